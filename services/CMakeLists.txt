# One folder per executable: its main wires DDS topics to a library of
# libs/ (the algorithms, without DDS). No service links another's code.
add_subdirectory(cli)
add_subdirectory(probe)
add_subdirectory(sim)
add_subdirectory(capture)
add_subdirectory(track)
add_subdirectory(depth)
add_subdirectory(calibrate)
add_subdirectory(record)
add_subdirectory(eval)
add_subdirectory(igtl)
add_subdirectory(console)
