#include "nirtrack/calibrate/board_workflow.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <thread>

#include "nirtrack/calibrate/messages.h"
#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/clock.h"

namespace nirtrack::calibrate {

namespace {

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
    if (im.width_px() == 0 || im.height_px() == 0 || stride < im.width_px() ||
        im.data().size() < stride * im.height_px()) {
        why = "size " + std::to_string(im.width_px()) + "x" + std::to_string(im.height_px()) +
              " does not match its " + std::to_string(im.data().size()) + " bytes";
        return false;
    }
    return true;
}

}  // namespace

BoardCollection::BoardCollection(const CalibrateOptions& o, LoadedCalibration current,
                                 BoardListener& listener)
    : o_(o), current_(std::move(current)), listener_(listener) {
    want_nir_ = o.has_camera("nir");
    want_plen_ = o.has_camera("plenoptic");
    do_intr_ = o.has_step("intrinsics");
    do_reg_ = o.has_step("registration") && want_nir_ && want_plen_;
    do_metric_ = o.has_step("metric") && want_plen_;
    collect_.views_wanted = o.views;
    collect_.min_view_change = o.min_view_change;
    collect_.still_px = o.still_px;
    collect_.min_coverage = o.min_coverage;
    nir_.name = "nir";
    plen_.name = "plenoptic";
    last_progress_ = std::chrono::steady_clock::now();
}

Status BoardCollection::check() const {
    if (do_intr_) return Status::ok();
    for (const auto& c : o_.cameras) {
        if (!current_camera(c)) {
            return Status::error("board.steps has no 'intrinsics' but " + o_.dir +
                                 "/current has no intrinsics of '" + c + "'");
        }
    }
    return Status::ok();
}

std::string BoardCollection::describe() const {
    return "cameras " + std::string(want_nir_ ? "nir " : "") + (want_plen_ ? "plenoptic" : "") + "; steps" +
           (do_intr_ ? " intrinsics" : "") + (do_reg_ ? " registration" : "") +
           (do_metric_ ? " metric" : "") + "; " + std::to_string(o_.views) + " views, board " +
           std::to_string(o_.board.cols) + "x" + std::to_string(o_.board.rows) + " inner corners of " +
           fmt(o_.board.square_mm) + " mm";
}

std::optional<CameraModel> BoardCollection::current_camera(const std::string& name) const {
    for (const auto& c : current_.cameras) {
        if (c.camera() == name) return from_message(c);
    }
    return std::nullopt;
}

void BoardCollection::add_nir(const msg::Image& im) {
    std::lock_guard<std::mutex> lock(mutex_);
    nir_frames_.push_back(im);
    while (nir_frames_.size() > 40)
        nir_frames_.pop_front();  // 2 s: the total focus of the same exposure comes later
}

void BoardCollection::add_plenoptic(const msg::Image& im) {
    std::lock_guard<std::mutex> lock(mutex_);
    plen_frames_.push_back(im);
    while (plen_frames_.size() > 4) plen_frames_.pop_front();
}

void BoardCollection::add_depth(const msg::DepthImage& d) {
    const size_t n = static_cast<size_t>(d.width_px()) * d.height_px();
    std::lock_guard<std::mutex> lock(mutex_);
    if (n == 0 || d.virtual_depth().size() != n || (!d.confidence().empty() && d.confidence().size() != n)) {
        ++malformed_depth_;
        return;
    }
    DepthFrame f;
    f.stamp_ns = d.header().stamp_ns();
    f.virtual_depth = d.virtual_depth();
    f.confidence = d.confidence();
    f.grid = DepthGrid{static_cast<int>(d.width_px()),
                       static_cast<int>(d.height_px()),
                       d.fx_px(),
                       d.fy_px(),
                       d.cx_px(),
                       d.cy_px(),
                       nullptr,
                       nullptr};
    depth_frames_.push_back(std::move(f));
    while (depth_frames_.size() > 8) depth_frames_.pop_front();
}

void BoardCollection::set_description(const msg::PlenopticDescription& d) {
    std::lock_guard<std::mutex> lock(mutex_);
    description_ = d;
}

std::optional<msg::PlenopticDescription> BoardCollection::description() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return description_;
}

uint64_t BoardCollection::malformed_depth() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return malformed_depth_;
}

void BoardCollection::publish_progress(const CameraViews& cam, const std::string& workflow,
                                       const std::string& state, double rms) {
    msg::CalibrationProgress p;
    p.header().stamp_ns(realtime_ns());
    p.camera(cam.name);
    p.workflow(workflow);
    p.state(state);
    p.frames_seen(static_cast<uint32_t>(cam.frames));
    p.frames_without_board(static_cast<uint32_t>(cam.without_board));
    p.views_wanted(static_cast<uint32_t>(o_.views));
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
    listener_.progress(p);
}

void BoardCollection::report(const std::string& workflow, const std::string& state,
                             const std::map<std::string, double>& rms_px) {
    for (const CameraViews* cam : {&nir_, &plen_}) {
        if (!cam->collector) continue;
        const auto it = rms_px.find(cam->name);
        publish_progress(*cam, workflow, state, it == rms_px.end() ? 0.0 : it->second);
    }
}

void BoardCollection::init_camera(CameraViews& cam, const msg::Image& im) {
    if (cam.collector) return;
    cam.width = static_cast<int>(im.width_px());
    cam.height = static_cast<int>(im.height_px());
    CameraModel guess = guess_model(cam.width, cam.height, 1.4 * cam.width);
    if (auto c = current_camera(cam.name); c && c->width == cam.width) guess = *c;
    CollectOptions cam_options = collect_;
    if (&cam == &plen_) {
        cam_options.min_coverage = o_.plenoptic_min_coverage;
        cam.detect.saddle_sigma_px = o_.plenoptic_saddle_sigma_px;
    } else {
        cam_options.max_principal_sigma_px = o_.max_principal_sigma_px;
        cam.detect.saddle_sigma_px = o_.saddle_sigma_px;
    }
    cam.collector.emplace(o_.board, cam.width, cam.height, guess, cam_options);
}

// Detects the board; says whether the view is one to keep; returns the detection.
BoardDetection BoardCollection::handle(CameraViews& cam, const msg::Image& im, bool* kept) {
    *kept = false;
    ++cam.frames;
    std::string why;
    if (!mono8_ok(im, why)) {
        listener_.frame_rejected();
        why_log_.log(LogLevel::kWarn, cam.name + " frame rejected: " + why);
        return BoardDetection{};
    }
    init_camera(cam, im);
    if (static_cast<int>(im.width_px()) != cam.width || static_cast<int>(im.height_px()) != cam.height) {
        listener_.frame_rejected();
        why_log_.log(LogLevel::kWarn, cam.name + " frame size changed; ignored");
        return BoardDetection{};
    }
    BoardDetection d = detect_board(gray_view(im), o_.board, cam.detect);
    if (!d.found) ++cam.without_board;
    std::string reason;
    *kept = cam.collector->acceptable(d, cam.previous, &reason);
    cam.last_why = reason;
    cam.previous = d;
    return d;
}

void BoardCollection::accepted_view(CameraViews& cam) {
    double rms = 0;
    if (cam.collector->views().size() >= 6) {
        IntrinsicsOptions io;
        io.distortion = cam.name == "nir" ? o_.nir_distortion : o_.plenoptic_distortion;
        io.fix_k3 = o_.fix_k3;
        io.min_tilt_range_deg = 0;
        if (auto r = calibrate_intrinsics(o_.board, cam.collector->views(), cam.width, cam.height, io)) {
            rms = r->model.rms_px;
            cam.collector->set_model(r->model);
        }
    }
    const ViewStats s = cam.collector->stats();
    const auto& sigma = cam.collector->model().sigma_px;
    const double deg = 180.0 / M_PI;
    log_info(cam.name + ": view " + std::to_string(s.views) + "/" + std::to_string(o_.views) + ", coverage " +
             std::to_string(static_cast<int>(s.coverage * 100)) + " %, tilts " +
             fmt(s.tilt_x_range_rad * deg, 3) + " x " + fmt(s.tilt_y_range_rad * deg, 3) + " deg, depths " +
             fmt(s.depth_range_mm, 3) + " mm" +
             (rms > 0 ? ", RMS " + fmt(rms, 3) + " px, principal point std " +
                            fmt(std::max(sigma[2], sigma[3]), 2) + " px"
                      : "") +
             " -- " + s.advice);
    listener_.views("views." + cam.name, static_cast<uint64_t>(s.views));
    publish_progress(cam, "intrinsics", "collecting", rms);
}

bool BoardCollection::done() const {
    bool done = true;
    if (want_nir_) done = done && nir_.collector && nir_.collector->complete();
    if (want_plen_) done = done && plen_.collector && plen_.collector->complete();
    if (do_reg_) done = done && static_cast<int>(pairs_.size()) >= o_.pairs;
    return done;
}

BoardDetection BoardCollection::detect_nir(const msg::Image& im, bool offer) {
    const int64_t stamp = im.header().stamp_ns();
    if (auto it = nir_detections_.find(stamp); it != nir_detections_.end()) return it->second;
    bool kept = false;
    BoardDetection d = handle(nir_, im, &kept);
    if (offer && kept) {
        nir_.collector->keep(d);
        accepted_view(nir_);
    }
    nir_detections_[stamp] = d;
    while (nir_detections_.size() > 64) nir_detections_.erase(nir_detections_.begin());
    return d;
}

bool BoardCollection::step() {
    std::optional<msg::Image> p_frame, n_sync, n_latest;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (want_plen_ && !plen_frames_.empty()) {
            p_frame = std::move(plen_frames_.front());
            plen_frames_.pop_front();
            if (want_nir_) {
                // The NIR frame of the same exposure (triggered together).
                // Stamps are exposure middles: overlapping exposures (the board is still).
                for (auto it = nir_frames_.rbegin(); it != nir_frames_.rend(); ++it) {
                    const double half = 0.5e3 * (it->exposure_us() + p_frame->exposure_us());
                    if (std::abs(it->header().stamp_ns() - p_frame->header().stamp_ns()) <=
                        half - o_.sync_tolerance_ms * 1e6) {
                        n_sync = *it;
                        break;
                    }
                }
            }
        } else if (want_nir_ && !nir_frames_.empty() &&
                   nir_frames_.back().header().stamp_ns() > last_nir_stamp_) {
            n_latest = nir_frames_.back();
            last_nir_stamp_ = n_latest->header().stamp_ns();
        }
    }
    if (!p_frame && !n_latest) return false;
    if (n_latest) detect_nir(*n_latest, true);
    BoardDetection pd;
    if (p_frame) {
        bool plen_kept = false;
        const BoardDetection prev = plen_.previous;
        pd = handle(plen_, *p_frame, &plen_kept);
        if (plen_kept) {
            plen_.collector->keep(pd);
            accepted_view(plen_);
        }
        // A simultaneous pair: the board still in the total-focus frames
        // around it and found in the NIR frame of the same exposure.
        if (want_nir_ && pd.found && max_corner_shift(pd, prev) <= o_.still_px) {
            if (!n_sync) {
                why_log_.log(
                    LogLevel::kInfo,
                    "no NIR frame of the plenoptic frame's exposure (trigger sync? board.sync_tolerance_ms)");
            } else {
                const BoardDetection nd = detect_nir(*n_sync, false);
                if (!pair_views_)
                    pair_views_.emplace(o_.board, plen_.width, plen_.height, plen_.collector->model(),
                                        collect_);
                pair_views_->set_model(plen_.collector->model());
                if (nd.found && pair_views_->acceptable(pd, prev)) {
                    pair_views_->keep(pd);
                    pairs_.push_back(ViewPair{nd.corners, pd.corners});
                    log_info("registration: simultaneous view " + std::to_string(pairs_.size()) + "/" +
                             std::to_string(o_.pairs));
                    listener_.views("views.pairs", pairs_.size());
                }
            }
        }
        if (do_metric_ && (want_nir_ ? n_sync.has_value() : pd.found))
            add_metric_frames(*p_frame, n_sync, pd);
    }
    if (std::chrono::steady_clock::now() - last_progress_ > std::chrono::seconds(2)) {
        last_progress_ = std::chrono::steady_clock::now();
        for (CameraViews* cam : {&nir_, &plen_}) {
            if (!cam->collector) continue;
            publish_progress(*cam, "intrinsics", "collecting", 0);
            if (cam->frames > 0 && !cam->last_why.empty()) {
                log_info(cam->name + ": " + std::to_string(cam->collector->views().size()) +
                         " views; last frame not taken: " + cam->last_why);
            }
        }
    }
    return true;
}

// Metric model: depth frames of a still board whose pose the NIR camera gives
// (it need not be whole in the small plenoptic field, so the board can come
// near the camera), one group per board pose.
void BoardCollection::add_metric_frames(const msg::Image& p_frame, const std::optional<msg::Image>& n_sync,
                                        const BoardDetection& pd) {
    std::vector<Eigen::Vector2d> key;
    bool still = false;
    if (want_nir_) {
        const BoardDetection nd = detect_nir(*n_sync, false);
        auto it = nir_detections_.find(n_sync->header().stamp_ns());
        if (nd.found && it != nir_detections_.begin() && it != nir_detections_.end()) {
            still = max_corner_shift(nd, std::prev(it)->second) <= o_.still_px;
            key = nd.corners;
        }
    } else {
        still = std::isfinite(max_corner_shift(pd, plen_.previous));
        key = pd.corners;
    }
    if (!still) return;
    MetricView* mv = nullptr;
    for (auto& v : metric_views_) {
        const auto& c = want_nir_ ? v.nir_corners : v.plen_corners;
        double m = 0;
        for (size_t k = 0; k < c.size(); ++k) m = std::max(m, (c[k] - key[k]).norm());
        if (m <= 2 * o_.still_px) mv = &v;
    }
    if (!mv) {
        metric_views_.push_back(MetricView{want_nir_ ? key : std::vector<Eigen::Vector2d>{},
                                           want_nir_ ? std::vector<Eigen::Vector2d>{} : key,
                                           {}});
        mv = &metric_views_.back();
    }
    // The latest frames of the view are kept: with the depth service
    // averaging a still scene (depth.average_still) they are the least noisy.
    // Wait briefly for the depth frame of this exposure (published with the total focus).
    for (int wait = 0; wait < 25; ++wait) {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            auto it = std::find_if(depth_frames_.begin(), depth_frames_.end(), [&](const DepthFrame& f) {
                return f.stamp_ns == p_frame.header().stamp_ns();
            });
            if (it != depth_frames_.end()) {
                if (static_cast<int>(mv->depth.size()) >= o_.metric_frames_per_view)
                    mv->depth.erase(mv->depth.begin());
                mv->depth.push_back(*it);
                return;
            }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

namespace {

BoardSolution failed(const std::string& step, const std::string& why) {
    BoardSolution s;
    s.failed_step = step;
    s.why = why;
    return s;
}

}  // namespace

BoardSolution solve_board(const BoardCollection& c) {
    const CalibrateOptions& o = c.options();
    const bool want_nir = c.wants_nir(), want_plen = c.wants_plenoptic();
    const bool do_intr = c.does_intrinsics(), do_reg = c.does_registration(), do_metric = c.does_metric();
    const CameraViews& nir = c.nir();
    const CameraViews& plen = c.plenoptic();
    for (const CameraViews* cam : {&nir, &plen}) {
        if ((cam == &nir && !want_nir) || (cam == &plen && !want_plen)) continue;
        if (!cam->collector)
            return failed(cam->name + " intrinsics",
                          "no " + cam->name + " frames arrived (is its topic published?)");
    }
    BoardCalibration out;
    std::map<std::string, std::string>& quality = out.quality;
    std::map<std::string, CameraModel>& models = out.models;
    for (const CameraViews* cam : {&nir, &plen}) {
        if ((cam == &nir && !want_nir) || (cam == &plen && !want_plen)) continue;
        if (do_intr) {
            IntrinsicsOptions io;
            io.distortion = cam->name == "nir" ? o.nir_distortion : o.plenoptic_distortion;
            io.fix_k3 = o.fix_k3;
            auto r = calibrate_intrinsics(o.board, cam->collector->views(), cam->width, cam->height, io);
            if (!r) return failed(cam->name + " intrinsics", r.message());
            log_info(cam->name + " intrinsics: " + r->summary);
            models[cam->name] = r->model;
            quality[cam->name + ".reprojection_rms_px"] = fmt(r->model.rms_px);
            quality[cam->name + ".views"] = std::to_string(r->model.views);
            quality[cam->name + ".std_fx_px"] = fmt(r->model.sigma_px[0], 3);
            quality[cam->name + ".std_cx_px"] = fmt(r->model.sigma_px[2], 3);
            quality[cam->name + ".std_cy_px"] = fmt(r->model.sigma_px[3], 3);
        } else {
            models[cam->name] = *c.current_camera(cam->name);
        }
    }
    // The plenoptic intrinsics are kept on the description's full virtual grid.
    double plen_scale = 1.0;
    const std::optional<msg::PlenopticDescription> desc = c.description();
    if (want_plen && do_intr) {
        if (!desc || desc->virtual_width_px() <= 0) {
            return failed("plenoptic intrinsics",
                          "no plenoptic/description received (needed for the virtual grid)");
        }
        plen_scale = static_cast<double>(plen.width) / desc->virtual_width_px();
        const CameraModel full =
            resized(models["plenoptic"], 1.0 / plen_scale, static_cast<int>(desc->virtual_width_px()),
                    static_cast<int>(desc->virtual_height_px()));
        const double dfx = 100.0 * (full.fx / desc->virtual_fx_px() - 1.0);
        log_info("plenoptic intrinsics (Zhang) on the virtual grid: fx " + fmt(full.fx, 7) +
                 " (description " + fmt(desc->virtual_fx_px(), 7) + ", " + fmt(dfx, 3) + " %) cx " +
                 fmt(full.cx, 6) + " (" + fmt(desc->virtual_cx_px(), 6) + ") cy " + fmt(full.cy, 6) + " (" +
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
            CameraModel at_tf =
                resized(used, plen_scale, plen.width, plen.height);  // on the total-focus image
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
            log_info("plenoptic: using the description's virtual pinhole (reprojection RMS " +
                     fmt(at_tf.rms_px, 3) +
                     " px on the total-focus views; intrinsics.plenoptic_model=zhang uses Zhang's)");
        }
        quality["plenoptic.reprojection_rms_px"] = fmt(models["plenoptic"].rms_px);
        out.plenoptic_file = used;
    } else if (want_plen && desc && desc->virtual_width_px() > 0) {
        // Stored on the full grid: bring it to the total-focus image's size.
        plen_scale = static_cast<double>(plen.width) / desc->virtual_width_px();
        models["plenoptic"] = resized(models["plenoptic"], plen_scale, plen.width, plen.height);
    }
    if (want_nir && do_intr) out.nir_file = models["nir"];
    std::optional<Eigen::Isometry3d> nir_T_plen;
    if (do_reg) {
        auto r = register_cameras(o.board, models["nir"], models["plenoptic"], c.pairs());
        if (!r) return failed("registration", r.message());
        log_info("nir_T_plenoptic: " + r->summary);
        nir_T_plen = r->a_T_b;
        out.nir_T_plenoptic =
            to_registration("nir", "plenoptic", r->a_T_b, r->residual_rms_mm, r->residual_rms_rad, r->views);
        quality["nir_T_plenoptic.reprojection_rms_px"] = fmt(r->reprojection_rms_px);
        quality["nir_T_plenoptic.residual_rms_mm"] = fmt(r->residual_rms_mm);
        quality["nir_T_plenoptic.residual_rms_deg"] = fmt(r->residual_rms_rad * 180.0 / M_PI);
    }
    if (do_metric) {
        if (!desc) return failed("metric model", "no plenoptic/description received");
        std::vector<MetricSample> samples;
        int frames = 0;
        for (const auto& mv : c.metric_views()) {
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
            for (const auto& f : mv.depth) {
                DepthGrid grid = f.grid;
                grid.virtual_depth = f.virtual_depth.data();
                grid.confidence = f.confidence.empty() ? nullptr : f.confidence.data();
                const auto s = board_depth_samples(grid, *plen_T_board, o.board, o.metric_margin_mm,
                                                   o.metric_min_confidence);
                samples.insert(samples.end(), s.begin(), s.end());
                ++frames;
            }
        }
        if (!o.metric_samples_file.empty()) {
            std::ofstream f(o.metric_samples_file);
            f << "virtual_depth,z_mm,confidence,edge_mm\n";
            for (const auto& sm : samples)
                f << sm.v << "," << sm.z_mm << "," << sm.confidence << "," << sm.edge_mm << "\n";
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
        if (!m) return failed("metric model", m.message() + " (" + std::to_string(frames) + " depth frames)");
        log_info("plenoptic metric model: z = (" + fmt(m->alpha, 8) + " v + " + fmt(m->beta, 8) + ") / (" +
                 fmt(m->gamma, 8) + " v + 1), " + std::to_string(m->samples) + " samples from " +
                 std::to_string(frames) + " depth frames over z " + fmt(m->z_min_mm) + ".." +
                 fmt(m->z_max_mm) + " mm, RMS " + fmt(m->rms_mm) + " mm, " + std::to_string(m->outliers) +
                 " depth bins dropped");
        msg::PlenopticDescription d = *desc;
        d.metric().kind("rational");
        d.metric().alpha(m->alpha);
        d.metric().beta(m->beta);
        d.metric().gamma(m->gamma);
        d.metric().valid_z_min_mm(m->z_min_mm);
        d.metric().valid_z_max_mm(m->z_max_mm);
        d.metric().fit_rms_mm(m->rms_mm);
        out.plenoptic_description = d;
        quality["metric.fit_rms_mm"] = fmt(m->rms_mm);
        quality["metric.samples"] = std::to_string(m->samples);
        quality["metric.z_range_mm"] = fmt(m->z_min_mm) + ".." + fmt(m->z_max_mm);
    }
    BoardSolution s;
    s.calibration = std::move(out);
    return s;
}

Status write_board_calibration(const BoardCalibration& cal, const std::string& dir) {
    if (cal.plenoptic_file) {
        const auto c = to_message("plenoptic", *cal.plenoptic_file, "");
        if (Status st = calibration::write_camera_calibration(dir + "/plenoptic.yaml", c); !st) return st;
        if (Status st = calibration::write_camera_info(dir + "/plenoptic.camera_info.yaml", c); !st)
            return st;
    }
    if (cal.nir_file) {
        const auto c = to_message("nir", *cal.nir_file, "");
        if (Status st = calibration::write_camera_calibration(dir + "/nir.yaml", c); !st) return st;
        if (Status st = calibration::write_camera_info(dir + "/nir.camera_info.yaml", c); !st) return st;
    }
    if (cal.nir_T_plenoptic) {
        if (Status st = calibration::write_registration(dir + "/nir_T_plenoptic.yaml", *cal.nir_T_plenoptic);
            !st)
            return st;
    }
    if (cal.plenoptic_description) {
        if (Status st = calibration::write_plenoptic_description(
                dir + "/plenoptic_description.yaml", *cal.plenoptic_description, "nirtrack-calibrate");
            !st)
            return st;
    }
    return Status::ok();
}

}  // namespace nirtrack::calibrate
