#include "nirtrack/eval/recording_input.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#include <variant>

#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/geometry/rigid_fit.h"
#include "nirtrack/record/player.h"

namespace nirtrack::eval {

namespace {

Eigen::Vector3d vec(const msg::Vector3& v) {
    return {v.x(), v.y(), v.z()};
}

void sort_by_time(Trajectory& t) {
    std::stable_sort(t.begin(), t.end(), [](const Sample& a, const Sample& b) { return a.t_ns < b.t_ns; });
}

}  // namespace

Result<RecordingData> read_recording(const std::string& path, const InputOptions& o) {
    record::Player player;
    Status s = player.open(path);
    if (!s) return Result<RecordingData>(s);
    bool have_markers = false;
    std::vector<std::string> topics;
    for (const auto& t : player.topics()) {
        if (t.dds_topic == "tracking/markers") have_markers = true;
        if (t.dds_topic == "tracking/markers" || t.dds_topic == "sim/robot" ||
            t.dds_topic == "sim/optical_tracker" || t.dds_topic == "system/status" ||
            t.dds_topic == "calibration/registration")
            topics.push_back(t.dds_topic);
    }
    if (!have_markers) return Result<RecordingData>::error(path + ": no tracking/markers in the recording");
    record::PlayOptions po;
    po.rate = 0;
    po.topics = topics;

    RecordingData out;
    struct Frame {
        int64_t arrival, exposure;
        std::map<uint32_t, Eigen::Vector3d> markers;       // NIR frame
        std::map<uint32_t, Eigen::Vector3d> markers_base;  // base frame, where the tracker gave it
    };
    std::vector<Eigen::Vector3d> pair_nir, pair_base;
    std::vector<Frame> frames;
    std::map<uint32_t, uint64_t> id_counts;
    const int64_t skip_ns = static_cast<int64_t>(o.skip_s * 1e9);
    int64_t first_exposure = 0, first_evaluated = 0;
    int64_t last_exposure = 0;
    std::vector<std::pair<int64_t, Eigen::Isometry3d>> robot_poses;
    bool robot_flange = false;
    const int64_t robot_clock_offset_ns = std::llround(o.robot_clock_offset_ms * 1e6);
    std::optional<Eigen::Isometry3d> flange_T_fixture;  // from the recording, else the option's
    auto played = player.play(
        po,
        [&](const record::DecodedSample& d, uint64_t log_time) {
            if (const auto* m = std::get_if<msg::MarkerArray>(&d.sample)) {
                const int64_t stamp = m->header().stamp_ns();
                if (first_exposure == 0) first_exposure = stamp;
                last_exposure = std::max(last_exposure, stamp);
                if (stamp < first_exposure + skip_ns) return;
                if (first_evaluated == 0) first_evaluated = stamp;
                // The positions' own time: the exposure middle, or where the tracker
                // predicted them to (track.predict_to_publish).
                const int64_t own =
                    m->predicted_stamp_ns() != 0 ? static_cast<int64_t>(m->predicted_stamp_ns()) : stamp;
                Frame f{static_cast<int64_t>(log_time), own, {}, {}};
                bool all_3d = true, any_tracking = false;
                for (const auto& mk : m->markers()) {
                    const char* src = to_string(mk.depth_source());
                    ++out.depth_sources[src];
                    const bool measured3d =
                        mk.depth_source() == msg::DEPTH_FULL_3D || mk.depth_source() == msg::DEPTH_HYBRID;
                    RecordingData::MarkerSummary& sum = out.marker_summary[mk.id()];
                    ++sum.frames;
                    if (mk.state() == msg::MARKER_TRACKING) {
                        any_tracking = true;
                        ++sum.tracking;
                        sum.peak_sum += mk.peak_intensity();
                        sum.mean_sum += mk.mean_intensity();
                        if (measured3d) ++sum.with_3d;
                        if (!measured3d) all_3d = false;
                    }
                    const bool usable = o.include_predicted
                                            ? mk.depth_source() != msg::DEPTH_NONE
                                            : measured3d && mk.state() == msg::MARKER_TRACKING;
                    if (!usable) continue;
                    f.markers[mk.id()] = vec(mk.position_nir_mm());
                    if (mk.base_valid()) {
                        f.markers_base[mk.id()] = vec(mk.position_base_mm());
                        if (pair_nir.size() < 4000) {
                            pair_nir.push_back(vec(mk.position_nir_mm()));
                            pair_base.push_back(vec(mk.position_base_mm()));
                        }
                    }
                    ++id_counts[mk.id()];
                }
                ++out.marker_frames;
                if (all_3d && any_tracking) ++out.frames_all_3d;
                out.latency_ms.push_back((static_cast<double>(log_time) - static_cast<double>(stamp)) / 1e6);
                frames.push_back(std::move(f));
            } else if (const auto* r = std::get_if<msg::RobotPose>(&d.sample)) {
                robot_poses.emplace_back(r->header().stamp_ns() - robot_clock_offset_ns,
                                         geometry::from_msg(r->base_T_tool()));
                if (r->base_T_tool().child_frame().to_string() == "tool/flange") robot_flange = true;
            } else if (const auto* g = std::get_if<msg::Registration>(&d.sample)) {
                if (g->name().to_string() == "flange_T_fixture")
                    flange_T_fixture = geometry::from_msg(g->transform());
            } else if (const auto* st = std::get_if<msg::ServiceStatus>(&d.sample)) {
                const std::string instance = st->instance().to_string();
                const std::string name = instance.empty() ? st->service().to_string() : instance;
                if (std::isfinite(st->latency_p50_ms()) && st->latency_p50_ms() > 0) {
                    out.service_latency_p50_ms[name] = st->latency_p50_ms();
                }
            } else if (const auto* p = std::get_if<msg::OpticalTrackerPose>(&d.sample)) {
                ++out.optical_frames;
                if (!p->visible()) return;
                ++out.optical_visible;
                out.optical.push_back({p->header().stamp_ns(), vec(p->tracker_T_tool().translation_mm())});
            }
        },
        [](const record::PlayTime&) { return true; });
    if (!played) return Result<RecordingData>(played.status().with_context(path));
    if (frames.empty())
        return Result<RecordingData>::error(path + ": no marker frame after the first " +
                                            std::to_string(o.skip_s) + " s");
    out.duration_s = (last_exposure - first_exposure) / 1e9;
    out.evaluated_s = (last_exposure - first_evaluated) / 1e9;

    // The tool: the most frequently measured ids.
    std::vector<std::pair<uint64_t, uint32_t>> by_count;
    for (const auto& [id, n] : id_counts) by_count.push_back({n, id});
    std::sort(by_count.rbegin(), by_count.rend());
    const size_t want = o.tool_markers ? o.tool_markers : std::min<size_t>(4, by_count.size());
    for (size_t i = 0; i < std::min(want, by_count.size()); ++i) out.tool_ids.push_back(by_count[i].second);
    std::sort(out.tool_ids.begin(), out.tool_ids.end());

    bool all_base = !pair_nir.empty();
    for (const Frame& f : frames) all_base = all_base && f.markers_base.size() == f.markers.size();
    if (o.frame == "base" && !all_base)
        return Result<RecordingData>::error(path +
                                            ": the tracker did not publish every position in the base frame "
                                            "(no world_T_nir calibration?); use --frame nir");
    const bool use_base = o.frame == "base" || (o.frame == "auto" && all_base);
    out.frame = use_base ? "base" : "nir";
    if (use_base) {
        // nir_R_base from the tracker's own pairs (base = world_T_nir * nir, exactly).
        const geometry::RigidFit fit = geometry::fit_rigid(pair_base, pair_nir);
        if (!fit.valid) {
            return Result<RecordingData>::error(
                path + ": cannot recover the base frame's rotation from the published positions (" +
                fit.why_invalid + "); use --frame nir");
        }
        out.nir_R_measured = fit.pose.linear();
    }
    for (Frame& f : frames) {
        if (use_base) f.markers = f.markers_base;
        for (const auto& [id, p] : f.markers) {
            out.markers[id].arrival.push_back({f.arrival, p});
            out.markers[id].exposure.push_back({f.exposure, p});
        }
        if (out.tool_ids.empty()) continue;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        bool all = true;
        for (uint32_t id : out.tool_ids) {
            auto it = f.markers.find(id);
            if (it == f.markers.end()) {
                all = false;
                break;
            }
            sum += it->second;
        }
        if (!all) continue;
        const Eigen::Vector3d c = sum / static_cast<double>(out.tool_ids.size());
        out.tool.arrival.push_back({f.arrival, c});
        out.tool.exposure.push_back({f.exposure, c});
        ++out.tool_frames;
    }
    // The robot's reference point: the fixture's origin, through the calibrated flange offset when
    // the robot reports its flange.
    if (!flange_T_fixture) flange_T_fixture = o.flange_T_fixture;
    const Eigen::Isometry3d X = flange_T_fixture.value_or(Eigen::Isometry3d::Identity());
    out.robot_reference = !robot_flange      ? "fixture"
                          : flange_T_fixture ? "flange + flange_T_fixture"
                                             : "flange, no flange_T_fixture";
    for (const auto& [stamp, base_T_tool] : robot_poses) {
        const Eigen::Isometry3d base_T_fixture = robot_flange ? base_T_tool * X : base_T_tool;
        out.robot.push_back({stamp, base_T_fixture.translation()});
        out.robot_poses.push_back({stamp, base_T_fixture});
    }
    std::stable_sort(out.robot_poses.begin(), out.robot_poses.end(),
                     [](const PoseSample& a, const PoseSample& b) { return a.t_ns < b.t_ns; });
    for (auto* t : {&out.tool.arrival, &out.tool.exposure, &out.robot, &out.optical}) sort_by_time(*t);
    for (auto& [id, t] : out.markers) {
        sort_by_time(t.arrival);
        sort_by_time(t.exposure);
    }
    return out;
}

}  // namespace nirtrack::eval
