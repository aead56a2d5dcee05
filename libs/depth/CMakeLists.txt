# nirtrack_depth: the plenoptic depth algorithms (micro-lens grid, virtual
# depth by multi-baseline matching, pixel noise, still averaging); no DDS.
# The matching kernel is the hot loop: -O3 and OpenMP SIMD reductions (no
# OpenMP runtime; float sums may be reordered there, nowhere else).
add_library(nirtrack_depth STATIC src/depth_image.cpp src/lens_type_check.cpp src/pixel_noise.cpp src/still_average.cpp
            src/virtual_depth.cpp)
target_include_directories(nirtrack_depth PUBLIC include)
target_compile_options(nirtrack_depth PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-O3 -fopenmp-simd>)
target_compile_definitions(nirtrack_depth PRIVATE NIRTRACK_OPENMP_SIMD)
target_link_libraries(nirtrack_depth PUBLIC nirtrack_geometry nirtrack_common nirtrack_msgs Threads::Threads PRIVATE nirtrack_warnings)

# The CUDA backend (same kernel, match_kernel.h), or its never-available stub.
if(NIRTRACK_HAVE_CUDA)
  add_library(nirtrack_depth_cuda STATIC src/cuda/virtual_depth_cuda.cu)
  set_target_properties(nirtrack_depth_cuda PROPERTIES CUDA_STANDARD 17 CUDA_STANDARD_REQUIRED ON)
  target_compile_options(nirtrack_depth_cuda PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr>)
  target_link_libraries(nirtrack_depth_cuda PUBLIC nirtrack_depth PRIVATE CUDA::cudart_static)
  target_compile_definitions(nirtrack_depth_cuda PUBLIC NIRTRACK_HAVE_CUDA=1)
else()
  add_library(nirtrack_depth_cuda STATIC src/cuda/cuda_stub.cpp)
  target_link_libraries(nirtrack_depth_cuda PUBLIC nirtrack_depth PRIVATE nirtrack_warnings)
endif()

# Backend choice (CPU / CUDA) around the kernel: what service, export and bench use.
add_library(nirtrack_depth_engine STATIC src/depth_engine.cpp)
target_link_libraries(nirtrack_depth_engine PUBLIC nirtrack_depth nirtrack_depth_cuda PRIVATE nirtrack_warnings)

# Description files (our YAML, Raytrix XML) and the image files of the tools
# (raw in, colour-mapped maps out; OpenCV only in depth_maps.cpp).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(nirtrack_depth_files STATIC src/description_source.cpp src/depth_maps.cpp)
target_include_directories(nirtrack_depth_files SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(nirtrack_depth_files PUBLIC nirtrack_depth nirtrack_calibration_io nirtrack_image_io
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs nirtrack_warnings)

# The service's per-frame work without DDS (DepthPipeline) and its options.
add_library(nirtrack_depth_pipeline STATIC src/depth_pipeline.cpp src/options.cpp)
target_link_libraries(nirtrack_depth_pipeline PUBLIC nirtrack_depth_engine nirtrack_depth_files nirtrack_calibration_io
                      PRIVATE nirtrack_warnings)

# `nirtrack-depth export`: depth of recorded raw frames to point clouds and
# maps. PCL only here, out of every other translation unit.
find_package(PCL 1.10 REQUIRED COMPONENTS common io)
add_library(nirtrack_depth_export STATIC src/export.cpp)
target_include_directories(nirtrack_depth_export SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(nirtrack_depth_export PUBLIC nirtrack_depth_engine nirtrack_depth_files
                      PRIVATE nirtrack_record ${PCL_LIBRARIES} nirtrack_warnings)
