// The registered error on synthetic runs with known answers: the robot's
// pose interpolated between its samples, a lag seen at arrival and not at
// exposure, a calibration offset seen as the bias (in the components'
// frame), the markers matched to their layout points whatever their ids, a
// glint matched to none, and the statistics against a hand computation.
#include "nirtrack/eval/registered.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace nirtrack::eval;

namespace {

constexpr int64_t kMs = 1'000'000;
constexpr double kPi = 3.14159265358979323846;

// The fixture moving along +x at speed mm/s while turning about z at 5 deg/s, sampled every 10 ms.
Eigen::Isometry3d fixture_at(double t_s, double speed) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(5.0 * kPi / 180.0 * t_s, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(400.0 + speed * t_s, -20.0, 180.0);
    return T;
}

PoseTrajectory robot(double seconds, double speed) {
    PoseTrajectory r;
    for (int64_t t = 0; t <= static_cast<int64_t>(seconds * 1000); t += 10)
        r.push_back({t * kMs, fixture_at(t / 1000.0, speed)});
    return r;
}

const std::vector<Eigen::Vector3d> kLayout = {{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4.5, 4, 0}};

// Each layout point measured exactly at the NIR frames (every 50 ms, exposure middles at 25 ms +
// k 50 ms), plus `offset` in the base frame, arriving `lag_ms` later; ids 10 + the point's index
// reversed, so that ids and points do not coincide.
std::map<uint32_t, TimedTrajectory> measured(double seconds, double speed, double lag_ms,
                                             const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
    std::map<uint32_t, TimedTrajectory> m;
    for (int64_t t = 25; t + 25 < static_cast<int64_t>(seconds * 1000); t += 50) {
        for (size_t k = 0; k < kLayout.size(); ++k) {
            const uint32_t id = 13 - static_cast<uint32_t>(k);
            const Eigen::Vector3d p = fixture_at(t / 1000.0, speed) * kLayout[k] + offset;
            m[id].exposure.push_back({t * kMs, p});
            m[id].arrival.push_back({t * kMs + static_cast<int64_t>(lag_ms * kMs), p});
        }
    }
    return m;
}

}  // namespace

TEST(Registered, ThePoseIsInterpolatedBetweenTheRobotsSamples) {
    const PoseTrajectory r = robot(2.0, 10.0);
    const auto p = pose_at(r, 1'234 * kMs);
    ASSERT_TRUE(p);
    const Eigen::Isometry3d truth = fixture_at(1.234, 10.0);
    EXPECT_NEAR((p->translation() - truth.translation()).norm(), 0.0, 1e-9);
    EXPECT_NEAR(Eigen::AngleAxisd(p->linear().transpose() * truth.linear()).angle(), 0.0, 1e-9);
    EXPECT_FALSE(pose_at(r, -1));           // before the first sample
    EXPECT_FALSE(pose_at(r, 2'001 * kMs));  // after the last
    PoseTrajectory gap = {{0, fixture_at(0, 10)}, {100 * kMs, fixture_at(0.1, 10)}};
    EXPECT_FALSE(pose_at(gap, 50 * kMs));  // a 100 ms dropout is not bridged
    EXPECT_TRUE(pose_at(gap, 50 * kMs, 200 * kMs));
}

TEST(Registered, ALagIsSeenAtArrivalAndNotAtExposure) {
    const double speed = 10.0, lag_ms = 40.0;
    const RegisteredReport rep =
        registered_report(measured(10.0, speed, lag_ms), robot(10.0, speed), kLayout, {});
    ASSERT_EQ(rep.rows.size(), 5u);  // the tool, then the four markers
    EXPECT_EQ(rep.rows[0].system, "NIR-3D tool");
    EXPECT_TRUE(rep.unmatched.empty());
    for (const RegisteredRow& row : rep.rows) {
        EXPECT_NEAR(row.at_exposure.stats.rmse, 0.0, 1e-6) << row.system;
        EXPECT_GT(row.at_exposure.stats.n, 190u);
    }
    // At arrival the robot has moved on by v * lag along +x (and the 5 deg/s turn moves the markers
    // by at most 6.1 mm * 0.0035 rad = 0.02 mm): the measurement is behind, bias -0.4 mm in x.
    const VectorErrorStats& tool = rep.rows[0].at_arrival.stats;
    EXPECT_NEAR(tool.bias.x(), -speed * lag_ms / 1000.0, 1e-3);
    EXPECT_NEAR(tool.bias.y(), 0.0, 1e-3);
    EXPECT_NEAR(tool.rmse, 0.4, 1e-3);
    EXPECT_LT(tool.spread_mm, 1e-3);
    for (size_t i = 1; i < rep.rows.size(); ++i) {
        EXPECT_NEAR(rep.rows[i].at_arrival.stats.rmse, 0.4, 0.025) << rep.rows[i].system;
        EXPECT_EQ(rep.rows[i].at_arrival.stats.gross, 0u);
    }
}

TEST(Registered, ACalibrationOffsetIsTheBiasInTheComponentsFrame) {
    const Eigen::Vector3d offset(0.3, 0.0, -0.2);
    // Components in a frame turned 90 degrees about z: x there is y of the base frame, negated.
    const Eigen::Matrix3d R = Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const RegisteredReport rep =
        registered_report(measured(5.0, 10.0, 0.0, offset), robot(5.0, 10.0), kLayout, {}, R);
    ASSERT_FALSE(rep.rows.empty());
    const VectorErrorStats& tool = rep.rows[0].at_exposure.stats;
    EXPECT_NEAR((tool.bias - R * offset).norm(), 0.0, 1e-6);
    EXPECT_NEAR(tool.rmse, offset.norm(), 1e-6);
    EXPECT_NEAR(tool.spread_mm, 0.0, 1e-6);  // a pure bias: nothing left once it is removed
}

TEST(Registered, MarkersAreMatchedToTheirLayoutPointsAndAGlintToNone) {
    auto m = measured(5.0, 10.0, 0.0);
    // A glint that stays 12 mm off the fixture's centre.
    for (int64_t t = 25; t < 4900; t += 50)
        m[99].exposure.push_back({t * kMs, fixture_at(t / 1000.0, 10.0) * Eigen::Vector3d(12, 0, 0)});
    m[99].arrival = m[99].exposure;
    const RegisteredReport rep = registered_report(m, robot(5.0, 10.0), kLayout, {});
    ASSERT_EQ(rep.unmatched, std::vector<uint32_t>{99});
    for (const RegisteredRow& row : rep.rows) {
        if (!row.id) continue;
        EXPECT_EQ(row.points.at(0), 13u - *row.id) << row.system;
        EXPECT_NEAR(row.median_mm, 0.0, 1e-6);
    }
    // Ids given by the fixture file: a wrong assignment is kept, and shows as the error.
    const RegisteredReport given =
        registered_report(m, robot(5.0, 10.0), kLayout, {{10, 0}, {11, 1}, {12, 2}, {13, 3}});
    bool wrong = false;
    for (const RegisteredRow& row : given.rows)
        if (row.id == 10u) wrong = row.at_exposure.stats.rmse > 8.0 && row.at_exposure.stats.gross > 0;
    EXPECT_TRUE(wrong);
    EXPECT_EQ(given.unmatched, std::vector<uint32_t>{99});
}

TEST(Registered, TheStatisticsAgreeWithAHandComputation) {
    // Errors 0.5, 1.5 along x and 1, 3 along y: bias (0.5, 1, 0).
    const std::vector<Eigen::Vector3d> e = {{0.5, 0, 0}, {1.5, 0, 0}, {0, 1, 0}, {0, 3, 0}};
    const VectorErrorStats s = vector_error_stats(e, 1.2);
    EXPECT_EQ(s.n, 4u);
    EXPECT_NEAR(s.bias.x(), 0.5, 1e-12);
    EXPECT_NEAR(s.bias.y(), 1.0, 1e-12);
    EXPECT_NEAR(s.rmse, std::sqrt((0.25 + 2.25 + 1 + 9) / 4.0), 1e-12);
    EXPECT_EQ(s.gross, 2u);  // 1.5 and 3
    EXPECT_NEAR(s.max, 3.0, 1e-12);
    EXPECT_NEAR(s.p95, 3.0, 1e-12);
    // sqrt(mean |e - bias|^2): |(0, -1)|^2 + |(1, -1)|^2 + |(-0.5, 0)|^2 + |(-0.5, 2)|^2 = 7.5
    EXPECT_NEAR(s.spread_mm, std::sqrt(7.5 / 4.0), 1e-12);
    EXPECT_EQ(vector_error_stats({}).n, 0u);
}
