add_executable(nirtrack main.cpp)
target_link_libraries(nirtrack PRIVATE nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack)
