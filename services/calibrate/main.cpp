// nirtrack-calibrate: the calibration service. Workflows collect views over
// DDS and solve with calibrate_core; results become a new version in the
// calibration directory and are published on the durable calibration topics,
// which `serve` (the default) keeps publishing, so a service that starts or
// restarts later gets the current calibration at once.
//
//   nirtrack-calibrate [serve]   publish DIR/current, follow version changes
//   nirtrack-calibrate board     intrinsics of each camera (Zhang), nir_T_plenoptic,
//                                plenoptic metric model, from checkerboard views
//   nirtrack-calibrate robot     world_T_nir from tracked markers and robot poses
//   nirtrack-calibrate list | use VERSION | check FILE...   (no DDS)
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "nirtrack/calibrate/board.h"
#include "nirtrack/calibrate/extrinsics.h"
#include "nirtrack/calibrate/intrinsics.h"
#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/msg/bench.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"
#include "nirtrack/calibrate/store.h"
#include "nirtrack/tool/tool_definition.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::calibrate;

struct CalibrateOptions {
    std::string workflow = "serve";
    std::string dir = "calibration";
    bool serve_after = false;
    int serve_poll_ms = 1000;

    BoardSpec board;
    std::vector<std::string> cameras = {"nir", "plenoptic"};
    std::vector<std::string> steps = {"intrinsics", "registration", "metric"};
    std::string nir_topic = "nir/image";
    std::string plenoptic_topic = "plenoptic/total_focus";
    std::string depth_topic = "plenoptic/depth";
    int views = 20;
    int pairs = 10;
    double timeout_s = 300;
    double min_view_change = 0.02;
    double still_px = 0.75;
    double min_coverage = 0.8;
    double plenoptic_min_coverage = 0.6;
    double max_principal_sigma_px = 0.35;
    double saddle_sigma_px = 2.0;
    double plenoptic_saddle_sigma_px = 0.0;
    double sync_tolerance_ms = 1.0;
    std::string nir_distortion = "plumb_bob";
    std::string plenoptic_distortion = "none";
    std::string plenoptic_model = "description";
    bool fix_k3 = true;
    double metric_margin_mm = 1.0;
    double metric_min_confidence = 0.0;
    int metric_frames_per_view = 3;
    double metric_min_span_mm = 10.0;
    std::string metric_samples_file;

    std::string robot_topic = "sim/robot";
    std::string markers_topic = "tracking/markers";
    std::string tools_topic = "tracking/tools";
    std::string robot_tool;
    std::string fixture_file;
    std::string robot_method = "reprojection";
    std::string base_frame = "world";
    int robot_samples = 150;
    double robot_timeout_s = 120;
    double robot_min_step_mm = 2.0;

    void declare(ConfigSchema& s) {
        s.add("calibrate.workflow", &workflow, "serve: publish the current calibration; board or robot: run that workflow",
              {"serve", "board", "robot"});
        s.add("calibrate.dir", &dir, "calibration directory (versions/, current -> the version in force)");
        s.add("calibrate.serve_after", &serve_after, "after a successful workflow, keep serving instead of exiting");
        s.add("calibrate.serve_poll_ms", &serve_poll_ms, "serve: how often DIR/current is checked for a new version", 100, 60000);
        s.add("board.cols", &board.cols, "inner corners along the board's x (11 squares: 10)", 3, 100);
        s.add("board.rows", &board.rows, "inner corners along the board's y (10 squares: 9)", 3, 100);
        s.add("board.square_mm", &board.square_mm, "square size, mm", 0.1, 1000.0);
        s.add("board.origin_square_white", &board.origin_square_white,
              "the square between inner corners (0,0) and (1,1) is white (fixes the board's orientation)");
        s.add("board.cameras", &cameras, "cameras to calibrate: nir and/or plenoptic (both: also their registration)");
        s.add("board.steps", &steps, "intrinsics, registration (needs both cameras), metric (plenoptic metric model)");
        s.add("board.nir_topic", &nir_topic, "NIR images");
        s.add("board.plenoptic_topic", &plenoptic_topic, "plenoptic total-focus images (depth service)");
        s.add("board.depth_topic", &depth_topic, "plenoptic depth images with virtual depth (metric model)");
        s.add("board.views", &views, "views to collect per camera (intrinsics)", 4, 500);
        s.add("board.pairs", &pairs, "simultaneous views of both cameras to collect (registration, metric model)", 4, 500);
        s.add("board.timeout_s", &timeout_s, "give up collecting after this long (solve with what there is if enough)", 1.0, 86400.0);
        s.add("board.min_view_change", &min_view_change, "a new view's corners move this much (fraction of image width) from every kept view", 0.0, 1.0);
        s.add("board.min_coverage", &min_coverage,
              "the NIR camera is done when its views also cover this part of the image (8 x 6 cells; at 0.6 the principal point "
              "was up to 1.9 px off on the bench)",
              0.0, 1.0);
        s.add("board.max_principal_sigma_px", &max_principal_sigma_px,
              "the NIR camera is done only when the fit's standard deviation of the principal point is at most this, px (0: no check)",
              0.0, 100.0);
        s.add("board.saddle_sigma_px", &saddle_sigma_px,
              "NIR corners: after cornerSubPix, the saddle point of a quadratic fitted to the image smoothed by this, px (0: cornerSubPix only)",
              0.0, 10.0);
        s.add("board.plenoptic_saddle_sigma_px", &plenoptic_saddle_sigma_px,
              "the same for the plenoptic total-focus images (0: cornerSubPix only; the saddle fit is not stable on them)", 0.0, 10.0);
        s.add("board.plenoptic_min_coverage", &plenoptic_min_coverage,
              "the same for the plenoptic camera (its field is small: the whole board in view reaches about 0.75)", 0.0, 1.0);
        s.add("board.still_px", &still_px, "a view is kept only if no corner moved more than this since the previous frame", 0.01, 100.0);
        s.add("board.sync_tolerance_ms", &sync_tolerance_ms,
              "NIR and plenoptic frames are simultaneous when their exposures overlap by at least this long", 0.0, 100.0);
        s.add("intrinsics.nir_distortion", &nir_distortion, "NIR lens distortion model", {"plumb_bob", "none"});
        s.add("intrinsics.plenoptic_distortion", &plenoptic_distortion, "total-focus image distortion model", {"plumb_bob", "none"});
        s.add("intrinsics.plenoptic_model", &plenoptic_model,
              "pinhole of the plenoptic total-focus image used for registration and the metric model: description "
              "(the virtual grid the depth service computes points on; Zhang's result is reported against it) or zhang",
              {"description", "zhang"});
        s.add("intrinsics.fix_k3", &fix_k3, "keep k3 = 0 (moderate lenses; a free k3 overfits)");
        s.add("metric.margin_mm", &metric_margin_mm, "depth samples this far inside the board's corner area only", 0.0, 20.0);
        s.add("metric.min_confidence", &metric_min_confidence, "depth samples with at least this confidence", 0.0, 1.0);
        s.add("metric.frames_per_view", &metric_frames_per_view, "depth frames used per kept board view (its latest)", 1, 50);
        s.add("metric.min_span_mm", &metric_min_span_mm, "board depths must span at least this range", 1.0, 1000.0);
        s.add("metric.samples_file", &metric_samples_file, "if set: write the (virtual depth, metric depth) samples as CSV (diagnosis)");
        s.add("robot.robot_topic", &robot_topic, "RobotPose of the robot holding the fixture (bench: sim/robot)");
        s.add("robot.markers_topic", &markers_topic, "tracked markers");
        s.add("robot.tools_topic", &tools_topic, "tracked tool poses (associate markers with the fixture)");
        s.add("robot.tool", &robot_tool, "tool name in the fixture file (empty: the first)");
        s.add("robot.fixture_file", &fixture_file, "fixture file: marker layout in the robot's tool frame (the tracker's tools file)");
        s.add("robot.method", &robot_method, "umeyama: 3D fit only; reprojection: then refine on the markers' NIR pixels",
              {"umeyama", "reprojection"});
        s.add("robot.base_frame", &base_frame, "name of the robot base frame (registration <base>_T_nir)");
        s.add("robot.samples", &robot_samples, "fixture poses to collect", 10, 100000);
        s.add("robot.timeout_s", &robot_timeout_s, "give up collecting after this long", 1.0, 86400.0);
        s.add("robot.min_step_mm", &robot_min_step_mm, "a new sample only after the fixture moved this far", 0.0, 100.0);
    }

    Status validate() const {
        if (Status st = board.validate(); !st) return st;
        for (const auto& c : cameras) {
            if (c != "nir" && c != "plenoptic") return Status::error("board.cameras: '" + c + "' (nir or plenoptic)");
        }
        for (const auto& s : steps) {
            if (s != "intrinsics" && s != "registration" && s != "metric") return Status::error("board.steps: '" + s + "' (intrinsics, registration, metric)");
        }
        if (workflow == "robot" && fixture_file.empty()) return Status::error("robot workflow: robot.fixture_file is required (--fixture FILE)");
        return Status::ok();
    }
};

CalibrateOptions g_options;

bool has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

std::string fmt(double v, int precision = 4) {
    std::ostringstream o;
    o << std::setprecision(precision) << v;
    return o.str();
}

// The readers of a workflow, kept alive while it runs; a failed creation is
// logged.
struct ReaderSet {
    std::vector<std::unique_ptr<ReaderBase>> readers;
    template <typename R>
    bool keep(R result) {
        if (!result) {
            log_error(result.message());
            return false;
        }
        readers.push_back(std::move(*result));
        return true;
    }
};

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
        for (WriterBase* w : {static_cast<WriterBase*>(cameras.get()), static_cast<WriterBase*>(registrations.get()),
                              static_cast<WriterBase*>(plenoptic.get())})
            w->wait_for_acknowledgments(std::chrono::milliseconds(2000));
        return what.empty() ? "nothing" : what;
    }
};

msg::CameraCalibration to_message(const std::string& camera, const CameraModel& m, const std::string& version) {
    msg::CameraCalibration c;
    c.camera(camera);
    c.header().frame_id(camera);
    c.header().stamp_ns(realtime_ns());
    c.width_px(static_cast<uint32_t>(m.width));
    c.height_px(static_cast<uint32_t>(m.height));
    c.fx_px(m.fx);
    c.fy_px(m.fy);
    c.cx_px(m.cx);
    c.cy_px(m.cy);
    c.skew(0);
    c.distortion_model("plumb_bob");
    for (double d : m.distortion) c.distortion().push_back(d);
    c.reprojection_rms_px(m.rms_px);
    c.view_count(static_cast<uint32_t>(m.views));
    c.version(version);
    return c;
}

CameraModel from_message(const msg::CameraCalibration& c) {
    CameraModel m;
    m.width = static_cast<int>(c.width_px());
    m.height = static_cast<int>(c.height_px());
    m.fx = c.fx_px();
    m.fy = c.fy_px();
    m.cx = c.cx_px();
    m.cy = c.cy_px();
    for (size_t k = 0; k < 5 && k < c.distortion().size(); ++k) m.distortion[k] = c.distortion()[k];
    m.rms_px = c.reprojection_rms_px();
    m.views = static_cast<int>(c.view_count());
    return m;
}

// The same camera on an image `factor` times the size (width x height),
// pixel centres at integer coordinates.
CameraModel resized(const CameraModel& m, double factor, int width, int height) {
    CameraModel r = m;
    r.width = width;
    r.height = height;
    r.fx = m.fx * factor;
    r.fy = m.fy * factor;
    r.cx = (m.cx + 0.5) * factor - 0.5;
    r.cy = (m.cy + 0.5) * factor - 0.5;
    r.rms_px = m.rms_px * factor;
    return r;
}

msg::Registration to_registration(const std::string& parent, const std::string& child, const Eigen::Isometry3d& t, double rms_mm,
                                  double rms_rad, int views) {
    msg::Registration r;
    r.name(parent + "_T_" + child);
    r.header().frame_id(parent);
    r.header().stamp_ns(realtime_ns());
    r.transform(geometry::to_msg(t, parent, child));
    r.residual_rms_mm(rms_mm);
    r.residual_rms_rad(rms_rad);
    r.view_count(static_cast<uint32_t>(views));
    return r;
}

// Writes a finished workflow's files into a new version, commits it and
// publishes it. Returns the process exit code.
int commit_and_publish(ServiceContext& ctx, const CalibrationStore& store, const std::string& staging, const std::string& workflow,
                       const std::map<std::string, std::string>& quality, Publishers& pub) {
    auto version = store.commit(staging, workflow, quality);
    if (!version) {
        store.abandon(staging);
        log_error("calibration not saved: " + version.message() + "; the previous calibration stays in force");
        ctx.status.report_error(version.message(), msg::SERVICE_ERROR);
        return 1;
    }
    LoadedCalibration cal = CalibrationStore::load(store.current_path());
    for (const auto& e : cal.errors) log_error(e);
    log_info("calibration version " + *version + " is current (" + store.dir() + "/current); published: " + pub.publish(cal));
    return 0;
}

// ---------------------------------------------------------------- serve

int serve(ServiceContext& ctx, Publishers& pub) {
    const CalibrateOptions& o = g_options;
    CalibrationStore store(o.dir);
    std::string served;
    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("serving the calibration in " + store.current_path() + " on calibration/camera, calibration/registration, calibration/plenoptic");
    bool warned_missing = false;
    while (!stop_requested()) {
        const std::string version = store.current_version();
        if (version.empty()) {
            if (!warned_missing) {
                const std::string m = "no calibration in " + o.dir + " yet (run nirtrack-calibrate board)";
                log_warn(m);
                ctx.status.report_error(m);
                warned_missing = true;
            }
        } else if (version != served) {
            LoadedCalibration cal = CalibrationStore::load(store.current_path());
            for (const auto& e : cal.errors) {
                log_error("refused: " + e + "; the previous value stays in force");
                ctx.status.add_count("files.rejected");
                ctx.status.report_error(e);
            }
            log_info("calibration version " + version + ": published " + pub.publish(cal));
            ctx.status.add_count("versions.published");
            if (cal.errors.empty()) ctx.status.set_state(msg::SERVICE_RUNNING);
            served = version;
        }
        for (int i = 0; i < o.serve_poll_ms / 50 && !stop_requested(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return 0;
}

// ---------------------------------------------------------------- board workflow

GrayView gray_view(const msg::Image& im) {
    GrayView v;
    v.data = im.data().data();
    v.width = static_cast<int>(im.width_px());
    v.height = static_cast<int>(im.height_px());
    v.stride = static_cast<int>(im.step_bytes() ? im.step_bytes() : im.width_px());
    return v;
}

bool mono8_ok(const msg::Image& im, std::string& why) {
    if (im.encoding() != "mono8") {
        why = "encoding '" + im.encoding().to_string() + "' (mono8 expected)";
        return false;
    }
    const size_t stride = im.step_bytes() ? im.step_bytes() : im.width_px();
    if (im.width_px() == 0 || im.height_px() == 0 || stride < im.width_px() || im.data().size() < stride * im.height_px()) {
        why = "size " + std::to_string(im.width_px()) + "x" + std::to_string(im.height_px()) + " does not match its " +
              std::to_string(im.data().size()) + " bytes";
        return false;
    }
    return true;
}

struct DepthFrame {
    int64_t stamp_ns = 0;
    DepthGrid grid;
    std::vector<float> virtual_depth, confidence;
};

struct CameraState {
    std::string name;
    std::optional<ViewCollector> collector;
    DetectOptions detect;  // this camera's corner refinement
    BoardDetection previous;
    int width = 0, height = 0;
    uint64_t frames = 0, without_board = 0;
    std::string last_why;
};

int board_workflow(ServiceContext& ctx, Publishers& pub) {
    const CalibrateOptions& o = g_options;
    const bool want_nir = has(o.cameras, "nir"), want_plen = has(o.cameras, "plenoptic");
    const bool do_intr = has(o.steps, "intrinsics");
    const bool do_reg = has(o.steps, "registration") && want_nir && want_plen;
    const bool do_metric = has(o.steps, "metric") && want_plen;
    CalibrationStore store(o.dir);
    LoadedCalibration current = CalibrationStore::load(store.current_path());
    auto current_camera = [&](const std::string& name) -> std::optional<CameraModel> {
        for (const auto& c : current.cameras) {
            if (c.camera() == name) return from_message(c);
        }
        return std::nullopt;
    };
    if (!do_intr) {
        for (const auto& c : o.cameras) {
            if (!current_camera(c)) {
                log_error("board.steps has no 'intrinsics' but " + o.dir + "/current has no intrinsics of '" + c + "'");
                return 1;
            }
        }
    }

    std::mutex mutex;
    std::deque<msg::Image> nir_frames;     // recent NIR frames (for the plenoptic frame of the same exposure)
    std::deque<msg::Image> plen_frames;    // total-focus frames not yet processed
    std::deque<DepthFrame> depth_frames;   // recent depth frames
    std::optional<msg::PlenopticDescription> description;
    uint64_t malformed = 0;

    auto progress_writer = Writer<msg::CalibrationProgress>::create(ctx.participant, "calibration/progress", QosClass::kStatus);
    if (!progress_writer) return log_error(progress_writer.message()), 1;
    ReaderSet readers;
    auto keep = [&](auto r) { return readers.keep(std::move(r)); };
    if (want_nir && !keep(Reader<msg::Image>::create(ctx.participant, o.nir_topic, QosClass::kStream, [&](const msg::Image& im, const SampleMeta&) {
            std::lock_guard<std::mutex> lock(mutex);
            nir_frames.push_back(im);
            while (nir_frames.size() > 40) nir_frames.pop_front();  // 2 s: the total focus of the same exposure comes later
        }))) {
        return 1;
    }
    if (want_plen) {
        if (!keep(Reader<msg::Image>::create(ctx.participant, o.plenoptic_topic, QosClass::kStream, [&](const msg::Image& im, const SampleMeta&) {
                std::lock_guard<std::mutex> lock(mutex);
                plen_frames.push_back(im);
                while (plen_frames.size() > 4) plen_frames.pop_front();
            }))) {
            return 1;
        }
        if (!keep(Reader<msg::PlenopticDescription>::create(ctx.participant, "plenoptic/description", QosClass::kState,
                                                            [&](const msg::PlenopticDescription& d, const SampleMeta&) {
                                                                std::lock_guard<std::mutex> lock(mutex);
                                                                description = d;
                                                            }))) {
            return 1;
        }
        if (do_metric &&
            !keep(Reader<msg::DepthImage>::create(ctx.participant, o.depth_topic, QosClass::kStream, [&](const msg::DepthImage& d, const SampleMeta&) {
                const size_t n = static_cast<size_t>(d.width_px()) * d.height_px();
                std::lock_guard<std::mutex> lock(mutex);
                if (n == 0 || d.virtual_depth().size() != n || (!d.confidence().empty() && d.confidence().size() != n)) {
                    ++malformed;
                    return;
                }
                DepthFrame f;
                f.stamp_ns = d.header().stamp_ns();
                f.virtual_depth = d.virtual_depth();
                f.confidence = d.confidence();
                f.grid = DepthGrid{static_cast<int>(d.width_px()), static_cast<int>(d.height_px()), d.fx_px(), d.fy_px(), d.cx_px(), d.cy_px(),
                                   nullptr, nullptr};
                depth_frames.push_back(std::move(f));
                while (depth_frames.size() > 8) depth_frames.pop_front();
            }))) {
            return 1;
        }
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("board workflow: cameras " + std::string(want_nir ? "nir " : "") + (want_plen ? "plenoptic" : "") + "; steps" +
             (do_intr ? " intrinsics" : "") + (do_reg ? " registration" : "") + (do_metric ? " metric" : "") + "; " +
             std::to_string(o.views) + " views, board " + std::to_string(o.board.cols) + "x" + std::to_string(o.board.rows) + " inner corners of " +
             fmt(o.board.square_mm) + " mm");

    CollectOptions co;
    co.views_wanted = o.views;
    co.min_view_change = o.min_view_change;
    co.still_px = o.still_px;
    co.min_coverage = o.min_coverage;
    CameraState nir, plen;
    nir.name = "nir";
    plen.name = "plenoptic";
    std::vector<ViewPair> pairs;
    std::optional<ViewCollector> pair_views;  // novelty of the simultaneous views (plenoptic corners)
    struct MetricView {
        std::vector<Eigen::Vector2d> nir_corners, plen_corners;
        std::vector<DepthFrame> depth;
    };
    std::vector<MetricView> metric_views;
    const auto start = std::chrono::steady_clock::now();
    auto elapsed_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    RateLimitedLog why_log;
    auto publish_progress = [&](CameraState& cam, const std::string& workflow, const std::string& state, double rms) {
        msg::CalibrationProgress p;
        p.header().stamp_ns(realtime_ns());
        p.camera(cam.name);
        p.workflow(workflow);
        p.state(state);
        p.frames_seen(static_cast<uint32_t>(cam.frames));
        p.frames_without_board(static_cast<uint32_t>(cam.without_board));
        p.views_wanted(static_cast<uint32_t>(o.views));
        if (cam.collector) {
            const ViewStats s = cam.collector->stats();
            p.views(static_cast<uint32_t>(s.views));
            p.image_coverage(s.coverage);
            p.tilt_x_range_rad(s.tilt_x_range_rad);
            p.tilt_y_range_rad(s.tilt_y_range_rad);
            p.depth_range_mm(s.depth_range_mm);
            p.advice(s.advice.substr(0, 255));
        }
        p.reprojection_rms_px(rms);
        (*progress_writer)->write(p);
    };
    auto init_camera = [&](CameraState& cam, const msg::Image& im) {
        if (cam.collector) return;
        cam.width = static_cast<int>(im.width_px());
        cam.height = static_cast<int>(im.height_px());
        CameraModel guess = guess_model(cam.width, cam.height, 1.4 * cam.width);
        if (auto c = current_camera(cam.name); c && c->width == cam.width) guess = *c;
        CollectOptions cam_options = co;
        if (&cam == &plen) {
            cam_options.min_coverage = o.plenoptic_min_coverage;
            cam.detect.saddle_sigma_px = o.plenoptic_saddle_sigma_px;
        } else {
            cam_options.max_principal_sigma_px = o.max_principal_sigma_px;
            cam.detect.saddle_sigma_px = o.saddle_sigma_px;
        }
        cam.collector.emplace(o.board, cam.width, cam.height, guess, cam_options);
    };
    // Detects the board; offers the view; returns the detection.
    auto handle = [&](CameraState& cam, const msg::Image& im, bool* kept) {
        *kept = false;
        ++cam.frames;
        std::string why;
        if (!mono8_ok(im, why)) {
            ctx.status.add_count("frames.malformed");
            why_log.log(LogLevel::kWarn, cam.name + " frame rejected: " + why);
            return BoardDetection{};
        }
        init_camera(cam, im);
        if (static_cast<int>(im.width_px()) != cam.width || static_cast<int>(im.height_px()) != cam.height) {
            ctx.status.add_count("frames.malformed");
            why_log.log(LogLevel::kWarn, cam.name + " frame size changed; ignored");
            return BoardDetection{};
        }
        BoardDetection d = detect_board(gray_view(im), o.board, cam.detect);
        if (!d.found) ++cam.without_board;
        std::string reason;
        *kept = cam.collector->acceptable(d, cam.previous, &reason);
        cam.last_why = reason;
        cam.previous = d;
        return d;
    };
    auto accepted_view_log = [&](CameraState& cam) {
        double rms = 0;
        if (cam.collector->views().size() >= 6) {
            IntrinsicsOptions io;
            io.distortion = cam.name == "nir" ? o.nir_distortion : o.plenoptic_distortion;
            io.fix_k3 = o.fix_k3;
            io.min_tilt_range_deg = 0;
            if (auto r = calibrate_intrinsics(o.board, cam.collector->views(), cam.width, cam.height, io)) {
                rms = r->model.rms_px;
                cam.collector->set_model(r->model);
            }
        }
        const ViewStats s = cam.collector->stats();
        const auto& sigma = cam.collector->model().sigma_px;
        const double deg = 180.0 / M_PI;
        log_info(cam.name + ": view " + std::to_string(s.views) + "/" + std::to_string(o.views) + ", coverage " +
                 std::to_string(static_cast<int>(s.coverage * 100)) + " %, tilts " + fmt(s.tilt_x_range_rad * deg, 3) + " x " +
                 fmt(s.tilt_y_range_rad * deg, 3) + " deg, depths " + fmt(s.depth_range_mm, 3) + " mm" +
                 (rms > 0 ? ", RMS " + fmt(rms, 3) + " px, principal point std " + fmt(std::max(sigma[2], sigma[3]), 2) + " px" : "") +
                 " -- " + s.advice);
        ctx.status.set_count("views." + cam.name, static_cast<uint64_t>(s.views));
        publish_progress(cam, "intrinsics", "collecting", rms);
    };
    auto done_collecting = [&] {
        bool done = true;
        if (want_nir) done = done && nir.collector && nir.collector->complete();
        if (want_plen) done = done && plen.collector && plen.collector->complete();
        if (do_reg) done = done && static_cast<int>(pairs.size()) >= o.pairs;
        return done;
    };
    auto last_progress = std::chrono::steady_clock::now();
    int64_t last_nir_stamp = 0;
    std::map<int64_t, BoardDetection> nir_detections;  // recent NIR detections by exposure stamp
    auto detect_nir = [&](const msg::Image& im, bool offer) {
        const int64_t stamp = im.header().stamp_ns();
        if (auto it = nir_detections.find(stamp); it != nir_detections.end()) return it->second;
        bool kept = false;
        BoardDetection d = handle(nir, im, &kept);
        if (offer && kept) {
            nir.collector->keep(d);
            accepted_view_log(nir);
        }
        nir_detections[stamp] = d;
        while (nir_detections.size() > 64) nir_detections.erase(nir_detections.begin());
        return d;
    };
    while (!stop_requested() && !done_collecting() && elapsed_s() < o.timeout_s) {
        std::optional<msg::Image> p_frame, n_sync, n_latest;
        {
            std::lock_guard<std::mutex> lock(mutex);
            if (want_plen && !plen_frames.empty()) {
                p_frame = std::move(plen_frames.front());
                plen_frames.pop_front();
                if (want_nir) {
                    // The NIR frame of the same exposure (triggered together).
                    // Stamps are exposure middles: overlapping exposures (the board is still).
                    for (auto it = nir_frames.rbegin(); it != nir_frames.rend(); ++it) {
                        const double half = 0.5e3 * (it->exposure_us() + p_frame->exposure_us());
                        if (std::abs(it->header().stamp_ns() - p_frame->header().stamp_ns()) <= half - o.sync_tolerance_ms * 1e6) {
                            n_sync = *it;
                            break;
                        }
                    }
                }
            } else if (want_nir && !nir_frames.empty() && nir_frames.back().header().stamp_ns() > last_nir_stamp) {
                n_latest = nir_frames.back();
                last_nir_stamp = n_latest->header().stamp_ns();
            }
        }
        if (!p_frame && !n_latest) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            continue;
        }
        // Each camera keeps its own views (intrinsics need the whole image
        // covered, which the other camera may not see).
        if (n_latest) detect_nir(*n_latest, true);
        BoardDetection pd;
        if (p_frame) {
            bool plen_kept = false;
            const BoardDetection prev = plen.previous;
            pd = handle(plen, *p_frame, &plen_kept);
            if (plen_kept) {
                plen.collector->keep(pd);
                accepted_view_log(plen);
            }
            // A simultaneous pair: the board still in the total-focus frames
            // around it and found in the NIR frame of the same exposure.
            if (want_nir && pd.found && max_corner_shift(pd, prev) <= o.still_px) {
                if (!n_sync) {
                    why_log.log(LogLevel::kInfo, "no NIR frame of the plenoptic frame's exposure (trigger sync? board.sync_tolerance_ms)");
                } else {
                    const BoardDetection nd = detect_nir(*n_sync, false);
                    if (!pair_views) pair_views.emplace(o.board, plen.width, plen.height, plen.collector->model(), co);
                    pair_views->set_model(plen.collector->model());
                    if (nd.found && pair_views->acceptable(pd, prev)) {
                        pair_views->keep(pd);
                        pairs.push_back(ViewPair{nd.corners, pd.corners});
                        log_info("registration: simultaneous view " + std::to_string(pairs.size()) + "/" + std::to_string(o.pairs));
                        ctx.status.set_count("views.pairs", pairs.size());
                    }
                }
            }
        }
        // Metric model: depth frames of a still board whose pose the NIR camera
        // gives (it need not be whole in the small plenoptic field, so the
        // board can come near the camera), one group per board pose.
        if (do_metric && p_frame && (want_nir ? n_sync.has_value() : pd.found)) {
            std::vector<Eigen::Vector2d> key;
            bool still = false;
            if (want_nir) {
                const BoardDetection nd = detect_nir(*n_sync, false);
                auto it = nir_detections.find(n_sync->header().stamp_ns());
                if (nd.found && it != nir_detections.begin() && it != nir_detections.end()) {
                    still = max_corner_shift(nd, std::prev(it)->second) <= o.still_px;
                    key = nd.corners;
                }
            } else {
                still = std::isfinite(max_corner_shift(pd, plen.previous));
                key = pd.corners;
            }
            if (still) {
                MetricView* mv = nullptr;
                for (auto& v : metric_views) {
                    const auto& c = want_nir ? v.nir_corners : v.plen_corners;
                    double m = 0;
                    for (size_t k = 0; k < c.size(); ++k) m = std::max(m, (c[k] - key[k]).norm());
                    if (m <= 2 * o.still_px) mv = &v;
                }
                if (!mv) {
                    metric_views.push_back(MetricView{want_nir ? key : std::vector<Eigen::Vector2d>{}, want_nir ? std::vector<Eigen::Vector2d>{} : key, {}});
                    mv = &metric_views.back();
                }
                // The latest frames of the view are kept: with the depth
                // service averaging a still scene (depth.average_still) they
                // are the least noisy.
                // Wait briefly for the depth frame of this exposure (published with the total focus).
                for (int wait = 0; wait < 25; ++wait) {
                    {
                        std::lock_guard<std::mutex> lock(mutex);
                        auto it = std::find_if(depth_frames.begin(), depth_frames.end(),
                                               [&](const DepthFrame& f) { return f.stamp_ns == p_frame->header().stamp_ns(); });
                        if (it != depth_frames.end()) {
                            if (static_cast<int>(mv->depth.size()) >= o.metric_frames_per_view) mv->depth.erase(mv->depth.begin());
                            mv->depth.push_back(*it);
                            break;
                        }
                    }
                    std::this_thread::sleep_for(std::chrono::milliseconds(20));
                }
            }
        }
        if (std::chrono::steady_clock::now() - last_progress > std::chrono::seconds(2)) {
            last_progress = std::chrono::steady_clock::now();
            for (CameraState* cam : {&nir, &plen}) {
                if (!cam->collector) continue;
                publish_progress(*cam, "intrinsics", "collecting", 0);
                if (cam->frames > 0 && !cam->last_why.empty()) {
                    log_info(cam->name + ": " + std::to_string(cam->collector->views().size()) + " views; last frame not taken: " + cam->last_why);
                }
            }
        }
    }
    if (stop_requested()) return 0;
    {
        std::lock_guard<std::mutex> lock(mutex);
        if (malformed) ctx.status.add_count("depth.malformed", malformed);
    }
    if (elapsed_s() >= o.timeout_s) log_warn("board: collection timed out after " + fmt(o.timeout_s) + " s; solving with the views taken");

    auto fail = [&](const std::string& step, const std::string& why) {
        const std::string m = step + " failed: " + why + "; nothing saved, the previous calibration stays in force";
        log_error(m);
        ctx.status.report_error(m, msg::SERVICE_ERROR);
        for (CameraState* cam : {&nir, &plen}) {
            if (cam->collector) publish_progress(*cam, step, "failed", 0);
        }
        return 1;
    };
    for (CameraState* cam : {&nir, &plen}) {
        if ((cam == &nir && !want_nir) || (cam == &plen && !want_plen)) continue;
        if (!cam->collector) return fail(cam->name + " intrinsics", "no " + cam->name + " frames arrived (is its topic published?)");
    }
    auto staging = store.begin();
    if (!staging) return fail("saving", staging.message());
    std::map<std::string, std::string> quality;
    std::map<std::string, CameraModel> models;
    std::map<std::string, IntrinsicsResult> intr;
    for (CameraState* cam : {&nir, &plen}) {
        if ((cam == &nir && !want_nir) || (cam == &plen && !want_plen)) continue;
        if (do_intr) {
            IntrinsicsOptions io;
            io.distortion = cam->name == "nir" ? o.nir_distortion : o.plenoptic_distortion;
            io.fix_k3 = o.fix_k3;
            auto r = calibrate_intrinsics(o.board, cam->collector->views(), cam->width, cam->height, io);
            if (!r) return store.abandon(*staging), fail(cam->name + " intrinsics", r.message());
            log_info(cam->name + " intrinsics: " + r->summary);
            models[cam->name] = r->model;
            intr[cam->name] = *r;
            quality[cam->name + ".reprojection_rms_px"] = fmt(r->model.rms_px);
            quality[cam->name + ".views"] = std::to_string(r->model.views);
            quality[cam->name + ".std_fx_px"] = fmt(r->model.sigma_px[0], 3);
            quality[cam->name + ".std_cx_px"] = fmt(r->model.sigma_px[2], 3);
            quality[cam->name + ".std_cy_px"] = fmt(r->model.sigma_px[3], 3);
        } else {
            models[cam->name] = *current_camera(cam->name);
        }
    }
    // The plenoptic intrinsics are kept on the description's full virtual grid.
    double plen_scale = 1.0;
    std::optional<msg::PlenopticDescription> desc;
    {
        std::lock_guard<std::mutex> lock(mutex);
        desc = description;
    }
    if (want_plen && do_intr) {
        if (desc && desc->virtual_width_px() > 0) {
            plen_scale = static_cast<double>(plen.width) / desc->virtual_width_px();
            const CameraModel full = resized(models["plenoptic"], 1.0 / plen_scale, static_cast<int>(desc->virtual_width_px()),
                                             static_cast<int>(desc->virtual_height_px()));
            const double dfx = 100.0 * (full.fx / desc->virtual_fx_px() - 1.0);
            log_info("plenoptic intrinsics (Zhang) on the virtual grid: fx " + fmt(full.fx, 7) + " (description " + fmt(desc->virtual_fx_px(), 7) +
                     ", " + fmt(dfx, 3) + " %) cx " + fmt(full.cx, 6) + " (" + fmt(desc->virtual_cx_px(), 6) + ") cy " + fmt(full.cy, 6) + " (" +
                     fmt(desc->virtual_cy_px(), 6) + ")");
            quality["plenoptic.zhang_fx_vs_description_pct"] = fmt(dfx, 3);
            CameraModel used = full;
            if (o.plenoptic_model == "description") {
                // The depth service places its points on the description's
                // virtual pinhole; registration and metric model use the same.
                used = CameraModel{};
                used.width = static_cast<int>(desc->virtual_width_px());
                used.height = static_cast<int>(desc->virtual_height_px());
                used.fx = desc->virtual_fx_px();
                used.fy = desc->virtual_fy_px();
                used.cx = desc->virtual_cx_px();
                used.cy = desc->virtual_cy_px();
                used.views = full.views;
                CameraModel at_tf = resized(used, plen_scale, plen.width, plen.height);  // on the total-focus image
                double ss = 0;
                int n = 0;
                for (const auto& v : plen.collector->views()) {
                    const BoardPose bp = board_pose(at_tf, o.board, v);
                    if (!bp.valid) continue;
                    ss += bp.rms_px * bp.rms_px;
                    ++n;
                }
                at_tf.rms_px = n ? std::sqrt(ss / n) : 0.0;
                used.rms_px = at_tf.rms_px / plen_scale;
                models["plenoptic"] = at_tf;
                log_info("plenoptic: using the description's virtual pinhole (reprojection RMS " + fmt(at_tf.rms_px, 3) +
                         " px on the total-focus views; intrinsics.plenoptic_model=zhang uses Zhang's)");
            }
            quality["plenoptic.reprojection_rms_px"] = fmt(models["plenoptic"].rms_px);
            if (Status st = calibration::write_camera_calibration(*staging + "/plenoptic.yaml", to_message("plenoptic", used, "")); !st) {
                return store.abandon(*staging), fail("saving", st.message());
            }
            if (Status st = calibration::write_camera_info(*staging + "/plenoptic.camera_info.yaml", to_message("plenoptic", used, "")); !st) {
                return store.abandon(*staging), fail("saving", st.message());
            }
        } else {
            return store.abandon(*staging), fail("plenoptic intrinsics", "no plenoptic/description received (needed for the virtual grid)");
        }
    } else if (want_plen && desc && desc->virtual_width_px() > 0) {
        // Stored on the full grid: bring it to the total-focus image's size.
        plen_scale = static_cast<double>(plen.width) / desc->virtual_width_px();
        models["plenoptic"] = resized(models["plenoptic"], plen_scale, plen.width, plen.height);
    }
    if (want_nir && do_intr) {
        const auto c = to_message("nir", models["nir"], "");
        if (Status st = calibration::write_camera_calibration(*staging + "/nir.yaml", c); !st) return store.abandon(*staging), fail("saving", st.message());
        if (Status st = calibration::write_camera_info(*staging + "/nir.camera_info.yaml", c); !st) return store.abandon(*staging), fail("saving", st.message());
    }
    std::optional<Eigen::Isometry3d> nir_T_plen;
    if (do_reg) {
        auto r = register_cameras(o.board, models["nir"], models["plenoptic"], pairs);
        if (!r) return store.abandon(*staging), fail("registration", r.message());
        log_info("nir_T_plenoptic: " + r->summary);
        nir_T_plen = r->a_T_b;
        const auto reg = to_registration("nir", "plenoptic", r->a_T_b, r->residual_rms_mm, r->residual_rms_rad, r->views);
        if (Status st = calibration::write_registration(*staging + "/nir_T_plenoptic.yaml", reg); !st) {
            return store.abandon(*staging), fail("saving", st.message());
        }
        quality["nir_T_plenoptic.reprojection_rms_px"] = fmt(r->reprojection_rms_px);
        quality["nir_T_plenoptic.residual_rms_mm"] = fmt(r->residual_rms_mm);
        quality["nir_T_plenoptic.residual_rms_deg"] = fmt(r->residual_rms_rad * 180.0 / M_PI);
    }
    if (do_metric) {
        if (!desc) return store.abandon(*staging), fail("metric model", "no plenoptic/description received");
        std::vector<MetricSample> samples;
        int frames = 0;
        for (auto& mv : metric_views) {
            if (mv.depth.empty()) continue;
            // Board pose in the plenoptic frame: through the registration from
            // the NIR view when there is one (sharper corners), else from the
            // total-focus view.
            std::optional<Eigen::Isometry3d> plen_T_board;
            if (nir_T_plen && !mv.nir_corners.empty()) {
                const BoardPose p = board_pose(models["nir"], o.board, mv.nir_corners);
                if (p.valid) plen_T_board = nir_T_plen->inverse() * p.camera_T_board;
            }
            if (!plen_T_board) {
                const BoardPose p = board_pose(models["plenoptic"], o.board, mv.plen_corners);
                if (p.valid) plen_T_board = p.camera_T_board;
            }
            if (!plen_T_board) continue;
            for (auto& f : mv.depth) {
                f.grid.virtual_depth = f.virtual_depth.data();
                f.grid.confidence = f.confidence.empty() ? nullptr : f.confidence.data();
                const auto s = board_depth_samples(f.grid, *plen_T_board, o.board, o.metric_margin_mm, o.metric_min_confidence);
                samples.insert(samples.end(), s.begin(), s.end());
                ++frames;
            }
        }
        if (!o.metric_samples_file.empty()) {
            std::ofstream f(o.metric_samples_file);
            f << "virtual_depth,z_mm,confidence,edge_mm\n";
            for (const auto& sm : samples) f << sm.v << "," << sm.z_mm << "," << sm.confidence << "," << sm.edge_mm << "\n";
        }
        MetricFitOptions mo;
        mo.min_z_span_mm = o.metric_min_span_mm;
        mo.z_min_mm = desc->metric().valid_z_min_mm();  // the range the camera's model is for
        mo.z_max_mm = desc->metric().valid_z_max_mm();
        MetricModel nominal;
        nominal.alpha = desc->metric().alpha();
        nominal.beta = desc->metric().beta();
        nominal.gamma = desc->metric().gamma();
        auto m = fit_metric_model(samples, nominal, mo);
        if (!m) return store.abandon(*staging), fail("metric model", m.message() + " (" + std::to_string(frames) + " depth frames)");
        log_info("plenoptic metric model: z = (" + fmt(m->alpha, 8) + " v + " + fmt(m->beta, 8) + ") / (" + fmt(m->gamma, 8) + " v + 1), " +
                 std::to_string(m->samples) + " samples from " + std::to_string(frames) + " depth frames over z " + fmt(m->z_min_mm) + ".." +
                 fmt(m->z_max_mm) + " mm, RMS " + fmt(m->rms_mm) + " mm, " + std::to_string(m->outliers) + " depth bins dropped");
        msg::PlenopticDescription d = *desc;
        d.metric().kind("rational");
        d.metric().alpha(m->alpha);
        d.metric().beta(m->beta);
        d.metric().gamma(m->gamma);
        d.metric().valid_z_min_mm(m->z_min_mm);
        d.metric().valid_z_max_mm(m->z_max_mm);
        d.metric().fit_rms_mm(m->rms_mm);
        if (Status st = calibration::write_plenoptic_description(*staging + "/plenoptic_description.yaml", d, "nirtrack-calibrate"); !st) {
            return store.abandon(*staging), fail("saving", st.message());
        }
        quality["metric.fit_rms_mm"] = fmt(m->rms_mm);
        quality["metric.samples"] = std::to_string(m->samples);
        quality["metric.z_range_mm"] = fmt(m->z_min_mm) + ".." + fmt(m->z_max_mm);
    }
    for (CameraState* cam : {&nir, &plen}) {
        if (cam->collector) publish_progress(*cam, "board", "done", models.count(cam->name) ? models[cam->name].rms_px : 0);
    }
    std::string wf = "board:";
    for (const auto& s : o.steps) wf += " " + s;
    const int rc = commit_and_publish(ctx, store, *staging, wf, quality, pub);
    if (rc == 0 && o.serve_after) return serve(ctx, pub);
    return rc;
}

// ---------------------------------------------------------------- robot workflow

int robot_workflow(ServiceContext& ctx, Publishers& pub) {
    const CalibrateOptions& o = g_options;
    CalibrationStore store(o.dir);
    LoadedCalibration current = CalibrationStore::load(store.current_path());
    std::optional<CameraModel> nir;
    for (const auto& c : current.cameras) {
        if (c.camera() == "nir") nir = from_message(c);
    }
    if (!nir && o.robot_method == "reprojection") {
        log_error("robot.method reprojection needs the NIR intrinsics in " + store.current_path() + "/nir.yaml (run the board workflow first)");
        return 1;
    }
    auto tools = tool::load_tool_definitions(o.fixture_file);
    if (!tools) return log_error(tools.message()), 1;
    const tool::ToolDefinition* tool = nullptr;
    for (const auto& t : *tools) {
        if (o.robot_tool.empty() || t.name == o.robot_tool) {
            tool = &t;
            break;
        }
    }
    if (!tool) return log_error(o.fixture_file + ": no tool '" + o.robot_tool + "'"), 1;

    std::mutex mutex;
    std::deque<msg::RobotPose> robot;
    std::deque<msg::MarkerArray> markers;
    std::deque<msg::ToolPoseArray> tool_poses;
    std::atomic<bool> warned_predicted{false};
    ReaderSet readers;
    auto keep = [&](auto r) { return readers.keep(std::move(r)); };
    auto progress = Writer<msg::CalibrationProgress>::create(ctx.participant, "calibration/progress", QosClass::kStatus);
    if (!progress) return log_error(progress.message()), 1;
    const QosClass robot_qos = o.robot_topic.rfind("sim/", 0) == 0 ? QosClass::kBench : QosClass::kTelemetry;
    if (!keep(Reader<msg::RobotPose>::create(ctx.participant, o.robot_topic, robot_qos, [&](const msg::RobotPose& p, const SampleMeta&) {
            std::lock_guard<std::mutex> lock(mutex);
            robot.push_back(p);
            while (robot.size() > 1000) robot.pop_front();
        })) ||
        !keep(Reader<msg::MarkerArray>::create(ctx.participant, o.markers_topic, QosClass::kTelemetry, [&](const msg::MarkerArray& m, const SampleMeta&) {
            // Predicted positions (track.predict_to_publish) are not where the
            // markers were at the exposure the pixels and the robot pose are of.
            if (m.predicted_stamp_ns() != 0) {
                ctx.status.add_count("robot.predicted_marker_arrays");
                if (!warned_predicted.exchange(true)) {
                    log_error("robot workflow: the tracker predicts its positions (track.predict_to_publish): they are "
                              "not used; run the tracker with track.predict_to_publish=false while calibrating");
                }
                return;
            }
            std::lock_guard<std::mutex> lock(mutex);
            markers.push_back(m);
            while (markers.size() > 40) markers.pop_front();
        })) ||
        !keep(Reader<msg::ToolPoseArray>::create(ctx.participant, o.tools_topic, QosClass::kTelemetry, [&](const msg::ToolPoseArray& t, const SampleMeta&) {
            std::lock_guard<std::mutex> lock(mutex);
            tool_poses.push_back(t);
            while (tool_poses.size() > 40) tool_poses.pop_front();
        }))) {
        return 1;
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);
    log_info("robot workflow: tool '" + tool->name + "' (" + std::to_string(tool->layout_mm.size()) + " markers) from " + o.fixture_file +
             "; robot poses on " + o.robot_topic + "; " + std::to_string(o.robot_samples) + " fixture poses");

    // base_T_tool at a stamp, interpolated between the robot samples around it.
    auto robot_at = [&](int64_t stamp) -> std::optional<Eigen::Isometry3d> {
        for (size_t k = 1; k < robot.size(); ++k) {
            const int64_t t0 = robot[k - 1].header().stamp_ns(), t1 = robot[k].header().stamp_ns();
            if (t0 <= stamp && stamp <= t1 && t1 - t0 < 50'000'000) {
                const double a = t1 > t0 ? static_cast<double>(stamp - t0) / static_cast<double>(t1 - t0) : 0.0;
                const Eigen::Isometry3d A = geometry::from_msg(robot[k - 1].base_T_tool()), B = geometry::from_msg(robot[k].base_T_tool());
                Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
                r.linear() = Eigen::Quaterniond(A.linear()).slerp(a, Eigen::Quaterniond(B.linear())).toRotationMatrix();
                r.translation() = (1 - a) * A.translation() + a * B.translation();
                return r;
            }
        }
        return std::nullopt;
    };
    std::vector<FixtureSample> samples;
    Eigen::Vector3d layout_centroid = Eigen::Vector3d::Zero();
    for (const auto& m : tool->layout_mm) layout_centroid += m;
    layout_centroid /= static_cast<double>(std::max<size_t>(1, tool->layout_mm.size()));
    double layout_radius = 0;
    for (const auto& m : tool->layout_mm) layout_radius = std::max(layout_radius, (m - layout_centroid).norm());
    int poses = 0;
    std::optional<Eigen::Vector3d> last_position;
    const auto start = std::chrono::steady_clock::now();
    auto elapsed_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    int64_t done_stamp = 0;
    auto last_log = std::chrono::steady_clock::now();
    while (!stop_requested() && poses < o.robot_samples && elapsed_s() < o.robot_timeout_s) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& tp : tool_poses) {
            const int64_t stamp = tp.header().stamp_ns();
            if (stamp <= done_stamp) continue;
            const auto base = robot_at(stamp);
            if (!base) {
                if (!robot.empty() && robot.back().header().stamp_ns() < stamp) break;  // robot sample not here yet
                done_stamp = stamp;
                continue;
            }
            done_stamp = stamp;
            const msg::ToolPose* pose = nullptr;
            for (const auto& t : tp.tools()) {
                if (t.tool() == tool->name && t.valid()) pose = &t;
            }
            if (!pose || pose->markers_used() < pose->markers_expected()) continue;
            const auto ma = std::find_if(markers.begin(), markers.end(), [&](const msg::MarkerArray& m) { return m.header().stamp_ns() == stamp; });
            if (ma == markers.end()) continue;
            const Eigen::Isometry3d nir_T_tool = geometry::from_msg(pose->pose());
            if (last_position && (nir_T_tool.translation() - *last_position).norm() < o.robot_min_step_mm) continue;
            // The fixture's tracked markers (near its centre), whatever the tracker named them.
            FixtureSample fs;
            fs.base_T_tool = *base;
            fs.centroid_camera_mm = nir_T_tool * layout_centroid;
            for (const auto& mk : ma->markers()) {
                if (mk.state() != msg::MARKER_TRACKING || mk.depth_source() == msg::DEPTH_NONE) continue;
                const Eigen::Vector3d p = geometry::from_msg(mk.position_nir_mm());
                if ((p - fs.centroid_camera_mm).norm() > layout_radius + 3.0) continue;
                fs.markers_camera_mm.push_back(p);
                fs.markers_pixel.emplace_back(mk.u_px(), mk.v_px());
            }
            if (fs.markers_camera_mm.size() < tool->layout_mm.size()) continue;
            samples.push_back(std::move(fs));
            last_position = nir_T_tool.translation();
            ++poses;
        }
        while (!tool_poses.empty() && tool_poses.front().header().stamp_ns() <= done_stamp) tool_poses.pop_front();
        if (std::chrono::steady_clock::now() - last_log > std::chrono::seconds(3)) {
            last_log = std::chrono::steady_clock::now();
            log_info("robot: " + std::to_string(poses) + "/" + std::to_string(o.robot_samples) + " fixture poses" + (robot.empty() ? "; no robot poses yet on " + o.robot_topic : "") +
                     (markers.empty() ? (warned_predicted ? "; the tracker's marker arrays are predicted (track.predict_to_publish): refused"
                                                          : "; no tracked markers yet")
                                      : ""));
            msg::CalibrationProgress p;
            p.header().stamp_ns(realtime_ns());
            p.camera("robot");
            p.workflow("robot");
            p.state("collecting");
            p.views(static_cast<uint32_t>(poses));
            p.views_wanted(static_cast<uint32_t>(o.robot_samples));
            p.advice(robot.empty() ? "no robot poses on " + o.robot_topic : "move the fixture through the whole work volume");
            (*progress)->write(p);
        }
    }
    if (stop_requested()) return 0;
    auto r = register_robot_fixture(samples, tool->layout_mm, o.robot_method == "reprojection" ? &*nir : nullptr);
    if (!r) {
        const std::string m = "robot registration failed: " + r.message() + "; nothing saved, the previous calibration stays in force";
        log_error(m);
        ctx.status.report_error(m, msg::SERVICE_ERROR);
        return 1;
    }
    log_info(o.base_frame + "_T_nir: " + r->summary);
    auto staging = store.begin();
    if (!staging) return log_error(staging.message()), 1;
    const auto reg = to_registration(o.base_frame, "nir", r->base_T_camera, r->residual_rms_mm, 0.0, poses);
    if (Status st = calibration::write_registration(*staging + "/" + o.base_frame + "_T_nir.yaml", reg); !st) {
        store.abandon(*staging);
        return log_error(st.message()), 1;
    }
    std::map<std::string, std::string> quality{{o.base_frame + "_T_nir.residual_rms_mm", fmt(r->residual_rms_mm)},
                                               {o.base_frame + "_T_nir.umeyama_rms_mm", fmt(r->umeyama_rms_mm)},
                                               {o.base_frame + "_T_nir.poses", std::to_string(poses)}};
    if (r->refined) quality[o.base_frame + "_T_nir.reprojection_rms_px"] = fmt(r->reprojection_rms_px);
    const int rc = commit_and_publish(ctx, store, *staging, "robot (" + o.robot_method + ")", quality, pub);
    if (rc == 0 && o.serve_after) return serve(ctx, pub);
    return rc;
}

int run(ServiceContext& ctx) {
    auto pub = Publishers::create(ctx.participant);
    if (!pub) return log_error(pub.message()), 1;
    if (g_options.workflow == "board") return board_workflow(ctx, *pub);
    if (g_options.workflow == "robot") return robot_workflow(ctx, *pub);
    return serve(ctx, *pub);
}

// ---------------------------------------------------------------- offline commands

int offline(const std::string& command, int argc, char** argv) {
    std::string dir = "calibration";
    std::vector<std::string> rest;
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        if ((a == "--dir" || a == "-d") && i + 1 < argc) {
            dir = argv[++i];
        } else if (a == "--help" || a == "-h") {
            std::cout << "nirtrack-calibrate " << command << ":\n"
                      << "  list [--dir DIR]           versions with time, workflow and quality; * = current\n"
                      << "  use VERSION [--dir DIR]    make an existing version current (roll back)\n"
                      << "  check FILE...              validate calibration files (camera, registration, camera_info, description)\n";
            return 0;
        } else {
            rest.push_back(a);
        }
    }
    CalibrationStore store(dir);
    if (command == "list") {
        const auto versions = store.list();
        if (versions.empty()) std::cout << "no calibration versions in " << dir << "/versions\n";
        for (const auto& v : versions) {
            std::cout << (v.current ? "* " : "  ") << v.version << "  " << v.created_utc << "  " << v.workflow << "\n";
            for (const auto& [k, q] : v.quality) std::cout << "      " << k << ": " << q << "\n";
        }
        return 0;
    }
    if (command == "use") {
        if (rest.size() != 1) return std::cerr << "usage: nirtrack-calibrate use VERSION [--dir DIR]\n", 2;
        LoadedCalibration cal = CalibrationStore::load(dir + "/versions/" + rest[0]);
        for (const auto& e : cal.errors) std::cerr << "error: " << e << "\n";
        if (!cal.errors.empty()) return std::cerr << "not switched: version " << rest[0] << " has invalid files\n", 1;
        if (Status st = store.use(rest[0]); !st) return std::cerr << "error: " << st.message() << "\n", 1;
        std::cout << dir << "/current -> versions/" << rest[0] << " (a running `nirtrack-calibrate serve` publishes it)\n";
        return 0;
    }
    // check
    if (rest.empty()) return std::cerr << "usage: nirtrack-calibrate check FILE...\n", 2;
    int bad = 0;
    for (const auto& f : rest) {
        if (std::filesystem::path(f).filename() == "plenoptic_description.yaml") {
            auto d = calibration::read_plenoptic_description(f);
            std::cout << f << ": " << (d ? "ok, plenoptic description, metric " + d->metric().kind().to_string() : "ERROR " + d.message()) << "\n";
            bad += !d;
            continue;
        }
        auto c = calibration::read_calibration_file(f);
        if (!c) {
            std::cout << f << ": ERROR " << c.message() << "\n";
            ++bad;
        } else if (c->is_camera) {
            std::cout << f << ": ok, camera '" << c->camera.camera().to_string() << "' " << c->camera.width_px() << "x" << c->camera.height_px()
                      << " fx " << c->camera.fx_px() << " fy " << c->camera.fy_px() << " RMS " << c->camera.reprojection_rms_px() << " px\n";
        } else {
            const auto& t = c->registration.transform().translation_mm();
            std::cout << f << ": ok, registration '" << c->registration.name().to_string() << "' t = (" << t.x() << ", " << t.y() << ", " << t.z()
                      << ") mm, residual " << c->registration.residual_rms_mm() << " mm\n";
        }
    }
    return bad ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc >= 2) {
        const std::string cmd = argv[1];
        if (cmd == "list" || cmd == "use" || cmd == "check") return offline(cmd, argc - 2, argv + 2);
    }
    // `nirtrack-calibrate board|robot|serve ...` selects the workflow.
    std::vector<std::string> args(argv, argv + argc);
    std::string workflow;
    if (args.size() >= 2 && (args[1] == "board" || args[1] == "robot" || args[1] == "serve")) {
        workflow = args[1];
        args.erase(args.begin() + 1);
        args.push_back("--set");
        args.push_back("calibrate.workflow=" + workflow);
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
        "  board            collect checkerboard views (guidance on calibration/progress and in the log) and\n"
        "                   solve the intrinsics of each camera (Zhang), nir_T_plenoptic and the plenoptic\n"
        "                   metric model; saves a new version and publishes it\n"
        "  robot            world_T_nir from tracked fixture markers and the robot's poses (Umeyama, refined\n"
        "                   by reprojection)\n"
        "  list | use VERSION | check FILE...   (offline; --dir DIR)\n"
        "See docs/calibration.md.";
    def.declare = [](ConfigSchema& s) { g_options.declare(s); };
    def.validate = [] { return g_options.validate(); };
    def.add_arguments = [](ArgParser& a, std::vector<std::string>& as) {
        a.alias_for_key("--dir", "calibrate.dir", &as, "DIR", "calibration directory");
        a.alias_for_key("--views", "board.views", &as, "N", "views per camera (board)");
        a.alias_for_key("--cameras", "board.cameras", &as, "LIST", "nir, plenoptic or [nir,plenoptic] (board)");
        a.alias_for_key("--timeout", "board.timeout_s", &as, "S", "collection time limit, s (board)");
        a.alias_for_key("--fixture", "robot.fixture_file", &as, "FILE", "fixture layout (robot)");
        a.alias_for_key("--samples", "robot.samples", &as, "N", "fixture poses (robot)");
    };
    def.run = run;
    return run_service(static_cast<int>(cargs.size()), cargs.data(), def);
}
