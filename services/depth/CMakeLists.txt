# nirtrack-depth: plenoptic raw frames to depth (nirtrack_depth_engine), and
# `nirtrack-depth export` of recordings (nirtrack_depth_export).
add_executable(nirtrack-depth main.cpp)
target_link_libraries(nirtrack-depth PRIVATE nirtrack_depth_engine nirtrack_depth_files nirtrack_depth_export nirtrack_calibration_io
                      nirtrack_dds yaml-cpp nirtrack_warnings)
install(TARGETS nirtrack-depth)
