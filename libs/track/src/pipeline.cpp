#include "nirtrack/track/pipeline.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/pixels.h"
#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/track/reidentify.h"

namespace nirtrack::track {

namespace {
msg::MarkerState to_msg(TrackState s) {
    switch (s) {
        case TrackState::kTracking:
            return msg::MARKER_TRACKING;
        case TrackState::kOccluded:
            return msg::MARKER_OCCLUDED;
        case TrackState::kLost:
            return msg::MARKER_LOST;
    }
    return msg::MARKER_LOST;
}
std::string seq_text(const msg::Header& h) {
    return "seq " + std::to_string(h.seq());
}
}  // namespace

TrackingPipeline::TrackingPipeline(PipelineOptions options, std::vector<tool::ToolDefinition> tools,
                                   Counter counter, Gauge gauge)
    : options_(std::move(options)),
      counter_(std::move(counter)),
      gauge_(std::move(gauge)),
      tracker_(options_.tracker),
      tools_(std::move(tools)) {
    if (options_.init != TrackInit::kAuto) auto_init_done_ = true;
}

TrackingPipeline::~TrackingPipeline() = default;

void TrackingPipeline::count(const std::string& name, uint64_t delta) const {
    if (counter_) counter_(name, delta);
}

Status TrackingPipeline::set_camera_calibration(const msg::CameraCalibration& c) {
    if (c.camera().to_string() != options_.camera) return Status::ok();  // another camera's
    if (Status st = calibration::validate(c); !st) {
        count("calibration.rejected");
        return Status::error(st.message() + "; previous calibration stays in force");
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (frame_width_ > 0 && (static_cast<int>(c.width_px()) != frame_width_ ||
                             static_cast<int>(c.height_px()) != frame_height_)) {
        count("calibration.rejected");
        return Status::error("calibration of '" + options_.camera + "' (version " + c.version().to_string() +
                             ") is for " + std::to_string(c.width_px()) + "x" +
                             std::to_string(c.height_px()) + " but the camera sends " +
                             std::to_string(frame_width_) + "x" + std::to_string(frame_height_) +
                             "; previous calibration stays in force");
    }
    camera_ = c;
    pinhole_ = calibration::to_pinhole(c);
    options_.fusion.fx = c.fx_px();
    options_.fusion.fy = c.fy_px();
    options_.fusion.cx = c.cx_px();
    options_.fusion.cy = c.cy_px();
    for (auto& [id, m] : markers_) m.filter->set_params(fusion_for(m.on_tool));
    resolution_mismatch_ = false;
    count("calibration.accepted");
    return Status::ok();
}

FusionParams TrackingPipeline::fusion_for(bool on_tool) const {
    FusionParams p = options_.fusion;
    p.accel_z_mm_s2 = on_tool ? 0.0 : options_.free_accel_z_mm_s2;
    return p;
}

bool TrackingPipeline::on_a_tool(uint32_t id) const {
    for (const tool::ToolDefinition& tool : tools_.tools()) {
        for (const int m : tool.marker_ids) {
            if (m == static_cast<int>(id)) return true;
        }
    }
    return false;
}

Status TrackingPipeline::set_registration(const msg::Registration& r) {
    const std::string name = r.name().to_string();
    const bool plenoptic = name == options_.plenoptic_registration;
    const bool base = !options_.base_registration.empty() && name == options_.base_registration;
    if (!plenoptic && !base) return Status::ok();
    if (Status st = calibration::validate(r); !st) {
        count("calibration.rejected");
        return Status::error(st.message() + "; previous registration stays in force");
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (plenoptic) {
        plenoptic_reg_ = r;
        nir_T_plenoptic_ = geometry::from_msg(r.transform());
    } else {
        base_reg_ = r;
        base_T_nir_ = geometry::from_msg(r.transform());
    }
    count("calibration.accepted");
    return Status::ok();
}

void TrackingPipeline::set_plenoptic_description(const msg::PlenopticDescription& d) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (d.virtual_fx_px() > 0 && d.virtual_fy_px() > 0 && std::isfinite(d.virtual_cx_px()) &&
        std::isfinite(d.virtual_cy_px())) {
        description_ = d;
    } else {
        count("description.rejected");
    }
}

void TrackingPipeline::queue_command(const msg::TrackerCommand& c) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (commands_.size() >= 64) {
        count("commands.dropped");
        commands_.pop_front();
    }
    commands_.push_back(c);
}

bool TrackingPipeline::three_d_ready_locked() const {
    return camera_.has_value() && plenoptic_reg_.has_value() && !resolution_mismatch_;
}

bool TrackingPipeline::calibration_ready() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return three_d_ready_locked();
}

bool TrackingPipeline::depth_available() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return three_d_ready_locked() && last_depth_stamp_ns_ != 0;
}

size_t TrackingPipeline::marker_count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return tracker_.size();
}

std::string TrackingPipeline::calibration_summary() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string s = "camera '" + options_.camera + "': ";
    s += camera_ ? "version " + camera_->version().to_string() : std::string("missing");
    s += resolution_mismatch_ ? " (RESOLUTION MISMATCH)" : "";
    s += "; " + options_.plenoptic_registration + ": " +
         (plenoptic_reg_ ? plenoptic_reg_->version().to_string() : "missing");
    if (!options_.base_registration.empty()) {
        s += "; " + options_.base_registration + ": " +
             (base_reg_ ? base_reg_->version().to_string() : "missing");
    }
    return s;
}

// Seed paper eq. 4: x = (u - cx)/fx z, y = (v - cy)/fy z, for an undistorted centre.
Eigen::Vector3d TrackingPipeline::point_on_ray(const Eigen::Vector2d& uv, double z) const {
    return {(uv.x() - pinhole_.cx_px) / pinhole_.fx_px * z, (uv.y() - pinhole_.cy_px) / pinhole_.fy_px * z,
            z};
}

// Covariance of that point: the centre's, scaled to mm at z, and the depth's.
Eigen::Matrix3d TrackingPipeline::ray_covariance(double z, const Eigen::Matrix2d& uv_cov,
                                                 double z_sigma_mm) const {
    const double kx = z / pinhole_.fx_px, ky = z / pinhole_.fy_px;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    cov(0, 0) = kx * kx * uv_cov(0, 0);
    cov(1, 1) = ky * ky * uv_cov(1, 1);
    cov(2, 2) = z_sigma_mm * z_sigma_mm;
    return cov;
}

Eigen::Vector2d TrackingPipeline::undistort(double u, double v) const {
    if (!camera_ || resolution_mismatch_ || !pinhole_.has_distortion()) return {u, v};
    return pinhole_.undistort_pixel({u, v});
}

void TrackingPipeline::apply_commands(const ImageView8& view, int64_t stamp, FrameOutputs& out) {
    while (!commands_.empty()) {
        const msg::TrackerCommand c = commands_.front();
        commands_.pop_front();
        CommandResult r;
        r.command_id = c.command_id();
        const std::string who = "command " + std::to_string(c.command_id()) +
                                (c.issuer().size() ? " from " + c.issuer().to_string() : std::string());
        switch (c.kind()) {
            case msg::TRACKER_ADD_AT_PIXEL: {
                const auto a = tracker_.add_at_pixel(view, stamp, c.u_px(), c.v_px());
                r.accepted = a.id.has_value();
                r.message =
                    r.accepted ? who + ": added marker " + std::to_string(*a.id) : who + ": " + a.error;
                break;
            }
            case msg::TRACKER_REMOVE:
                r.accepted = tracker_.remove(c.marker_id());
                if (r.accepted) markers_.erase(c.marker_id());
                r.message = who + (r.accepted ? ": removed marker " : ": unknown marker id ") +
                            std::to_string(c.marker_id());
                if (!r.accepted) count("commands.unknown_id");
                break;
            case msg::TRACKER_RESET:
                tracker_.reset();
                markers_.clear();
                free_arrangement_.clear();
                tools_.forget_matches();
                tool_states_.clear();
                r.accepted = true;
                r.message = who + ": all markers dropped";
                break;
            case msg::TRACKER_AUTO_DETECT: {
                const auto ids = tracker_.auto_detect(view, stamp);
                r.accepted = true;
                r.message = who + ": auto-detect started " + std::to_string(ids.size()) + " marker(s)";
                break;
            }
            case msg::TRACKER_CONFIRM: {
                const auto it = markers_.find(c.marker_id());
                const std::string id = std::to_string(c.marker_id());
                if (it == markers_.end()) {
                    r.message = who + ": unknown marker id " + id;
                    count("commands.unknown_id");
                } else if (it->second.identity_known()) {
                    r.message = who + ": marker " + id + " is not a candidate";
                } else {
                    it->second.awaiting_confirmation = false;
                    it->second.identity_confirmed = true;
                    it->second.rivals.clear();
                    r.accepted = true;
                    r.message = who + ": marker " + id + " confirmed";
                    count("tracking.confirmed_by_command");
                }
                break;
            }
            default:
                r.accepted = false;
                r.message = who + ": unknown command kind " + std::to_string(static_cast<int>(c.kind()));
        }
        count(r.accepted ? "commands.accepted" : "commands.rejected");
        out.commands.push_back(r);
    }
}

void TrackingPipeline::fill_marker(msg::Marker& m, uint32_t id, const MarkerState3D& s,
                                   const Eigen::Vector3d* p, const Eigen::Matrix3d* cov,
                                   msg::DepthSource source, int64_t depth_stamp, int64_t frame_stamp) const {
    m.id(id);
    const bool candidate = s.state == TrackState::kTracking && !s.identity_known();
    m.state(candidate ? msg::MARKER_CANDIDATE : to_msg(s.state));
    m.u_px(s.last_uv_raw.x());
    m.v_px(s.last_uv_raw.y());
    m.u_undistorted_px(s.last_uv.x());
    m.v_undistorted_px(s.last_uv.y());
    m.uv_covariance_px2({s.last_cov(0, 0), s.last_cov(0, 1), s.last_cov(1, 1)});
    m.depth_source(p ? source : msg::DEPTH_NONE);
    if (p) {
        m.position_nir_mm(geometry::to_msg(*p));
        if (base_reg_) {
            m.position_base_mm(geometry::to_msg(Eigen::Vector3d(base_T_nir_ * *p)));
            m.base_valid(true);
        }
        const Eigen::Matrix3d& c = *cov;
        m.covariance_nir_mm2({c(0, 0), c(0, 1), c(0, 2), c(1, 1), c(1, 2), c(2, 2)});
        m.depth_age_ns(depth_stamp != 0 ? frame_stamp - depth_stamp : 0);
    }
    m.peak_intensity(s.blob.peak);
    m.mean_intensity(s.blob.mean);
    m.area_px(static_cast<uint32_t>(s.blob.area_px));
    m.frames_unseen(s.frames_unseen);
}

Status TrackingPipeline::process_frame(const msg::Image& image, int64_t received_ns, FrameOutputs& out) {
    const Status st = track_frame(image, received_ns, out);
    std::optional<msg::DepthImage> pending;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (pending_depth_ && pending_depth_->header().stamp_ns() <= last_frame_stamp_ns_) {
            pending = std::move(pending_depth_);
            pending_depth_.reset();
        }
    }
    if (pending) {
        out.depth_processed = true;
        if (const Status d = process_depth(*pending, out.depth); !d) out.depth_error = d.message();
    }
    return st;
}

Status TrackingPipeline::track_frame(const msg::Image& image, int64_t received_ns, FrameOutputs& out) {
    const std::string enc = image.encoding().to_string();
    const int w = static_cast<int>(image.width_px()), h = static_cast<int>(image.height_px());
    const int bpp = enc == "mono8" ? 1 : enc == "mono16" ? 2 : 0;
    const std::string what =
        "NIR frame " + seq_text(image.header()) + " from '" + image.camera().to_string() + "'";
    if (bpp == 0) {
        count("frames.rejected");
        return Status::error(what + ": encoding '" + enc + "' (expected mono8 or mono16)");
    }
    if (w <= 0 || h <= 0 || image.step_bytes() < static_cast<uint32_t>(w * bpp) ||
        image.data().size() < static_cast<size_t>(image.step_bytes()) * h) {
        count("frames.rejected");
        return Status::error(what + ": " + std::to_string(w) + "x" + std::to_string(h) + " step " +
                             std::to_string(image.step_bytes()) + " does not match its " +
                             std::to_string(image.data().size()) + " data bytes");
    }
    std::lock_guard<std::mutex> lock(mutex_);
    const int64_t stamp = image.header().stamp_ns();
    if (stamp <= last_frame_stamp_ns_) {
        count("frames.rejected");
        return Status::error(what + ": stamp " + std::to_string(stamp) +
                             " is not after the previous frame's");
    }
    ImageView8 view{image.data().data(), w, h, static_cast<int>(image.step_bytes())};
    if (bpp == 2) {  // 16-bit container: track on the high byte
        mono16_scratch_.resize(static_cast<size_t>(w) * h);
        mono16_high_byte(image.data().data(), w, h, image.step_bytes(), mono16_scratch_.data());
        view = {mono16_scratch_.data(), w, h, w};
    }
    if (frame_width_ != w || frame_height_ != h) {
        frame_width_ = w;
        frame_height_ = h;
        resolution_mismatch_ = camera_ && (static_cast<int>(camera_->width_px()) != w ||
                                           static_cast<int>(camera_->height_px()) != h);
        if (resolution_mismatch_) count("calibration.resolution_mismatch");
    }
    last_frame_stamp_ns_ = stamp;
    count("frames.processed");

    std::vector<MarkerObservation> obs = tracker_.update(view, stamp);
    apply_commands(view, stamp, out);
    if (!auto_init_done_) {
        const auto ids = tracker_.auto_detect(view, stamp);
        if (!ids.empty()) {
            auto_init_done_ = true;
            count("markers.auto_detected", ids.size());
        }
    }

    // Per-marker 3D state follows the 2D tracker's markers.
    for (auto it = markers_.begin(); it != markers_.end();) {
        const bool alive = std::any_of(obs.begin(), obs.end(),
                                       [&](const MarkerObservation& o) { return o.id == it->first; });
        it = alive ? std::next(it) : markers_.erase(it);
    }
    const bool ready = three_d_ready_locked();
    if (ready && options_.mode == TrackMode::kFused && options_.tools_reidentify)
        reidentify_tools(obs, stamp);
    if (options_.reidentify_free) reidentify_free(obs);
    const bool depth = ready && last_depth_stamp_ns_ != 0;
    const int64_t now = options_.publish_clock ? options_.publish_clock() : realtime_ns();
    const int64_t publish_stamp = options_.predict_to_publish ? std::max(now, stamp) : stamp;

    out.markers.header().stamp_ns(stamp);
    out.markers.header().frame_id("nir");
    out.markers.base_frame(base_reg_ ? base_reg_->transform().parent_frame().to_string() : std::string());
    out.markers.depth_available(depth);
    out.markers.predicted_stamp_ns(options_.predict_to_publish ? publish_stamp : 0);
    std::map<uint32_t, Eigen::Vector3d> positions;
    std::map<uint32_t, double> z_sigma;
    for (const MarkerObservation& o : obs) {
        MarkerState3D& s = markers_[o.id];
        const bool on_tool = on_a_tool(o.id) || follows_free_pose(o.id, stamp);
        const bool back = s.back_after_gap(o);  // before this frame's state is taken in
        if (!s.filter) {
            s.filter = std::make_unique<MarkerFilter3D>(fusion_for(on_tool));
            s.on_tool = on_tool;
        } else if (on_tool !=
                   s.on_tool) {  // a tool's match was made or forgotten, a free pose began or ended
            s.filter->set_params(fusion_for(on_tool));
            s.on_tool = on_tool;
        }
        // Back after a gap, where re-acquisition waits for a person: a candidate until confirmed.
        if (options_.reacquire == Reacquire::kConfirm && back) {
            if (!s.awaiting_confirmation) count("tracking.awaiting_confirmation");
            s.awaiting_confirmation = true;
        }
        s.state = o.state;
        s.measured = o.measured;
        s.frames_unseen = o.frames_unseen;
        if (o.measured) s.blob = o.blob;
        s.last_uv_raw = {o.u, o.v};
        s.last_uv = undistort(o.u, o.v);
        s.last_cov << o.cov_xx, o.cov_xy, o.cov_xy, o.cov_yy;
        // A partly hidden blob's centre is biased towards the visible part: 2D
        // reports it, the 3D filter does not learn from it.
        s.used_uv = o.measured && !o.partial;
        s.filter->add_frame(stamp, s.used_uv ? std::optional<Eigen::Vector2d>(s.last_uv) : std::nullopt,
                            s.last_cov);
        if (o.reacquired) s.filter->reset_velocity();
    }
    if (ready && options_.mode == TrackMode::kFused && options_.tools_pose_z) fuse_tool_poses(stamp);
    if (ready && options_.mode == TrackMode::kFused && options_.free_pose_z && free_tool_) {
        fuse_pose(*free_tool_, free_state_, stamp, true, free_min_markers(), "free",
                  free_pose_sigma_floor_mm());
    }
    for (const MarkerObservation& o : obs) {
        MarkerState3D& s = markers_[o.id];
        msg::Marker m;
        Eigen::Vector3d p;
        Eigen::Matrix3d cov;
        bool have = false;
        msg::DepthSource source = msg::DEPTH_NONE;
        int64_t depth_stamp = 0;
        if (ready && options_.mode == TrackMode::kFused) {
            Estimate3D e = s.filter->estimate();
            if (options_.predict_to_publish && e.valid) {
                const double z_at_frame = e.position_mm.z();
                e = s.filter->predict_to(publish_stamp);
                // z from the smoothed pose z's velocity where this frame has one:
                // the filter's own z velocity follows the pose's noise.
                if (s.pose_z_stamp_ns == stamp && options_.predict_z_from_pose) {
                    const double dt = static_cast<double>(publish_stamp - stamp) * 1e-9;
                    e.position_mm.z() = z_at_frame + s.pose_z_velocity_mm_s * dt;
                }
            }
            if (e.valid) {
                have = true;
                p = e.position_mm;
                cov = e.covariance;
                depth_stamp = e.depth_stamp_ns;
                source = o.state != TrackState::kTracking ? msg::DEPTH_PREDICTED
                         : e.depth_stamp_ns == stamp      ? msg::DEPTH_FULL_3D
                                                          : msg::DEPTH_HYBRID;
            }
        } else if (ready && s.hybrid_stamp_ns != 0) {  // hybrid (eq. 4) or full_3d between depth frames
            p = point_on_ray(s.last_uv, s.hybrid_z);
            cov = ray_covariance(s.hybrid_z, s.last_cov, options_.fusion.depth_sigma_mm);
            have = true;
            depth_stamp = s.hybrid_stamp_ns;
            source = o.state != TrackState::kTracking ? msg::DEPTH_PREDICTED : msg::DEPTH_HYBRID;
        }
        fill_marker(m, o.id, s, have ? &p : nullptr, have ? &cov : nullptr, source, depth_stamp, stamp);
        // A candidate's position is not its id's: no tool fit or depth request takes it.
        if (have && o.state != TrackState::kLost && s.identity_known()) {
            positions[o.id] = p;
            z_sigma[o.id] = std::sqrt(std::max(0.0, cov(2, 2)));
        }
        if (out.markers.markers().size() < 256) out.markers.markers().push_back(m);
    }
    if (gauge_) {
        uint64_t candidates = 0;
        for (const msg::Marker& m : out.markers.markers()) candidates += m.state() == msg::MARKER_CANDIDATE;
        gauge_("tracking.candidates", candidates);
    }
    if (depth && static_cast<double>(stamp - last_depth_stamp_ns_) * 1e-6 > options_.depth_stale_ms) {
        count("depth.stale_frames");
    }
    out.markers.processing_latency_ns(realtime_ns() - received_ns);
    out.publish_markers = options_.mode != TrackMode::kFull3d;
    // The tools' poses are for the time their markers' positions are for.
    msg::Header tool_header = out.markers.header();
    if (options_.predict_to_publish) tool_header.stamp_ns(publish_stamp);
    fill_tools(positions, tool_header, out);
    fill_requests(positions, z_sigma, out.markers.header(), out);
    return Status::ok();
}

bool TrackingPipeline::apply_reidentification(const ReidentifyResult& r,
                                              std::vector<MarkerObservation>& obs) {
    std::map<uint32_t, uint32_t> changed;
    if (!r.relabel.empty()) {
        const auto done = tracker_.relabel(r.relabel);
        if (!done) return false;  // an id the layout names has no track: wait
        changed = *done;
        count("tracking.reidentified", r.relabel.size());
        count("tracking.suspected_swaps");  // the 2D tracker's, undone
    }
    for (MarkerObservation& o : obs) {
        const bool confirmed = r.confirmed.count(o.id) > 0;
        if (const auto c = changed.find(o.id); c != changed.end()) {
            o.id = c->second;
            o.reacquired = true;  // its 3D filter restarts its motion
        }
        if (confirmed) {
            MarkerState3D& s = markers_[o.id];
            s.identity_confirmed = true;
            s.rivals.clear();
            count("tracking.identity_confirmed");
        }
    }
    return true;
}

// Markers on no tool have no layout file, but they sit on one tissue: their
// arrangement in the last frame in which all of them were seen, whole and
// known, is their layout (a hidden marker's prediction drifts from it). A
// marker that came back where other markers, hidden or just lost, could have
// been (Tracker2D's rivals) is a candidate; the seen markers are placed on that
// arrangement (reidentify.h: with a confirmed one, by its offset; with none,
// by the one placement or translation that alone fits), which confirms or
// relabels them. A rival seen elsewhere with its identity known also clears a
// candidate.
void TrackingPipeline::reidentify_free(std::vector<MarkerObservation>& obs) {
    std::vector<MarkerObservation*> free;
    for (MarkerObservation& o : obs) {
        if (!on_a_tool(o.id)) free.push_back(&o);
    }
    bool candidates = false;
    for (MarkerObservation* o : free) {
        MarkerState3D& s = markers_[o->id];
        if (s.filter && o->measured && !o->rivals.empty()) {
            if (s.identity_confirmed) count("tracking.suspected_swaps");
            s.identity_confirmed = false;
            s.rivals.insert(o->rivals.begin(), o->rivals.end());
        }
        candidates = candidates || (o->measured && !s.identity_confirmed);
    }
    // The arrangement: the last frame in which every one of them was seen, whole, with its
    // identity known (a hidden marker's prediction drifts from it; the tissue mostly translates).
    const auto remember_arrangement = [&] {
        if (free.size() < 2) return;
        for (const MarkerObservation* o : free) {
            if (!o->measured || o->partial || o->state != TrackState::kTracking ||
                !markers_[o->id].identity_confirmed)
                return;
        }
        free_arrangement_.clear();
        for (const MarkerObservation* o : free) free_arrangement_[o->id] = undistort(o->u, o->v);
    };
    if (!candidates) {
        remember_arrangement();
        return;
    }
    std::set<uint32_t> alive;
    for (const MarkerObservation& o : obs) alive.insert(o.id);
    for (auto it = free_arrangement_.begin(); it != free_arrangement_.end();) {  // removed since
        it = alive.count(it->first) ? std::next(it) : free_arrangement_.erase(it);
    }
    std::vector<LayoutSlot> slots;
    std::map<uint32_t, Eigen::Vector2d> measured;
    std::set<uint32_t> unconfirmed;
    double spacing = 1e300;
    for (const auto& [id, uv] : free_arrangement_) {
        slots.push_back({id, uv});
        for (size_t j = 0; j + 1 < slots.size(); ++j)
            spacing = std::min(spacing, (slots[j].predicted - uv).norm());
    }
    for (MarkerObservation* o : free) {
        const MarkerState3D& s = markers_[o->id];
        if (!free_arrangement_.count(o->id)) continue;
        if (!o->measured || (o->partial && !s.identity_confirmed)) continue;
        measured[o->id] = undistort(o->u, o->v);
        if (!s.identity_confirmed) unconfirmed.insert(o->id);
    }
    if (slots.size() >= 2 && !unconfirmed.empty()) {
        apply_reidentification(reidentify_on_layout(slots, measured, unconfirmed, 0.35 * spacing), obs);
    }
    // A rival seen elsewhere, itself known, is not this one; gone, it is not either.
    std::set<uint32_t> known;
    for (const MarkerObservation& o : obs) {
        if (o.measured && markers_[o.id].identity_confirmed) known.insert(o.id);
    }
    for (MarkerObservation* o : free) {
        MarkerState3D& s = markers_[o->id];
        if (s.identity_confirmed || s.rivals.empty()) continue;
        for (auto it = s.rivals.begin(); it != s.rivals.end();) {
            it = known.count(*it) || !alive.count(*it) ? s.rivals.erase(it) : std::next(it);
        }
        if (s.rivals.empty()) {
            s.identity_confirmed = true;
            count("tracking.identity_confirmed");
        }
    }
    remember_arrangement();
}

void TrackingPipeline::reidentify_tools(std::vector<MarkerObservation>& obs, int64_t stamp) {
    for (const tool::ToolDefinition& tool : tools_.tools()) {
        if (tool.marker_ids.empty()) continue;
        const auto state = tool_states_.find(tool.name);
        if (state == tool_states_.end() || state->second.pose_stamp_ns == 0) continue;  // no pose yet
        const auto on_this_tool = [&](uint32_t id) {
            return std::find(tool.marker_ids.begin(), tool.marker_ids.end(), static_cast<int>(id)) !=
                   tool.marker_ids.end();
        };
        std::map<uint32_t, Eigen::Vector2d> measured;
        std::set<uint32_t> unconfirmed;
        bool hidden = false;
        for (const MarkerObservation& o : obs) {
            if (!on_this_tool(o.id)) continue;
            MarkerState3D& m = markers_[o.id];
            // The 2D tracker may have given it a neighbour's blob, within its gate after one frame, at speed.
            if (m.back_after_gap(o)) m.identity_confirmed = false;
            hidden = hidden || !o.measured;
            // A partly hidden blob's centre is off by a few px: good enough to anchor the tool's
            // motion if it is confirmed, not to confirm who it is.
            if (!o.measured || (o.partial && !m.identity_confirmed)) continue;
            measured[o.id] = point_on_ray(undistort(o.u, o.v), 1.0).head<2>();
            if (!m.identity_confirmed) unconfirmed.insert(o.id);
        }
        if (unconfirmed.empty() && !hidden) continue;
        std::vector<LayoutSlot> slots;
        double spacing = 1e300;
        for (size_t i = 0; i < tool.marker_ids.size() && i < tool.layout_mm.size(); ++i) {
            const Eigen::Vector3d p = state->second.pose * tool.layout_mm[i];
            if (p.z() <= 0) break;
            slots.push_back({static_cast<uint32_t>(tool.marker_ids[i]), p.head<2>() / p.z()});
            for (size_t j = 0; j + 1 < slots.size(); ++j)
                spacing = std::min(spacing, (slots[j].predicted - slots.back().predicted).norm());
        }
        if (slots.size() != tool.marker_ids.size() || slots.size() < 2) continue;
        // A slot's gate is well inside half the distance to its nearest neighbour.
        ToolState& ts = state->second;
        // The motion found a frame ago, carried on (at 100 mm/s a marker moves ~50 px a frame;
        // carried on for one frame, the error is its acceleration's, a few px).
        constexpr double kCarryS = 0.11;  // a little over two NIR frames
        const double since_s = static_cast<double>(stamp - ts.image_offset_stamp_ns) * 1e-9;
        const bool recent = ts.image_offset_stamp_ns != 0 &&
                            ts.image_offset_pose_stamp_ns == ts.pose_stamp_ns && since_s > 0 &&
                            since_s <= kCarryS;
        std::optional<Eigen::Vector2d> carried;
        if (recent) carried = ts.image_offset + ts.image_offset_rate * since_s;
        ReidentifyResult r =
            reidentify_on_layout(slots, measured, unconfirmed, 0.35 * spacing, carried ? &*carried : nullptr);
        const bool offset_measured = r.offset_known;  // not carried on: only such an offset is kept
        if (!r.offset_known && carried) {  // nothing seen to anchor it: the hidden ones where it carried on
            r.offset_known = true;
            r.offset = *carried;
        }
        const bool applied = apply_reidentification(r, obs);
        std::set<uint32_t> still = unconfirmed;
        if (applied) {
            for (const uint32_t id : r.confirmed) still.erase(id);
        }
        count("tracking.candidate_frames", still.size());
        if (applied && offset_measured) {
            ts.image_offset_rate =
                recent ? Eigen::Vector2d((r.offset - ts.image_offset) / since_s) : Eigen::Vector2d::Zero();
            ts.image_offset = r.offset;
            ts.image_offset_stamp_ns = stamp;
            ts.image_offset_pose_stamp_ns = ts.pose_stamp_ns;
        }
        // The tool's hidden markers are where its layout and its seen markers say: searched there,
        // not where their own motion, carried on while hidden, would take them.
        if (applied && r.offset_known) {
            std::map<uint32_t, Eigen::Vector2d> slot_of;
            for (const LayoutSlot& sl : slots) slot_of[sl.id] = sl.predicted + r.offset;
            for (const MarkerObservation& o : obs) {
                const auto sl = slot_of.find(o.id);
                if (o.measured || sl == slot_of.end()) continue;
                const Eigen::Vector2d d =
                    pinhole_.has_distortion() ? pinhole_.distort(sl->second) : sl->second;
                if (tracker_.reseed(o.id, pinhole_.fx_px * d.x() + pinhole_.cx_px,
                                    pinhole_.fy_px * d.y() + pinhole_.cy_px,
                                    std::max(2.0, 0.1 * spacing * pinhole_.fx_px))) {
                    count("tracking.reseeded");
                }
            }
        }
    }
}

void TrackingPipeline::fill_tools(const std::map<uint32_t, Eigen::Vector3d>& positions,
                                  const msg::Header& header, FrameOutputs& out) {
    if (tools_.tools().empty()) return;
    out.publish_tools = true;
    out.tools.header().stamp_ns(header.stamp_ns());
    out.tools.header().frame_id("nir");
    for (const ToolPoseResult& r : tools_.update(positions)) {
        msg::ToolPose t;
        t.tool(r.name);
        t.valid(r.fit.valid);
        t.pose(geometry::to_msg(r.fit.pose, "nir", "tool/" + r.name));
        t.fit_rms_mm(r.fit.rms_mm);
        t.markers_used(static_cast<uint32_t>(r.markers_used));
        t.markers_expected(static_cast<uint32_t>(r.markers_expected));
        if (out.tools.tools().size() < 32) out.tools.tools().push_back(t);
    }
}

double TrackingPipeline::region_half_mm() const {
    return options_.depth_sample == DepthSample::kRing
               ? std::max(options_.depth_roi_mm, options_.depth_ring_outer_mm + 0.5)
               : options_.depth_roi_mm;
}

double TrackingPipeline::search_half_length_mm(double z_mm, double z_sigma_mm) const {
    if (!(z_mm > 1.0) || !std::isfinite(z_sigma_mm))
        return 0.0;  // callers skip such markers; never a bad clamp
    return std::clamp(options_.depth_search_sigma * z_sigma_mm, 0.0,
                      std::min(options_.depth_search_max_mm, 0.5 * z_mm));
}

void TrackingPipeline::fill_requests(const std::map<uint32_t, Eigen::Vector3d>& positions,
                                     const std::map<uint32_t, double>& z_sigma, const msg::Header& header,
                                     FrameOutputs& out) {
    if (!options_.requests_enabled || !description_ || !plenoptic_reg_ || !camera_ || resolution_mismatch_)
        return;
    out.publish_requests = true;
    out.requests.header().stamp_ns(header.stamp_ns());
    out.requests.header().frame_id("plenoptic");
    const Eigen::Isometry3d plenoptic_T_nir = nir_T_plenoptic_.inverse();
    const auto& d = *description_;
    const auto to_virtual = [&](const Eigen::Vector3d& p_nir, Eigen::Vector2d& px) {
        const Eigen::Vector3d q = plenoptic_T_nir * p_nir;
        if (q.z() <= 1.0) return false;
        px = {d.virtual_fx_px() * q.x() / q.z() + d.virtual_cx_px(),
              d.virtual_fy_px() * q.y() / q.z() + d.virtual_cy_px()};
        return px.allFinite();
    };
    for (const auto& [id, s] : markers_) {
        if (s.state == TrackState::kLost) continue;
        // The marker's depth is searched along its ray over its z uncertainty
        // (a stale z grows it): the segment between the two ends is covered by
        // regions of the request radius, spaced by the radius.
        Eigen::Vector2d a, b;
        const auto it = positions.find(id);
        const bool have_3d = it != positions.end();
        // No 3D yet: at the nominal distance.
        const Eigen::Vector3d p =
            have_3d ? it->second : point_on_ray(s.last_uv, options_.nominal_distance_mm);
        if (!(p.z() > 1.0) || !p.allFinite()) continue;  // behind or at the camera: no ray to search along
        if (have_3d) {
            const auto sig = z_sigma.find(id);
            const double half = search_half_length_mm(p.z(), sig != z_sigma.end() ? sig->second : 0.0);
            if (!to_virtual(p * ((p.z() - half) / p.z()), a) || !to_virtual(p * ((p.z() + half) / p.z()), b))
                continue;
        } else {
            if (!to_virtual(p, a)) continue;
            b = a;
        }
        // A region holds the marker's depth sample (the ring around it) ...
        double radius = options_.requests_radius_px;
        const double z_plenoptic = (plenoptic_T_nir * p).z();
        if (z_plenoptic > 1.0) radius = std::max(radius, region_half_mm() * d.virtual_fx_px() / z_plenoptic);
        if (!have_3d) radius += 2 * options_.requests_radius_px;  // ... wider: the distance is a guess
        const double length = (b - a).norm();
        // At most 256 regions in all: every marker keeps at least one.
        const int budget = std::max(1, 256 / std::max<int>(1, static_cast<int>(markers_.size())));
        const int n = std::min(
            {options_.requests_max_regions, budget, 1 + static_cast<int>(std::ceil(length / radius))});
        if (n > 1 && length / (n - 1) > radius) radius = length / (n - 1);  // capped count: wider regions
        for (int k = 0; k < n && out.requests.regions().size() < 256; ++k) {
            const Eigen::Vector2d c = n == 1 ? a : a + (b - a) * (static_cast<double>(k) / (n - 1));
            msg::DepthRegion r;
            r.marker_id(id);
            r.u_px(static_cast<float>(c.x()));
            r.v_px(static_cast<float>(c.y()));
            r.radius_px(static_cast<float>(radius));
            out.requests.regions().push_back(r);
        }
    }
}

// Markers of a tool that this depth frame missed get their depth from the
// tool's other markers (tool_fit.h, depth_from_tool). Without it a marker that
// leaves the plenoptic view holds its z while the tool moves on: at 10 mm/s
// along the paper's diagonals two of the fixture's markers leave the bench's
// plenoptic view for 1.3 s at every near corner, and their z was up to 4 mm
// off (docs/tracking.md, "Depth from the tool's other markers").
void TrackingPipeline::fuse_tool_depth(int64_t stamp, const std::map<uint32_t, Eigen::Vector3d>& measured,
                                       const std::map<uint32_t, Eigen::Vector3d>& missed_rays,
                                       DepthOutputs& out) {
    const int64_t max_prior_age = static_cast<int64_t>(options_.tools_depth_prior_s * 1e9);
    for (const tool::ToolDefinition& tool : tools_.tools()) {
        if (tool.marker_ids.empty()) continue;  // auto match not made yet
        ToolState& state = tool_states_[tool.name];
        std::optional<Eigen::Matrix3d> rotation;
        if (state.prior_stamp_ns != 0 && std::llabs(stamp - state.prior_stamp_ns) <= max_prior_age) {
            rotation = state.prior_rotation;
        }
        const ToolDepthResult r =
            depth_from_tool(tool, measured, missed_rays, rotation, options_.tools_depth_max_ray_distance_mm);
        if (r.rotation && stamp >= state.prior_stamp_ns) {
            state.prior_rotation = *r.rotation;
            state.prior_stamp_ns = stamp;
        }
        const double sigma =
            std::sqrt(options_.fusion.depth_sigma_mm * options_.fusion.depth_sigma_mm + r.rms_mm * r.rms_mm +
                      options_.tools_depth_sigma_mm * options_.tools_depth_sigma_mm);
        for (const auto& [id, z] : r.z_mm) {
            const auto it = markers_.find(id);
            if (it == markers_.end() || !it->second.filter->add_depth(stamp, z, sigma)) continue;
            ++out.fused;
            --out.missed;
            ++out.from_tool;
        }
    }
    count("depth.marker_from_tool", static_cast<uint64_t>(out.from_tool));
}

std::optional<ToolPnP> TrackingPipeline::tool_pose_at(const tool::ToolDefinition& tool, ToolState& track,
                                                      const std::map<uint32_t, Eigen::Vector2d>& normalized,
                                                      int64_t stamp, int min_markers,
                                                      const std::string& what) {
    Eigen::Isometry3d initial = track.pose;
    if (track.pose_stamp_ns == 0 || std::llabs(stamp - track.pose_stamp_ns) > 1'000'000'000) {
        // No recent pose: start from a fit of the layout to the markers' 3D estimates.
        std::vector<Eigen::Vector3d> model, points;
        for (size_t i = 0; i < tool.marker_ids.size() && i < tool.layout_mm.size(); ++i) {
            const auto it = markers_.find(static_cast<uint32_t>(tool.marker_ids[i]));
            if (it == markers_.end() || !it->second.filter) continue;
            const Estimate3D e = it->second.filter->estimate();
            if (!e.valid) continue;
            model.push_back(tool.layout_mm[i]);
            points.push_back(e.position_mm);
        }
        const geometry::RigidFit fit = geometry::fit_rigid(model, points);
        if (!fit.valid) return std::nullopt;
        initial = fit.pose;
    }
    const double sigma = 0.02 / pinhole_.fx_px;  // a typical marker centre's noise, px (docs/tracking.md)
    const std::map<uint32_t, double> each = centre_sigmas(tool);
    const bool full = static_cast<int>(normalized.size()) >= min_markers;
    const double held_s = static_cast<double>(stamp - track.full_pose_stamp_ns) * 1e-9;
    ToolPnP pnp;
    if (full) {
        pnp = pnp_tool(tool, normalized, initial, sigma, min_markers, &each);
    } else if (normalized.size() >= 2 && track.full_pose_stamp_ns != 0 && held_s >= 0 &&
               held_s <= options_.tools_pose_hold_rotation_s) {
        // Partly hidden (an instrument over some of its markers): the last full pose's rotation.
        const double rotation_sigma =
            options_.tools_pose_hold_rate_deg_s * (std::acos(-1.0) / 180.0) * held_s;
        pnp = pnp_tool_translation(tool, normalized, initial, sigma, rotation_sigma, &each);
        if (pnp.valid) count(what + ".pose_rotation_held");
    } else {
        return std::nullopt;
    }
    if (!pnp.valid || pnp.rms * pinhole_.fx_px > options_.tools_pose_max_rms_px) {
        count(what + ".pose_rejected");
        return std::nullopt;
    }
    if (stamp >= track.pose_stamp_ns) {
        track.pose = pnp.pose;
        track.pose_stamp_ns = stamp;
        if (full) track.full_pose_stamp_ns = stamp;
    }
    return pnp;
}

std::map<uint32_t, Eigen::Vector2d> TrackingPipeline::tool_centres(const tool::ToolDefinition& tool,
                                                                   std::optional<int64_t> at) const {
    std::map<uint32_t, Eigen::Vector2d> out;
    for (const int id : tool.marker_ids) {
        const auto it = markers_.find(static_cast<uint32_t>(id));
        // A marker whose identity is not confirmed would make a pose of a wrong one (a square
        // layout with two ids swapped fits as well, turned by 90 degrees).
        if (it == markers_.end() || !it->second.filter || !it->second.identity_known()) continue;
        std::optional<Eigen::Vector2d> uv;
        if (at)
            uv = it->second.filter->uv_at(*at);
        else if (it->second.used_uv)
            uv = it->second.last_uv;
        if (uv) out[static_cast<uint32_t>(id)] = point_on_ray(*uv, 1.0).head<2>();
    }
    return out;
}

std::map<uint32_t, double> TrackingPipeline::centre_sigmas(const tool::ToolDefinition& tool) const {
    std::map<uint32_t, double> out;
    for (const int id : tool.marker_ids) {
        const auto it = markers_.find(static_cast<uint32_t>(id));
        if (it == markers_.end()) continue;
        const Eigen::Matrix2d& c = it->second.last_cov;
        const double px = std::sqrt(std::max(0.0, 0.5 * (c(0, 0) + c(1, 1))));
        if (px > 0 && std::isfinite(px)) out[static_cast<uint32_t>(id)] = px / pinhole_.fx_px;
    }
    return out;
}

bool pose_z_tied_to_depth(PoseAnchor anchor, const tool::ToolDefinition& tool) {
    switch (anchor) {
        case PoseAnchor::kDepth:
            return true;
        case PoseAnchor::kCalibration:
            return false;
        case PoseAnchor::kAuto:
            break;
    }
    return tool::relative_layout_tolerance(tool) > kAnchorRelativeTolerance;
}

// Every NIR frame: the tool's pose from its markers' centres gives each
// marker a z (plus the depth offset when tools.pose_anchor ties it to the
// depth), fused at this frame.
void TrackingPipeline::fuse_tool_poses(int64_t stamp) {
    for (const tool::ToolDefinition& tool : tools_.tools()) {
        if (tool.marker_ids.empty()) continue;
        ToolState& track = tool_states_[tool.name];
        // Anchored to depth: nothing fused before the offset's first sample (the IMMs still run).
        const bool anchored =
            !pose_z_tied_to_depth(options_.tools_pose_anchor, tool) || track.offset_stamp_ns != 0;
        fuse_pose(tool, track, stamp, anchored, options_.tools_pose_min_markers, "tools");
    }
}

void TrackingPipeline::fuse_pose(const tool::ToolDefinition& tool, ToolState& track, int64_t stamp,
                                 bool anchored, int min_markers, const std::string& what,
                                 double sigma_floor_mm) {
    const std::optional<ToolPnP> pnp =
        tool_pose_at(tool, track, tool_centres(tool), stamp, min_markers, what);
    if (!pnp) return;
    uint64_t fused = 0, hidden = 0;
    // The tool's hidden markers are where its pose puts them (their centre as well as their z),
    // with the largest z sigma of the seen ones, and that again across the image.
    double seen_sigma = 0;
    for (const auto& [id, sg] : pnp->z_sigma_mm) seen_sigma = std::max(seen_sigma, sg);
    for (size_t i = 0; i < tool.marker_ids.size() && i < tool.layout_mm.size(); ++i) {
        const auto id = static_cast<uint32_t>(tool.marker_ids[i]);
        double raw = 0, pose_sigma = seen_sigma;
        std::optional<Eigen::Vector2d> placed;
        if (const auto seen = pnp->z_mm.find(id); seen != pnp->z_mm.end()) {
            raw = seen->second;
            pose_sigma = pnp->z_sigma_mm.at(id);
        } else {
            const auto m = markers_.find(id);
            if (m == markers_.end() || !m->second.filter || m->second.measured ||
                m->second.state == TrackState::kLost) {
                continue;
            }
            const Eigen::Vector3d X = pnp->pose * tool.layout_mm[i];
            if (!(X.z() > 1.0)) continue;
            raw = X.z();
            placed = Eigen::Vector2d(pinhole_.fx_px * X.x() / X.z() + pinhole_.cx_px,
                                     pinhole_.fy_px * X.y() / X.z() + pinhole_.cy_px);
        }
        double z = raw;
        if (options_.tools_pose_smooth) {
            auto it = track.pose_z.find(id);
            if (it == track.pose_z.end()) {
                ImmParams ip;
                ip.low_accel_mm_s2 = options_.tools_pose_smooth_accel_mm_s2;
                ip.high_accel_mm_s2 =
                    std::max(options_.tools_pose_smooth_accel_mm_s2, options_.fusion.accel_mm_s2);
                ip.switch_per_frame = options_.tools_pose_smooth_switch;
                it = track.pose_z.emplace(id, Imm1D(ip)).first;
            }
            const ImmEstimate smoothed = it->second.update(stamp, raw, std::max(1e-3, pose_sigma));
            z = smoothed.position_mm;
            MarkerState3D& m = markers_.at(id);
            m.pose_z_velocity_mm_s = smoothed.velocity_mm_s;
            m.pose_z_stamp_ns = stamp;
        }
        if (!anchored) continue;
        const auto own = track.marker_offsets.find(id);
        const double offset = own != track.marker_offsets.end() ? own->second.mm : track.offset_mm;
        const double sigma = std::max({options_.tools_pose_sigma_mm, pose_sigma, sigma_floor_mm});
        MarkerFilter3D& filter = *markers_.at(id).filter;
        if (placed) {
            const double px = std::max(0.5, pinhole_.fx_px * sigma / raw);
            if (filter.add_tool_position(stamp, *placed, Eigen::Matrix2d::Identity() * px * px, z + offset,
                                         sigma)) {
                ++hidden;
            }
        } else if (filter.add_tool_z(stamp, z + offset, sigma)) {
            ++fused;
        }
    }
    count(what + ".pose_z", fused);
    count(what + ".hidden_placed", hidden);
}

// Every depth frame: the offset between the plenoptic depth of the tool's
// markers and their z in the tool's pose at that frame's stamp, averaged.
void TrackingPipeline::update_tool_offsets(int64_t stamp,
                                           const std::map<uint32_t, Eigen::Vector3d>& measured) {
    for (const tool::ToolDefinition& tool : tools_.tools()) {
        // A tool not tied to the depth keeps its offset at 0.
        if (tool.marker_ids.empty() || !pose_z_tied_to_depth(options_.tools_pose_anchor, tool)) continue;
        ToolState& track = tool_states_[tool.name];
        const std::optional<ToolPnP> pnp = tool_pose_at(tool, track, tool_centres(tool, stamp), stamp,
                                                        options_.tools_pose_min_markers, "tools");
        if (!pnp) continue;
        double sum = 0;
        int n = 0;
        for (const auto& [id, z] : pnp->z_mm) {
            if (const auto m = measured.find(id); m != measured.end()) {
                sum += m->second.z() - z;
                ++n;
            }
        }
        if (n == 0) continue;
        const double sample = sum / n;
        // The mean of all samples so far until the window is tau long, then an
        // exponential average over tau (so the first, noisy samples do not linger).
        const double dt = track.offset_stamp_ns == 0
                              ? 0.0
                              : std::abs(static_cast<double>(stamp - track.offset_stamp_ns)) * 1e-9;
        const double fading = options_.tools_pose_offset_tau_s > 0
                                  ? 1.0 - std::exp(-dt / options_.tools_pose_offset_tau_s)
                                  : 1.0;
        const double a = std::max(1.0 / static_cast<double>(++track.offset_samples), fading);
        track.offset_mm += a * (sample - track.offset_mm);
        track.offset_stamp_ns = std::max(track.offset_stamp_ns, stamp);
    }
}

int TrackingPipeline::free_min_markers() const {
    // At least 3 seen for a pose of its own (a 2 x 2 square's 3 fix it), the tools' rule if fewer.
    const int n = free_tool_ ? static_cast<int>(free_tool_->marker_ids.size()) : 0;
    return std::max(3, std::min(options_.tools_pose_min_markers, n));
}

double TrackingPipeline::free_pose_sigma_floor_mm() const {
    if (!options_.free_pose_sigma_from_depth || free_state_.residual_samples < 10) return 0.0;
    return std::sqrt(free_state_.residual_var_mm2);
}

bool TrackingPipeline::follows_free_pose(uint32_t id, int64_t stamp) const {
    if (!options_.free_pose_z || !free_tool_ || free_state_.pose_stamp_ns == 0 || !free_layout_.contains(id))
        return false;
    return static_cast<double>(stamp - free_state_.pose_stamp_ns) * 1e-9 <= options_.free_pose_follow_s;
}

// Every depth frame: the measured markers on no tool, whole and known, into
// their learned layout (free_layout.h); the layout as a tool for the poses.
void TrackingPipeline::update_free_layout(int64_t stamp,
                                          const std::map<uint32_t, Eigen::Vector3d>& measured) {
    std::map<uint32_t, Eigen::Vector3d> snapshot;
    std::set<uint32_t> alive;  // tracks that go on, on no tool (a tool's match may have been made since)
    for (const auto& [id, s] : markers_) {
        if (!on_a_tool(id)) alive.insert(id);
    }
    for (const auto& [id, p] : measured) {
        const auto it = markers_.find(id);
        if (it == markers_.end() || on_a_tool(id) || !it->second.identity_known() ||
            it->second.state != TrackState::kTracking)
            continue;
        snapshot[id] = p;
    }
    free_layout_.retain(alive);
    // Each marker's depth against its z in the layout's pose at this frame's stamp, averaged: the
    // mean of the samples until the window is tau long, then an exponential average over tau.
    if (free_tool_ && options_.free_offset_tau_s > 0) {
        static const std::map<uint32_t, double> kNoZ;
        const std::optional<ToolPnP> pnp = tool_pose_at(
            *free_tool_, free_state_, tool_centres(*free_tool_, stamp), stamp, free_min_markers(), "free");
        for (const auto& [id, z] : pnp ? pnp->z_mm : kNoZ) {
            const auto m = snapshot.find(id);
            if (m == snapshot.end()) continue;
            ToolState::MarkerOffset& o = free_state_.marker_offsets[id];
            const double sample = m->second.z() - z;
            // A sample this far off the average is a depth that is not the marker's (an instrument
            // over part of its ring); restart_after of them in a row, and the average starts again.
            if (o.samples > 0 && std::abs(sample - o.mm) > options_.free_offset_outlier_mm) {
                count("free.offset_outliers");
                if (++o.outlier_streak < options_.free_layout.restart_after) continue;
                o = ToolState::MarkerOffset{};
            }
            o.outlier_streak = 0;
            // How far the pose z (+ its offset) and the depth disagree, squared: each marker's sample
            // in turn, with the weight of a 0.2 s step (a 5 Hz depth frame) over free.tau_s, so with 4
            // markers averaged over about a quarter of it. Its root is the floor of the pose z's sigma
            // (free.pose_sigma_from_depth).
            if (o.samples > 0) {
                const double r2 = (sample - o.mm) * (sample - o.mm);
                const double w = std::max(1.0 / static_cast<double>(++free_state_.residual_samples),
                                          1.0 - std::exp(-0.2 / std::max(0.2, options_.free_layout.tau_s)));
                free_state_.residual_var_mm2 += w * (r2 - free_state_.residual_var_mm2);
            }
            const double dt = o.samples == 0 ? 0.0 : std::abs(static_cast<double>(stamp - o.stamp_ns)) * 1e-9;
            const double a = std::max(1.0 / static_cast<double>(++o.samples),
                                      1.0 - std::exp(-dt / options_.free_offset_tau_s));
            o.mm += a * (sample - o.mm);
            o.stamp_ns = std::max(o.stamp_ns, stamp);
        }
    }
    const uint64_t outliers = free_layout_.outliers();
    switch (free_layout_.add_snapshot(stamp, snapshot)) {
        case FreeLayoutUpdate::kStarted:
            count("free.layout_started");
            free_state_ = ToolState{};  // a new layout frame: the last pose is not of it
            break;
        case FreeLayoutUpdate::kUpdated:
            count("free.layout_updates");
            break;
        case FreeLayoutUpdate::kRejected:
            count("free.layout_rejected");
            break;
        case FreeLayoutUpdate::kTooFew:
            break;
    }
    count("free.layout_outliers", free_layout_.outliers() - outliers);
    free_tool_ = free_layout_.as_tool("free markers");
    if (gauge_) gauge_("free.layout_markers", free_tool_ ? free_tool_->marker_ids.size() : 0);
}

Status TrackingPipeline::process_depth(const msg::DepthImage& depth, DepthOutputs& out) {
    const int w = static_cast<int>(depth.width_px()), h = static_cast<int>(depth.height_px());
    const std::string what = "depth frame " + seq_text(depth.header());
    const size_t n = static_cast<size_t>(w) * h;
    if (w <= 0 || h <= 0 || depth.depth_mm().size() != n) {
        count("depth.rejected");
        return Status::error(what + ": " + std::to_string(w) + "x" + std::to_string(h) + " grid but " +
                             std::to_string(depth.depth_mm().size()) + " depth values");
    }
    if (!depth.confidence().empty() && depth.confidence().size() != n) {
        count("depth.rejected");
        return Status::error(what + ": " + std::to_string(depth.confidence().size()) +
                             " confidence values for " + std::to_string(n) + " pixels");
    }
    for (double v : {depth.fx_px(), depth.fy_px(), depth.cx_px(), depth.cy_px()}) {
        if (!std::isfinite(v)) {
            count("depth.rejected");
            return Status::error(what + ": NaN or infinite intrinsics");
        }
    }
    if (depth.fx_px() <= 0 || depth.fy_px() <= 0) {
        count("depth.rejected");
        return Status::error(what + ": focal lengths must be > 0");
    }
    std::lock_guard<std::mutex> depth_lock(depth_mutex_);
    NirPinhole nir;
    Eigen::Isometry3d nir_T_plenoptic;
    std::vector<DepthIndex::Roi> rois;
    bool whole_frame = !options_.depth_roi;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!three_d_ready_locked()) {
            count("depth.no_calibration");
            return Status::error(what + ": no usable calibration yet (" +
                                 std::string(camera_ ? "" : "camera ") +
                                 (plenoptic_reg_ ? "" : options_.plenoptic_registration + " ") +
                                 (resolution_mismatch_ ? "resolution mismatch" : "missing") + "); 2D only");
        }
        // Exposed after the newest NIR frame by more than a marker's position may be taken from
        // it: the NIR frame after it is still on its way (the depth path was the faster). Fused
        // right after that frame instead of being lost for want of a position.
        if (options_.mode != TrackMode::kHybrid && last_frame_stamp_ns_ != 0 &&
            static_cast<double>(depth.header().stamp_ns() - last_frame_stamp_ns_) * 1e-9 >
                options_.fusion.uv_match_s) {
            if (pending_depth_) count("depth.deferred_replaced");
            pending_depth_ = depth;
            count("depth.deferred");
            out.deferred = true;
            return Status::ok();
        }
        nir = {pinhole_.width_px, pinhole_.height_px, pinhole_.fx_px,
               pinhole_.fy_px,    pinhole_.cx_px,     pinhole_.cy_px};
        nir_T_plenoptic = nir_T_plenoptic_;
        // Regions of the depth grid where the markers are expected: around
        // the 3D estimate, stretched along its ray over the z uncertainty, or
        // -- without one yet -- along the whole ray through the marker between
        // 0.5x and 2x the nominal distance.
        const Eigen::Isometry3d plenoptic_T_nir = nir_T_plenoptic_.inverse();
        const auto to_grid = [&](const Eigen::Vector3d& p_nir, Eigen::Vector2d& px, double& mm_per_px) {
            const Eigen::Vector3d q = plenoptic_T_nir * p_nir;
            if (q.z() <= 1.0) return false;
            px = {depth.fx_px() * q.x() / q.z() + depth.cx_px(),
                  depth.fy_px() * q.y() / q.z() + depth.cy_px()};
            mm_per_px = q.z() / depth.fx_px();
            return px.allFinite();
        };
        for (const auto& [id, s] : markers_) {
            if (whole_frame) break;
            if (s.state == TrackState::kLost) continue;
            const Estimate3D e = s.filter->estimate();
            Eigen::Vector2d a, b;
            double mm_a = 1, mm_b = 1;
            bool ok;
            if (e.valid && options_.mode == TrackMode::kFused) {  // along the ray over the z uncertainty
                const Eigen::Vector3d& p = e.position_mm;
                const double half =
                    search_half_length_mm(p.z(), std::sqrt(std::max(0.0, e.covariance(2, 2))));
                ok = p.z() > 1.0 && to_grid(p * ((p.z() - half) / p.z()), a, mm_a) &&
                     to_grid(p * ((p.z() + half) / p.z()), b, mm_b);
            } else {
                ok = to_grid(point_on_ray(s.last_uv, 0.5 * options_.nominal_distance_mm), a, mm_a) &&
                     to_grid(point_on_ray(s.last_uv, 2.0 * options_.nominal_distance_mm), b, mm_b);
            }
            if (!ok) {
                whole_frame = true;  // cannot place the region: look everywhere
                break;
            }
            const double half = region_half_mm() / std::min(mm_a, mm_b) + 2.0;
            rois.push_back({static_cast<int>(std::floor(std::min(a.x(), b.x()) - half)),
                            static_cast<int>(std::floor(std::min(a.y(), b.y()) - half)),
                            static_cast<int>(std::ceil(std::max(a.x(), b.x()) + half)) + 1,
                            static_cast<int>(std::ceil(std::max(a.y(), b.y()) + half)) + 1});
        }
    }
    const auto t0 = std::chrono::steady_clock::now();
    const DepthGrid grid{depth.depth_mm().data(),
                         depth.confidence().empty() ? nullptr : depth.confidence().data(),
                         w,
                         h,
                         depth.fx_px(),
                         depth.fy_px(),
                         depth.cx_px(),
                         depth.cy_px()};
    // Grid step: a dense depth grid has far more points within 5 NIR pixels
    // than a median needs; depth pixels per NIR pixel ~ fx_depth / fx_nir.
    int step = options_.depth_grid_step;
    if (step <= 0) {
        const double per_nir_px = depth.fx_px() / nir.fx;
        const double per_query =
            M_PI * options_.depth_radius_px * options_.depth_radius_px * per_nir_px * per_nir_px;
        step = std::max(1, static_cast<int>(
                               std::floor(std::sqrt(per_query / std::max(1, options_.depth_target_points)))));
    }
    if (options_.depth_max_points > 0) {  // bound the work when markers cover much of the frame
        double area = 0;
        if (whole_frame) {
            area = static_cast<double>(w) * h;
        } else {
            for (const auto& r : rois) {
                area += static_cast<double>(std::clamp(r.x1, 0, w) - std::clamp(r.x0, 0, w)) *
                        (std::clamp(r.y1, 0, h) - std::clamp(r.y0, 0, h));
            }
            area = std::min(area, static_cast<double>(w) * h);
        }
        const double per_step = area / (static_cast<double>(step) * step);
        if (per_step > options_.depth_max_points) {
            step = static_cast<int>(std::ceil(std::sqrt(area / options_.depth_max_points)));
        }
    }
    index_.build(grid, nir_T_plenoptic, nir, options_.depth_radius_px,
                 static_cast<float>(options_.depth_min_confidence), whole_frame ? nullptr : &rois, step);
    out.grid_step = step;
    out.pixels_visited = index_.stats().pixels_visited;
    count("depth.frames");
    const int64_t stamp = depth.header().stamp_ns();

    std::lock_guard<std::mutex> lock(mutex_);
    last_depth_stamp_ns_ = std::max(last_depth_stamp_ns_, stamp);
    const bool full = options_.mode == TrackMode::kFull3d;
    if (full) {
        out.publish_markers = true;
        out.markers.header().stamp_ns(stamp);
        out.markers.header().frame_id("nir");
        out.markers.base_frame(base_reg_ ? base_reg_->transform().parent_frame().to_string() : std::string());
        out.markers.depth_available(true);
    }
    const bool fused_mode = options_.mode == TrackMode::kFused;
    std::map<uint32_t, Eigen::Vector3d> measured, missed_rays;  // for the tools' depth (below)
    for (auto& [id, s] : markers_) {
        if (s.state == TrackState::kLost) continue;
        std::optional<Eigen::Vector2d> uv;
        if (options_.mode == TrackMode::kHybrid) {
            uv = s.last_uv;  // the paper: latest depth at the marker's current position
        } else {
            uv = s.filter->uv_at(stamp);
        }
        DepthQuery q;
        const bool ring = options_.depth_sample == DepthSample::kRing;
        if (uv && ring) {
            // The ring's radii in NIR pixels at the marker's distance (its
            // estimate, the held z, or the nominal distance before any).
            const Estimate3D e = s.filter->estimate();
            double z_guess = options_.mode == TrackMode::kFused && e.valid ? e.position_mm.z()
                             : s.hybrid_stamp_ns != 0                      ? s.hybrid_z
                                                                           : options_.nominal_distance_mm;
            if (!(z_guess > 1.0) || !std::isfinite(z_guess)) z_guess = options_.nominal_distance_mm;
            const double px_per_mm = nir.fx / z_guess;
            q = index_.query_ring(uv->x(), uv->y(), options_.depth_ring_inner_mm * px_per_mm,
                                  options_.depth_ring_outer_mm * px_per_mm, options_.depth_ring_min_points);
        } else if (uv) {
            q = index_.query(uv->x(), uv->y(), options_.depth_radius_px, options_.depth_min_points);
        }
        if (!uv || !q.valid || q.spread_mm > options_.depth_max_spread_mm) {
            ++out.missed;
            if (uv) missed_rays[id] = point_on_ray(*uv, 1.0);
            continue;
        }
        const double z = q.z_mm + (ring ? options_.depth_ring_offset_mm : options_.depth_marker_offset_mm);
        const double sigma = std::hypot(options_.fusion.depth_sigma_mm, static_cast<double>(q.spread_mm));
        bool used = true;
        if (options_.mode == TrackMode::kFused) {
            used = s.filter->add_depth(stamp, z, sigma);
        } else {
            s.hybrid_z = z;
            s.hybrid_stamp_ns = stamp;
        }
        if (!used) {
            ++out.missed;
            if (s.filter->last_depth_outlier()) count("depth.marker_outliers");
            if (s.filter->last_depth_cover()) count("depth.marker_covered");
            continue;
        }
        ++out.fused;
        if (fused_mode) measured[id] = point_on_ray(*uv, z);
        if (full) {
            msg::Marker m;
            const Eigen::Vector3d p = point_on_ray(*uv, z);
            const Eigen::Matrix3d cov = ray_covariance(z, s.last_cov, sigma);
            MarkerState3D copy_state;  // report the 2D state as of this depth frame
            copy_state.state = TrackState::kTracking;
            copy_state.last_uv = *uv;
            copy_state.last_uv_raw = s.last_uv_raw;
            copy_state.last_cov = s.last_cov;
            copy_state.blob = s.blob;
            fill_marker(m, id, copy_state, &p, &cov, msg::DEPTH_FULL_3D, stamp, stamp);
            if (out.markers.markers().size() < 256) out.markers.markers().push_back(m);
        }
    }
    // Every frame, not only when one is missed: the fit with >= 3 markers is the next frame's rotation prior.
    if (fused_mode && options_.tools_depth) fuse_tool_depth(stamp, measured, missed_rays, out);
    if (fused_mode && options_.tools_pose_z) update_tool_offsets(stamp, measured);
    if (fused_mode && options_.free_pose_z) update_free_layout(stamp, measured);
    count("depth.marker_fused", static_cast<uint64_t>(out.fused));
    count("depth.marker_missed", static_cast<uint64_t>(out.missed));
    out.update_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
    return Status::ok();
}

}  // namespace nirtrack::track
