# Benchmarks report figures (docs/performance.md); they never gate CI.
# bench/transport is a script over nirtrack-probe (two real processes).

find_package(benchmark REQUIRED)
add_executable(render_bench render/render_bench.cpp)
target_link_libraries(render_bench PRIVATE nirtrack_sim benchmark::benchmark nirtrack_warnings)

# Tracking: accuracy against ViSP vpDot2 (the seed paper's tracker) on the
# same rendered frames, time per frame, 3D update per depth frame.
add_executable(tracking_bench tracking/tracking_bench.cpp)
target_link_libraries(tracking_bench PRIVATE nirtrack_track nirtrack_sim nirtrack_warnings)
find_package(VISP QUIET COMPONENTS visp_blob)
if(VISP_FOUND)
  # ViSP 3.5's headers are not C++20-clean: its wrapper is a C++17 library.
  add_library(nirtrack_vpdot2_runner STATIC tracking/vpdot2_runner.cpp)
  set_target_properties(nirtrack_vpdot2_runner PROPERTIES CXX_STANDARD 17)
  target_link_libraries(nirtrack_vpdot2_runner PRIVATE ${VISP_LIBRARIES})
  target_include_directories(nirtrack_vpdot2_runner SYSTEM PRIVATE ${VISP_INCLUDE_DIRS})
  target_compile_definitions(tracking_bench PRIVATE NIRTRACK_HAVE_VISP)
  target_link_libraries(tracking_bench PRIVATE nirtrack_vpdot2_runner)
else()
  message(STATUS "ViSP not found: tracking_bench runs without the vpDot2 comparison (apt install libvisp-dev)")
endif()

# Plenoptic depth: accuracy against the bench's true depth, time dense / targeted.
add_executable(depth_bench depth/depth_bench.cpp)
target_link_libraries(depth_bench PRIVATE nirtrack_depth_engine nirtrack_sim nirtrack_warnings)

# The web console's per-request costs: live JPEG, /api/state, a request through the HTTP server.
if(TARGET nirtrack_console)
  add_executable(console_bench console/console_bench.cpp)
  target_link_libraries(console_bench PRIVATE nirtrack_console benchmark::benchmark nirtrack_warnings)
endif()
