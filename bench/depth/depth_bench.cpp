// Plenoptic depth benchmark: bench-rendered raw frames (bench
// preset) of the textured fixture plate with its marker domes at poses along
// the paper path, which spans the 50 x 50 x 30 mm volume. Reports the
// virtual-depth error per lens (against the true depth at the micro-image
// centre; "smooth" lenses see less than 0.3 mm of depth change, the others
// straddle a dome or the plate edge), the metric depth error of the depth
// image against the true depth of each pixel's ray (every pixel whose truth is
// in the volume), the valid fraction, and the time for dense (1 and 2 threads)
// and targeted (10 marker regions, one thread). docs/performance.md.
//   depth_bench [--repeat N] [--poses N] [--ring PITCHES] [--steps N] [--radius F] [--presmooth A]
//   [--no-noise] [--no-filter]
//               [--v-min V] [--v-max V] [--smooth PITCHES] [--smooth-ratio R] [--no-fixed-support]
//               [--no-edge] [--by-depth]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>

#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/depth/depth_engine.h"
#include "nirtrack/depth/depth_image.h"
#include "nirtrack/depth/pixel_noise.h"
#include "nirtrack/depth/virtual_depth.h"
#include "nirtrack/sim/bench_outputs.h"
#include "nirtrack/sim/plenoptic_renderer.h"
#include "nirtrack/sim/scene.h"

using namespace nirtrack;
using namespace nirtrack::depth;
using Clock = std::chrono::steady_clock;

namespace {

struct Errors {
    std::vector<double> e;
    void add(double x) { e.push_back(x); }
    std::string summary() {
        if (e.empty()) return "none";
        std::sort(e.begin(), e.end());
        double q = 0, m = 0;
        for (double x : e) q += x * x, m += x;
        char buf[160];
        std::snprintf(buf, sizeof buf, "RMS %.3f, mean %+.3f, p5 %+.3f, p50 %+.3f, p95 %+.3f (%zu)",
                      std::sqrt(q / e.size()), m / e.size(), e[e.size() / 20], e[e.size() / 2],
                      e[e.size() * 19 / 20], e.size());
        return buf;
    }
    double rms() const {
        double q = 0;
        for (double x : e) q += x * x;
        return e.empty() ? 0 : std::sqrt(q / e.size());
    }
};

}  // namespace

int main(int argc, char** argv) {
    int repeat = 5, poses = 6;
    MatchParams p;
    double ring = 1.8;  // the 6 first-ring and 6 sqrt(3) neighbours (the service default)
    bool noise = true;
    std::string backend = "cpu", preset = "bench";
    std::string board_pose;           // --board: the calibration board in front of the fixture
    std::string noise_model = "off";  // as the service (depth.noise.model)
    std::string metric_file;          // --metric: the metric model of this description file (a calibration's)
    bool by_depth = false;            // --by-depth: errors binned by the true depth
    double speckle = 0.0;
    int average =
        1;  // --average: the mean of N frames of the same pose (independent noise), rounded to 8 bit
    for (int i = 1; i < argc; ++i) {
        const auto arg = [&](const char* name) { return !std::strcmp(argv[i], name) && i + 1 < argc; };
        if (arg("--repeat")) {
            repeat = std::max(1, std::atoi(argv[++i]));
        } else if (std::strcmp(argv[i], "--by-depth") == 0) {
            by_depth = true;
        } else if (arg("--average")) {
            average = std::max(1, std::atoi(argv[++i]));
        } else if (arg("--poses")) {
            poses = std::max(1, std::atoi(argv[++i]));
        } else if (arg("--ring")) {
            ring = std::atof(argv[++i]);
        } else if (arg("--steps")) {
            p.steps = std::atoi(argv[++i]);
        } else if (arg("--radius")) {
            p.radius_fraction = std::atof(argv[++i]);
        } else if (arg("--backend")) {
            backend = argv[++i];
        } else if (arg("--preset")) {
            preset = argv[++i];
        } else if (arg("--presmooth")) {
            p.presmooth = std::atof(argv[++i]);
        } else if (arg("--smooth")) {
            p.smooth_pitches = std::atof(argv[++i]);
        } else if (arg("--smooth-ratio")) {
            p.smooth_ratio = std::atof(argv[++i]);
        } else if (arg("--smooth-sigmas")) {
            p.smooth_sigmas = std::atof(argv[++i]);
        } else if (arg("--noise-correction")) {
            p.noise_correction = std::atof(argv[++i]);
        } else if (arg("--noise-model")) {
            // off (the default, as the service), description (the bench camera's sensor noise),
            // auto (estimated from the frames), or "K,F" (variance = K DN + F)
            noise_model = argv[++i];
            p.noise_auto = noise_model == "auto";
            p.noise_dn_per_e = p.noise_floor_dn2 = 0;
            if (noise_model != "auto" && noise_model != "off" && noise_model != "description" &&
                std::sscanf(noise_model.c_str(), "%lf,%lf", &p.noise_dn_per_e, &p.noise_floor_dn2) != 2) {
                std::fprintf(stderr,
                             "depth_bench: --noise-model takes description, auto, off or K,F (not '%s')\n",
                             noise_model.c_str());
                return 2;
            }
        } else if (arg("--v-min")) {
            p.v_min = std::atof(argv[++i]);
        } else if (arg("--v-max")) {
            p.v_max = std::atof(argv[++i]);
        } else if (arg("--board")) {
            board_pose = argv[++i];
        } else if (arg("--metric")) {
            metric_file = argv[++i];
        } else if (arg("--speckle")) {
            speckle = std::atof(argv[++i]);
        } else if (!std::strcmp(argv[i], "--no-noise")) {
            noise = false;
        } else if (!std::strcmp(argv[i], "--no-edge")) {
            p.edge_samples = false;
        } else if (!std::strcmp(argv[i], "--no-fixed-support")) {
            p.fixed_support = false;
        } else if (!std::strcmp(argv[i], "--no-filter")) {
            p.median_filter = false;
        } else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::printf(
                "usage: depth_bench [--repeat N] [--poses N] [--ring PITCHES] [--steps N] [--radius "
                "FRACTION]\n"
                "                   [--presmooth A] [--v-min V] [--v-max V] [--smooth PITCHES] "
                "[--smooth-ratio R] [--smooth-sigmas K]\n"
                "                   [--no-fixed-support] [--no-edge] [--no-noise] [--no-filter] [--backend "
                "cpu|cuda|auto]\n"
                "                   [--preset bench|full] [--board \"x y z rx ry rz\" [--speckle A]] "
                "[--by-depth] [--metric FILE]\n"
                "                   [--noise-model description|auto|off|K,F] [--noise-correction SHARE] "
                "[--average N]\n"
                "  Renders the fixture at N poses along the paper path (the 50x50x30 mm volume) and\n"
                "  prints accuracy and timing as markdown (docs/performance.md). --board: the calibration\n"
                "  checkerboard in front at that pose (world, mm and degrees), speckled by A. --metric: use "
                "the\n"
                "  metric model of that description file (a calibration's plenoptic_description.yaml) "
                "instead of\n"
                "  the bench's true one. --average: each pose's frame is the mean of N renders with "
                "independent\n"
                "  noise (a still scene averaged, as depth.average_still does).\n");
            return 0;
        } else {
            std::fprintf(stderr, "depth_bench: unknown argument '%s' (try --help)\n", argv[i]);
            return 2;
        }
    }
    sim::ScenarioOptions s;
    if (!board_pose.empty()) {
        s.board_enabled = true;
        s.board_poses = {board_pose};
        s.board_speckle = speckle;
    }
    s.motion_path = "paper";
    s.speed_mm_s = 1.0;
    s.plenoptic_noise = noise;
    s.plenoptic_preset = preset;
    const sim::Rig rig = sim::make_rig(s);
    msg::PlenopticDescription d = sim::plenoptic_description(rig, &s);
    const auto g = *geometry_from_description(d);
    if (!metric_file.empty()) {
        // A calibrated metric model (nirtrack-calibrate's plenoptic_description.yaml) instead of the
        // bench's true thin lens: its error on this scene, which the calibration never saw.
        auto cal = calibration::read_plenoptic_description(metric_file);
        if (!cal) {
            std::fprintf(stderr, "depth_bench: %s\n", cal.message().c_str());
            return 1;
        }
        if (cal->sensor_width_px() != d.sensor_width_px() ||
            cal->sensor_height_px() != d.sensor_height_px()) {
            std::fprintf(stderr, "depth_bench: %s is for a %ux%u sensor, the %s preset is %ux%u\n",
                         metric_file.c_str(), cal->sensor_width_px(), cal->sensor_height_px(), preset.c_str(),
                         d.sensor_width_px(), d.sensor_height_px());
            return 1;
        }
        d.metric(cal->metric());
        std::printf("metric model: %s (%s)\n", metric_file.c_str(), d.metric().kind().c_str());
    }
    sim::PlenopticRenderer r(s, rig);
    const MicroLensGrid grid(g, ring, p.smooth_pitches);
    std::vector<uint8_t> raw(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px);
    std::vector<float> ztrue;
    const RawView view{raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px};
    DepthEngine engine1(p, 1, backend), engine2(p, 2, backend);
    if (noise_model == "description") {
        // As the service does: the description's sensor noise at the frames' gain.
        engine1.set_noise_model(noise_from_description(d, s.plenoptic_gain));
        engine2.set_noise_model(noise_from_description(d, s.plenoptic_gain));
    }
    std::printf("backend: %s\n\n", engine1.note().c_str());
    double gpu_kernel_ms = 0, focus_ms = 0;

    Errors v_smooth, v_rough, z_all, z_smooth;
    // --by-depth: smooth-surface errors binned by the true depth (1 mm of z;
    // 0.25 of virtual depth), to see a bias that depends on depth.
    std::map<int, Errors> z_by_depth, v_by_depth, w_by_depth;
    int in_volume = 0, valid = 0;
    double zmin = 1e9, zmax = -1e9;
    double dense1 = 0, dense2 = 0, targeted1 = 0;
    int selected_lenses = 0;
    const double period = sim::paper_path_length_mm() / s.speed_mm_s;
    for (int pose = 0; pose < poses; ++pose) {
        const double t = period * (pose + 0.5) / poses;
        const sim::SceneState scene = sim::scene_at(s, rig, t);
        r.render(scene, s.plenoptic_exposure_us, s.plenoptic_gain, static_cast<uint64_t>(pose), raw.data(),
                 g.sensor_width_px, &ztrue);
        if (average > 1) {
            // A still scene seen N times: the mean frame (what depth.average_still does).
            std::vector<uint32_t> sum(raw.begin(), raw.end());
            std::vector<uint8_t> more(raw.size());
            for (int k = 1; k < average; ++k) {
                r.render(scene, s.plenoptic_exposure_us, s.plenoptic_gain,
                         static_cast<uint64_t>(pose) + 100000u * k, more.data(), g.sensor_width_px, nullptr);
                for (size_t j = 0; j < sum.size(); ++j) sum[j] += more[j];
            }
            for (size_t j = 0; j < sum.size(); ++j)
                raw[j] = static_cast<uint8_t>((sum[j] + average / 2) / average);
        }
        const Vignetting vig = estimate_vignetting(view, grid);
        const auto time_ms = [&](int threads, const std::vector<uint8_t>* sel) {
            std::vector<double> times;
            std::vector<LensDepth> out;
            DepthEngine& e = threads == 1 ? engine1 : engine2;
            for (int k = 0; k < (pose == 0 ? repeat : 1); ++k) {
                const auto t0 = Clock::now();
                out = e.estimate(view, grid, vig, sel);
                times.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
                if (!sel) gpu_kernel_ms = e.last_gpu_kernel_ms();
            }
            std::sort(times.begin(), times.end());
            return std::pair{times[times.size() / 2], out};
        };
        const auto [t1, lenses] = time_ms(1, nullptr);
        if (pose == 0) {
            const PixelNoise& n = engine1.noise();
            if (n.valid) {
                std::printf("pixel noise model (first frame): variance = %.4f DN + %.3f DN^2", n.dn_per_e,
                            n.floor_dn2);
                if (p.noise_auto) {
                    std::printf(", estimated (%d levels, %ld px)\n\n", n.levels, n.samples);
                } else {
                    std::printf(", %s\n\n", noise_model == "description" ? "the description's" : "as given");
                }
            } else {
                std::printf("pixel noise model: none (%s)\n\n", n.why.c_str());
            }
            dense1 = t1;
            dense2 = time_ms(2, nullptr).first;
            // Targeted: 10 regions of 36 raw px (3 lens pitches, ~2.4 mm) around
            // marker-like points spread over the view.
            std::vector<uint8_t> sel(grid.lenses().size(), 0);
            for (int m = 0; m < 10; ++m) {
                const Eigen::Vector2d c(d.virtual_cx_px() + (m % 5 - 2) * 60.0,
                                        d.virtual_cy_px() + (m / 5 - 0.5) * 80.0);
                for (size_t k = 0; k < sel.size(); ++k) {
                    if ((grid.lenses()[k].image_center_px - c).norm() <= 36.0) sel[k] = 1;
                }
            }
            for (uint8_t f : sel) selected_lenses += f;
            targeted1 = time_ms(1, &sel).first;
        }
        // Virtual depth per lens.
        for (size_t k = 0; k < lenses.size(); ++k) {
            const Lens& l = grid.lenses()[k];
            const int cx = static_cast<int>(std::lround(l.image_center_px.x())),
                      cy = static_cast<int>(std::lround(l.image_center_px.y()));
            const float z = ztrue[static_cast<size_t>(cy) * g.sensor_width_px + cx];
            if (!std::isfinite(z) || !std::isfinite(lenses[k].v)) continue;
            const double vt = g.virtual_depth_of_z(z);
            if (vt < p.v_min * 1.05 || vt > p.v_max * 0.95) continue;
            double lo = 1e9, hi = -1e9;
            for (int yy = -4; yy <= 4; ++yy) {
                for (int xx = -4; xx <= 4; ++xx) {
                    const float zz = ztrue[static_cast<size_t>(cy + yy) * g.sensor_width_px + cx + xx];
                    if (std::isfinite(zz)) lo = std::min(lo, double(zz)), hi = std::max(hi, double(zz));
                }
            }
            (hi - lo < 0.3 ? v_smooth : v_rough).add(lenses[k].v - vt);
            if (by_depth && hi - lo < 0.3) {
                const int bin = static_cast<int>(std::floor(vt * 4));
                v_by_depth[bin].add(lenses[k].v - vt);
                // The same in w = 1/v (what the matching measures), as v units: -v^2 dw.
                w_by_depth[bin].add(-vt * vt * (1.0 / lenses[k].v - 1.0 / vt));
            }
        }
        if (pose == 0) {
            msg::Image focus;
            const auto t0 = Clock::now();
            render_total_focus(grid, lenses, engine1.prepared(), d, 0.5, focus);
            focus_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        }
        // Metric depth per depth-image pixel.
        DepthProducts prod;
        make_products(grid, lenses, view, vig, d, 0.5, prod);
        const int w = static_cast<int>(prod.image.width_px()), h = static_cast<int>(prod.image.height_px());
        std::vector<float> truth(static_cast<size_t>(w) * h);
        std::vector<uint8_t> albedo(truth.size());
        r.render_depth(scene, w, h, prod.image.fx_px(), prod.image.fy_px(), prod.image.cx_px(),
                       prod.image.cy_px(), truth.data(), albedo.data());
        for (int y = 1; y + 1 < h; ++y) {
            for (int x = 1; x + 1 < w; ++x) {
                const size_t i = static_cast<size_t>(y) * w + x;
                if (!(truth[i] > 185 && truth[i] < 215)) continue;
                ++in_volume;
                zmin = std::min(zmin, double(truth[i]));
                zmax = std::max(zmax, double(truth[i]));
                const float z = prod.image.depth_mm()[i];
                if (!std::isfinite(z)) continue;
                ++valid;
                z_all.add(z - truth[i]);
                // Smooth: the true depth within +-3 depth-image pixels (~1.2 lens pitches) varies < 0.3 mm.
                double lo = 1e9, hi = -1e9;
                for (int yy = std::max(0, y - 3); yy <= std::min(h - 1, y + 3); ++yy) {
                    for (int xx = std::max(0, x - 3); xx <= std::min(w - 1, x + 3); ++xx) {
                        const float zz = truth[static_cast<size_t>(yy) * w + xx];
                        lo = std::min(lo, double(zz)), hi = std::max(hi, double(zz));
                    }
                }
                if (hi - lo < 0.3) z_smooth.add(z - truth[i]);
                if (by_depth && hi - lo < 0.3)
                    z_by_depth[static_cast<int>(std::floor(truth[i]))].add(z - truth[i]);
            }
        }
    }

    std::printf(
        "## Plenoptic depth, %s preset (%dx%d raw, %zu lenses), %d poses on the paper path (true z "
        "%.0f..%.0f mm)\n\n",
        preset.c_str(), g.sensor_width_px, g.sensor_height_px, grid.lenses().size(), poses, zmin, zmax);
    std::printf("| figure | value |\n|---|---|\n");
    std::printf("| virtual depth error, smooth lenses | %s |\n", v_smooth.summary().c_str());
    std::printf("| virtual depth error, lenses on a dome or edge | %s |\n", v_rough.summary().c_str());
    std::printf("| metric depth error, all pixels in the 185..215 mm volume | %s mm |\n",
                z_all.summary().c_str());
    std::printf("| metric depth error, pixels on smooth surface | %s mm |\n", z_smooth.summary().c_str());
    std::printf("| **metric depth RMSE (all) / valid pixels in the volume** | **%.3f mm / %.1f %%** |\n",
                z_all.rms(), 100.0 * valid / std::max(1, in_volume));
    std::printf("| dense, 1 thread | %.0f ms |\n| dense, 2 threads | %.0f ms |\n", dense1, dense2);
    std::printf("| targeted, 10 regions (%d lenses), 1 thread | %.1f ms |\n", selected_lenses, targeted1);
    if (gpu_kernel_ms > 0) std::printf("| dense, GPU kernel alone | %.2f ms |\n", gpu_kernel_ms);
    std::printf("| total-focus image (half size), 1 thread | %.0f ms |\n", focus_ms);
    if (by_depth) {
        const auto mean = [](const Errors& e) {
            double m = 0;
            for (double x : e.e) m += x;
            return e.e.empty() ? 0.0 : m / e.e.size();
        };
        std::printf(
            "\n### Error on smooth surface by true depth\n\n| true z [mm] | mean [mm] | RMS [mm] | pixels "
            "|\n|---|---|---|---|\n");
        for (auto& [bin, e] : z_by_depth) {
            if (e.e.size() >= 50)
                std::printf("| %d | %+.3f | %.3f | %zu |\n", bin, mean(e), e.rms(), e.e.size());
        }
        std::printf(
            "\n| true virtual depth | mean | median | RMS | mean of -v^2 dw | lenses "
            "|\n|---|---|---|---|---|---|\n");
        for (auto& [bin, e] : v_by_depth) {
            if (e.e.size() < 20) continue;
            std::sort(e.e.begin(), e.e.end());
            std::printf("| %.2f..%.2f | %+.4f | %+.4f | %.4f | %+.4f | %zu |\n", bin / 4.0, (bin + 1) / 4.0,
                        mean(e), e.e[e.e.size() / 2], e.rms(), mean(w_by_depth[bin]), e.e.size());
        }
    }
    return 0;
}
