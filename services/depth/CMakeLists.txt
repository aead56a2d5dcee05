# nirtrack-depth: plenoptic raw frames to depth (nirtrack_depth_pipeline), and
# `nirtrack-depth export` of recordings (nirtrack_depth_export).
add_executable(nirtrack-depth main.cpp)
target_link_libraries(nirtrack-depth PRIVATE nirtrack_depth_pipeline nirtrack_depth_export nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-depth)
