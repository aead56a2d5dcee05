# nirtrack-eval: prints and writes the tables of nirtrack_eval.
add_executable(nirtrack-eval main.cpp)
target_link_libraries(nirtrack-eval PRIVATE nirtrack_eval nirtrack_calibration_io nirtrack_tool nlohmann_json::nlohmann_json nirtrack_warnings)
install(TARGETS nirtrack-eval)
