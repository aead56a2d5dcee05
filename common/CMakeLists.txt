# nirtrack_common: what every process shares, without DDS (status values,
# logging, clocks, config, command line, signals).
configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/nirtrack/common/version.h @ONLY)

add_library(nirtrack_common STATIC
  src/clock.cpp
  src/cli.cpp
  src/config.cpp
  src/log.cpp
  src/pgm.cpp
  src/signals.cpp
  src/tcp.cpp
  src/text_file.cpp)
target_include_directories(nirtrack_common PUBLIC include ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(nirtrack_common PUBLIC Threads::Threads PRIVATE yaml-cpp nirtrack_warnings)

# nirtrack_dds: the DDS layer (participant, typed readers/writers, generic
# readers for tools, JSON of messages, service runtime and ServiceStatus).
add_library(nirtrack_dds STATIC
  src/dds/endpoint.cpp
  src/dds/generic_reader.cpp
  src/dds/image_view_writer.cpp
  src/dds/message_json.cpp
  src/dds/participant.cpp
  src/dds/service.cpp
  src/dds/status_reporter.cpp
  src/dds/topics.cpp
  src/dds/type_registry.cpp)
target_include_directories(nirtrack_dds PUBLIC include)
target_link_libraries(nirtrack_dds PUBLIC nirtrack_common nirtrack_msgs fastrtps fastcdr
                      nlohmann_json::nlohmann_json PRIVATE nirtrack_warnings)
target_compile_definitions(nirtrack_dds PRIVATE NIRTRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# nirtrack_geometry: camera models and rigid transforms (Eigen), no DDS.
add_library(nirtrack_geometry STATIC
  src/geometry/pinhole_camera.cpp
  src/geometry/plenoptic_geometry.cpp
  src/geometry/rigid.cpp
  src/geometry/rigid_fit.cpp)
target_include_directories(nirtrack_geometry PUBLIC include)
target_link_libraries(nirtrack_geometry PUBLIC Eigen3::Eigen PRIVATE nirtrack_warnings)

# nirtrack_calibration_io: calibration files (OpenCV FileStorage YAML) and
# their validation, shared by the calibration service, the tracker and the
# bench. OpenCV stays inside this library.
find_package(OpenCV REQUIRED COMPONENTS core)
# nirtrack_image_io: image files through OpenCV imgcodecs (raw frames from
# PNG/TIFF/PGM, grey images out) for the tools and the bench.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(nirtrack_image_io STATIC src/image_file.cpp)
target_link_libraries(nirtrack_image_io PUBLIC nirtrack_common PRIVATE opencv_core opencv_imgproc opencv_imgcodecs nirtrack_warnings)
target_include_directories(nirtrack_image_io SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# tinyxml2 (Raytrix RayCalibData XML); Fast DDS depends on it too.
find_package(tinyxml2 REQUIRED)
add_library(nirtrack_calibration_io STATIC src/calibration/calibration_files.cpp src/calibration/plenoptic_description_file.cpp
            src/calibration/raytrix_calibration.cpp)
target_include_directories(nirtrack_calibration_io PUBLIC include)
target_link_libraries(nirtrack_calibration_io PUBLIC nirtrack_geometry nirtrack_common nirtrack_msgs
                      PRIVATE opencv_core yaml-cpp tinyxml2::tinyxml2 nirtrack_warnings)
target_include_directories(nirtrack_calibration_io SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
