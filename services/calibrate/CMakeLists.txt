# nirtrack-calibrate: wires image, depth, tracking and robot topics to
# nirtrack_calibrate and serves the result on the durable calibration topics.
add_executable(nirtrack-calibrate main.cpp)
target_link_libraries(nirtrack-calibrate PRIVATE nirtrack_calibrate nirtrack_calibration_io nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-calibrate)
