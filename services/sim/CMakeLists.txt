# nirtrack-sim: the virtual bench (nirtrack_sim) serving its cameras over
# GigE Vision (nirtrack_sim_gige) and its references over DDS.
add_executable(nirtrack-sim main.cpp)
target_link_libraries(nirtrack-sim PRIVATE nirtrack_sim nirtrack_sim_gige nirtrack_calibration_io nirtrack_image_io nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-sim)
