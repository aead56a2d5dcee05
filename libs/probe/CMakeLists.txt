# nirtrack_probe: the traffic pattern and loss/latency accounting of nirtrack-probe.
add_library(nirtrack_probe STATIC src/probe_traffic.cpp)
target_include_directories(nirtrack_probe PUBLIC include)
target_link_libraries(nirtrack_probe PUBLIC nirtrack_msgs nirtrack_common PRIVATE nirtrack_warnings)
