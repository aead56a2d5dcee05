// The tracker's whole per-frame logic, without DDS: NIR frame -> 2D tracking
// -> undistortion -> per-marker 3D fusion -> MarkerArray, ToolPoseArray and
// DepthRequest; depth frame -> depth index -> late depth measurements;
// calibration samples (validated; a bad one never replaces a good one);
// commands. The service main only moves messages between DDS and this class;
// tests and benchmarks drive it directly.
//
// Modes (tracking.mode):
//   fused    the default: 3D Kalman filter per marker with delayed depth
//            fused at its exposure time; an estimate per NIR frame;
//   hybrid   the seed paper's eq. 4: z of the latest depth frame at the
//            marker's current position, x and y from each NIR frame;
//   full_3d  the seed paper's full 3D: markers published once per depth
//            frame, at its stamp, z from that frame.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/geometry/pinhole_camera.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"
#include "nirtrack/track/depth_index.h"
#include "nirtrack/track/free_layout.h"
#include "nirtrack/track/fusion3d.h"
#include "nirtrack/track/motion_imm.h"
#include "nirtrack/track/tool_fit.h"
#include "nirtrack/track/tracker2d.h"

namespace nirtrack::track {

struct ReidentifyResult;  // reidentify.h

// How 3D positions are made (track.mode): fused: a 3D Kalman filter with
// late depth at its exposure time; hybrid: the paper's eq. 4 (latest z, x/y
// per frame); full_3d: markers once per depth frame.
enum class TrackMode { kFused, kHybrid, kFull3d };
// track.reacquire: a reappearing marker re-acquired by itself, or only on a
// TRACKER_CONFIRM command.
enum class Reacquire { kAuto, kConfirm };
// track.init: markers started on the first frame's blobs, or by commands only.
enum class TrackInit { kAuto, kCommand };
// depth.sample: a marker's depth from the surface around it, or the median at its centre.
enum class DepthSample { kRing, kCentre };
// tools.pose_anchor: the pose z tied to the plenoptic depth by an averaged
// offset, or as the NIR calibration and the layout give it, or per tool: to
// the depth when its layout is known no better than kAnchorRelativeTolerance.
enum class PoseAnchor { kDepth, kCalibration, kAuto };
// auto: a layout tolerance above this share of the layout's size moves the pose z by more than the
// NIR focal length's calibration does (0.02 %) several times over: such a tool's z is tied to the depth.
constexpr double kAnchorRelativeTolerance = 1e-3;
// Whether `anchor` ties this tool's pose z to the depth (auto: by its layout_tolerance_mm).
bool pose_z_tied_to_depth(PoseAnchor anchor, const tool::ToolDefinition& tool);
// The config words, for logs.
inline const char* to_string(TrackMode m) {
    return m == TrackMode::kFused ? "fused" : m == TrackMode::kHybrid ? "hybrid" : "full_3d";
}
inline const char* to_string(TrackInit i) {
    return i == TrackInit::kAuto ? "auto" : "command";
}

struct PipelineOptions {
    Tracker2DParams tracker;
    FusionParams fusion;  // intrinsics are taken from the calibration
    // A marker on no tool: its z is the depth's alone (5 Hz); its filter's
    // acceleration noise along z (fusion.accel_mm_s2 stays across). 0: the same.
    double free_accel_z_mm_s2 = 10.0;
    TrackMode mode = TrackMode::kFused;
    // auto: a marker that reappears is re-acquired by itself (a tool's once its layout
    // confirms it); confirm: it stays a candidate until a TRACKER_CONFIRM command says who it is.
    Reacquire reacquire = Reacquire::kAuto;
    TrackInit init = TrackInit::kAuto;  // auto: detect every blob on the first frame that has any; command
    bool predict_to_publish = false;    // positions predicted to the publish time
    // The publish time predict_to_publish predicts to; empty: the host clock
    // (realtime_ns). Benchmarks on simulated time set their own.
    std::function<int64_t()> publish_clock;
    // predict_to_publish: a tool marker's z extrapolated with its smoothed
    // pose z's velocity (tools.pose_smooth) instead of the 3D filter's.
    bool predict_z_from_pose = true;
    std::string camera = "nir";  // calibration/camera key of the NIR camera
    std::string plenoptic_registration = "nir_T_plenoptic";
    std::string base_registration = "world_T_nir";  // empty: no base frame
    double depth_radius_px = 5.0;                   // paper: median of the points within 5 px
    int depth_min_points = 3;
    double depth_min_confidence = 0.5;
    double depth_max_spread_mm = 1.5;  // points disagree more (an edge, the shaft): no depth
    // Where a marker's depth is sampled: "ring": the surface around it (a
    // plane through the depth points between the two radii, at its centre);
    // "centre": the paper's median within depth_radius_px (on the dome).
    DepthSample depth_sample = DepthSample::kRing;
    double depth_ring_inner_mm = 2.5;  // the dome (1.25 mm radius) and the blur of its depth stay inside
    double depth_ring_outer_mm = 4.0;  // < half the marker spacing (>= 5 mm in the paper) + the inner blur
    double depth_ring_offset_mm =
        0.0;                         // "ring": the marker reference (base centre) this far behind the surface
    int depth_ring_min_points = 12;  // "ring": fewest points (after outliers) for a plane
    double depth_marker_offset_mm = 1.25;  // "centre": marker reference point (base centre) this far behind
                                           // its measured top (2.5 mm domes)
    bool depth_roi = true;      // project only the depth pixels around the markers (else the whole frame)
    double depth_roi_mm = 2.0;  // half size of that region around a marker with a 3D estimate, mm
    double depth_search_sigma = 3.0;    // ... stretched along the marker's ray by this many sigmas of its z
    double depth_search_max_mm = 30.0;  // ... at most this far each way (a held, stale z: the working depth)
    int depth_grid_step = 0;  // project every n-th depth row/column; 0: auto, so that ~depth_target_points
    int depth_max_points = 60000;    // more depth pixels to project than this: a larger step (bounded cost)
    int depth_target_points = 6;     // ... points fall within depth_radius_px of a marker
    double depth_stale_ms = 1000.0;  // older depth: flagged stale (hybrid holds the last z)
    // Fused mode: a tool's marker that a depth frame missed gets its depth
    // from the tool's other markers and its layout (tool_fit.h, depth_from_tool).
    bool tools_depth = true;
    double tools_depth_sigma_mm = 0.3;  // added (in quadrature) to fusion.depth_sigma_mm and the fit RMS
    double tools_depth_max_ray_distance_mm = 2.0;  // the placed marker this far off its ray: no depth
    double tools_depth_prior_s = 10.0;  // 2 measured markers: the rotation of a fit at most this old
    // Fused mode: each NIR frame, a tool's pose from its markers' centres
    // (tool_fit.h, pnp_tool) gives every marker a z, anchored to the
    // plenoptic depth by an offset averaged over tools_pose_offset_tau_s.
    // Fused mode: a tool's marker that reappears after being hidden gets its
    // identity from the tool's layout in its last pose (reidentify.h).
    bool tools_reidentify = true;
    // A marker on no tool that came back where another could have been is a candidate until
    // the markers' own arrangement (or the other seen elsewhere) says who it is.
    bool reidentify_free = true;
    bool tools_pose_z = true;
    // Fused mode: the markers on no tool get a layout learned from the depth frames
    // (free_layout.h), and its pose in each NIR frame gives each of them a z, as a tool's
    // does (the tools_pose_* settings apply; no offset: the layout has the depth's scale).
    // A marker of that layout whose pose is at most free_pose_follow_s old has a tool's
    // z noise (fusion.accel_mm_s2) instead of free_accel_z_mm_s2.
    bool free_pose_z = true;
    FreeLayoutParams free_layout;
    double free_pose_follow_s = 0.5;
    // Each free marker's pose z is tied to its own plenoptic depth by an offset averaged over this
    // time constant (what the layout's average and the image's centres leave: a marker's height, a
    // tilt that changed since); 0: no offset.
    double free_offset_tau_s = 0.5;
    // A depth - pose z sample this far from a marker's average is not averaged in (free.restart_after
    // in a row: it starts again).
    double free_offset_outlier_mm = 1.0;
    // A free marker's pose z is fused with at least the RMS by which the layout's pose z (+ the
    // offset) and the depth have disagreed over free.tau_s (what the image's layout gets wrong).
    bool free_pose_sigma_from_depth = true;
    int tools_pose_min_markers = 4;
    double tools_pose_sigma_mm = 0.15;   // a pose's z is fused with at least this noise
    double tools_pose_max_rms_px = 1.0;  // reprojection RMS above this: the pose is not used
    // Fewer than tools_pose_min_markers seen, but 2 or more: the pose's
    // translation alone, its rotation held from the last full pose if that is
    // at most this old (0: no such pose), with z sigma grown by the lever arm
    // times tools_pose_hold_rate_deg_s x the hold's age (tool_fit.h, pnp_tool_translation).
    double tools_pose_hold_rotation_s = 1.0;
    double tools_pose_hold_rate_deg_s = 10.0;
    // depth: the pose z + an offset to the plenoptic depth (below); calibration:
    // the pose z as it is (the NIR intrinsics and the layout give its scale).
    PoseAnchor tools_pose_anchor = PoseAnchor::kAuto;
    double tools_pose_offset_tau_s = 60.0;  // time constant of the depth - pose z offset
    // The pose z of each marker through a two-model IMM (motion_imm.h) before
    // it is fused: smooth where the motion is, fusion.accel_mm_s2 in turns.
    bool tools_pose_smooth = true;
    double tools_pose_smooth_accel_mm_s2 = 0.5;  // the smooth model's acceleration noise (docs/tracking.md)
    double tools_pose_smooth_switch = 0.01;      // model switch probability per frame
    bool requests_enabled = true;
    double requests_radius_px = 24.0;    // in plenoptic virtual-image pixels, plus the uncertainty
    int requests_max_regions = 8;        // per marker, along its ray (more: wider regions)
    double nominal_distance_mm = 250.0;  // requests before any depth: along the ray at this distance
};

struct CommandResult {
    uint64_t command_id = 0;
    bool accepted = false;
    std::string message;
};

struct DepthOutputs {
    bool publish_markers = false;  // full_3d mode
    msg::MarkerArray markers;
    int fused = 0;               // markers that got a depth measurement (from_tool included)
    int missed = 0;              // tracked markers without usable depth points
    int from_tool = 0;           // of the fused: depth from their tool's other markers
    int64_t update_ns = 0;       // index build + all marker updates
    int64_t pixels_visited = 0;  // depth pixels projected (roi mode: those near markers)
    int grid_step = 1;           // every grid_step-th row and column
    bool deferred = false;       // exposed after the newest NIR frame: fused after the next one
};

struct FrameOutputs {
    bool publish_markers = false;
    msg::MarkerArray markers;
    bool publish_tools = false;
    msg::ToolPoseArray tools;
    bool publish_requests = false;
    msg::DepthRequest requests;
    std::vector<CommandResult> commands;
    // A depth frame that came before the NIR frame after its exposure, fused after this frame.
    bool depth_processed = false;
    DepthOutputs depth;
    std::string depth_error;  // why it was not used, if it was not
};

class TrackingPipeline {
public:
    using Counter = std::function<void(const std::string& name, uint64_t delta)>;
    using Gauge = std::function<void(const std::string& name, uint64_t value)>;  // a value now, not a count

    TrackingPipeline(PipelineOptions options, std::vector<tool::ToolDefinition> tools, Counter counter = {},
                     Gauge gauge = {});
    ~TrackingPipeline();

    // Calibration: validated; on error the previous value stays in force.
    Status set_camera_calibration(const msg::CameraCalibration& c);
    Status set_registration(const msg::Registration& r);
    void set_plenoptic_description(const msg::PlenopticDescription& d);

    void queue_command(const msg::TrackerCommand& c);

    // One NIR frame. An error (bad encoding, size) means nothing was tracked.
    Status process_frame(const msg::Image& image, int64_t received_ns, FrameOutputs& out);
    // One depth frame. An error means it was not used. A frame exposed more than
    // fusion.uv_match_s after the newest NIR frame has no marker position at its time yet (the
    // depth path was the faster): it is kept (out.deferred) and fused right after the next NIR
    // frame, in process_frame (its FrameOutputs::depth). A newer one replaces it.
    Status process_depth(const msg::DepthImage& depth, DepthOutputs& out);

    bool depth_available() const;    // calibration and at least one depth frame
    bool calibration_ready() const;  // camera + plenoptic registration, matching the frames
    std::string calibration_summary() const;
    size_t marker_count() const;

private:
    struct MarkerState3D {
        std::unique_ptr<MarkerFilter3D> filter;
        double hybrid_z = 0;  // hybrid / full_3d: z of the latest depth frame
        int64_t hybrid_stamp_ns = 0;
        Eigen::Vector2d last_uv{0, 0};  // latest undistorted centre
        Eigen::Vector2d last_uv_raw{0, 0};
        Eigen::Matrix2d last_cov = Eigen::Matrix2d::Identity();
        TrackState state = TrackState::kTracking;
        bool measured = false;
        bool used_uv = false;  // this frame's centre went into the 3D filter
        Blob blob;
        uint32_t frames_unseen = 0;
        // The z velocity of its tool's smoothed pose z (tools.pose_smooth) at
        // pose_z_stamp_ns: what predict_to_publish extrapolates z with.
        double pose_z_velocity_mm_s = 0;
        int64_t pose_z_stamp_ns = 0;
        bool on_tool = false;  // one of a tool's markers (its filter's z noise is fusion.accel_mm_s2)
        // A tool's marker that reappeared is not sure to be itself until its
        // tool's layout says so (reidentify.h).
        bool identity_confirmed = true;
        // track.reacquire: confirm -- back after a gap, and not confirmed by a command yet.
        bool awaiting_confirmation = false;
        // A marker on no tool that came back where other markers, hidden then, could have been
        // (Tracker2D's rivals): a candidate until each of them is seen elsewhere or gone.
        std::set<uint32_t> rivals;
        // Its id can be followed: confirmed by its tool's layout, and by a command where one is asked for.
        bool identity_known() const { return identity_confirmed && !awaiting_confirmation; }
        // Measured in this frame after a gap (`measured` is still the last frame's), not its first.
        bool back_after_gap(const MarkerObservation& o) const {
            return o.measured && filter && (o.reacquired || !measured);
        }
    };
    // The filter parameters of a marker on a tool or on none.
    FusionParams fusion_for(bool on_tool) const;
    bool on_a_tool(uint32_t id) const;
    void count(const std::string& name, uint64_t delta = 1) const;
    void apply_commands(const ImageView8& view, int64_t stamp, FrameOutputs& out);
    Eigen::Vector2d undistort(double u, double v) const;
    Eigen::Vector3d point_on_ray(const Eigen::Vector2d& uv, double z) const;  // eq. 4 (locked)
    Eigen::Matrix3d ray_covariance(double z, const Eigen::Matrix2d& uv_cov, double z_sigma_mm) const;
    void fill_marker(msg::Marker& m, uint32_t id, const MarkerState3D& s, const Eigen::Vector3d* position,
                     const Eigen::Matrix3d* cov, msg::DepthSource source, int64_t depth_stamp,
                     int64_t frame_stamp) const;
    // Who is who among each tool's reappeared markers, by the tool's layout in
    // its last pose; relabels the 2D tracker and `obs` where they were wrong.
    void reidentify_tools(std::vector<MarkerObservation>& obs, int64_t stamp);
    // Who is who among markers on no tool that came back (their own arrangement in the last frame).
    void reidentify_free(std::vector<MarkerObservation>& obs);
    // Relabels the 2D tracker's tracks and confirms markers as a re-identification found;
    // false (nothing changed) if an id it names has no track.
    bool apply_reidentification(const ReidentifyResult& r, std::vector<MarkerObservation>& obs);
    // Markers on no tool: where each was (undistorted px) in the last frame all were seen and known.
    std::map<uint32_t, Eigen::Vector2d> free_arrangement_;
    void fill_tools(const std::map<uint32_t, Eigen::Vector3d>& positions, const msg::Header& header,
                    FrameOutputs& out);
    void fill_requests(const std::map<uint32_t, Eigen::Vector3d>& positions,
                       const std::map<uint32_t, double>& z_sigma, const msg::Header& header,
                       FrameOutputs& out);
    // Half size (mm) of the depth-grid region a marker's depth sample needs.
    double region_half_mm() const;
    // Half length (mm, along the ray) of the depth search around a marker at z.
    double search_half_length_mm(double z_mm, double z_sigma_mm) const;
    void fuse_tool_depth(int64_t stamp, const std::map<uint32_t, Eigen::Vector3d>& measured,
                         const std::map<uint32_t, Eigen::Vector3d>& missed_rays, DepthOutputs& out);
    bool three_d_ready_locked() const;
    Status track_frame(const msg::Image& image, int64_t received_ns, FrameOutputs& out);

    PipelineOptions options_;
    Counter counter_;
    Gauge gauge_;
    mutable std::mutex mutex_;
    Tracker2D tracker_;
    ToolEstimator tools_;
    struct ToolState {
        Eigen::Matrix3d prior_rotation =
            Eigen::Matrix3d::Identity();  // of the last depth fit with >= 3 markers
        int64_t prior_stamp_ns = 0;
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // last pnp_tool pose
        int64_t pose_stamp_ns = 0;
        int64_t full_pose_stamp_ns = 0;  // of the last pose with its rotation fitted (not held)
        double offset_mm = 0;            // plenoptic depth - pose z, averaged
        int64_t offset_stamp_ns = 0;     // 0: none yet
        uint64_t offset_samples = 0;
        // The free layout's: each marker's own depth - pose z, averaged over free_offset_tau_s (the
        // markers' heights and tilts differ; a tool's share one offset_mm).
        struct MarkerOffset {
            double mm = 0;
            int64_t stamp_ns = 0;
            uint64_t samples = 0;
            int outlier_streak = 0;
        };
        std::map<uint32_t, MarkerOffset> marker_offsets;
        // The free layout's: its markers' depth - (pose z + offset), squared, averaged; with
        // free_pose_sigma_from_depth its root is the least sigma a pose z is fused with.
        double residual_var_mm2 = 0;
        uint64_t residual_samples = 0;
        std::map<uint32_t, Imm1D> pose_z;  // by marker id: its pose z, smoothed (tools_pose_smooth)
        // Its image motion since `pose` as the last re-identification found it (reidentify.h), and
        // that motion's rate: for a frame in which none of its seen markers is confirmed.
        Eigen::Vector2d image_offset = Eigen::Vector2d::Zero();
        Eigen::Vector2d image_offset_rate = Eigen::Vector2d::Zero();  // per second
        int64_t image_offset_stamp_ns = 0;
        int64_t image_offset_pose_stamp_ns = 0;  // the pose it is relative to
    };
    std::map<std::string, ToolState> tool_states_;  // by tool name
    // The markers on no tool: their learned layout, as a tool (none until it has 3 points), and its state.
    FreeLayout free_layout_;
    std::optional<tool::ToolDefinition> free_tool_;
    ToolState free_state_;
    // A marker of the free layout whose pose is recent: its z follows that pose (a tool's z noise).
    bool follows_free_pose(uint32_t id, int64_t stamp) const;
    int free_min_markers() const;  // seen for a full pose of the free layout
    // free_pose_sigma_from_depth: the root of free_state_'s residual, once it has 10 samples; else 0.
    double free_pose_sigma_floor_mm() const;
    // Every depth frame: the free markers it measured, into the learned layout.
    void update_free_layout(int64_t stamp, const std::map<uint32_t, Eigen::Vector3d>& measured);
    // The tool's markers' undistorted centres in normalised coordinates: this
    // frame's (those that went into the filters), or, with `at`, where each was
    // at that stamp (interpolated by its filter). Locked.
    std::map<uint32_t, Eigen::Vector2d> tool_centres(const tool::ToolDefinition& tool,
                                                     std::optional<int64_t> at = {}) const;
    // The tool's pose from the centres `normalized` at `stamp` (initial: its
    // last pose, or a fit to the markers' 3D estimates). Locked.
    // `what` names its counters ("tools" or "free"); min_markers: the fewest seen for a full pose.
    std::optional<ToolPnP> tool_pose_at(const tool::ToolDefinition& tool, ToolState& track,
                                        const std::map<uint32_t, Eigen::Vector2d>& normalized, int64_t stamp,
                                        int min_markers, const std::string& what);
    std::map<uint32_t, double> centre_sigmas(
        const tool::ToolDefinition& tool) const;  // normalised units, from the blobs
    void fuse_tool_poses(int64_t stamp);
    // One layout's pose in this frame fused into its markers' filters (anchored: the offset may be
    // used; sigma_floor_mm: the least sigma of its z, beside tools_pose_sigma_mm).
    void fuse_pose(const tool::ToolDefinition& tool, ToolState& track, int64_t stamp, bool anchored,
                   int min_markers, const std::string& what, double sigma_floor_mm = 0.0);
    void update_tool_offsets(int64_t stamp, const std::map<uint32_t, Eigen::Vector3d>& measured);
    std::map<uint32_t, MarkerState3D> markers_;
    std::deque<msg::TrackerCommand> commands_;
    bool auto_init_done_ = false;

    std::optional<msg::CameraCalibration> camera_;
    std::optional<msg::Registration> plenoptic_reg_, base_reg_;
    std::optional<msg::PlenopticDescription> description_;
    geometry::PinholeCamera pinhole_;
    Eigen::Isometry3d nir_T_plenoptic_ = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d base_T_nir_ = Eigen::Isometry3d::Identity();
    bool resolution_mismatch_ = false;
    int frame_width_ = 0, frame_height_ = 0;
    int64_t last_depth_stamp_ns_ = 0;
    int64_t last_frame_stamp_ns_ = 0;
    std::optional<msg::DepthImage> pending_depth_;  // deferred by process_depth
    bool stale_reported_ = false;
    std::vector<uint8_t> mono16_scratch_;

    std::mutex depth_mutex_;  // one depth frame at a time; index built outside mutex_
    DepthIndex index_;
};

}  // namespace nirtrack::track
