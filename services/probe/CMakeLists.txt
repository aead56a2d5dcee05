# nirtrack-probe: synthetic traffic and its loss/latency report (nirtrack_probe).
add_executable(nirtrack-probe main.cpp)
target_link_libraries(nirtrack-probe PRIVATE nirtrack_probe nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-probe)
