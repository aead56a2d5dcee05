// nirtrack-calibrate: the calibration service. Workflows collect views over
// DDS and solve with nirtrack_calibrate (board_workflow.h, robot_workflow.h);
// this file wires the topics to them. Results become a new version in the
// calibration directory and are published on the durable calibration topics,
// which `serve` (the default) keeps publishing, so a service that starts or
// restarts later gets the current calibration at once.
//
//   nirtrack-calibrate [serve]   publish DIR/current, follow version changes
//   nirtrack-calibrate board     intrinsics of each camera (Zhang), nir_T_plenoptic,
//                                plenoptic metric model, from checkerboard views
//   nirtrack-calibrate robot     world_T_nir from tracked markers and robot poses
//   nirtrack-calibrate list | use VERSION | check FILE...   (no DDS)
#include <chrono>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "nirtrack/calibrate/board_workflow.h"
#include "nirtrack/calibrate/messages.h"
#include "nirtrack/calibrate/offline.h"
#include "nirtrack/calibrate/options.h"
#include "nirtrack/calibrate/robot_workflow.h"
#include "nirtrack/calibrate/store.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/msg/bench.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::calibrate;

// ---------------------------------------------------------------- publishing

struct Publishers {
    std::unique_ptr<Writer<msg::CameraCalibration>> cameras;
    std::unique_ptr<Writer<msg::Registration>> registrations;
    std::unique_ptr<Writer<msg::PlenopticDescription>> plenoptic;

    static Result<Publishers> create(Participant& p) {
        Publishers out;
        auto c = Writer<msg::CameraCalibration>::create(p, "calibration/camera", QosClass::kState);
        auto r = Writer<msg::Registration>::create(p, "calibration/registration", QosClass::kState);
        auto d = Writer<msg::PlenopticDescription>::create(p, "calibration/plenoptic", QosClass::kState);
        if (!c) return Result<Publishers>(c.status());
        if (!r) return Result<Publishers>(r.status());
        if (!d) return Result<Publishers>(d.status());
        out.cameras = std::move(*c);
        out.registrations = std::move(*r);
        out.plenoptic = std::move(*d);
        return Result<Publishers>(std::move(out));
    }

    // Publishes every valid item of a version; returns a one-line summary.
    std::string publish(LoadedCalibration& cal) {
        std::string what;
        for (auto& c : cal.cameras) {
            c.version(cal.version);
            cameras->write(c);
            what += (what.empty() ? "" : ", ") + c.camera().to_string();
        }
        for (auto& r : cal.registrations) {
            r.version(cal.version);
            registrations->write(r);
            what += (what.empty() ? "" : ", ") + r.name().to_string();
        }
        if (cal.has_plenoptic) {
            plenoptic->write(cal.plenoptic);
            what += (what.empty() ? "" : ", ") + std::string("plenoptic metric model");
        }
        // A workflow exits right after this: let the matched readers have it first (durable
        // topics keep it for later joiners only while this process lives).
        for (WriterBase* w :
             {static_cast<WriterBase*>(cameras.get()), static_cast<WriterBase*>(registrations.get()),
              static_cast<WriterBase*>(plenoptic.get())})
            w->wait_for_acknowledgments(std::chrono::milliseconds(2000));
        return what.empty() ? "nothing" : what;
    }
};

int serve(ServiceContext& ctx, const CalibrateOptions& o, Publishers& pub);

// Writes a solved workflow into a new version, makes it current and
// publishes it, then serves if calibrate.serve_after. Returns the exit code.
int save(ServiceContext& ctx, const CalibrateOptions& o, Publishers& pub, const std::string& workflow,
         const std::map<std::string, std::string>& quality,
         const std::function<Status(const std::string&)>& write) {
    CalibrationStore store(o.dir);
    auto not_saved = [&](const std::string& why) {
        log_error("calibration not saved: " + why + "; the previous calibration stays in force");
        ctx.status.report_error(why, msg::SERVICE_ERROR);
        return 1;
    };
    auto staging = store.begin();
    if (!staging) return not_saved(staging.message());
    if (Status st = write(*staging); !st) return store.abandon(*staging), not_saved(st.message());
    auto version = store.commit(*staging, workflow, quality);
    if (!version) return store.abandon(*staging), not_saved(version.message());
    LoadedCalibration cal = CalibrationStore::load(store.current_path());
    for (const auto& e : cal.errors) log_error(e);
    log_info("calibration version " + *version + " is current (" + store.dir() +
             "/current); published: " + pub.publish(cal));
    return o.serve_after ? serve(ctx, o, pub) : 0;
}

// ---------------------------------------------------------------- serve

int serve(ServiceContext& ctx, const CalibrateOptions& o, Publishers& pub) {
    CalibrationStore store(o.dir);
    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("serving the calibration in " + store.current_path() +
             " on calibration/camera, calibration/registration, calibration/plenoptic");
    CurrentVersionFollower current(store);
    bool warned_missing = false;
    while (!stop_requested()) {
        if (auto cal = current.poll()) {
            for (const auto& e : cal->errors) {
                log_error("refused: " + e + "; the previous value stays in force");
                ctx.status.add_count("files.rejected");
                ctx.status.report_error(e);
            }
            log_info("calibration version " + cal->version + ": published " + pub.publish(*cal));
            ctx.status.add_count("versions.published");
            if (cal->errors.empty()) ctx.status.set_state(msg::SERVICE_RUNNING);
        } else if (current.none_yet() && !warned_missing) {
            const std::string m = "no calibration in " + o.dir + " yet (run nirtrack-calibrate board)";
            log_warn(m);
            ctx.status.report_error(m);
            warned_missing = true;
        }
        for (int i = 0; i < o.serve_poll_ms / 50 && !stop_requested(); ++i)
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return 0;
}

// ---------------------------------------------------------------- board workflow

// The collection's progress and counts, to the service's status and topic.
struct BoardReport : BoardListener {
    BoardReport(ServiceContext& c, Writer<msg::CalibrationProgress>& w) : ctx(c), writer(w) {}
    void progress(const msg::CalibrationProgress& p) override {
        msg::CalibrationProgress sample = p;  // write() assigns its seq
        writer.write(sample);
    }
    void frame_rejected() override { ctx.status.add_count("frames.malformed"); }
    void views(const std::string& key, uint64_t n) override { ctx.status.set_count(key, n); }
    ServiceContext& ctx;
    Writer<msg::CalibrationProgress>& writer;
};

int board_workflow(ServiceContext& ctx, const CalibrateOptions& o, Publishers& pub) {
    auto progress_writer =
        Writer<msg::CalibrationProgress>::create(ctx.participant, "calibration/progress", QosClass::kStatus);
    if (!progress_writer) return log_error(progress_writer.message()), 1;
    BoardReport report(ctx, **progress_writer);
    BoardCollection collection(o, CalibrationStore::load(CalibrationStore(o.dir).current_path()), report);
    if (Status st = collection.check(); !st) return log_error(st.message()), 1;

    const bool want_nir = o.has_camera("nir"), want_plen = o.has_camera("plenoptic");
    ReaderSet readers;
    auto keep = [&](auto r) { return readers.keep(std::move(r)); };
    if (want_nir && !keep(Reader<msg::Image>::create(
                        ctx.participant, o.nir_topic, QosClass::kStream,
                        [&](const msg::Image& im, const SampleMeta&) { collection.add_nir(im); }))) {
        return 1;
    }
    if (want_plen && (!keep(Reader<msg::Image>::create(
                          ctx.participant, o.plenoptic_topic, QosClass::kStream,
                          [&](const msg::Image& im, const SampleMeta&) { collection.add_plenoptic(im); })) ||
                      !keep(Reader<msg::PlenopticDescription>::create(
                          ctx.participant, "plenoptic/description", QosClass::kState,
                          [&](const msg::PlenopticDescription& d, const SampleMeta&) {
                              collection.set_description(d);
                          })) ||
                      (o.has_step("metric") && !keep(Reader<msg::DepthImage>::create(
                                                   ctx.participant, o.depth_topic, QosClass::kStream,
                                                   [&](const msg::DepthImage& d, const SampleMeta&) {
                                                       collection.add_depth(d);
                                                   }))))) {
        return 1;
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("board workflow: " + collection.describe());

    const auto start = std::chrono::steady_clock::now();
    auto elapsed_s = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    while (!stop_requested() && !collection.done() && elapsed_s() < o.timeout_s) {
        if (!collection.step()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (stop_requested()) return 0;
    if (const uint64_t n = collection.malformed_depth()) ctx.status.add_count("depth.malformed", n);
    if (elapsed_s() >= o.timeout_s)
        log_warn("board: collection timed out after " + fmt(o.timeout_s) +
                 " s; solving with the views taken");

    auto fail = [&](const std::string& step, const std::string& why) {
        const std::string m =
            step + " failed: " + why + "; nothing saved, the previous calibration stays in force";
        log_error(m);
        ctx.status.report_error(m, msg::SERVICE_ERROR);
        collection.report(step, "failed");
        return 1;
    };
    const BoardSolution solution = solve_board(collection);
    if (!solution.calibration) return fail(solution.failed_step, solution.why);
    const BoardCalibration& cal = *solution.calibration;
    std::map<std::string, double> rms;
    for (const auto& [name, m] : cal.models) rms[name] = m.rms_px;
    collection.report("board", "done", rms);
    std::string wf = "board:";
    for (const auto& st : o.steps) wf += " " + st;
    return save(ctx, o, pub, wf, cal.quality,
                [&](const std::string& dir) { return write_board_calibration(cal, dir); });
}

// ---------------------------------------------------------------- robot workflow

int robot_workflow(ServiceContext& ctx, const CalibrateOptions& o, Publishers& pub) {
    auto setup = prepare_robot(o, CalibrationStore::load(CalibrationStore(o.dir).current_path()));
    if (!setup) return log_error(setup.message()), 1;
    const std::optional<CameraModel> nir = setup->nir;
    const tool::ToolDefinition& tool = setup->tool;
    RobotCollection collection(o, tool);

    ReaderSet readers;
    auto keep = [&](auto r) { return readers.keep(std::move(r)); };
    auto progress =
        Writer<msg::CalibrationProgress>::create(ctx.participant, "calibration/progress", QosClass::kStatus);
    if (!progress) return log_error(progress.message()), 1;
    const QosClass robot_qos = o.robot_topic.rfind("sim/", 0) == 0 ? QosClass::kBench : QosClass::kTelemetry;
    if (!keep(Reader<msg::RobotPose>::create(
            ctx.participant, o.robot_topic, robot_qos,
            [&](const msg::RobotPose& p, const SampleMeta&) { collection.add_robot(p); })) ||
        !keep(Reader<msg::MarkerArray>::create(ctx.participant, o.markers_topic, QosClass::kTelemetry,
                                               [&](const msg::MarkerArray& m, const SampleMeta&) {
                                                   if (!collection.add_markers(m))
                                                       ctx.status.add_count("robot.predicted_marker_arrays");
                                               })) ||
        !keep(Reader<msg::ToolPoseArray>::create(
            ctx.participant, o.tools_topic, QosClass::kTelemetry,
            [&](const msg::ToolPoseArray& t, const SampleMeta&) { collection.add_tools(t); }))) {
        return 1;
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("robot workflow: tool '" + tool.name + "' (" + std::to_string(tool.layout_mm.size()) +
             " markers) from " + o.fixture_file + "; robot poses on " + o.robot_topic + "; " +
             std::to_string(o.robot_samples) + " fixture poses");
    const auto start = std::chrono::steady_clock::now();
    auto elapsed_s = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    while (!stop_requested() && !collection.done() && elapsed_s() < o.robot_timeout_s) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (auto p = collection.step()) (*progress)->write(*p);
    }
    if (stop_requested()) return 0;
    auto r = solve_robot(collection, nir);
    if (!r) {
        const std::string m = "robot registration failed: " + r.message() +
                              "; nothing saved, the previous calibration stays in force";
        log_error(m);
        ctx.status.report_error(m, msg::SERVICE_ERROR);
        return 1;
    }
    log_info(o.base_frame + "_T_nir: " + r->summary);
    return save(ctx, o, pub, "robot (" + o.robot_method + ")", r->quality,
                [&](const std::string& dir) { return write_robot_calibration(*r, dir); });
}

int run(ServiceContext& ctx, const CalibrateOptions& o) {
    auto pub = Publishers::create(ctx.participant);
    if (!pub) return log_error(pub.message()), 1;
    if (o.workflow == "board") return board_workflow(ctx, o, *pub);
    if (o.workflow == "robot") return robot_workflow(ctx, o, *pub);
    return serve(ctx, o, *pub);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc >= 2) {
        const std::string cmd = argv[1];
        if (cmd == "list" || cmd == "use" || cmd == "check")
            return offline_command(cmd, std::vector<std::string>(argv + 2, argv + argc), std::cout,
                                   std::cerr);
    }
    // `nirtrack-calibrate board|robot|serve ...` selects the workflow.
    std::vector<std::string> args(argv, argv + argc);
    if (args.size() >= 2 && (args[1] == "board" || args[1] == "robot" || args[1] == "serve")) {
        const std::string workflow = args[1];
        args.erase(args.begin() + 1);
        args.insert(args.end(), {"--set", "calibrate.workflow=" + workflow});
    }
    std::vector<char*> cargs;
    for (auto& a : args) cargs.push_back(a.data());
    ServiceDefinition def;
    def.name = "nirtrack-calibrate";
    def.shm_segment_mb = 16;  // it sends calibrations and progress only
    def.summary =
        "The calibration service. Workflows (first argument):\n"
        "  serve (default)  publish DIR/current on calibration/camera, calibration/registration and\n"
        "                   calibration/plenoptic (durable) and follow version changes\n"
        "  board            collect checkerboard views (guidance on calibration/progress and in the log) "
        "and\n"
        "                   solve the intrinsics of each camera (Zhang), nir_T_plenoptic and the plenoptic\n"
        "                   metric model; saves a new version and publishes it\n"
        "  robot            world_T_nir from tracked fixture markers and the robot's poses (Umeyama, "
        "refined\n"
        "                   by reprojection)\n"
        "  list | use VERSION | check FILE...   (offline; --dir DIR)\n"
        "See docs/calibration.md.";
    CalibrateOptions options;
    def.declare = [&](ConfigSchema& s) { options.declare(s); };
    def.validate = [&] { return options.validate(); };
    def.add_arguments = CalibrateOptions::add_arguments;
    def.run = [&](ServiceContext& ctx) { return run(ctx, options); };
    return run_service(static_cast<int>(cargs.size()), cargs.data(), def);
}
