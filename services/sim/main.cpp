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
#include "nirtrack/sim/reference_messages.h"
#include "nirtrack/sim/schedule.h"
#include "nirtrack/sim/sim_options.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::sim;
using namespace nirtrack::dds;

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

    // A GigE frame whose render and transfer take longer than the camera's frame period delays the
    // next: the bench then serves fewer frames than configured (the tissue patch's plenoptic image is
    // the heaviest, ~60 ms on one core of the 2-core VM: render_bench). Both the overrun and the
    // slots missed for any reason are counted, each warned once per camera.
    auto count_warned_once = [&ctx](const std::string& counter, uint64_t n, std::atomic<bool>& warned,
                                    const std::string& what) {
        ctx.status.add_count(counter, n);
        if (!warned.exchange(true)) log_warn(what + " (counter " + counter + "; warned once)");
    };
    auto overrun_counter = [&count_warned_once](const char* camera, std::atomic<bool>& warned) {
        return [&count_warned_once, camera, &warned](double took_us, double period_us) {
            count_warned_once(std::string("camera.") + camera + ".render_overruns", 1, warned,
                              std::string(camera) + " camera: a frame took " +
                                  std::to_string(std::lround(took_us / 1000)) +
                                  " ms to render and send, longer than its frame period of " +
                                  std::to_string(std::lround(period_us / 1000)) +
                                  " ms; the bench serves fewer frames than configured");
        };
    };
    auto missed_counter = [&count_warned_once](const char* camera, std::atomic<bool>& warned) {
        return [&count_warned_once, camera, &warned](uint64_t slots) {
            count_warned_once(std::string("camera.") + camera + ".frames_missed", slots, warned,
                              std::string(camera) + " camera: missed " + std::to_string(slots) +
                                  " frame slot(s): rendering and sending a frame took longer than its "
                                  "period on this host");
        };
    };
    std::atomic<bool> nir_overrun_warned{false}, plenoptic_overrun_warned{false};
    std::atomic<bool> nir_missed_warned{false}, plenoptic_missed_warned{false};

    // GigE Vision cameras.
    std::vector<std::unique_ptr<GigeCameraServer>> servers;
    auto has = [&](const char* name) {
        return std::find(o.gige_cameras.begin(), o.gige_cameras.end(), name) != o.gige_cameras.end();
    };
    std::unique_ptr<NirRenderer> gige_nir;
    std::unique_ptr<PlenopticRenderer> gige_plenoptic;
    std::vector<uint8_t> nir_full(static_cast<size_t>(rig.nir.width_px) * rig.nir.height_px);
    std::vector<uint16_t> nir_full12;  // a 12-bit readout (the formats other than Mono8)
    std::vector<uint8_t> plen_full(static_cast<size_t>(rig.plenoptic.sensor_width_px) *
                                   rig.plenoptic.sensor_height_px);
    const std::string info =
        "scenario seed " + std::to_string(s.seed) + ", " + s.motion_path + ", " + s.occlusion_kind;
    // The cameras' own clocks and the link (realistic preset; PTP-synchronised and instant on the ideal one,
    // or when the bench's clock is not the host's: a speed factor).
    const bool own_clocks = s.speed_factor == 1.0;
    const DeviceClock nir_clock = own_clocks ? camera_clock(s, "nir", clock.stamp_of_t(0)) : DeviceClock{};
    const DeviceClock plenoptic_clock =
        own_clocks ? camera_clock(s, "plenoptic", clock.stamp_of_t(0)) : DeviceClock{};
    if (!own_clocks && realistic(s) && !s.realism.camera_ptp)
        log_warn(
            "clock.speed_factor is not 1: the cameras stamp frames by the bench's clock (as if "
            "PTP-synchronised), not by their own");
    const double link_mbit_s = realistic(s) ? s.realism.link_mbit_s : 0.0;
    if (has("nir")) {
        gige_nir = std::make_unique<NirRenderer>(s, rig);
        GigeCameraOptions go =
            camera_options(o.nir_address, o.nir_serial, "bench-nir", info, rig.nir.width_px,
                           rig.nir.height_px, s.nir_rate_hz * s.speed_factor, s.nir_exposure_us, s.nir_gain);
        go.ptp_synchronised = nir_clock.synchronised;
        go.link_mbit_s = link_mbit_s;
        go.on_overrun = overrun_counter("nir", nir_overrun_warned);
        go.on_missed_slots = missed_counter("nir", nir_missed_warned);
        auto server = GigeCameraServer::start(go, [&](const FrameRequest& r) {
            const double t_end =
                frame_end_time(clock, r.wall_ns, r.triggered, r.frame_period_us, r.exposure_us);
            const double t = t_end - 0.5e-6 * r.exposure_us;  // exposure middle
            const SceneState scene = scene_at(s, rig, t);
            // Mono8 is read out at 8 bits; the other formats at the converter's 12.
            const uint64_t index = static_cast<uint64_t>(std::llround(t_end * s.nir_rate_hz));
            NirFrameTruth truth;
            if (r.format == MonoFormat::kMono8) {
                truth =
                    gige_nir->render(scene, r.exposure_us, r.gain, index, nir_full.data(), rig.nir.width_px);
                copy_region(nir_full, rig.nir.width_px, rig.nir.height_px, r);
            } else {
                nir_full12.resize(nir_full.size());
                truth = gige_nir->render12(scene, r.exposure_us, r.gain, index, nir_full12.data(),
                                           rig.nir.width_px);
                copy_region12(nir_full12, rig.nir.width_px, rig.nir.height_px, r);
            }
            ctx.status.add_count("camera.nir.frames_served");
            const int64_t stamp = clock.stamp_of_t(t);
            nir_frame_rendered(scene, truth, stamp);
            return RenderedFrame{nir_clock.device_ns(stamp), clock.wall_of_t(t_end)};
        });
        if (!server) return log_error(server.message()), 1;
        servers.push_back(std::move(*server));
    }
    if (has("plenoptic") && !still.data.empty()) {
        GigeCameraOptions go = camera_options(
            o.plenoptic_address, o.plenoptic_serial, "still-plenoptic", o.plenoptic_still, still.width,
            still.height, s.plenoptic_rate_hz * s.speed_factor, s.plenoptic_exposure_us, s.plenoptic_gain);
        go.ptp_synchronised = plenoptic_clock.synchronised;
        go.link_mbit_s = link_mbit_s;
        auto server = GigeCameraServer::start(go, [&](const FrameRequest& r) {
            const double t_end =
                frame_end_time(clock, r.wall_ns, r.triggered, r.frame_period_us, r.exposure_us);
            copy_region(still.data, still.width, still.height, r);
            ctx.status.add_count("camera.plenoptic.frames_served");
            return RenderedFrame{plenoptic_clock.device_ns(clock.stamp_of_t(t_end - 0.5e-6 * r.exposure_us)),
                                 clock.wall_of_t(t_end)};
        });
        if (!server) return log_error(server.message()), 1;
        servers.push_back(std::move(*server));
    } else if (has("plenoptic")) {
        gige_plenoptic = std::make_unique<PlenopticRenderer>(s, rig);
        GigeCameraOptions go =
            camera_options(o.plenoptic_address, o.plenoptic_serial, "bench-plenoptic-" + s.plenoptic_preset,
                           info, rig.plenoptic.sensor_width_px, rig.plenoptic.sensor_height_px,
                           s.plenoptic_rate_hz * s.speed_factor, s.plenoptic_exposure_us, s.plenoptic_gain);
        go.ptp_synchronised = plenoptic_clock.synchronised;
        go.link_mbit_s = link_mbit_s;
        go.on_overrun = overrun_counter("plenoptic", plenoptic_overrun_warned);
        go.on_missed_slots = missed_counter("plenoptic", plenoptic_missed_warned);
        auto server = GigeCameraServer::start(go, [&](const FrameRequest& r) {
            const double t_end =
                frame_end_time(clock, r.wall_ns, r.triggered, r.frame_period_us, r.exposure_us);
            const double t = t_end - 0.5e-6 * r.exposure_us;  // exposure middle
            gige_plenoptic->render(scene_at(s, rig, t), r.exposure_us, r.gain,
                                   static_cast<uint64_t>(std::llround(t_end * s.plenoptic_rate_hz)),
                                   plen_full.data(), rig.plenoptic.sensor_width_px);
            copy_region(plen_full, rig.plenoptic.sensor_width_px, rig.plenoptic.sensor_height_px, r);
            ctx.status.add_count("camera.plenoptic.frames_served");
            return RenderedFrame{plenoptic_clock.device_ns(clock.stamp_of_t(t)), clock.wall_of_t(t_end)};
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
            FramePacer frame(s.plenoptic_rate_hz);
            while (!stop_requested()) {
                const double t = frame.start_time();
                const int64_t wall =
                    clock.wall_of_t(t + 1e-6 * s.plenoptic_exposure_us);  // after its exposure
                if (wait_for_stop(std::chrono::nanoseconds(std::max<int64_t>(0, wall - realtime_ns()))))
                    break;
                if (const uint64_t skipped = frame.skip_behind(clock.t_of_wall(realtime_ns()))) {
                    ctx.status.add_count("plenoptic.frames_skipped", skipped);  // rendering fell behind
                    continue;
                }
                const double te = t + 0.5e-6 * s.plenoptic_exposure_us;
                if (still.data.empty()) {
                    renderer.render(scene_at(s, rig, te), s.plenoptic_exposure_us, s.plenoptic_gain,
                                    frame.index(), image.data().data(), rig.plenoptic.sensor_width_px);
                }
                image.header().stamp_ns(clock.stamp_of_t(te));
                image.device_stamp_ns(clock.stamp_of_t(te));
                raw_writer->write(image);
                frame.next();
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
            OracleDepth oracle(s, rig, description, o.oracle_depth_scale, o.oracle_depth_noise_mm);
            for (uint64_t n = 0; !stop_requested(); ++n) {
                const double te = n / s.plenoptic_rate_hz + 0.5e-6 * s.plenoptic_exposure_us;
                if (s.duration_s > 0 && te > s.duration_s) break;
                msg::DepthImage& depth = oracle.render(n, te, clock.stamp_of_t(te));  // no per-frame copy
                const int64_t due = clock.wall_of_t(te) + static_cast<int64_t>(o.oracle_depth_delay_ms * 1e6);
                if (wait_for_stop(std::chrono::nanoseconds(std::max<int64_t>(0, due - realtime_ns())))) break;
                depth_writer->write(depth);
                ctx.status.add_count("oracle_depth.published");
            }
        });
    }

    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("bench running: " + s.scene_kind + ", " + s.motion_path + " at " + std::to_string(s.speed_mm_s) +
             " mm/s, occlusion " + s.occlusion_kind + ", speed factor " + std::to_string(s.speed_factor));

    // Reference streams (and direct NIR frames) on the simulation clock.
    std::mt19937_64 rng(static_cast<uint64_t>(s.seed) * 977 + 5);
    RobotModel robot;
    robot_model(s, robot);  // validated with the options
    ReferenceSchedule schedule(o.references, o.robot_rate_hz, o.tracker_rate_hz, direct_nir != nullptr,
                               s.nir_rate_hz, s.nir_exposure_us);
    msg::Image nir_image;
    if (direct_nir)
        nir_image = mono8_frame("nir", rig.nir.width_px, rig.nir.height_px, s.nir_exposure_us, s.nir_gain);
    for (;;) {
        const ReferenceSchedule::Due due = schedule.next();
        if (s.duration_s > 0 && (due.event == ReferenceSchedule::Event::kNone || due.t_s > s.duration_s))
            break;
        if (due.event == ReferenceSchedule::Event::kNone) {
            if (wait_for_stop(std::chrono::milliseconds(200))) break;
            continue;
        }
        if (wait_for_stop(
                std::chrono::nanoseconds(std::max<int64_t>(0, clock.wall_of_t(due.t_s) - realtime_ns()))))
            break;
        if (due.event == ReferenceSchedule::Event::kRobot) {
            // Published now, sampled `latency` ago, stamped by the robot's clock (realistic preset).
            const double t = schedule.robot_time() - robot.latency_s;
            msg::RobotPose pose =
                robot_pose_message(scene_at(s, rig, t), clock.stamp_of_t(t + robot.clock_offset_s),
                                   o.robot_noise_mm, rng, robot.flange_T_fixture);
            robot_writer->write(pose);
        } else if (due.event == ReferenceSchedule::Event::kTracker) {
            const double t = schedule.tracker_time();
            msg::OpticalTrackerPose pose = tracker_pose_message(scene_at(s, rig, t), s, min_visibility.load(),
                                                                clock.stamp_of_t(t), o.tracker_rms_mm, rng);
            tracker_writer->write(pose);
        } else {
            FramePacer& frame = schedule.nir();
            if (const uint64_t skipped = frame.skip_behind(clock.t_of_wall(realtime_ns()))) {
                ctx.status.add_count("nir.frames_skipped", skipped);
                continue;
            }
            const double te = frame.start_time() + 0.5e-6 * s.nir_exposure_us;
            const SceneState scene = scene_at(s, rig, te);
            const NirFrameTruth truth =
                direct_nir->render(scene, s.nir_exposure_us, s.nir_gain, frame.index(),
                                   nir_image.data().data(), rig.nir.width_px);
            const int64_t stamp = clock.stamp_of_t(te);
            nir_image.header().stamp_ns(stamp);
            nir_image.device_stamp_ns(stamp);
            nir_writer->write(nir_image);
            nir_frame_rendered(scene, truth, stamp);
        }
        schedule.done(due.event);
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
        args.alias_for_key("--preset", "scenario.preset", &a, "PRESET",
                           "realistic (the default) or ideal (the first bench, for A/B)");
        args.alias_for_key("--path", "motion.path", &a, "PATH", "static, paper, circle, breathing, cardiac");
        args.alias_for_key("--speed", "motion.speed_mm_s", &a, "MM_S", "path speed");
        args.alias_for_key("--occlusion", "occlusion.kind", &a, "KIND", "none, blood, tissue, tool_pass");
        args.alias_for_key("--duration", "clock.duration_s", &a, "SECONDS", "simulated duration");
        args.alias_for_key("--output-dir", "sim.output_dir", &a, "DIR", "description and truth files");
    };
    def.run = [&](ServiceContext& ctx) { return run(ctx, options); };
    return run_service(argc, argv, def);
}
