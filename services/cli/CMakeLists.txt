# nirtrack: the command-line tool (topics, echo, control, launch).
add_executable(nirtrack main.cpp launch_command.cpp)
target_link_libraries(nirtrack PRIVATE nirtrack_dds nirtrack_launch nirtrack_warnings)
install(TARGETS nirtrack)
