# nirtrack_capture is plain (time stamps, frame ids, auto exposure, GigE
# Vision discovery); nirtrack_capture_aravis wraps a camera through Aravis.
add_library(nirtrack_capture STATIC src/auto_exposure.cpp src/frame_timing.cpp src/gige_discovery.cpp)
target_include_directories(nirtrack_capture PUBLIC include)
target_link_libraries(nirtrack_capture PUBLIC nirtrack_common PRIVATE nirtrack_warnings)

find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS_CAPTURE REQUIRED IMPORTED_TARGET aravis-0.8)
add_library(nirtrack_capture_aravis STATIC src/aravis_camera.cpp)
target_include_directories(nirtrack_capture_aravis PUBLIC include)
target_link_libraries(nirtrack_capture_aravis PUBLIC nirtrack_common PRIVATE nirtrack_capture PkgConfig::ARAVIS_CAPTURE nirtrack_warnings)
