// 3D position of one marker: a constant-velocity Kalman filter in the NIR
// camera frame (mm) that fuses
//   - every NIR observation: the undistorted centre (u, v), a projection
//     measurement h(p) = (fx x/z + cx, fy y/z + cy) (extended KF), covariance
//     from the blob's moments;
//   - every depth frame: z of the marker at the depth frame's exposure time
//     (median of the depth points near the marker's centre at that time).
// Depth arrives late (after its computation), so the filter keeps a short
// history of its measurements and posteriors: a depth measurement is put in
// at its own exposure time and the later NIR measurements are re-applied
// after it (out-of-sequence update by re-filtering). The estimate for each
// NIR frame is thus the one at that frame's exposure time, without the
// paper's lag; a prediction to another time is available.
//
// Until the first depth measurement the filter is not initialised: there is
// no 3D position (2D only).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>

namespace nirtrack::track {

struct FusionParams {
    double accel_mm_s2 = 100.0;   // white-acceleration process noise (sigma), mm/s^2
    double accel_z_mm_s2 = 0.0;   // along z (depth) instead, if > 0 (the tracker: markers on no tool)
    double depth_sigma_mm = 0.5;  // depth measurement noise (plus the points' spread)
    double initial_velocity_sigma_mm_s = 50.0;
    double history_s = 2.0;              // how far back a late depth frame can still be fused
    double uv_match_s = 0.030;           // nearest NIR measurement this close to a depth stamp is used ...
    double uv_interpolate_gap_s = 0.12;  // ... or two around it at most this far apart, interpolated
    double depth_gate_sigma = 5.0;       // depth innovation gate (sigmas) ...
    double depth_gate_min_mm =
        3.0;                      // ... never tighter than this: larger jumps are outliers (a tool in front)
    int depth_outlier_reset = 2;  // this many outliers in a row: the filter is wrong, restart from depth
    int depth_outlier_reset_tool = 5;  // ... where its tool gave it a z after the depth's exposure
    // For this long after an NIR frame in which the marker was hidden or partly hidden, a depth
    // more than depth_gate_min_mm in front of it is the cover's, never the marker's, and is
    // rejected (no restart): the depth camera sees the scene from elsewhere, so the cover (an
    // instrument above the tissue, a fold, blood) may still be over the marker in its view, for
    // frames on end, when the NIR camera sees the marker again. Covers are in front. 0: never.
    double depth_cover_s = 1.0;
    double unseen_velocity_tau_s =
        0.25;  // frames without a measurement: velocity fades with this time constant
    double depth_stale_s =
        0.45;  // no depth for this long (> 2 plenoptic frames): z held (no z velocity, not moved by 2D)
    double hold_z_diffusion_mm2_s =
        25.0;  // ... and its variance grows by this per second (sigma 5 mm after 1 s, 16 after 10)
    double fx = 1, fy = 1, cx = 0, cy = 0;  // undistorted NIR intrinsics
};

struct Estimate3D {
    bool valid = false;
    Eigen::Vector3d position_mm{0, 0, 0};
    Eigen::Vector3d velocity_mm_s{0, 0, 0};
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    int64_t depth_stamp_ns = 0;  // exposure stamp of the newest depth fused (0: none)
};

class MarkerFilter3D {
public:
    explicit MarkerFilter3D(const FusionParams& params) : params_(params) {}

    // An NIR frame at `stamp_ns`: with the undistorted centre and its
    // covariance if the marker was measured, or without (prediction only).
    // Frames must come in stamp order.
    void add_frame(int64_t stamp_ns, const std::optional<Eigen::Vector2d>& uv, const Eigen::Matrix2d& uv_cov);

    // Where the marker was (undistorted px) at `stamp_ns`, interpolated from
    // the NIR measurements around it; nullopt if none within uv_match_s.
    std::optional<Eigen::Vector2d> uv_at(int64_t stamp_ns) const;

    // A depth measurement of the marker's z (NIR frame) at `stamp_ns`, which
    // may be older than the newest frame. False if it cannot be used (older
    // than the history, no NIR measurement near that time, or an outlier:
    // outside the innovation gate -- e.g. the depth of a tool passing in
    // front of the marker); last_depth_outlier() tells which.
    bool add_depth(int64_t stamp_ns, double z_mm, double sigma_mm);

    // The marker's z at the NIR frame `stamp_ns` (one added with add_frame)
    // from its tool's pose in that frame (tool_fit.h, pnp_tool). Not a depth
    // measurement -- the depth stamp, and so the depth age, stays -- but z is
    // observed, so it is not held. False if the filter has no estimate yet,
    // there is no such frame, or the value is outside the depth gate.
    bool add_tool_z(int64_t stamp_ns, double z_mm, double sigma_mm);
    // The same for a marker hidden in that frame: where its tool's pose puts
    // it, its undistorted centre (with that covariance) as well as its z, so a
    // hidden marker follows its tool instead of its own fading prediction.
    // False, and nothing changed, if the frame has its own centre.
    bool add_tool_position(int64_t stamp_ns, const Eigen::Vector2d& uv, const Eigen::Matrix2d& uv_cov,
                           double z_mm, double sigma_mm);

    // Estimate after the newest frame, or predicted to `stamp_ns` (>= it).
    Estimate3D estimate() const;
    Estimate3D predict_to(int64_t stamp_ns) const;

    bool initialised() const { return initialised_; }
    bool last_depth_outlier() const { return last_outlier_; }
    // ... and of those, the depth of what covered the marker a moment ago (FusionParams::depth_cover_s).
    bool last_depth_cover() const { return last_cover_; }
    // The marker was found again after being hidden: forget its velocity.
    void reset_velocity();
    int64_t newest_stamp_ns() const { return history_.empty() ? 0 : history_.back().stamp_ns; }
    void set_params(const FusionParams& p) { params_ = p; }

private:
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    struct Entry {
        int64_t stamp_ns = 0;
        bool frame = false;  // an NIR frame (add_frame), not a depth inserted between two
        bool has_uv = false;
        bool uv_from_tool = false;  // add_tool_position: not seen (uv_at skips it)
        Eigen::Vector2d uv{0, 0};
        Eigen::Matrix2d uv_cov = Eigen::Matrix2d::Identity();
        bool has_z = false;
        double z_mm = 0, z_var = 0;
        bool has_tool_z = false;  // add_tool_z
        double tool_z_mm = 0, tool_z_var = 0;
        bool reset_velocity = false;
        bool posterior_valid = false;
        Vec6 x = Vec6::Zero();
        Mat6 P = Mat6::Identity();
    };
    void predict(Vec6& x, Mat6& P, double dt) const;
    void update_uv(Vec6& x, Mat6& P, const Entry& e, bool hold_z) const;
    static void update_z(Vec6& x, Mat6& P, double z, double var);
    // add_tool_z, and add_tool_position with uv and uv_cov.
    bool add_from_tool(int64_t stamp_ns, const Eigen::Vector2d* uv, const Eigen::Matrix2d* uv_cov,
                       double z_mm, double sigma_mm);
    // Re-filters entries [from, end) starting from the posterior of from-1.
    void refilter(size_t from);
    void trim();

    FusionParams params_;
    std::deque<Entry> history_;
    bool initialised_ = false;
    int64_t depth_stamp_ns_ = 0;
    bool last_outlier_ = false;
    bool last_cover_ = false;
    int outlier_streak_ = 0;
    bool tool_suspended_ = false;  // restarted from depth: a tool's z only once it agrees again
};

}  // namespace nirtrack::track
