#include "nirtrack/eval/registered.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace nirtrack::eval {

std::optional<Eigen::Isometry3d> pose_at(const PoseTrajectory& robot, int64_t t, int64_t max_gap_ns) {
    if (robot.empty() || t < robot.front().t_ns || t > robot.back().t_ns) return std::nullopt;
    auto it = std::lower_bound(robot.begin(), robot.end(), t,
                               [](const PoseSample& s, int64_t v) { return s.t_ns < v; });
    if (it->t_ns == t) return it->base_T_fixture;
    const PoseSample& b = *it;
    const PoseSample& a = *(it - 1);
    if (b.t_ns - a.t_ns > max_gap_ns) return std::nullopt;
    const double u = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
    const Eigen::Quaterniond qa(a.base_T_fixture.linear()), qb(b.base_T_fixture.linear());
    out.linear() = qa.slerp(u, qb).toRotationMatrix();
    out.translation() = (1.0 - u) * a.base_T_fixture.translation() + u * b.base_T_fixture.translation();
    return out;
}

namespace {

// The median distance of a marker's samples (at most about 400, evenly taken) to where the robot puts
// `point`; infinite where the robot has no pose for any of them.
double median_distance(const Trajectory& t, const PoseTrajectory& robot, const Eigen::Vector3d& point) {
    const size_t step = std::max<size_t>(1, t.size() / 400);
    std::vector<double> d;
    for (size_t s = 0; s < t.size(); s += step)
        if (const auto pose = pose_at(robot, t[s].t_ns)) d.push_back((t[s].p - *pose * point).norm());
    return d.empty() ? std::numeric_limits<double>::infinity() : percentile(std::move(d), 0.5);
}

}  // namespace

VectorErrorStats vector_error_stats(const std::vector<Eigen::Vector3d>& e, double gross_mm) {
    VectorErrorStats s;
    s.n = e.size();
    if (e.empty()) return s;
    const double n = static_cast<double>(e.size());
    std::vector<double> norms;
    norms.reserve(e.size());
    double sq = 0.0;
    for (const Eigen::Vector3d& v : e) {
        s.bias += v;
        const double d = v.norm();
        norms.push_back(d);
        sq += d * d;
        s.max = std::max(s.max, d);
        if (d > gross_mm) ++s.gross;
    }
    s.bias /= n;
    s.rmse = std::sqrt(sq / n);
    Eigen::Vector3d var = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& v : e) var += (v - s.bias).cwiseAbs2();
    s.spread_mm = std::sqrt(var.sum() / n);
    if (e.size() > 1) s.spread = (var / (n - 1.0)).cwiseSqrt();
    s.p95 = percentile(std::move(norms), 0.95);
    return s;
}

LayoutMatch match_layout(const std::map<uint32_t, Trajectory>& markers, const PoseTrajectory& robot,
                         const std::vector<Eigen::Vector3d>& layout, double max_median_mm) {
    LayoutMatch out;
    std::vector<uint32_t> ids;
    for (const auto& [id, t] : markers) ids.push_back(id);
    const size_t n = ids.size(), m = layout.size();
    if (n == 0 || m == 0) return out;
    // cost[i][k]: the median distance of marker i to layout point k.
    std::vector<std::vector<double>> cost(n, std::vector<double>(m));
    for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < m; ++k) cost[i][k] = median_distance(markers.at(ids[i]), robot, layout[k]);
    // The cheapest assignment of layout points to markers (each point at most one marker): every
    // permutation while that is cheap (9! of them), else the closest pair first.
    std::vector<int> best(n, -1);
    if (m <= 8 && n <= 9) {
        // Every injective choice of markers for the points: permute the points, pad with "none".
        std::vector<int> perm(std::max(n, m));
        std::iota(perm.begin(), perm.end(), 0);  // perm[i] >= m: marker i gets no point
        double best_cost = std::numeric_limits<double>::infinity();
        size_t best_matched = 0;
        do {
            double c = 0.0;
            size_t matched = 0;
            for (size_t i = 0; i < n; ++i) {
                const int k = perm[i];
                if (k >= static_cast<int>(m) || cost[i][k] > max_median_mm) continue;
                c += cost[i][k];
                ++matched;
            }
            if (matched > best_matched || (matched == best_matched && c < best_cost)) {
                best_matched = matched;
                best_cost = c;
                for (size_t i = 0; i < n; ++i)
                    best[i] =
                        perm[i] < static_cast<int>(m) && cost[i][perm[i]] <= max_median_mm ? perm[i] : -1;
            }
        } while (std::next_permutation(perm.begin(), perm.end()));
    } else {
        std::vector<bool> used(m, false);
        for (;;) {
            double c = max_median_mm;
            int bi = -1, bk = -1;
            for (size_t i = 0; i < n; ++i)
                for (size_t k = 0; k < m; ++k)
                    if (best[i] < 0 && !used[k] && cost[i][k] <= c) {
                        c = cost[i][k];
                        bi = static_cast<int>(i);
                        bk = static_cast<int>(k);
                    }
            if (bi < 0) break;
            best[bi] = bk;
            used[bk] = true;
        }
    }
    for (size_t i = 0; i < n; ++i) {
        if (best[i] < 0) {
            out.unmatched.push_back(ids[i]);
            continue;
        }
        out.point_of_id[ids[i]] = static_cast<size_t>(best[i]);
        out.median_mm[ids[i]] = cost[i][best[i]];
    }
    return out;
}

RegisteredErrors registered_errors(const Trajectory& measured, const PoseTrajectory& robot,
                                   const Eigen::Vector3d& point, const Eigen::Matrix3d& components_R_base,
                                   double gross_mm, int64_t max_gap_ns) {
    RegisteredErrors out;
    std::vector<Eigen::Vector3d> e;
    e.reserve(measured.size());
    for (const Sample& s : measured) {
        const auto pose = pose_at(robot, s.t_ns, max_gap_ns);
        if (!pose) continue;
        const Eigen::Vector3d reference = *pose * point;
        const Eigen::Vector3d err = components_R_base * (s.p - reference);
        e.push_back(err);
        out.samples.push_back({s.t_ns, s.p, reference, err});
    }
    out.stats = vector_error_stats(e, gross_mm);
    return out;
}

Trajectory average_where_all(const std::map<uint32_t, Trajectory>& markers,
                             const std::vector<uint32_t>& ids) {
    Trajectory out;
    if (ids.empty()) return out;
    std::map<int64_t, std::pair<Eigen::Vector3d, size_t>> by_time;
    for (uint32_t id : ids) {
        auto it = markers.find(id);
        if (it == markers.end()) return out;
        for (const Sample& s : it->second) {
            auto& [sum, count] = by_time.try_emplace(s.t_ns, Eigen::Vector3d::Zero(), 0).first->second;
            sum += s.p;
            ++count;
        }
    }
    for (const auto& [t, v] : by_time)
        if (v.second == ids.size()) out.push_back({t, v.first / static_cast<double>(ids.size())});
    return out;
}

RegisteredReport registered_report(const std::map<uint32_t, TimedTrajectory>& markers,
                                   const PoseTrajectory& robot, const std::vector<Eigen::Vector3d>& layout,
                                   const std::map<uint32_t, size_t>& ids_given, const Eigen::Matrix3d& R,
                                   double gross_mm, double max_median_mm) {
    RegisteredReport out;
    std::map<uint32_t, Trajectory> own, arrival;
    for (const auto& [id, t] : markers) {
        own[id] = t.exposure;
        arrival[id] = t.arrival;
    }
    LayoutMatch match;
    if (ids_given.empty()) {
        match = match_layout(own, robot, layout, max_median_mm);
    } else {
        for (const auto& [id, t] : own) {
            auto it = ids_given.find(id);
            if (it == ids_given.end() || it->second >= layout.size()) {
                match.unmatched.push_back(id);
                continue;
            }
            match.point_of_id[id] = it->second;
            match.median_mm[id] = median_distance(t, robot, layout[it->second]);
        }
    }
    out.unmatched = match.unmatched;
    std::vector<uint32_t> ids;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    RegisteredRow tool{"NIR-3D tool", std::nullopt, {}, 0.0, {}, {}};
    for (const auto& [id, k] : match.point_of_id) {
        ids.push_back(id);
        centre += layout[k];
        tool.points.push_back(k);
    }
    if (ids.size() >= 2) {
        centre /= static_cast<double>(ids.size());
        tool.at_exposure = registered_errors(average_where_all(own, ids), robot, centre, R, gross_mm);
        tool.at_arrival = registered_errors(average_where_all(arrival, ids), robot, centre, R, gross_mm);
        out.rows.push_back(std::move(tool));
    }
    for (const auto& [id, k] : match.point_of_id) {
        RegisteredRow r{"marker " + std::to_string(id), id, {k}, match.median_mm[id], {}, {}};
        r.at_exposure = registered_errors(own[id], robot, layout[k], R, gross_mm);
        r.at_arrival = registered_errors(arrival[id], robot, layout[k], R, gross_mm);
        out.rows.push_back(std::move(r));
    }
    return out;
}

}  // namespace nirtrack::eval
