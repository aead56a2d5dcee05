// Render-time benchmark of the virtual bench (Google Benchmark), one core:
// NIR frame (2048 x 1088, 4 markers, with noise), plenoptic bench preset
// (1020 x 767) and full preset (4080 x 3068). Targets: NIR <= 5 ms on the
// ideal preset, <= 25 ms on the realistic one (the camera's 50 ms period on
// half a core); bench raw <= 100 ms; full preset reported.
#include <benchmark/benchmark.h>

#include "nirtrack/sim/nir_renderer.h"
#include "nirtrack/sim/plenoptic_renderer.h"

namespace nirtrack::sim {
namespace {

// Args: markers, tissue layer (0/1), preset (0 ideal, 1 realistic), path
// (0 paper at 1 mm/s, 1 cardiac: up to ~100 mm/s, the longest motion blur).
void BM_NirFrame(benchmark::State& state) {
    ScenarioOptions s;
    s.marker_count = static_cast<int>(state.range(0));
    s.occlusion_kind = state.range(1) ? "tissue" : "none";
    s.preset = state.range(2) ? "realistic" : "ideal";
    if (state.range(3)) s.motion_path = "cardiac";
    const Rig rig = make_rig(s);
    NirRenderer r(s, rig);
    std::vector<uint8_t> frame(static_cast<size_t>(r.width()) * r.height());
    uint64_t i = 0;
    for (auto _ : state) {
        const SceneState scene = scene_at(s, rig, 0.05 * static_cast<double>(i));
        benchmark::DoNotOptimize(r.render(scene, 50000, 40, i++, frame.data(), r.width()));
    }
}
BENCHMARK(BM_NirFrame)
    ->Args({4, 0, 0, 0})
    ->Args({4, 0, 1, 0})
    ->Args({4, 1, 1, 0})
    ->Args({10, 0, 1, 0})
    ->Args({4, 0, 1, 1})
    ->Args({10, 0, 1, 1})
    ->Args({64, 0, 0, 0})
    ->Args({64, 0, 1, 0})
    ->Unit(benchmark::kMillisecond);

// Worst case for an auto-exposure loop: a new exposure every frame (each
// change re-noises one background realisation per frame).
void BM_NirFrameNewExposureEveryFrame(benchmark::State& state) {
    ScenarioOptions s;
    const Rig rig = make_rig(s);
    NirRenderer r(s, rig);
    std::vector<uint8_t> frame(static_cast<size_t>(r.width()) * r.height());
    uint64_t i = 0;
    for (auto _ : state) {
        const SceneState scene = scene_at(s, rig, 0.05 * static_cast<double>(i));
        benchmark::DoNotOptimize(r.render(scene, 40000.0 + (i % 2) * 1000.0, 40, i, frame.data(), r.width()));
        ++i;
    }
}
BENCHMARK(BM_NirFrameNewExposureEveryFrame)->Unit(benchmark::kMillisecond);

void BM_PlenopticFrame(benchmark::State& state, const char* preset, const char* scene_kind,
                       const char* bench_preset = "realistic", const char* path = "paper") {
    ScenarioOptions s;
    s.plenoptic_preset = preset;
    s.scene_kind = scene_kind;
    s.preset = bench_preset;
    s.motion_path = path;
    const Rig rig = make_rig(s);
    PlenopticRenderer r(s, rig);
    std::vector<uint8_t> frame(static_cast<size_t>(r.width()) * r.height());
    uint64_t i = 0;
    for (auto _ : state) {
        const SceneState scene = scene_at(s, rig, 0.2 * static_cast<double>(i));
        r.render(scene, 20000, 10, i++, frame.data(), r.width());
        benchmark::DoNotOptimize(frame.data());
    }
}
BENCHMARK_CAPTURE(BM_PlenopticFrame, bench, "bench", "tool")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlenopticFrame, bench_ideal, "bench", "tool", "ideal")->Unit(benchmark::kMillisecond);
// Cardiac motion (~100 mm/s): the realistic frame's motion blur renders 3 sub-steps.
BENCHMARK_CAPTURE(BM_PlenopticFrame, bench_cardiac, "bench", "tool", "realistic", "cardiac")
    ->Unit(benchmark::kMillisecond);
// The deforming tissue patch (seed paper Table II): a height field intersected per ray.
BENCHMARK_CAPTURE(BM_PlenopticFrame, bench_tissue, "bench", "tissue")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlenopticFrame, full, "full", "tool")->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace nirtrack::sim

BENCHMARK_MAIN();
