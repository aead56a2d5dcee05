# nirtrack-calibrate: calibrate_core is the plain library (board detection,
# Zhang intrinsics, camera-to-camera and robot registration, the plenoptic
# metric model, the versioned calibration directory; OpenCV calib3d inside,
# not in its headers); the main wires image, depth, tracking and robot topics
# to it and serves the result on the durable calibration topics.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
add_library(nirtrack_calibrate_core STATIC board.cpp intrinsics.cpp extrinsics.cpp store.cpp)
target_include_directories(nirtrack_calibrate_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(nirtrack_calibrate_core SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(nirtrack_calibrate_core PUBLIC Eigen3::Eigen nirtrack_common nirtrack_calibration_io nirtrack_msgs
                      PRIVATE opencv_calib3d opencv_imgproc opencv_core yaml-cpp nirtrack_warnings)

add_executable(nirtrack-calibrate main.cpp)
target_link_libraries(nirtrack-calibrate PRIVATE nirtrack_calibrate_core nirtrack_tracking_core nirtrack_calibration_io nirtrack_dds yaml-cpp nirtrack_warnings)
install(TARGETS nirtrack-calibrate)
