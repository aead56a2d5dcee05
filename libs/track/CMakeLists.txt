# nirtrack_track: the tracking algorithms (blob detection, association, 3D
# fusion, depth lookup, tool pose, the per-frame pipeline); no DDS.
add_library(nirtrack_track STATIC
  src/assignment.cpp
  src/background_model.cpp
  src/blob_detector.cpp
  src/depth_index.cpp
  src/free_layout.cpp
  src/fusion3d.cpp
  src/pipeline.cpp
  src/motion_imm.cpp
  src/reidentify.cpp
  src/tool_fit.cpp
  src/tracker2d.cpp
  src/track_options.cpp)
target_include_directories(nirtrack_track PUBLIC include)
target_link_libraries(nirtrack_track PUBLIC Eigen3::Eigen nirtrack_common nirtrack_geometry nirtrack_msgs nirtrack_calibration_io
                      nirtrack_tool PRIVATE yaml-cpp nirtrack_warnings)
