#include "nirtrack/sim/reference_messages.h"

#include <cmath>

#include "nirtrack/common/clock.h"
#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/geometry/rigid.h"

namespace nirtrack::sim {

using geometry::to_msg;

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

msg::RobotPose robot_pose_message(const SceneState& scene, int64_t stamp, double noise_mm,
                                  std::mt19937_64& rng, const Transform& flange_T_fixture) {
    msg::RobotPose pose;
    pose.header().stamp_ns(stamp);
    pose.header().frame_id("world");
    const bool flange = !flange_T_fixture.isApprox(Transform::Identity());
    pose.base_T_tool(to_msg(noisy_pose(scene.world_T_tool * flange_T_fixture.inverse(), noise_mm, rng),
                            "world", flange ? "tool/flange" : "tool/fixture"));
    return pose;
}

msg::OpticalTrackerPose tracker_pose_message(const SceneState& scene, const ScenarioOptions& s,
                                             double min_visibility, int64_t stamp, double rms_mm,
                                             std::mt19937_64& rng) {
    static const Transform tracker_T_world =
        geometry::look_at(kWorkCenter + Eigen::Vector3d(-300, 0, 600), kWorkCenter, {1, 0, 0}).inverse();
    msg::OpticalTrackerPose pose;
    pose.header().stamp_ns(stamp);
    pose.header().frame_id("optical_tracker");
    // Blood and tissue cover the tracker's markers too; a passing shaft hides them.
    const bool covered = s.occlusion_kind == "blood" || s.occlusion_kind == "tissue" ||
                         (scene.shaft_present && min_visibility < 0.5);
    pose.visible(!covered);
    if (!covered) {
        pose.tracker_T_tool(to_msg(noisy_pose(tracker_T_world * scene.world_T_tool, rms_mm, rng),
                                   "optical_tracker", "tool/fixture"));
        pose.rms_mm(rms_mm);
    }
    return pose;
}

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

OracleDepth::OracleDepth(const ScenarioOptions& s, const Rig& rig,
                         const msg::PlenopticDescription& description, double scale, double noise_mm)
    : s_(s),
      rig_(rig),
      renderer_(s, rig),
      noise_mm_(noise_mm),
      rng_(static_cast<uint64_t>(s.seed) * 31 + 17),
      noise_(0.0f, static_cast<float>(noise_mm)) {
    const double k = scale;
    const int w = std::max(1, static_cast<int>(std::lround(description.virtual_width_px() * k)));
    const int h = std::max(1, static_cast<int>(std::lround(description.virtual_height_px() * k)));
    depth_.header().frame_id("plenoptic");
    depth_.camera("plenoptic");
    depth_.width_px(static_cast<uint32_t>(w));
    depth_.height_px(static_cast<uint32_t>(h));
    depth_.fx_px(description.virtual_fx_px() * k);
    depth_.fy_px(description.virtual_fy_px() * k);
    depth_.cx_px((description.virtual_cx_px() + 0.5) * k - 0.5);
    depth_.cy_px((description.virtual_cy_px() + 0.5) * k - 0.5);
    depth_.depth_mm().resize(static_cast<size_t>(w) * h);
    depth_.confidence().assign(static_cast<size_t>(w) * h, 1.0f);
    depth_.intensity().resize(static_cast<size_t>(w) * h);
}

msg::DepthImage& OracleDepth::render(uint64_t n, double te_s, int64_t stamp) {
    const int64_t begin = realtime_ns();
    renderer_.render_depth(scene_at(s_, rig_, te_s), static_cast<int>(depth_.width_px()),
                           static_cast<int>(depth_.height_px()), depth_.fx_px(), depth_.fy_px(),
                           depth_.cx_px(), depth_.cy_px(), depth_.depth_mm().data(),
                           depth_.intensity().data());
    for (size_t i = 0; i < depth_.depth_mm().size(); ++i) {
        float& z = depth_.depth_mm()[i];
        if (std::isfinite(z)) {
            if (noise_mm_ > 0) z += noise_(rng_);
            depth_.confidence()[i] = 1.0f;
        } else {
            depth_.confidence()[i] = 0.0f;
        }
    }
    depth_.compute_ns(realtime_ns() - begin);
    depth_.source_seq(n);
    depth_.header().stamp_ns(stamp);
    return depth_;
}

}  // namespace nirtrack::sim
