# nirtrack-capture: camera_core is plain (time stamps, frame ids, auto exposure,
# GigE Vision discovery); the Aravis wrapper and the service main wire a camera to DDS.
add_library(nirtrack_capture_core STATIC auto_exposure.cpp frame_timing.cpp gige_discovery.cpp)
target_include_directories(nirtrack_capture_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_capture_core PRIVATE nirtrack_warnings)

find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS_CAPTURE REQUIRED IMPORTED_TARGET aravis-0.8)
add_library(nirtrack_capture_aravis STATIC aravis_camera.cpp)
target_include_directories(nirtrack_capture_aravis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_capture_aravis PUBLIC nirtrack_common PRIVATE nirtrack_capture_core PkgConfig::ARAVIS_CAPTURE nirtrack_warnings)

add_executable(nirtrack-capture main.cpp)
target_link_libraries(nirtrack-capture PRIVATE nirtrack_capture_core nirtrack_capture_aravis nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-capture)
