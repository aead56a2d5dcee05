# nirtrack-eval: eval_core is the plain library (the paper's metrics and
# alignment -- Umeyama, ICP with PCL in icp.cpp only -- and reading the
# published trajectories from a recording); the main prints and writes tables.
find_package(PCL 1.10 REQUIRED COMPONENTS common registration kdtree search)
add_library(nirtrack_eval_core STATIC metrics.cpp icp.cpp recording_input.cpp)
target_include_directories(nirtrack_eval_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(nirtrack_eval_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(nirtrack_eval_core PUBLIC Eigen3::Eigen nirtrack_common nirtrack_record_core
                      PRIVATE ${PCL_LIBRARIES} nirtrack_warnings)

add_executable(nirtrack-eval main.cpp)
target_link_libraries(nirtrack-eval PRIVATE nirtrack_eval_core nlohmann_json::nlohmann_json nirtrack_warnings)
install(TARGETS nirtrack-eval)
