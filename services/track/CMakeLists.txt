# nirtrack-track: tracking_core is the plain algorithm library (blob
# detection, association, 3D fusion, depth lookup, tool fit; no DDS); the
# main wires the NIR, depth, calibration and command topics to it.
add_library(nirtrack_tracking_core STATIC
  assignment.cpp
  background_model.cpp
  blob_detector.cpp
  depth_index.cpp
  fusion3d.cpp
  pipeline.cpp
  motion_imm.cpp
  reidentify.cpp
  tool_fit.cpp
  tracker2d.cpp)
target_include_directories(nirtrack_tracking_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_tracking_core PUBLIC Eigen3::Eigen nirtrack_common nirtrack_geometry nirtrack_msgs nirtrack_calibration_io PRIVATE yaml-cpp nirtrack_warnings)

add_executable(nirtrack-track main.cpp)
target_link_libraries(nirtrack-track PRIVATE nirtrack_tracking_core nirtrack_calibration_io nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-track)
