# nirtrack-depth (issue 6, in progress): depth_core is the plain library
# (micro-lens grid, virtual depth by multi-baseline matching); no DDS.
add_library(nirtrack_depth_core STATIC depth_image.cpp lens_type_check.cpp pixel_noise.cpp still_average.cpp virtual_depth.cpp)
target_include_directories(nirtrack_depth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The matching kernel is the hot loop: -O3 and OpenMP SIMD reductions (no
# OpenMP runtime; float sums may be reordered there, nowhere else).
target_compile_options(nirtrack_depth_core PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-O3 -fopenmp-simd>)
target_compile_definitions(nirtrack_depth_core PRIVATE NIRTRACK_OPENMP_SIMD)
target_link_libraries(nirtrack_depth_core PUBLIC nirtrack_geometry nirtrack_common nirtrack_msgs Threads::Threads PRIVATE nirtrack_warnings)

# The CUDA backend (same kernel, match_kernel.h), or its never-available stub.
if(NIRTRACK_HAVE_CUDA)
  add_library(nirtrack_depth_cuda STATIC cuda/virtual_depth_cuda.cu)
  set_target_properties(nirtrack_depth_cuda PROPERTIES CUDA_STANDARD 17 CUDA_STANDARD_REQUIRED ON)
  target_compile_options(nirtrack_depth_cuda PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr>)
  target_link_libraries(nirtrack_depth_cuda PUBLIC nirtrack_depth_core PRIVATE CUDA::cudart_static)
  target_compile_definitions(nirtrack_depth_cuda PUBLIC NIRTRACK_HAVE_CUDA=1)
else()
  add_library(nirtrack_depth_cuda STATIC cuda/cuda_stub.cpp)
  target_link_libraries(nirtrack_depth_cuda PUBLIC nirtrack_depth_core PRIVATE nirtrack_warnings)
endif()

# Backend choice (CPU / CUDA) around the kernel: what service, export and bench use.
add_library(nirtrack_depth_engine STATIC depth_engine.cpp)
target_link_libraries(nirtrack_depth_engine PUBLIC nirtrack_depth_core nirtrack_depth_cuda PRIVATE nirtrack_warnings)

# PCL only here (export.cpp), out of every other translation unit.
find_package(PCL 1.10 REQUIRED COMPONENTS common io)
# Description files (our YAML, Raytrix XML) and the image files of the tools
# (raw in, colour-mapped maps out; OpenCV only in depth_maps.cpp).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(nirtrack_depth_files STATIC description_source.cpp depth_maps.cpp)
target_include_directories(nirtrack_depth_files SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(nirtrack_depth_files PUBLIC nirtrack_depth_core nirtrack_calibration_io nirtrack_image_io
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs nirtrack_warnings)

add_executable(nirtrack-depth main.cpp export.cpp)
target_include_directories(nirtrack-depth PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(nirtrack-depth PRIVATE nirtrack_depth_engine nirtrack_depth_files nirtrack_calibration_io nirtrack_record_core nirtrack_dds yaml-cpp ${PCL_LIBRARIES} nirtrack_warnings)
install(TARGETS nirtrack-depth)
