# nirtrack-record and nirtrack-replay. record_core is the plain library (MCAP
# writer/reader/recovery, DDS sample <-> protobuf, the recorder's queue and
# files, the replayer's schedule; no DDS); the mains wire topics to it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)

add_library(nirtrack_mcap STATIC mcap.cpp)
target_include_directories(nirtrack_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_mcap PUBLIC nirtrack_common PRIVATE PkgConfig::LZ4 PkgConfig::ZSTD ZLIB::ZLIB nirtrack_warnings)
set_target_properties(nirtrack_mcap PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(nirtrack_record_core STATIC message_codec.cpp recorder.cpp player.cpp record_tools.cpp)
target_include_directories(nirtrack_record_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_record_core PUBLIC nirtrack_mcap nirtrack_msgs nirtrack_proto nirtrack_common
                      PRIVATE nlohmann_json::nlohmann_json nirtrack_warnings)

add_executable(nirtrack-record main.cpp)
target_link_libraries(nirtrack-record PRIVATE nirtrack_record_core nirtrack_dds nlohmann_json::nlohmann_json nirtrack_warnings)
add_executable(nirtrack-replay replay_main.cpp)
target_link_libraries(nirtrack-replay PRIVATE nirtrack_record_core nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-record nirtrack-replay)
