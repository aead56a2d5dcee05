# nirtrack_launch: deployment files and the process supervisor behind
# `nirtrack launch` (services/cli/launch_command.cpp). No DDS.
add_library(nirtrack_launch STATIC src/deployment.cpp src/supervisor.cpp)
target_include_directories(nirtrack_launch PUBLIC include)
target_link_libraries(nirtrack_launch PUBLIC nirtrack_common PRIVATE yaml-cpp nlohmann_json::nlohmann_json nirtrack_warnings)
