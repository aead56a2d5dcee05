# nirtrack_eval: the paper's metrics and alignment (Umeyama; ICP with PCL in
# icp.cpp only) and reading the published trajectories from a recording.
find_package(PCL 1.10 REQUIRED COMPONENTS common registration kdtree search)
add_library(nirtrack_eval STATIC src/metrics.cpp src/icp.cpp src/recording_input.cpp src/registered.cpp)
target_include_directories(nirtrack_eval PUBLIC include)
target_include_directories(nirtrack_eval SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(nirtrack_eval PUBLIC Eigen3::Eigen nirtrack_common nirtrack_record
                      PRIVATE nirtrack_geometry ${PCL_LIBRARIES} nirtrack_warnings)
