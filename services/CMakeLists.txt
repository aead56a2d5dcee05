# One folder per executable. Each service has a plain algorithm library (no
# DDS) and a thin main that wires topics to it; tools have only a main.
add_subdirectory(launch)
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
