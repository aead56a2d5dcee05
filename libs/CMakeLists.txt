# One library per concept: libs/<module>/include/nirtrack/<module>/ holds the
# public headers (namespace nirtrack::<module>), libs/<module>/src/ the code.
# No library here uses DDS; the service mains under services/ wire topics to
# them (docs/architecture.md, "Layout").
add_subdirectory(tool)
add_subdirectory(launch)
add_subdirectory(probe)
add_subdirectory(record)
add_subdirectory(sim)
add_subdirectory(capture)
add_subdirectory(track)
add_subdirectory(depth)
add_subdirectory(calibrate)
add_subdirectory(eval)
add_subdirectory(igtl_bridge)
add_subdirectory(console)
