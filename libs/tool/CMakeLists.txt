# nirtrack_tool: a marker fixture's definition and its file loader, shared by
# the tracker (tool pose) and the calibration (robot registration).
add_library(nirtrack_tool STATIC src/tool_definition.cpp)
target_include_directories(nirtrack_tool PUBLIC include)
target_link_libraries(nirtrack_tool PUBLIC Eigen3::Eigen nirtrack_common PRIVATE nirtrack_geometry yaml-cpp nirtrack_warnings)
