# The recording library, used by nirtrack-record, nirtrack-replay,
# nirtrack-eval and `nirtrack-depth export`: nirtrack_mcap is the MCAP writer,
# reader and recovery; nirtrack_record adds DDS sample <-> protobuf codecs,
# the recorder's queue and files, and the player's schedule. No DDS.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)

add_library(nirtrack_mcap STATIC src/mcap.cpp)
target_include_directories(nirtrack_mcap PUBLIC include)
target_link_libraries(nirtrack_mcap PUBLIC nirtrack_common PRIVATE PkgConfig::LZ4 PkgConfig::ZSTD ZLIB::ZLIB nirtrack_warnings)
set_target_properties(nirtrack_mcap PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(nirtrack_record STATIC src/message_codec.cpp src/recorder.cpp src/player.cpp src/record_tools.cpp)
target_include_directories(nirtrack_record PUBLIC include)
target_link_libraries(nirtrack_record PUBLIC nirtrack_mcap nirtrack_msgs nirtrack_proto nirtrack_common
                      PRIVATE nlohmann_json::nlohmann_json nirtrack_warnings)
