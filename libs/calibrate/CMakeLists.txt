# nirtrack_calibrate: board detection, Zhang intrinsics, camera-to-camera
# and robot registration, the plenoptic metric model, the versioned
# calibration directory (OpenCV calib3d inside, not in its headers), and the
# board and robot workflows as objects (collection, solver, files); no DDS.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
add_library(nirtrack_calibrate STATIC src/board.cpp src/intrinsics.cpp src/extrinsics.cpp src/store.cpp src/options.cpp
            src/messages.cpp src/board_workflow.cpp src/robot_workflow.cpp src/offline.cpp)
target_include_directories(nirtrack_calibrate PUBLIC include)
target_include_directories(nirtrack_calibrate SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(nirtrack_calibrate PUBLIC Eigen3::Eigen nirtrack_common nirtrack_calibration_io nirtrack_msgs nirtrack_tool
                      PRIVATE nirtrack_geometry opencv_calib3d opencv_imgproc opencv_core yaml-cpp nirtrack_warnings)
