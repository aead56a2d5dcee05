# Benchmarks report figures (docs/performance.md); they never gate CI.
# bench/transport is a script over nirtrack-probe (two real processes).

find_package(benchmark REQUIRED)
add_executable(render_bench render/render_bench.cpp)
target_link_libraries(render_bench PRIVATE nirtrack_sim_core benchmark::benchmark nirtrack_warnings)
