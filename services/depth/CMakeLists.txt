# nirtrack-depth (issue 6, in progress): depth_core is the plain library
# (micro-lens grid, virtual depth by multi-baseline matching); no DDS.
add_library(nirtrack_depth_core STATIC depth_image.cpp virtual_depth.cpp)
target_include_directories(nirtrack_depth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The matching kernel is the hot loop: -O3 and OpenMP SIMD reductions (no
# OpenMP runtime; float sums may be reordered there, nowhere else).
target_compile_options(nirtrack_depth_core PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-O3 -fopenmp-simd>)
target_compile_definitions(nirtrack_depth_core PRIVATE NIRTRACK_OPENMP_SIMD)
target_link_libraries(nirtrack_depth_core PUBLIC nirtrack_geometry nirtrack_common nirtrack_msgs Threads::Threads PRIVATE nirtrack_warnings)

add_executable(nirtrack-depth main.cpp)
target_link_libraries(nirtrack-depth PRIVATE nirtrack_depth_core nirtrack_dds yaml-cpp nirtrack_warnings)
install(TARGETS nirtrack-depth)
