# nirtrack-track: wires the NIR, depth, calibration and command topics to
# the tracking pipeline (nirtrack_track).
add_executable(nirtrack-track main.cpp)
target_link_libraries(nirtrack-track PRIVATE nirtrack_track nirtrack_calibration_io nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-track)
