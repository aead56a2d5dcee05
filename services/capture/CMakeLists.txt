# nirtrack-capture: a GigE Vision camera (nirtrack_capture_aravis) to the image topic.
add_executable(nirtrack-capture main.cpp)
target_link_libraries(nirtrack-capture PRIVATE nirtrack_capture nirtrack_capture_aravis nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-capture)
