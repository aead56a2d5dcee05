// Plenoptic depth benchmark (issue 6, first version): on a bench-rendered raw
// frame (bench preset, static fixture): virtual-depth error per lens, metric
// depth error of the depth image against the true depth over the 30 mm
// volume, valid fraction; time for dense (1 and 2 threads) and targeted
// (10 marker regions, one thread). docs/performance.md.
//   depth_bench [--repeat N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "bench_outputs.h"
#include "depth_image.h"
#include "plenoptic_renderer.h"
#include "scene.h"
#include "virtual_depth.h"

using namespace nirtrack;
using namespace nirtrack::depth;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
    int repeat = 5;
    double ring = 1.8;  // the 6 first-ring and 6 sqrt(3) neighbours: better and faster than adding the 2-pitch ring
    int steps = MatchParams{}.steps;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
            repeat = std::max(1, std::atoi(argv[++i]));
        } else if (!std::strcmp(argv[i], "--ring") && i + 1 < argc) {
            ring = std::atof(argv[++i]);
        } else if (!std::strcmp(argv[i], "--steps") && i + 1 < argc) {
            steps = std::atoi(argv[++i]);
        } else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::printf("usage: depth_bench [--repeat N] [--ring PITCHES] [--steps N]\n");
            return 0;
        } else {
            std::fprintf(stderr, "depth_bench: unknown argument '%s'\n", argv[i]);
            return 2;
        }
    }
    sim::ScenarioOptions s;
    s.motion_path = "static";
    const sim::Rig rig = sim::make_rig(s);
    const msg::PlenopticDescription d = sim::plenoptic_description(rig);
    const auto g = *geometry_from_description(d);
    sim::PlenopticRenderer r(s, rig);
    std::vector<uint8_t> raw(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px);
    std::vector<float> ztrue;
    const sim::SceneState scene = sim::scene_at(s, rig, 0.0);
    r.render(scene, s.plenoptic_exposure_us, s.plenoptic_gain, 0, raw.data(), g.sensor_width_px, &ztrue);
    const MicroLensGrid grid(g, ring);
    const RawView view{raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px};
    const Vignetting vig = estimate_vignetting(view, grid);
    MatchParams p;
    p.steps = steps;

    auto time_ms = [&](int threads, const std::vector<uint8_t>* sel) {
        std::vector<double> t;
        std::vector<LensDepth> out;
        for (int k = 0; k < repeat; ++k) {
            const auto t0 = Clock::now();
            out = estimate_virtual_depth(view, grid, p, threads, &vig, sel);
            t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        }
        std::sort(t.begin(), t.end());
        return std::pair{t[t.size() / 2], out};
    };
    const auto [dense1, lenses] = time_ms(1, nullptr);
    const auto [dense2, lenses2] = time_ms(2, nullptr);
    (void)lenses2;

    // Accuracy: virtual depth per lens, metric depth per depth-image pixel.
    std::vector<double> dv;
    for (size_t k = 0; k < lenses.size(); ++k) {
        const Lens& l = grid.lenses()[k];
        const float z = ztrue[static_cast<size_t>(std::lround(l.image_center_px.y())) * g.sensor_width_px +
                              static_cast<size_t>(std::lround(l.image_center_px.x()))];
        if (!std::isfinite(z) || !std::isfinite(lenses[k].v)) continue;
        const double vt = g.virtual_depth_of_z(z);
        if (vt < p.v_min * 1.05 || vt > p.v_max * 0.95) continue;
        dv.push_back(lenses[k].v - vt);
    }
    DepthProducts prod;
    make_products(grid, lenses, view, vig, d, 0.5, prod);
    std::vector<float> truth(prod.image.depth_mm().size());
    std::vector<uint8_t> albedo(truth.size());
    r.render_depth(scene, static_cast<int>(prod.image.width_px()), static_cast<int>(prod.image.height_px()),
                   prod.image.fx_px(), prod.image.fy_px(), prod.image.cx_px(), prod.image.cy_px(), truth.data(), albedo.data());
    double sq = 0;
    int n = 0, in_volume = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
        if (!(truth[i] > 185 && truth[i] < 215)) continue;
        ++in_volume;
        if (!std::isfinite(prod.image.depth_mm()[i])) continue;
        const double e = prod.image.depth_mm()[i] - truth[i];
        sq += e * e;
        ++n;
    }
    double vsq = 0;
    for (double e : dv) vsq += e * e;
    std::sort(dv.begin(), dv.end());

    // Targeted: 10 regions of 24 + 12 px around marker-like points spread over the view.
    std::vector<uint8_t> sel(grid.lenses().size(), 0);
    for (int m = 0; m < 10; ++m) {
        const Eigen::Vector2d c(d.virtual_cx_px() + (m % 5 - 2) * 60.0, d.virtual_cy_px() + (m / 5 - 0.5) * 80.0);
        for (size_t k = 0; k < sel.size(); ++k) {
            if ((grid.lenses()[k].image_center_px - c).norm() <= 36.0) sel[k] = 1;  // centres ~ virtual px here
        }
    }
    const auto [targeted1, tl] = time_ms(1, &sel);
    (void)tl;
    int selected = 0;
    for (uint8_t v : sel) selected += v;

    std::printf("## Plenoptic depth, bench preset (%dx%d raw, %zu lenses), static fixture\n\n", g.sensor_width_px,
                g.sensor_height_px, grid.lenses().size());
    std::printf("| figure | value |\n|---|---|\n");
    std::printf("| virtual depth error per lens (in 1.05 v_min..0.95 v_max) | RMS %.3f, p10 %.3f, median %.3f, p90 %.3f (%zu lenses) |\n",
                std::sqrt(vsq / std::max<size_t>(1, dv.size())), dv[dv.size() / 10], dv[dv.size() / 2], dv[dv.size() * 9 / 10],
                dv.size());
    std::printf("| metric depth RMSE over the 185-215 mm volume (depth image, 510x384) | %.3f mm |\n", std::sqrt(sq / std::max(1, n)));
    std::printf("| valid pixels in that volume | %.1f %% |\n", 100.0 * n / std::max(1, in_volume));
    std::printf("| dense, 1 thread | %.0f ms |\n| dense, 2 threads | %.0f ms |\n", dense1, dense2);
    std::printf("| targeted, 10 regions (%d lenses), 1 thread | %.1f ms |\n", selected, targeted1);
    return 0;
}
