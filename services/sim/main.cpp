// nirtrack-sim: the virtual bench. Renders the NIR and plenoptic cameras of a
// scenario and serves them as GigE Vision cameras on loopback (and/or
// publishes the frames straight on DDS), and publishes the references the
// paper used -- robot pose (100 Hz), optical tracker (60 Hz) -- and the
// ground truth per NIR frame on sim/* topics. Writes the plenoptic camera
// description (the only thing the depth service gets from the bench) and the
// true calibration (tests and evaluation only).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <random>
#include <thread>

#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/image_file.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/pgm.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/sim/bench_outputs.h"
#include "nirtrack/sim/gige_camera_server.h"
#include "nirtrack/sim/nir_renderer.h"
#include "nirtrack/sim/plenoptic_renderer.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::sim;
using namespace nirtrack::dds;
using geometry::to_msg;

struct SimOptions {
    ScenarioOptions scenario;
    std::vector<std::string> gige_cameras{"nir", "plenoptic"};
    std::string nir_address = "127.0.0.1";
    std::string plenoptic_address = "127.0.0.2";
    std::string nir_serial = "NIR";
    std::string plenoptic_serial = "PLENOPTIC";
    bool publish_frames = false;
    bool references = true;
    std::string output_dir = "bench-out";
    bool raw_snapshot = true;
    double robot_rate_hz = 100.0;
    double robot_noise_mm = 0.05;  // KUKA LWR 4+ repeatability
    double tracker_rate_hz = 60.0;
    double tracker_rms_mm = 0.35;  // NDI Polaris Hybrid
    bool oracle_depth = false;     // stand-in for nirtrack-depth: true depth on plenoptic/depth
    double oracle_depth_delay_ms = 150.0;
    double oracle_depth_noise_mm = 0.2;
    double oracle_depth_scale = 0.5;
    std::string plenoptic_still;  // a real raw image served as the plenoptic camera's frames

    void declare(ConfigSchema& s) {
        scenario.declare(s);
        s.add("sim.gige_cameras", &gige_cameras,
              "cameras served over GigE Vision: nir, plenoptic (empty: none)");
        s.add("sim.nir_address", &nir_address, "loopback address of the NIR camera");
        s.add("sim.plenoptic_address", &plenoptic_address, "loopback address of the plenoptic camera");
        s.add("sim.nir_serial", &nir_serial,
              "serial number of the NIR camera (device id Aravis-Fake-<serial>)");
        s.add("sim.plenoptic_serial", &plenoptic_serial, "serial number of the plenoptic camera");
        s.add("sim.plenoptic_still", &plenoptic_still,
              "serve this image (PGM, PNG, TIFF; grey or colour, made grey) as every frame of the plenoptic "
              "camera instead "
              "of rendering the bench -- a real camera's raw image (docs/depth.md); plenoptic/description is "
              "then not "
              "published: give the depth service that camera's own description");
        s.add("sim.publish_frames", &publish_frames,
              "also publish frames straight on nir/image and plenoptic/raw");
        s.add("sim.references", &references, "publish sim/robot, sim/optical_tracker, sim/ground_truth");
        s.add("sim.output_dir", &output_dir, "where plenoptic_description.yaml and truth.yaml are written");
        s.add("sim.raw_snapshot", &raw_snapshot,
              "also write plenoptic_raw.pgm and plenoptic_raw_depth.pgm (raw frame at t = 0 and its true z, "
              "0.01 mm)");
        s.add("sim.robot_rate_hz", &robot_rate_hz, "robot reference rate, Hz (paper: 100)", 1.0, 1000.0);
        s.add("sim.robot_noise_mm", &robot_noise_mm, "robot repeatability, mm rms (paper: 0.05)", 0.0, 5.0);
        s.add("sim.tracker_rate_hz", &tracker_rate_hz, "optical tracker rate, Hz (paper: 60)", 1.0, 1000.0);
        s.add("sim.tracker_rms_mm", &tracker_rms_mm, "optical tracker accuracy, mm rms (paper: 0.35)", 0.0,
              5.0);
        s.add(
            "sim.oracle_depth", &oracle_depth,
            "publish the true depth on plenoptic/depth at the plenoptic rate (stand-in for nirtrack-depth)");
        s.add("sim.oracle_depth_delay_ms", &oracle_depth_delay_ms,
              "oracle depth: published this long after its exposure (emulated computation)", 0.0, 5000.0);
        s.add("sim.oracle_depth_noise_mm", &oracle_depth_noise_mm,
              "oracle depth: Gaussian noise per pixel, mm", 0.0, 10.0);
        s.add("sim.oracle_depth_scale", &oracle_depth_scale,
              "oracle depth: grid size relative to the virtual image", 0.05, 1.0);
    }
    Status validate() const {
        if (Status st = scenario.validate(); !st) return st;
        for (const auto& c : gige_cameras) {
            if (c != "nir" && c != "plenoptic") {
                return Status::error("sim.gige_cameras: unknown camera '" + c + "' (nir, plenoptic)");
            }
        }
        for (const auto& p : scenario.board_poses) {
            Transform t;
            if (!parse_pose(p, t))
                return Status::error("board.poses: '" + p +
                                     "' is not 'x y z rx ry rz' (optionally + 'hold S', S > 0 seconds)");
        }
        return Status::ok();
    }
};

// Simulation clock: t_sim = (wall - start) * speed; stamps = start + t_sim.
struct SimClock {
    int64_t start_wall_ns = 0;
    double speed = 1.0;
    double t_of_wall(int64_t wall_ns) const {
        return static_cast<double>(wall_ns - start_wall_ns) * 1e-9 * speed;
    }
    int64_t stamp_of_t(double t_s) const {
        return start_wall_ns + static_cast<int64_t>(std::llround(t_s * 1e9));
    }
    int64_t wall_of_t(double t_s) const {
        return start_wall_ns + static_cast<int64_t>(std::llround(t_s * 1e9 / speed));
    }
};

// Trigger time of a served frame on the simulation clock. Free running, the
// fake camera triggers on multiples of its (wall) frame period, which we
// snap to; with TriggerMode On the frame is taken when the trigger came.
// When the requested frame's exposure ended. Free-running, the camera hands a
// frame over when it is read out, so its exposure lies before the request: it
// ends on the last grid point of the frame period at or before it. Triggered,
// the exposure starts at the trigger.
double frame_end_time(const SimClock& clock, const FrameRequest& r) {
    const double t = clock.t_of_wall(r.wall_ns);
    if (r.triggered || r.frame_period_us <= 0) return t + 1e-6 * r.exposure_us;
    const double period_s = r.frame_period_us * 1e-6 * clock.speed;  // simulation seconds
    return std::floor(t / period_s + 1e-9) * period_s;
}

void copy_region(const std::vector<uint8_t>& full, int full_w, int full_h, const FrameRequest& r) {
    for (int y = 0; y < r.height_px; ++y) {
        const int sy = std::min(full_h - 1, y + r.offset_y_px);
        const uint8_t* src = full.data() + static_cast<size_t>(sy) * full_w;
        for (int x = 0; x < r.width_px; ++x) {
            const int sx = std::min(full_w - 1, x + r.offset_x_px);
            if (r.bytes_per_pixel == 1) {
                r.data[static_cast<size_t>(y) * r.width_px + x] = src[sx];
            } else {
                const uint16_t v =
                    static_cast<uint16_t>(src[sx] * 257);  // 8-bit sensor model, 16-bit container
                std::memcpy(r.data + (static_cast<size_t>(y) * r.width_px + x) * 2, &v, 2);
            }
        }
    }
}

GigeCameraOptions camera_options(const std::string& address, const std::string& serial,
                                 const std::string& model, const std::string& info, int width_px,
                                 int height_px, double wall_rate_hz, double exposure_us, double gain) {
    GigeCameraOptions go;
    go.address = address;
    go.serial = serial;
    go.model = model;
    go.info = info;
    go.sensor_width_px = width_px;
    go.sensor_height_px = height_px;
    go.frame_rate_hz = wall_rate_hz;
    go.exposure_us = exposure_us;
    go.gain = gain;
    return go;
}

// A mono8 frame message for the direct-publishing path, pixels allocated once.
msg::Image mono8_frame(const std::string& camera, int width_px, int height_px, double exposure_us,
                       double gain) {
    msg::Image image;
    image.camera(camera);
    image.header().frame_id(camera);
    image.encoding("mono8");
    image.width_px(static_cast<uint32_t>(width_px));
    image.height_px(static_cast<uint32_t>(height_px));
    image.step_bytes(static_cast<uint32_t>(width_px));
    image.exposure_us(exposure_us);
    image.gain(gain);
    image.data().resize(static_cast<size_t>(width_px) * height_px);
    return image;
}

msg::GroundTruth ground_truth(const Rig& rig, const SceneState& scene, const NirFrameTruth& truth,
                              int64_t stamp, uint64_t nir_seq) {
    msg::GroundTruth gt;
    gt.header().stamp_ns(stamp);
    gt.header().frame_id("world");
    gt.nir_seq(nir_seq);
    gt.world_T_tool(to_msg(scene.world_T_tool, "world", "tool/fixture"));
    const Transform plenoptic_T_world = rig.world_T_plenoptic.inverse();
    for (size_t k = 0; k < truth.markers.size() && k < 64; ++k) {
        const MarkerTruth& m = truth.markers[k];
        msg::GroundTruthMarker g;
        g.id(m.id);
        g.position_world_mm(to_msg(scene.markers[k].position_world_mm));
        g.position_nir_mm(to_msg(m.position_nir_mm));
        g.position_plenoptic_mm(
            to_msg(Eigen::Vector3d(plenoptic_T_world * scene.markers[k].position_world_mm)));
        g.u_px(m.pixel.x());
        g.v_px(m.pixel.y());
        g.in_view(m.in_view);
        g.visibility(static_cast<float>(m.visibility));
        gt.markers().push_back(g);
    }
    return gt;
}

Transform noisy_pose(const Transform& pose, double rms_mm, std::mt19937_64& rng) {
    std::normal_distribution<double> n(0.0, rms_mm / std::sqrt(3.0));
    Transform t = pose;
    t.translation() += Eigen::Vector3d(n(rng), n(rng), n(rng));
    return t;
}

int run(ServiceContext& ctx, const SimOptions& o) {
    const ScenarioOptions& s = o.scenario;
    const Rig rig = make_rig(s);
    // Start on a whole second so that frame times on the simulation clock fall
    // on the same period multiples as the fake cameras' own pacing.
    SimClock clock{realtime_ns() / 1'000'000'000 * 1'000'000'000, s.speed_factor};

    // Files for the other services and the tests.
    const msg::PlenopticDescription description = plenoptic_description(rig, &s);
    for (const auto& [name, text] :
         {std::pair{std::string("plenoptic_description.yaml"),
                    calibration::plenoptic_description_yaml(description, "nirtrack-sim")},
          std::pair{std::string("truth.yaml"), truth_yaml(rig, s)}}) {
        if (Status st = write_text_file(o.output_dir + "/" + name, text); !st) {
            log_error(st.message());
            return 1;
        }
    }
    if (Status st = write_bench_calibration(o.output_dir, rig, s); !st) {
        log_error(st.message());
        return 1;
    }
    log_info("wrote " + o.output_dir +
             "/plenoptic_description.yaml, truth.yaml, calibration/ and fixture.yaml");
    if (o.raw_snapshot) {
        // One raw frame as a file (nirtrack-depth export, inspection) and its
        // true depth per pixel (16 bit, 0.01 mm; 0 = nothing hit).
        PlenopticRenderer renderer(s, rig);
        PgmImage raw, depth;
        raw.width = depth.width = renderer.width();
        raw.height = depth.height = renderer.height();
        raw.data.resize(static_cast<size_t>(raw.width) * raw.height);
        std::vector<float> z;
        renderer.render(scene_at(s, rig, 0.0), s.plenoptic_exposure_us, s.plenoptic_gain, 0, raw.data.data(),
                        raw.width, &z);
        depth.bytes_per_pixel = 2;
        depth.data.resize(z.size() * 2);
        for (size_t i = 0; i < z.size(); ++i) {
            const double v = std::isfinite(z[i]) ? std::clamp(z[i] * 100.0, 0.0, 65535.0) : 0.0;
            const auto z16 = static_cast<uint16_t>(std::lround(v));
            std::memcpy(&depth.data[2 * i], &z16, 2);
        }
        for (const auto& [name, img] :
             {std::pair{"/plenoptic_raw.pgm", &raw}, std::pair{"/plenoptic_raw_depth.pgm", &depth}}) {
            if (Status st = write_pgm(o.output_dir + name, *img); !st) {
                log_error(st.message());
                return 1;
            }
        }
        log_info("wrote " + o.output_dir + "/plenoptic_raw.pgm and plenoptic_raw_depth.pgm");
    }

    // A still raw image for the plenoptic camera (a real camera's), 8 bit.
    struct Still {
        int width = 0, height = 0;
        std::vector<uint8_t> data;
    } still;
    if (!o.plenoptic_still.empty()) {
        std::string note;
        auto im = read_image_file(o.plenoptic_still, &note);
        if (!im) return log_error("sim.plenoptic_still: " + im.message()), 1;
        still.width = im->width;
        still.height = im->height;
        to_mono8(*im, still.data);
        log_info("plenoptic camera serves the still image " + o.plenoptic_still + " (" + note +
                 "); plenoptic/description is not published");
    }

    std::unique_ptr<Writer<msg::PlenopticDescription>> description_writer;
    if (still.data.empty()) {
        auto w = Writer<msg::PlenopticDescription>::create(ctx.participant, "plenoptic/description",
                                                           QosClass::kState);
        if (!w) return log_error(w.message()), 1;
        description_writer = std::move(*w);
        msg::PlenopticDescription d = description;
        d.header().stamp_ns(realtime_ns());
        description_writer->write(d);
    }

    std::unique_ptr<Writer<msg::GroundTruth>> truth_writer;
    std::unique_ptr<Writer<msg::RobotPose>> robot_writer;
    std::unique_ptr<Writer<msg::OpticalTrackerPose>> tracker_writer;
    if (o.references) {
        auto a = Writer<msg::GroundTruth>::create(ctx.participant, "sim/ground_truth", QosClass::kBench);
        auto b = Writer<msg::RobotPose>::create(ctx.participant, "sim/robot", QosClass::kBench);
        auto c =
            Writer<msg::OpticalTrackerPose>::create(ctx.participant, "sim/optical_tracker", QosClass::kBench);
        if (!a || !b || !c) return log_error("cannot create the sim/* writers"), 1;
        truth_writer = std::move(*a);
        robot_writer = std::move(*b);
        tracker_writer = std::move(*c);
    }
    std::mutex truth_mutex;
    uint64_t nir_seq = 0;
    std::atomic<double> min_visibility{1.0};  // of the last NIR frame, for the optical tracker's occlusion
    // Every rendered NIR frame, from either path: remember how hidden the
    // markers are and publish the ground truth.
    auto nir_frame_rendered = [&](const SceneState& scene, const NirFrameTruth& truth, int64_t stamp) {
        double visibility = 1.0;
        for (const auto& m : truth.markers) visibility = std::min(visibility, m.visibility);
        min_visibility = visibility;
        if (!truth_writer) return;
        std::lock_guard<std::mutex> lock(truth_mutex);
        msg::GroundTruth gt = ground_truth(rig, scene, truth, stamp, nir_seq++);
        truth_writer->write(gt);
    };

    // A frame that takes longer to render than the camera's frame period
    // delays the next: the bench then serves fewer frames than configured
    // (the tissue patch's plenoptic image is the heaviest, ~60 ms on one core
    // of the 2-core VM: render_bench). Counted, and warned once per camera.
    auto account_render = [&ctx](const char* camera, int64_t started_ns, const FrameRequest& r,
                                 std::atomic<bool>& warned) {
        const double took_us = 1e-3 * static_cast<double>(monotonic_ns() - started_ns);
        if (r.triggered || r.frame_period_us <= 0 || took_us <= r.frame_period_us) return;
        ctx.status.add_count(std::string("camera.") + camera + ".render_overruns");
        if (!warned.exchange(true)) {
            log_warn(std::string(camera) + " camera: a frame took " +
                     std::to_string(std::lround(took_us / 1000)) +
                     " ms to render, longer than its frame period of " +
                     std::to_string(std::lround(r.frame_period_us / 1000)) +
                     " ms; the bench serves fewer frames than configured (counter camera." + camera +
                     ".render_overruns; warned once)");
        }
    };
    std::atomic<bool> nir_overrun_warned{false}, plenoptic_overrun_warned{false};

    // GigE Vision cameras.
    std::vector<std::unique_ptr<GigeCameraServer>> servers;
    auto has = [&](const char* name) {
        return std::find(o.gige_cameras.begin(), o.gige_cameras.end(), name) != o.gige_cameras.end();
    };
    std::unique_ptr<NirRenderer> gige_nir;
    std::unique_ptr<PlenopticRenderer> gige_plenoptic;
    std::vector<uint8_t> nir_full(static_cast<size_t>(rig.nir.width_px) * rig.nir.height_px);
    std::vector<uint8_t> plen_full(static_cast<size_t>(rig.plenoptic.sensor_width_px) *
                                   rig.plenoptic.sensor_height_px);
    const std::string info =
        "scenario seed " + std::to_string(s.seed) + ", " + s.motion_path + ", " + s.occlusion;
    if (has("nir")) {
        gige_nir = std::make_unique<NirRenderer>(s, rig);
        const GigeCameraOptions go =
            camera_options(o.nir_address, o.nir_serial, "bench-nir", info, rig.nir.width_px,
                           rig.nir.height_px, s.nir_rate_hz * s.speed_factor, s.nir_exposure_us, s.nir_gain);
        auto server = GigeCameraServer::start(go, [&](const FrameRequest& r) {
            const int64_t started = monotonic_ns();
            const double t_end = frame_end_time(clock, r);
            const double t = t_end - 0.5e-6 * r.exposure_us;  // exposure middle
            const SceneState scene = scene_at(s, rig, t);
            const NirFrameTruth truth = gige_nir->render(
                scene, r.exposure_us, r.gain, static_cast<uint64_t>(std::llround(t_end * s.nir_rate_hz)),
                nir_full.data(), rig.nir.width_px);
            copy_region(nir_full, rig.nir.width_px, rig.nir.height_px, r);
            ctx.status.add_count("camera.nir.frames_served");
            const int64_t stamp = clock.stamp_of_t(t);
            nir_frame_rendered(scene, truth, stamp);
            account_render("nir", started, r, nir_overrun_warned);
            return stamp;
        });
        if (!server) return log_error(server.message()), 1;
        servers.push_back(std::move(*server));
    }
    if (has("plenoptic") && !still.data.empty()) {
        const GigeCameraOptions go = camera_options(
            o.plenoptic_address, o.plenoptic_serial, "still-plenoptic", o.plenoptic_still, still.width,
            still.height, s.plenoptic_rate_hz * s.speed_factor, s.plenoptic_exposure_us, s.plenoptic_gain);
        auto server = GigeCameraServer::start(go, [&](const FrameRequest& r) {
            const double t_end = frame_end_time(clock, r);
            copy_region(still.data, still.width, still.height, r);
            ctx.status.add_count("camera.plenoptic.frames_served");
            return clock.stamp_of_t(t_end - 0.5e-6 * r.exposure_us);
        });
        if (!server) return log_error(server.message()), 1;
        servers.push_back(std::move(*server));
    } else if (has("plenoptic")) {
        gige_plenoptic = std::make_unique<PlenopticRenderer>(s, rig);
        const GigeCameraOptions go =
            camera_options(o.plenoptic_address, o.plenoptic_serial, "bench-plenoptic-" + s.plenoptic_preset,
                           info, rig.plenoptic.sensor_width_px, rig.plenoptic.sensor_height_px,
                           s.plenoptic_rate_hz * s.speed_factor, s.plenoptic_exposure_us, s.plenoptic_gain);
        auto server = GigeCameraServer::start(go, [&](const FrameRequest& r) {
            const int64_t started = monotonic_ns();
            const double t_end = frame_end_time(clock, r);
            const double t = t_end - 0.5e-6 * r.exposure_us;  // exposure middle
            gige_plenoptic->render(scene_at(s, rig, t), r.exposure_us, r.gain,
                                   static_cast<uint64_t>(std::llround(t_end * s.plenoptic_rate_hz)),
                                   plen_full.data(), rig.plenoptic.sensor_width_px);
            copy_region(plen_full, rig.plenoptic.sensor_width_px, rig.plenoptic.sensor_height_px, r);
            ctx.status.add_count("camera.plenoptic.frames_served");
            account_render("plenoptic", started, r, plenoptic_overrun_warned);
            return clock.stamp_of_t(t);
        });
        if (!server) return log_error(server.message()), 1;
        servers.push_back(std::move(*server));
    }

    // Direct publishing of frames (runs without the GigE path).
    std::thread plenoptic_thread, depth_thread;
    std::unique_ptr<Writer<msg::Image>> nir_writer, raw_writer;
    std::unique_ptr<NirRenderer> direct_nir;
    std::unique_ptr<Writer<msg::DepthImage>> depth_writer;
    // An error return after a thread started (e.g. a writer refused by DDS
    // Security) stops and joins it before the writers it uses go: no
    // std::terminate on a joinable thread.
    struct StopAndJoin {
        std::thread* a;
        std::thread* b;
        ~StopAndJoin() {
            if (!a->joinable() && !b->joinable()) return;
            request_stop();
            if (a->joinable()) a->join();
            if (b->joinable()) b->join();
        }
    } stop_and_join{&plenoptic_thread, &depth_thread};
    if (o.publish_frames) {
        auto a = Writer<msg::Image>::create(ctx.participant, "nir/image", QosClass::kStream);
        auto b = Writer<msg::Image>::create(ctx.participant, "plenoptic/raw", QosClass::kStream);
        if (!a || !b) return log_error("cannot create the image writers"), 1;
        nir_writer = std::move(*a);
        raw_writer = std::move(*b);
        direct_nir = std::make_unique<NirRenderer>(s, rig);
        plenoptic_thread = std::thread([&] {
            PlenopticRenderer renderer(s, rig);
            msg::Image image = still.data.empty() ? mono8_frame("plenoptic", rig.plenoptic.sensor_width_px,
                                                                rig.plenoptic.sensor_height_px,
                                                                s.plenoptic_exposure_us, s.plenoptic_gain)
                                                  : mono8_frame("plenoptic", still.width, still.height,
                                                                s.plenoptic_exposure_us, s.plenoptic_gain);
            if (!still.data.empty()) image.data() = still.data;
            for (uint64_t k = 0; !stop_requested(); ++k) {
                const double t = k / s.plenoptic_rate_hz;
                const int64_t wall =
                    clock.wall_of_t(t + 1e-6 * s.plenoptic_exposure_us);  // after its exposure
                if (wait_for_stop(std::chrono::nanoseconds(std::max<int64_t>(0, wall - realtime_ns()))))
                    break;
                const uint64_t due_k = static_cast<uint64_t>(
                    std::max(0.0, std::floor(clock.t_of_wall(realtime_ns()) * s.plenoptic_rate_hz)));
                if (due_k > k + 1) {  // rendering fell behind: skip to the frame due now
                    ctx.status.add_count("plenoptic.frames_skipped", due_k - k);
                    k = due_k - 1;
                    continue;
                }
                const double te = t + 0.5e-6 * s.plenoptic_exposure_us;
                if (still.data.empty()) {
                    renderer.render(scene_at(s, rig, te), s.plenoptic_exposure_us, s.plenoptic_gain, k,
                                    image.data().data(), rig.plenoptic.sensor_width_px);
                }
                image.header().stamp_ns(clock.stamp_of_t(te));
                image.device_stamp_ns(clock.stamp_of_t(te));
                raw_writer->write(image);
            }
        });
    }

    // Oracle depth: the true scene depth on the virtual-image grid, published
    // late by the emulated computation time, like a depth service would.
    if (o.oracle_depth) {
        auto a = Writer<msg::DepthImage>::create(ctx.participant, "plenoptic/depth", QosClass::kStream);
        if (!a) return log_error(a.message()), 1;
        depth_writer = std::move(*a);
        depth_thread = std::thread([&] {
            PlenopticRenderer renderer(s, rig);
            const double k = o.oracle_depth_scale;
            const int w = std::max(1, static_cast<int>(std::lround(description.virtual_width_px() * k)));
            const int h = std::max(1, static_cast<int>(std::lround(description.virtual_height_px() * k)));
            msg::DepthImage depth;
            depth.header().frame_id("plenoptic");
            depth.camera("plenoptic");
            depth.width_px(static_cast<uint32_t>(w));
            depth.height_px(static_cast<uint32_t>(h));
            depth.fx_px(description.virtual_fx_px() * k);
            depth.fy_px(description.virtual_fy_px() * k);
            depth.cx_px((description.virtual_cx_px() + 0.5) * k - 0.5);
            depth.cy_px((description.virtual_cy_px() + 0.5) * k - 0.5);
            depth.depth_mm().resize(static_cast<size_t>(w) * h);
            depth.confidence().assign(static_cast<size_t>(w) * h, 1.0f);
            depth.intensity().resize(static_cast<size_t>(w) * h);
            std::mt19937_64 noise_rng(static_cast<uint64_t>(s.seed) * 31 + 17);
            std::normal_distribution<float> noise(0.0f, static_cast<float>(o.oracle_depth_noise_mm));
            for (uint64_t n = 0; !stop_requested(); ++n) {
                const double te = n / s.plenoptic_rate_hz + 0.5e-6 * s.plenoptic_exposure_us;
                if (s.duration_s > 0 && te > s.duration_s) break;
                const int64_t begin = realtime_ns();
                renderer.render_depth(scene_at(s, rig, te), w, h, depth.fx_px(), depth.fy_px(), depth.cx_px(),
                                      depth.cy_px(), depth.depth_mm().data(), depth.intensity().data());
                for (size_t i = 0; i < depth.depth_mm().size(); ++i) {
                    float& z = depth.depth_mm()[i];
                    if (std::isfinite(z)) {
                        if (o.oracle_depth_noise_mm > 0) z += noise(noise_rng);
                        depth.confidence()[i] = 1.0f;
                    } else {
                        depth.confidence()[i] = 0.0f;
                    }
                }
                depth.compute_ns(realtime_ns() - begin);
                depth.source_seq(n);
                depth.header().stamp_ns(clock.stamp_of_t(te));
                const int64_t due = clock.wall_of_t(te) + static_cast<int64_t>(o.oracle_depth_delay_ms * 1e6);
                if (wait_for_stop(std::chrono::nanoseconds(std::max<int64_t>(0, due - realtime_ns())))) break;
                depth_writer->write(depth);
                ctx.status.add_count("oracle_depth.published");
            }
        });
    }

    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("bench running: " + s.scene_kind + ", " + s.motion_path + " at " + std::to_string(s.speed_mm_s) +
             " mm/s, occlusion " + s.occlusion + ", speed factor " + std::to_string(s.speed_factor));

    // Reference streams (and direct NIR frames) on the simulation clock.
    std::mt19937_64 rng(static_cast<uint64_t>(s.seed) * 977 + 5);
    const Transform world_T_tracker =
        geometry::look_at(kWorkCenter + Eigen::Vector3d(-300, 0, 600), kWorkCenter, {1, 0, 0});
    const Transform tracker_T_world = world_T_tracker.inverse();
    uint64_t robot_k = 0, tracker_k = 0, nir_k = 0;
    msg::Image nir_image;
    if (direct_nir)
        nir_image = mono8_frame("nir", rig.nir.width_px, rig.nir.height_px, s.nir_exposure_us, s.nir_gain);
    for (;;) {
        const double t_robot = robot_k / o.robot_rate_hz;
        const double t_tracker = tracker_k / o.tracker_rate_hz;
        // A frame exists only once its exposure has ended: published then (stamped at its middle).
        const double t_nir_start = nir_k / s.nir_rate_hz;
        const double t_nir = direct_nir ? t_nir_start + 1e-6 * s.nir_exposure_us : 1e300;
        const double t_next =
            std::min({o.references ? t_robot : 1e300, o.references ? t_tracker : 1e300, t_nir});
        if (s.duration_s > 0 && t_next > s.duration_s) break;
        if (t_next >= 1e300) {
            if (wait_for_stop(std::chrono::milliseconds(200))) break;
            continue;
        }
        const int64_t wall = clock.wall_of_t(t_next);
        if (wait_for_stop(std::chrono::nanoseconds(std::max<int64_t>(0, wall - realtime_ns())))) break;
        if (o.references && t_next == t_robot) {
            msg::RobotPose pose;
            pose.header().stamp_ns(clock.stamp_of_t(t_robot));
            pose.header().frame_id("world");
            pose.base_T_tool(to_msg(noisy_pose(scene_at(s, rig, t_robot).world_T_tool, o.robot_noise_mm, rng),
                                    "world", "tool/fixture"));
            robot_writer->write(pose);
            ++robot_k;
        } else if (o.references && t_next == t_tracker) {
            const SceneState scene = scene_at(s, rig, t_tracker);
            msg::OpticalTrackerPose pose;
            pose.header().stamp_ns(clock.stamp_of_t(t_tracker));
            pose.header().frame_id("optical_tracker");
            // Blood and tissue cover the tracker's markers too; a passing shaft hides them.
            const bool covered = s.occlusion == "blood" || s.occlusion == "tissue" ||
                                 (scene.shaft_present && min_visibility.load() < 0.5);
            pose.visible(!covered);
            if (!covered) {
                pose.tracker_T_tool(
                    to_msg(noisy_pose(tracker_T_world * scene.world_T_tool, o.tracker_rms_mm, rng),
                           "optical_tracker", "tool/fixture"));
                pose.rms_mm(o.tracker_rms_mm);
            }
            tracker_writer->write(pose);
            ++tracker_k;
        } else {
            // A camera never lags: when rendering fell more than a frame
            // behind, the frames in between are skipped (counted), as a host
            // that cannot keep up loses frames of a free-running camera.
            const uint64_t due_k = static_cast<uint64_t>(
                std::max(0.0, std::floor(clock.t_of_wall(realtime_ns()) * s.nir_rate_hz)));
            if (due_k > nir_k + 1) {
                ctx.status.add_count("nir.frames_skipped", due_k - nir_k);
                nir_k = due_k;
                continue;
            }
            const double te = t_nir_start + 0.5e-6 * s.nir_exposure_us;
            const SceneState scene = scene_at(s, rig, te);
            const NirFrameTruth truth = direct_nir->render(scene, s.nir_exposure_us, s.nir_gain, nir_k,
                                                           nir_image.data().data(), rig.nir.width_px);
            const int64_t stamp = clock.stamp_of_t(te);
            nir_image.header().stamp_ns(stamp);
            nir_image.device_stamp_ns(stamp);
            nir_writer->write(nir_image);
            nir_frame_rendered(scene, truth, stamp);
            ++nir_k;
        }
    }
    if (!stop_requested()) request_stop();  // duration reached
    if (plenoptic_thread.joinable()) plenoptic_thread.join();
    if (depth_thread.joinable()) depth_thread.join();
    servers.clear();
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-sim";
    def.summary =
        "The virtual bench: renders the NIR camera (2048x1088, 20 Hz) and the plenoptic camera (Raytrix R12\n"
        "class, 5 Hz) of a scenario -- tool fixture or tissue patch with NIRF markers, the paper's motions,\n"
        "blood / tissue / passing-tool occlusion, checkerboard -- and serves them as GigE Vision cameras on\n"
        "loopback through Aravis. Publishes the robot (100 Hz) and optical-tracker (60 Hz) references and\n"
        "the ground truth on sim/* topics. See docs/simulation.md.";
    SimOptions options;
    def.declare = [&](ConfigSchema& s) { options.declare(s); };
    def.validate = [&] { return options.validate(); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& a) {
        args.alias_for_key("--seed", "scenario.seed", &a, "N", "random seed");
        args.alias_for_key("--path", "motion.path", &a, "PATH", "static, paper, circle, breathing, cardiac");
        args.alias_for_key("--speed", "motion.speed_mm_s", &a, "MM_S", "path speed");
        args.alias_for_key("--occlusion", "occlusion.kind", &a, "KIND", "none, blood, tissue, tool_pass");
        args.alias_for_key("--duration", "clock.duration_s", &a, "SECONDS", "simulated duration");
        args.alias_for_key("--output-dir", "sim.output_dir", &a, "DIR", "description and truth files");
    };
    def.run = [&](ServiceContext& ctx) { return run(ctx, options); };
    return run_service(argc, argv, def);
}
