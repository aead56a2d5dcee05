// Tracking benchmark on bench-rendered NIR frames (docs/performance.md):
//
//  1. 2D accuracy, side by side with ViSP vpDot2 configured as in the seed
//     paper (gray 100..255, ellipsoid shape test, size precision 0.1, lost
//     markers searched in a box around the last position), on the same
//     frames: centre RMSE against the renderer's true projection, with no
//     occlusion, blood and tissue; and time per frame.
//  2. Time to track 10 markers in a 2048x1088 frame (2D tracker alone and the
//     whole per-frame pipeline with 3D fusion), one core.
//  3. The 3D update per depth frame (depth index build + every marker's depth
//     lookup and late-measurement fusion) for 1, 10 and 64 markers, at two
//     depth-grid sizes.
//  4. The tool's 3D error in process: the whole pipeline on the 4-marker
//     fixture at 1 mm/s with no occlusion, blood and tissue (no robot, no
//     DDS), as rendered and noise-free.
//  5. Free markers on moving tissue in process: the tissue patch's markers
//     (no layout) on the paper path, breathing and cardiac motion, each
//     marker's 3D error against the truth and the normalised error (NEES)
//     of the published covariance.
//
//   tracking_bench [--frames N] [--quick] [--tool-only] [--free-only] ... (--help)
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/sim/bench_outputs.h"
#include "nirtrack/sim/nir_renderer.h"
#include "nirtrack/sim/plenoptic_renderer.h"
#include "nirtrack/sim/scene.h"
#include "nirtrack/track/pipeline.h"
#include "nirtrack/track/tool_fit.h"
#include "nirtrack/track/track_options.h"
#include "nirtrack/track/tracker2d.h"

#ifdef NIRTRACK_HAVE_VISP
#include "vpdot2_runner.h"
constexpr bool kHaveVisp = true;
#else
constexpr bool kHaveVisp = false;
#endif

using namespace nirtrack;
using namespace nirtrack::sim;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

struct Frames {
    int w = 0, h = 0;
    std::vector<std::vector<uint8_t>> images;
    std::vector<NirFrameTruth> truth;
    std::vector<int64_t> stamps;
};

// The 4-marker fixture on the paper path at 1 mm/s under `occlusion`, with or
// without sensor noise; background_dn >= 0: that NIR background level.
// --preset, --seed: the bench every section renders.
struct BenchScene {
    std::string preset = "realistic";
    int64_t seed = 1;
    std::vector<std::string> assignments;        // --set KEY=VALUE: any scenario key (realism.*, ...)
    std::vector<std::string> track_assignments;  // --track-set KEY=VALUE: a tracker key (tools.*, ...)
};
BenchScene& bench_scene() {
    static BenchScene b;
    return b;
}

void apply_assignments(ScenarioOptions& s) {
    if (bench_scene().assignments.empty()) return;
    ConfigSchema schema;
    s.declare(schema);
    if (Status st = load_config(schema, "", bench_scene().assignments); !st) {
        std::fprintf(stderr, "tracking_bench: --set: %s\n", st.message().c_str());
        std::exit(2);
    }
}

// --track-set KEY=VALUE: tracker keys (tools.*, free.*, ...) applied over `po`.
track::PipelineOptions with_track_assignments(const track::PipelineOptions& po) {
    if (bench_scene().track_assignments.empty()) return po;
    track::TrackOptions to;
    to.pipeline = po;
    ConfigSchema schema;
    to.declare(schema);
    if (Status st = load_config(schema, "", bench_scene().track_assignments); !st) {
        std::fprintf(stderr, "tracking_bench: --track-set: %s\n", st.message().c_str());
        std::exit(2);
    }
    return to.pipeline;
}

ScenarioOptions paper_1mm(const char* occlusion, bool noise, double background_dn) {
    ScenarioOptions s;
    s.preset = bench_scene().preset;
    s.seed = bench_scene().seed;
    apply_assignments(s);
    s.occlusion_kind = occlusion;
    s.nir_noise = noise;
    s.motion_path = "paper";
    s.speed_mm_s = 1.0;
    if (background_dn >= 0) s.background_dn = background_dn;
    return s;
}

Frames render(const ScenarioOptions& s, int count) {
    const Rig rig = make_rig(s);
    NirRenderer r(s, rig);
    Frames f;
    f.w = rig.nir.width_px;
    f.h = rig.nir.height_px;
    for (int k = 0; k < count; ++k) {
        const double t = k / s.nir_rate_hz + 0.5e-6 * s.nir_exposure_us;
        std::vector<uint8_t> img(static_cast<size_t>(f.w) * f.h);
        f.truth.push_back(r.render(scene_at(s, rig, t), s.nir_exposure_us, s.nir_gain,
                                   static_cast<uint64_t>(k), img.data(), f.w));
        f.images.push_back(std::move(img));
        f.stamps.push_back(1'000'000'000LL + static_cast<int64_t>(std::llround(t * 1e9)));
    }
    return f;
}

struct Result2D {
    double rmse_px = NAN, max_px = NAN, ms_p50 = NAN, ms_p99 = NAN;
    double reported_px = NAN;  // median sqrt(cov_xx + cov_yy) the detector reported (compare with rmse_px)
    int losses = 0, samples = 0, from_model = 0;
    Eigen::Vector2d bias{0, 0};  // sum of errors; mean after the run
};

// Error sums and per-frame times -> the figures of one tracker on one frame set.
void finish(Result2D& r, double sum_sq, double max_px, const std::vector<double>& times) {
    r.rmse_px = std::sqrt(sum_sq / std::max(1, r.samples));
    r.max_px = max_px;
    r.ms_p50 = percentile(times, 0.5);
    r.ms_p99 = percentile(times, 0.99);
    r.bias /= std::max(1, r.samples);
}

Result2D run_ours(const Frames& f, const track::BlobParams& blob) {
    track::Tracker2DParams tp;
    tp.blob = blob;
    track::Tracker2D tracker(tp);
    const track::ImageView8 v0{f.images[0].data(), f.w, f.h, f.w};
    const auto ids = tracker.auto_detect(v0, f.stamps[0]);
    // id -> true marker (nearest at frame 0)
    std::vector<int> truth_of(ids.size() + 16, -1);
    std::vector<track::MarkerObservation> first = tracker.update(v0, f.stamps[0] + 1);
    for (const auto& o : first) {
        double best = 1e9;
        for (size_t k = 0; k < f.truth[0].markers.size(); ++k) {
            const double d = (f.truth[0].markers[k].pixel - Eigen::Vector2d(o.u, o.v)).norm();
            if (d < best) best = d, truth_of[o.id] = static_cast<int>(k);
        }
    }
    Result2D r;
    double sq = 0, mx = 0;
    std::vector<double> times, reported;
    for (size_t i = 1; i < f.images.size(); ++i) {
        const track::ImageView8 v{f.images[i].data(), f.w, f.h, f.w};
        const auto t0 = Clock::now();
        const auto obs = tracker.update(v, f.stamps[i] + 1);
        times.push_back(ms_since(t0));
        for (const auto& o : obs) {
            if (!o.measured) {
                ++r.losses;
                continue;
            }
            const auto& m = f.truth[i].markers[truth_of[o.id]];
            const double e = (m.pixel - Eigen::Vector2d(o.u, o.v)).norm();
            r.bias += Eigen::Vector2d(o.u, o.v) - m.pixel;
            r.from_model += o.blob.background_from_model ? 1 : 0;
            reported.push_back(std::sqrt(o.cov_xx + o.cov_yy));
            sq += e * e;
            mx = std::max(mx, e);
            ++r.samples;
        }
    }
    finish(r, sq, mx, times);
    r.reported_px = percentile(reported, 0.5);
    return r;
}

#ifdef NIRTRACK_HAVE_VISP
Result2D run_vpdot2(const Frames& f) {
    VpDot2Runner runner;
    std::vector<VpDot2Point> clicks;
    for (const auto& m : f.truth[0].markers)
        clicks.push_back({m.pixel.x(), m.pixel.y(), true});  // on the true centre
    runner.init(f.images[0].data(), f.w, f.h, clicks);
    Result2D r;
    double sq = 0, mx = 0;
    std::vector<double> times;
    for (size_t i = 1; i < f.images.size(); ++i) {
        const auto t0 = Clock::now();
        const std::vector<VpDot2Point> c = runner.track(f.images[i].data(), f.w, f.h);
        times.push_back(ms_since(t0));
        for (size_t k = 0; k < c.size(); ++k) {
            if (!c[k].ok) {
                ++r.losses;
                continue;
            }
            const double e = (f.truth[i].markers[k].pixel - Eigen::Vector2d(c[k].u, c[k].v)).norm();
            r.bias += Eigen::Vector2d(c[k].u, c[k].v) - f.truth[i].markers[k].pixel;
            sq += e * e;
            mx = std::max(mx, e);
            ++r.samples;
        }
    }
    finish(r, sq, mx, times);
    return r;
}
#endif

track::PipelineOptions pipeline_options() {
    track::PipelineOptions o;
    o.requests_enabled = false;
    return o;
}

void setup_calibration(track::TrackingPipeline& p, const Rig& rig) {
    (void)p.set_camera_calibration(bench_nir_calibration(rig));
    for (const auto& r : bench_registrations(rig)) (void)p.set_registration(r);
}

msg::Image image_msg(const Frames& f, size_t i) {
    msg::Image m;
    m.header().stamp_ns(f.stamps[i]);
    m.header().seq(i);
    m.camera("nir");
    m.encoding("mono8");
    m.width_px(static_cast<uint32_t>(f.w));
    m.height_px(static_cast<uint32_t>(f.h));
    m.step_bytes(static_cast<uint32_t>(f.w));
    m.data(f.images[i]);
    return m;
}

// A depth frame of `scene` on the plenoptic camera's virtual grid scaled by
// `scale` (the true surface), as the depth service would publish it.
msg::DepthImage rendered_depth(PlenopticRenderer& pr, const SceneState& scene,
                               const msg::PlenopticDescription& d, double scale) {
    const int w = static_cast<int>(std::lround(d.virtual_width_px() * scale));
    const int h = static_cast<int>(std::lround(d.virtual_height_px() * scale));
    msg::DepthImage depth;
    depth.width_px(static_cast<uint32_t>(w));
    depth.height_px(static_cast<uint32_t>(h));
    depth.fx_px(d.virtual_fx_px() * scale);
    depth.fy_px(d.virtual_fy_px() * scale);
    depth.cx_px((d.virtual_cx_px() + 0.5) * scale - 0.5);
    depth.cy_px((d.virtual_cy_px() + 0.5) * scale - 0.5);
    depth.depth_mm().resize(static_cast<size_t>(w) * h);
    depth.intensity().resize(static_cast<size_t>(w) * h);
    pr.render_depth(scene, w, h, depth.fx_px(), depth.fy_px(), depth.cx_px(), depth.cy_px(),
                    depth.depth_mm().data(), depth.intensity().data());
    return depth;
}

// The tool's 3D error in process: the whole tracking pipeline (2D, undistortion,
// 3D filters, the tool's pose) on bench-rendered NIR frames of the 4-marker
// fixture on the paper path at 1 mm/s, with depth frames rendered at every 4th
// NIR frame's time (the true surface plus white noise, depth_noise_mm per
// point) and fused three NIR frames late, as the depth service's would be.
// Error: the published markers' mean against the true one, per axis in the NIR
// frame, after removing each axis' mean (the alignment's translation); the
// robot's noise, its sampling and DDS are not in it (docs/performance.md).
struct ToolError {
    double x = NAN, y = NAN, z = NAN, norm = NAN;
    int samples = 0, frames = 0;
};

// The tool section's settings beyond the blob detector's.
struct ToolCase {
    int frames = 440;             // --tool-frames: 20 s after the first 2 s
    double depth_noise_mm = 0.4;  // --depth-noise: white noise on the rendered depth, mm
    bool pose_smooth = true;      // --no-pose-smooth: track.tools.pose_smooth off
    double pose_switch = -1;      // --pose-switch: its model switch probability per frame (< 0: the default)
    double pose_accel = -1;  // --pose-accel: its smooth model's acceleration noise, mm/s^2 (< 0: the default)
    double background_dn = -1;  // --background DN: the scene's NIR background level (< 0: the scenario's)
    double speed_mm_s = 1.0;    // --tool-speed: along the paper path
    double lag_ms =
        0.0;  // --tool-lag-ms: > 0: predicted this far past each exposure middle (track.predict_to_publish)
    double exposure_us =
        -1;  // --tool-exposure-us, --tool-gain: the NIR camera's (< 0: the scenario's, 50 ms, 40)
    double gain = -1;
    double fusion_accel = -1;         // --fusion-accel: fusion.accel_mm_s2 (< 0: the default)
    bool predict_z_from_pose = true;  // --no-predict-z-from-pose: track.predict_z_from_pose off
};

ToolError run_tool(const char* occlusion, bool noise, const track::BlobParams& blob, const ToolCase& c) {
    ScenarioOptions s = paper_1mm(occlusion, noise, c.background_dn);
    s.speed_mm_s = c.speed_mm_s;
    if (c.exposure_us > 0) s.nir_exposure_us = c.exposure_us;
    if (c.gain >= 0) s.nir_gain = c.gain;
    const int frames = c.frames;
    const Rig rig = make_rig(s);
    const Transform nir_T_world = rig.world_T_nir.inverse();
    NirRenderer nir(s, rig);
    PlenopticRenderer pr(s, rig);
    const std::string dir = "/tmp/nirtrack-tracking-bench-" + std::to_string(::getpid());
    std::vector<tool::ToolDefinition> tools;
    if (write_bench_calibration(dir, rig, s)) {
        auto loaded = tool::load_tool_definitions(dir + "/fixture.yaml");
        if (loaded) tools = std::move(*loaded);
    }
    track::PipelineOptions po;
    po.requests_enabled = false;
    po.tracker.blob = blob;
    po.tools_pose_smooth = c.pose_smooth;
    if (c.pose_accel > 0) po.tools_pose_smooth_accel_mm_s2 = c.pose_accel;
    if (c.pose_switch > 0) po.tools_pose_smooth_switch = c.pose_switch;
    if (c.fusion_accel > 0) po.fusion.accel_mm_s2 = c.fusion_accel;
    const int64_t lag_ns = static_cast<int64_t>(std::llround(c.lag_ms * 1e6));
    int64_t frame_stamp = 0;
    if (lag_ns > 0) {
        po.predict_to_publish = true;
        po.predict_z_from_pose = c.predict_z_from_pose;
        po.publish_clock = [&frame_stamp, lag_ns] { return frame_stamp + lag_ns; };
    }
    po = with_track_assignments(po);
    track::TrackingPipeline p(po, tools);
    setup_calibration(p, rig);
    const msg::PlenopticDescription d = plenoptic_description(rig);
    const double scale = 0.5;
    std::vector<msg::DepthImage> pending;  // rendered, waiting for their 3-frame delay
    std::mt19937 rng(11);
    std::normal_distribution<float> depth_noise(0.0f, static_cast<float>(c.depth_noise_mm));
    std::vector<Eigen::Vector3d> err;
    Frames f;
    f.w = rig.nir.width_px;
    f.h = rig.nir.height_px;
    f.images.resize(1);
    f.stamps.resize(1);
    f.images[0].resize(static_cast<size_t>(f.w) * f.h);
    for (int k = 0; k < frames; ++k) {
        const double t = k / s.nir_rate_hz + 0.5e-6 * s.nir_exposure_us;
        const SceneState scene = scene_at(s, rig, t);
        const NirFrameTruth truth = nir.render(scene, s.nir_exposure_us, s.nir_gain, static_cast<uint64_t>(k),
                                               f.images[0].data(), f.w);
        f.stamps[0] = 1'000'000'000LL + static_cast<int64_t>(std::llround(t * 1e9));
        frame_stamp = f.stamps[0];
        track::FrameOutputs out;
        (void)p.process_frame(image_msg(f, 0), 0, out);
        if (k % 4 == 0) {
            msg::DepthImage depth = rendered_depth(pr, scene, d, scale);
            depth.header().stamp_ns(f.stamps[0]);
            for (float& z : depth.depth_mm()) z += depth_noise(rng);
            pending.push_back(std::move(depth));
        }
        if (k % 4 == 3 && !pending.empty()) {
            track::DepthOutputs dout;
            (void)p.process_depth(pending.front(), dout);
            pending.erase(pending.begin());
        }
        if (k < 40 || out.markers.markers().size() != truth.markers.size()) continue;
        Eigen::Vector3d mean(0, 0, 0), truth_mean(0, 0, 0);
        for (const auto& m : out.markers.markers())
            mean +=
                Eigen::Vector3d(m.position_nir_mm().x(), m.position_nir_mm().y(), m.position_nir_mm().z());
        // Where the markers are at the publish time (the exposure middle without a lag).
        for (const auto& m : scene_at(s, rig, t + 1e-9 * static_cast<double>(lag_ns)).markers) {
            truth_mean += nir_T_world * m.position_world_mm;
        }
        const double n = static_cast<double>(truth.markers.size());
        err.push_back(mean / n - truth_mean / n);
    }
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    ToolError r;
    r.frames = frames - 40;
    r.samples = static_cast<int>(err.size());
    if (err.empty()) return r;
    Eigen::Vector3d mean(0, 0, 0);
    for (const auto& e : err) mean += e;
    mean /= static_cast<double>(err.size());
    Eigen::Vector3d sq(0, 0, 0);
    for (const auto& e : err) sq += (e - mean).cwiseAbs2();
    sq /= static_cast<double>(err.size());
    r.x = std::sqrt(sq.x());
    r.y = std::sqrt(sq.y());
    r.z = std::sqrt(sq.z());
    r.norm = std::sqrt(sq.sum());
    return r;
}

// Free markers on moving tissue in process: the four markers of the tissue
// patch (no layout given), with depth frames as in the tool section (the true
// surface + depth_noise_mm, every 4th NIR frame, fused three NIR frames late).
// Each published TRACKING marker with a 3D position is scored against the true
// position of the marker it was matched to (the nearest, within 3 px, when its
// id first appeared; a glint matches none and is not scored): the 3D RMS per
// axis, the mean error (bias) and the normalised error per axis, e^2 / sigma^2
// with sigma from the published covariance (1: the covariance is honest).
struct FreeError {
    Eigen::Vector3d rms{NAN, NAN, NAN};
    Eigen::Vector3d bias{NAN, NAN, NAN};
    Eigen::Vector3d nees{NAN, NAN, NAN};    // mean e^2 / sigma^2 per axis
    double norm = NAN, worst_marker = NAN;  // 3D RMS over all; of the worst marker
    int samples = 0, frames = 0;
};

// --free-csv: every scored sample of the free-marker section (motion, free.pose_z, t, marker, error, sigma).
std::FILE*& free_csv() {
    static std::FILE* f = nullptr;
    return f;
}

FreeError run_free(const std::string& motion, bool free_pose, const track::BlobParams& blob,
                   const ToolCase& c) {
    ScenarioOptions s = paper_1mm("none", true, c.background_dn);
    s.scene_kind = "tissue";
    if (motion != "paper") {
        s.motion_path = motion;
        s.periodic_amplitude_mm = 10.0;  // deploy/scenarios/breathing.yaml, cardiac.yaml
    }
    const Rig rig = make_rig(s);
    const Transform nir_T_world = rig.world_T_nir.inverse();
    NirRenderer nir(s, rig);
    PlenopticRenderer pr(s, rig);
    track::PipelineOptions po;
    po.requests_enabled = false;
    po.tracker.blob = blob;
    po = with_track_assignments(po);
    po.free_pose_z = free_pose;
    track::TrackingPipeline p(po, {});
    setup_calibration(p, rig);
    const msg::PlenopticDescription d = plenoptic_description(rig);
    std::vector<msg::DepthImage> pending;
    std::mt19937 rng(13);
    std::normal_distribution<float> depth_noise(0.0f, static_cast<float>(c.depth_noise_mm));
    Frames f;
    f.w = rig.nir.width_px;
    f.h = rig.nir.height_px;
    f.images.resize(1);
    f.stamps.resize(1);
    f.images[0].resize(static_cast<size_t>(f.w) * f.h);
    std::map<uint32_t, int> truth_of;                  // tracker id -> true marker index (-1: none)
    std::map<int, std::pair<double, int>> per_marker;  // true index -> sum of squares, samples
    Eigen::Vector3d sq(0, 0, 0), sum(0, 0, 0), nees(0, 0, 0);
    FreeError r;
    for (int k = 0; k < c.frames; ++k) {
        const double t = k / s.nir_rate_hz + 0.5e-6 * s.nir_exposure_us;
        const SceneState scene = scene_at(s, rig, t);
        const NirFrameTruth truth = nir.render(scene, s.nir_exposure_us, s.nir_gain, static_cast<uint64_t>(k),
                                               f.images[0].data(), f.w);
        f.stamps[0] = 1'000'000'000LL + static_cast<int64_t>(std::llround(t * 1e9));
        track::FrameOutputs out;
        (void)p.process_frame(image_msg(f, 0), 0, out);
        if (k % 4 == 0) {
            msg::DepthImage depth = rendered_depth(pr, scene, d, 0.5);
            depth.header().stamp_ns(f.stamps[0]);
            for (float& z : depth.depth_mm()) z += depth_noise(rng);
            pending.push_back(std::move(depth));
        }
        if (k % 4 == 3 && !pending.empty()) {
            track::DepthOutputs dout;
            (void)p.process_depth(pending.front(), dout);
            pending.erase(pending.begin());
        }
        for (const auto& m : out.markers.markers()) {
            if (truth_of.count(m.id())) continue;
            int best = -1;
            double best_px = 3.0;
            for (size_t i = 0; i < truth.markers.size(); ++i) {
                const double e = (truth.markers[i].pixel - Eigen::Vector2d(m.u_px(), m.v_px())).norm();
                if (e < best_px) best_px = e, best = static_cast<int>(i);
            }
            truth_of[m.id()] = best;
        }
        if (k < 40) continue;
        ++r.frames;
        for (const auto& m : out.markers.markers()) {
            const int i = truth_of[m.id()];
            if (i < 0 || m.state() != msg::MARKER_TRACKING || m.depth_source() == msg::DEPTH_NONE) continue;
            const Eigen::Vector3d e =
                Eigen::Vector3d(m.position_nir_mm().x(), m.position_nir_mm().y(), m.position_nir_mm().z()) -
                nir_T_world * scene.markers[static_cast<size_t>(i)].position_world_mm;
            const auto& cv = m.covariance_nir_mm2();
            const Eigen::Vector3d var(cv[0], cv[3], cv[5]);
            sq += e.cwiseAbs2();
            sum += e;
            nees += e.cwiseAbs2().cwiseQuotient(var.cwiseMax(1e-12));
            if (free_csv()) {
                std::fprintf(free_csv(), "%s,%d,%.3f,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", motion.c_str(),
                             free_pose ? 1 : 0, t, i, e.x(), e.y(), e.z(), std::sqrt(std::max(0.0, var.x())),
                             std::sqrt(std::max(0.0, var.y())), std::sqrt(std::max(0.0, var.z())));
            }
            per_marker[i].first += e.squaredNorm();
            ++per_marker[i].second;
            ++r.samples;
        }
    }
    if (r.samples == 0) return r;
    const double n = r.samples;
    r.rms = (sq / n).cwiseSqrt();
    r.bias = sum / n;
    r.nees = nees / n;
    r.norm = std::sqrt(sq.sum() / n);
    r.worst_marker = 0;
    for (const auto& [i, v] : per_marker)
        r.worst_marker = std::max(r.worst_marker, std::sqrt(v.first / v.second));
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    int frames = 200;
    bool quick = false, noise = true, tool_only = false, free_only = false;
    int free_frames = 440;  // --free-frames: the free-marker section's NIR frames (the first 40 not scored)
    bool tool_as_rendered = false;  // --tool-as-rendered: the tool section without its noise-free rerun
    ToolCase tool;                  // the tool section's settings
    track::BlobParams blob;         // --blob-margin, --floor-sigma, --iters, --ring-gap
    double& background_dn = tool.background_dn;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--no-noise")) {
            noise = false;
            continue;
        }
        if (!std::strcmp(argv[i], "--preset") && i + 1 < argc) {
            bench_scene().preset = argv[++i];
            continue;
        }
        if (!std::strcmp(argv[i], "--track-set") && i + 1 < argc) {
            bench_scene().track_assignments.push_back(argv[++i]);
            continue;
        }
        if (!std::strcmp(argv[i], "--set") && i + 1 < argc) {
            bench_scene().assignments.push_back(argv[++i]);
            continue;
        }
        if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
            bench_scene().seed = std::atoll(argv[++i]);
            continue;
        }
        if (!std::strcmp(argv[i], "--frames") && i + 1 < argc)
            frames = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--background") && i + 1 < argc)
            background_dn = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--iters") && i + 1 < argc)
            blob.centroid_iterations = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--ring-gap") && i + 1 < argc)
            blob.ring_gap_factor = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--box-ring"))
            blob.background_annulus = false;
        else if (!std::strcmp(argv[i], "--no-background-model"))
            blob.background_model = false;
        else if (!std::strcmp(argv[i], "--ring-px") && i + 1 < argc)
            blob.ring_px = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--blob-margin") && i + 1 < argc)
            blob.centroid_margin_px = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--floor-sigma") && i + 1 < argc)
            blob.centroid_floor_sigma = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--centre-floor") && i + 1 < argc)
            blob.centre_sigma_floor_px = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--quick"))
            quick = true;
        else if (!std::strcmp(argv[i], "--tool-only"))
            tool_only = true;
        else if (!std::strcmp(argv[i], "--free-only"))
            free_only = true;
        else if (!std::strcmp(argv[i], "--free-frames") && i + 1 < argc)
            free_frames = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--free-csv") && i + 1 < argc) {
            free_csv() = std::fopen(argv[++i], "w");
            if (!free_csv()) {
                std::fprintf(stderr, "tracking_bench: --free-csv %s: %s\n", argv[i], std::strerror(errno));
                return 2;
            }
            std::fprintf(free_csv(), "motion,free_pose_z,t_s,marker,ex_mm,ey_mm,ez_mm,sx_mm,sy_mm,sz_mm\n");
        } else if (!std::strcmp(argv[i], "--tool-as-rendered"))
            tool_as_rendered = true;
        else if (!std::strcmp(argv[i], "--pose-accel") && i + 1 < argc)
            tool.pose_accel = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--pose-switch") && i + 1 < argc)
            tool.pose_switch = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--no-pose-smooth"))
            tool.pose_smooth = false;
        else if (!std::strcmp(argv[i], "--depth-noise") && i + 1 < argc)
            tool.depth_noise_mm = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--tool-frames") && i + 1 < argc)
            tool.frames = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--tool-speed") && i + 1 < argc)
            tool.speed_mm_s = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--tool-lag-ms") && i + 1 < argc)
            tool.lag_ms = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--tool-exposure-us") && i + 1 < argc)
            tool.exposure_us = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--tool-gain") && i + 1 < argc)
            tool.gain = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--fusion-accel") && i + 1 < argc)
            tool.fusion_accel = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--no-predict-z-from-pose"))
            tool.predict_z_from_pose = false;
        else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::printf(
                "usage: tracking_bench [--preset realistic|ideal] [--seed N] [--set KEY=VALUE] [--track-set "
                "KEY=VALUE] [--frames N] "
                "[--quick] "
                "[--no-noise] [--background DN]\n"
                "                      [--free-only] [--free-frames N] [--free-csv FILE]\n"
                "                      [--blob-margin PX] [--iters N] [--ring-gap F] [--ring-px N] "
                "[--floor-sigma K]\n"
                "                      [--centre-floor PX] [--pose-switch P]\n"
                "                      [--box-ring] [--no-background-model]\n"
                "                      [--tool-only] [--tool-frames N] [--tool-as-rendered] [--depth-noise "
                "MM]\n"
                "                      [--no-pose-smooth] [--pose-accel MM_S2] [--tool-speed MM_S] "
                "[--tool-lag-ms MS]\n"
                "                      [--tool-exposure-us US] [--tool-gain G] [--fusion-accel MM_S2]\n"
                "                      [--no-predict-z-from-pose]\n"
                "2D accuracy vs ViSP vpDot2, time per frame, 3D update per depth frame, and the tool's 3D "
                "error\n"
                "in process (docs/performance.md).\n"
                "The blob options set the detector's blob.centroid_margin_px, centroid_iterations,\n"
                "ring_gap_factor, ring_px, centroid_floor_sigma, centre_sigma_floor_px (--centre-floor),\n"
                "background_annulus (off: --box-ring) and\n"
                "background_model (off: --no-background-model); --background the scene's NIR background "
                "level.\n"
                "--tool-only: only the tool section (--tool-frames NIR frames, the first 40 not scored; "
                "also\n"
                "rerun noise-free unless --tool-as-rendered); --depth-noise: white noise on its depth "
                "frames;\n"
                "--no-pose-smooth, --pose-accel, --pose-switch: tools.pose_smooth off, its smooth model's\n"
                "acceleration noise, its model switch probability per frame;\n"
                "--tool-speed: the paper path's speed (1 mm/s); --tool-lag-ms: the positions predicted this "
                "far\n"
                "past each exposure middle (track.predict_to_publish) and scored against the truth then;\n"
                "--tool-exposure-us, --tool-gain: the NIR camera's (50000, 40); --fusion-accel: "
                "fusion.accel_mm_s2;\n"
                "--no-predict-z-from-pose: track.predict_z_from_pose off.\n"
                "--free-only: only the free-marker section (the tissue patch's markers, no layout, on the "
                "paper\n"
                "path at 1 mm/s, breathing and cardiac motion; --free-frames NIR frames, the first 40 not "
                "scored;\n"
                "--free-csv: each of its scored samples, error and published sigma per axis, as CSV).\n");
            return 0;
        } else {
            std::fprintf(stderr, "tracking_bench: unknown argument '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    if (quick) frames = std::min(frames, 40);
    if (quick) tool.frames = std::min(tool.frames, 120);
    if (quick) free_frames = std::min(free_frames, 200);

    const auto free_section = [&] {
        ToolCase fc = tool;
        fc.frames = free_frames;
        std::printf(
            "\n## Free markers on moving tissue in process (4 markers on the tissue patch, no layout, %d "
            "frames)\n\n"
            "Each TRACKING marker with a 3D position against its true position (NIR frame, no mean removed); "
            "depth frames: the true surface + %.2f mm noise, every 4th NIR frame, 3 NIR frames late. NEES: "
            "the mean of e^2 / sigma^2 per axis, sigma from the published covariance (1: honest). "
            "free.pose_z: the markers' layout learned from the depth frames gives each a z in every NIR "
            "frame.\n\n"
            "| motion | free.pose_z | X mm | Y mm | Z mm | 3D mm | worst marker mm | bias X, Y, Z mm | NEES "
            "X, "
            "Y, Z | samples |\n|---|---|---|---|---|---|---|---|---|---|\n",
            free_frames - 40, fc.depth_noise_mm);
        for (const char* motion : {"paper", "breathing", "cardiac"}) {
            for (const bool on : {true, false}) {
                const FreeError e = run_free(motion, on, blob, fc);
                std::printf(
                    "| %s | %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f, %.3f, %.3f | %.2f, %.2f, %.2f | %d "
                    "|\n",
                    motion, on ? "on" : "off", e.rms.x(), e.rms.y(), e.rms.z(), e.norm, e.worst_marker,
                    e.bias.x(), e.bias.y(), e.bias.z(), e.nees.x(), e.nees.y(), e.nees.z(), e.samples);
                std::fflush(stdout);
            }
        }
    };
    if (free_only) {
        free_section();
        return 0;
    }

    const auto tool_section = [&] {
        std::printf(
            "\n## The tool's 3D error in process (4-marker fixture, paper path at %g mm/s, %d frames)\n\n"
            "The published markers' mean against the truth, each axis' mean removed; depth frames: the true "
            "surface + %.2f mm noise, 3 NIR frames late. No robot, no DDS.",
            tool.speed_mm_s, tool.frames - 40, tool.depth_noise_mm);
        if (tool.lag_ms > 0)
            std::printf(" Predicted %.1f ms past each exposure middle, scored then.", tool.lag_ms);
        if (tool.exposure_us > 0 || tool.gain >= 0)
            std::printf(" NIR exposure %g us, gain %g.", tool.exposure_us, tool.gain);
        std::printf(
            "\n\n| condition | image noise | X mm | Y mm | Z mm | norm mm | frames with the tool "
            "|\n|---|---|---|---|---|---|---|\n");
        for (const bool with_noise : {noise, false}) {
            for (const char* occ : {"none", "blood", "tissue"}) {
                const ToolError e = run_tool(occ, with_noise, blob, tool);
                std::printf("| %s | %s | %.4f | %.4f | %.4f | %.4f | %d / %d |\n", occ,
                            with_noise ? "yes" : "no", e.x, e.y, e.z, e.norm, e.samples, e.frames);
                std::fflush(stdout);
            }
            if (!noise || tool_as_rendered) break;
        }
    };
    if (tool_only) {
        tool_section();
        return 0;
    }

    std::printf("## 2D centre accuracy on bench frames (4 markers, paper path at 1 mm/s, %d frames)\n\n",
                frames);
    if (!kHaveVisp) {
        std::printf(
            "The vpDot2 comparison is missing: this build found no ViSP "
            "(deploy/install-deps.sh --bench && deploy/build.sh).\n\n");
        std::fprintf(stderr, "tracking_bench: the vpDot2 comparison is missing (no ViSP in this build)\n");
    }
    std::printf(
        "| condition | nirtrack RMSE px | max px | reported sigma px | ms/frame p50 | p99 | vpDot2 RMSE px | "
        "max px | ms/frame p50 | p99 | vpDot2 losses | ratio |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const char* occ : {"none", "blood", "tissue"}) {
        const Frames f = render(paper_1mm(occ, noise, background_dn), frames);
        const Result2D ours = run_ours(f, blob);
#ifdef NIRTRACK_HAVE_VISP
        const Result2D vp = run_vpdot2(f);
#else
        const Result2D vp;
#endif
        std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f | ", occ, ours.rmse_px, ours.max_px,
                    ours.reported_px, ours.ms_p50, ours.ms_p99);
        if (kHaveVisp) {
            std::printf("%.3f | %.3f | %.3f | %.3f | %d | %.2f |\n", vp.rmse_px, vp.max_px, vp.ms_p50,
                        vp.ms_p99, vp.losses, ours.rmse_px / vp.rmse_px);
        } else {
            std::printf("missing | missing | missing | missing | missing | missing |\n");
        }
        std::fprintf(stderr,
                     "%s: mean error nirtrack (%.3f, %.3f) px, vpDot2 (%.3f, %.3f) px; background model used "
                     "for %d of %d\n",
                     occ, ours.bias.x(), ours.bias.y(), vp.bias.x(), vp.bias.y(), ours.from_model,
                     ours.samples);
        std::fflush(stdout);
    }

    std::printf("\n## Time per 2048x1088 frame, 10 markers, one core (%d frames)\n\n", frames);
    {
        ScenarioOptions s;
        s.preset = bench_scene().preset;
        s.seed = bench_scene().seed;
        apply_assignments(s);
        s.marker_count = 10;
        s.motion_path = "paper";
        const Frames f = render(s, frames);
        const Result2D ours = run_ours(f, blob);
        const Rig rig = make_rig(s);
        track::TrackingPipeline p(pipeline_options(), {});
        setup_calibration(p, rig);
        std::vector<double> times;
        for (size_t i = 0; i < f.images.size(); ++i) {
            const msg::Image m = image_msg(f, i);
            track::FrameOutputs out;
            const auto t0 = Clock::now();
            (void)p.process_frame(m, 0, out);
            if (i > 0) times.push_back(ms_since(t0));
        }
        std::printf("| what | markers | p50 ms | p99 ms |\n|---|---|---|---|\n");
        std::printf("| 2D tracker (detection, association, filters) | 10 | %.3f | %.3f |\n", ours.ms_p50,
                    ours.ms_p99);
        std::printf(
            "| whole per-frame pipeline (2D + undistortion + 3D filters + tools + message) | %zu | %.3f | "
            "%.3f |\n",
            p.marker_count(), percentile(times, 0.5), percentile(times, 0.99));
#ifdef NIRTRACK_HAVE_VISP
        const Result2D vp = run_vpdot2(f);
        std::printf("| vpDot2, 10 dots | 10 | %.3f | %.3f |\n", vp.ms_p50, vp.ms_p99);
#endif
        std::fflush(stdout);
    }

    std::printf("\n## 3D update per depth frame (index build + lookup + late fusion for every marker)\n\n");
    std::printf(
        "| markers | depth grid | projected | step | valid points | pixels projected | p50 ms | p99 ms | "
        "markers fused |\n"
        "|---|---|---|---|---|---|---|---|---|\n");
    for (int n : {1, 10, 64}) {
        ScenarioOptions s;
        s.preset = bench_scene().preset;
        s.seed = bench_scene().seed;
        apply_assignments(s);
        s.marker_count = n;
        s.marker_spacing_mm = n > 16 ? 6.0 : 8.0;
        s.motion_path = "static";
        const Rig rig = make_rig(s);
        const int nframes = quick ? 12 : 30;
        const Frames f = render(s, nframes);
        const msg::PlenopticDescription d = plenoptic_description(rig);
        struct Case {
            double scale;
            bool roi;
            int step;
        };
        for (const Case& cs : {Case{0.5, true, 0}, Case{1.0, true, 0}, Case{0.5, false, 1},
                               Case{0.5, false, 2}, Case{1.0, false, 1}, Case{1.0, false, 4}}) {
            const double scale = cs.scale;
            const bool roi = cs.roi;
            track::PipelineOptions po = pipeline_options();
            po.depth_roi = roi;
            po.depth_grid_step = cs.step;
            if (cs.step > 0) po.depth_max_points = 0;  // the fixed-step rows: exactly that step
            track::TrackingPipeline p(po, {});
            setup_calibration(p, rig);
            PlenopticRenderer pr(s, rig);
            msg::DepthImage depth = rendered_depth(pr, scene_at(s, rig, 0.0), d, scale);
            const int w = static_cast<int>(depth.width_px()), h = static_cast<int>(depth.height_px());
            size_t valid = 0;
            for (float z : depth.depth_mm()) valid += std::isfinite(z) ? 1 : 0;
            std::vector<double> times;
            int fused = 0;
            int64_t visited = 0;
            int step = 1;
            for (size_t i = 0; i < f.images.size(); ++i) {
                track::FrameOutputs out;
                (void)p.process_frame(image_msg(f, i), 0, out);
                if (i >= 4) {
                    depth.header().stamp_ns(f.stamps[i - 3]);  // a depth frame three NIR frames late
                    track::DepthOutputs dout;
                    const auto t0 = Clock::now();
                    (void)p.process_depth(depth, dout);
                    times.push_back(ms_since(t0));
                    fused = dout.fused;
                    visited = dout.pixels_visited;
                    step = dout.grid_step;
                }
            }
            std::printf("| %d | %dx%d | %s | %d | %zu | %lld | %.3f | %.3f | %d |\n", n, w, h,
                        roi ? "around markers" : "whole frame", step, valid, static_cast<long long>(visited),
                        percentile(times, 0.5), percentile(times, 0.99), fused);
            std::fflush(stdout);
        }
    }
    tool_section();
    free_section();
    return 0;
}
