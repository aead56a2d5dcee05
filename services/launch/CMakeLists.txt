# nirtrack_launch_core: deployment files and the process supervisor behind
# `nirtrack launch` (services/cli/launch_command.cpp). No DDS.
add_library(nirtrack_launch_core STATIC deployment.cpp supervisor.cpp)
target_include_directories(nirtrack_launch_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_launch_core PUBLIC nirtrack_common PRIVATE yaml-cpp nlohmann_json::nlohmann_json nirtrack_warnings)
