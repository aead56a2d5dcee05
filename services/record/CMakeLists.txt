# nirtrack-record and nirtrack-replay: DDS topics to and from MCAP files
# through the recording library (nirtrack_record).
add_executable(nirtrack-record main.cpp)
target_link_libraries(nirtrack-record PRIVATE nirtrack_record nirtrack_dds nlohmann_json::nlohmann_json nirtrack_warnings)
add_executable(nirtrack-replay replay_main.cpp)
target_link_libraries(nirtrack-replay PRIVATE nirtrack_record nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-record nirtrack-replay)
