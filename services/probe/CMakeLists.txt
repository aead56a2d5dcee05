add_library(nirtrack_probe_core STATIC probe_traffic.cpp)
target_include_directories(nirtrack_probe_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_probe_core PUBLIC nirtrack_msgs nirtrack_common PRIVATE nirtrack_warnings)

add_executable(nirtrack-probe main.cpp)
target_link_libraries(nirtrack-probe PRIVATE nirtrack_probe_core nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-probe)
