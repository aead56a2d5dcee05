// The paper's metrics on synthetic trajectories with known answers: a
// constant lag at a constant speed, a known rigid misalignment (recovered by
// the rough alignment and ICP), the one-sided confidence bound against a hand
// computation, the spatial error, and a static trajectory.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "nirtrack/eval/metrics.h"

using namespace nirtrack::eval;

namespace {

// The paper's path: four diagonal lines through a 50 x 50 x 30 mm volume, at
// `speed` mm/s, sampled every `dt_ms` (robot: 10 ms).
// The point `along` mm along the path.
Eigen::Vector3d zigzag_point(double along) {
    const Eigen::Vector3d corners[] = {{0, 0, 0}, {50, 50, 30}, {50, 0, 0}, {0, 50, 30}, {0, 0, 0}};
    double left = along;
    for (int k = 0; k < 4 * 100; ++k) {
        const Eigen::Vector3d a = corners[k % 4], b = corners[k % 4 + 1];
        const double len = (b - a).norm();
        if (left <= len) return a + (b - a) * (left / len);
        left -= len;
    }
    return corners[0];
}

// Sampled every `dt_ms` from `first_s` on (the path starts at t0).
Trajectory zigzag(double speed, double dt_ms, double seconds, int64_t t0 = 1'000'000'000,
                  double first_s = 0.0) {
    Trajectory t;
    for (double s = first_s; s <= seconds; s += dt_ms / 1000.0)
        t.push_back({t0 + static_cast<int64_t>(std::llround(s * 1e9)), zigzag_point(speed * s)});
    return t;
}

Trajectory shifted_in_time(const Trajectory& ref, int64_t lag_ns, double dt_ms) {
    // What a system with a constant lag reports: the position at t, stamped t + lag.
    Trajectory out;
    const size_t step = static_cast<size_t>(std::llround(dt_ms / 10.0));
    for (size_t i = 0; i < ref.size(); i += step) out.push_back({ref[i].t_ns + lag_ns, ref[i].p});
    return out;
}

}  // namespace

TEST(Metrics, ConstantLagGivesSpeedTimesLag) {
    const Trajectory robot = zigzag(10.0, 10.0, 40.0);                      // 10 mm/s, 100 Hz
    const Trajectory measured = shifted_in_time(robot, 100'000'000, 50.0);  // 100 ms late, 20 Hz
    AlignOptions o;
    o.icp = false;  // the rough alignment would absorb part of a lag along one line; the path has four
    auto e = evaluate(measured, robot, o);
    ASSERT_TRUE(e) << e.message();
    EXPECT_NEAR(e->norm.rmse, 10.0 * 0.1, 0.05);  // s * tau = 1 mm
    EXPECT_LT(e->spatial.rmse, 0.15);             // along the path: almost no spatial error
}

TEST(Metrics, LagErrorWithIcpStaysNearSpeedTimesLag) {
    const Trajectory robot = zigzag(10.0, 10.0, 40.0);
    const Trajectory measured = shifted_in_time(robot, 50'000'000, 50.0);
    auto e = evaluate(measured, robot);
    ASSERT_TRUE(e) << e.message();
    EXPECT_NEAR(e->norm.rmse, 0.5, 0.1);
    EXPECT_TRUE(e->alignment.icp_converged);
}

TEST(Metrics, IcpRecoversAKnownRigidMisalignment) {
    const Trajectory robot = zigzag(5.0, 10.0, 60.0);
    Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
    truth.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
    truth.translation() = Eigen::Vector3d(120, -40, 210);  // measured = truth * reference
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 0.2);
    Trajectory measured;
    for (size_t i = 0; i < robot.size(); i += 5) {
        const Eigen::Vector3d n(noise(rng), noise(rng), noise(rng));
        measured.push_back({robot[i].t_ns, truth * robot[i].p + n});
    }
    auto al = align_to_reference(measured, robot);
    ASSERT_TRUE(al) << al.message();
    const Eigen::Isometry3d est = al->reference_T_measured;
    const Eigen::Isometry3d err = est * truth;  // identity if recovered
    EXPECT_LT(err.translation().norm(), 0.2);
    EXPECT_LT(Eigen::AngleAxisd(err.rotation()).angle(), 0.005);
    EXPECT_EQ(al->method, "umeyama+icp");
    auto e = evaluate(measured, robot);
    ASSERT_TRUE(e);
    EXPECT_NEAR(e->norm.rmse, 0.2 * std::sqrt(3.0), 0.05);  // only the noise remains
}

TEST(Metrics, IcpAloneFixesAWrongStart) {
    const Trajectory robot = zigzag(5.0, 10.0, 60.0);
    std::vector<Eigen::Vector3d> target, source;
    for (const auto& s : robot) target.push_back(s.p);
    Eigen::Isometry3d off = Eigen::Isometry3d::Identity();
    off.rotate(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ()));
    off.translation() = Eigen::Vector3d(1.0, -0.5, 0.7);
    for (size_t i = 0; i < robot.size(); i += 4) source.push_back(off * robot[i].p);
    double fitness = 0;
    bool converged = false;
    AlignOptions o;
    auto t = icp_refine(source, target, Eigen::Isometry3d::Identity(), o, &fitness, &converged);
    ASSERT_TRUE(t) << t.message();
    const Eigen::Isometry3d err = t.value() * off;
    EXPECT_LT(err.translation().norm(), 0.05);
    EXPECT_TRUE(converged);
    EXPECT_LT(fitness, 0.05);
}

TEST(Metrics, ConfidenceBoundMatchesAHandComputation) {
    // e = 1, 2, 3, 4, 5: mean 3, sample std sqrt(2.5), t(0.95, 4) = 2.132
    const ErrorStats s = error_stats({1, 2, 3, 4, 5});
    EXPECT_EQ(s.n, 5u);
    EXPECT_DOUBLE_EQ(s.mean, 3.0);
    EXPECT_NEAR(s.std, std::sqrt(2.5), 1e-12);
    EXPECT_NEAR(s.rmse, std::sqrt(55.0 / 5.0), 1e-12);
    EXPECT_NEAR(s.ci95, 3.0 + 2.132 * std::sqrt(2.5) / std::sqrt(5.0), 1e-9);  // 4.5075
    EXPECT_DOUBLE_EQ(s.max, 5.0);
    EXPECT_NEAR(student_t95(1000), 1.645, 1e-9);
    EXPECT_NEAR(student_t95(10), 1.812, 1e-9);
}

TEST(Metrics, SpatialErrorIsTheDistanceToThePath) {
    Trajectory path = {{0, {0, 0, 0}}, {1, {10, 0, 0}}, {2, {10, 10, 0}}};
    EXPECT_NEAR((closest_on_path(path, {5, 2, 0}) - Eigen::Vector3d(5, 0, 0)).norm(), 0.0, 1e-12);
    EXPECT_NEAR((closest_on_path(path, {12, 5, 1}) - Eigen::Vector3d(10, 5, 0)).norm(), 0.0, 1e-12);
    EXPECT_NEAR((closest_on_path(path, {-3, -4, 0}) - Eigen::Vector3d(0, 0, 0)).norm(), 0.0, 1e-12);
    EXPECT_EQ(closest_in_time(path, 0).p.x(), 0);
    EXPECT_EQ(closest_in_time(path, 2).p.y(), 10);
    EXPECT_EQ(closest_in_time(path, 99).p.y(), 10);
}

TEST(Metrics, AStaticTrajectoryIsAlignedByTranslation) {
    Trajectory robot, measured;
    std::mt19937 rng(1);
    std::normal_distribution<double> noise(0.0, 0.1);
    for (int i = 0; i < 400; ++i) {
        robot.push_back({i * 10'000'000LL, {500, 0, 200}});
        if (i % 5 == 0)
            measured.push_back({i * 10'000'000LL, Eigen::Vector3d(3, 4, 190) +
                                                      Eigen::Vector3d(noise(rng), noise(rng), noise(rng))});
    }
    auto e = evaluate(measured, robot);
    ASSERT_TRUE(e) << e.message();
    EXPECT_TRUE(e->alignment.translation_only);
    EXPECT_NEAR(e->norm.rmse, 0.1 * std::sqrt(3.0), 0.05);
}

TEST(Metrics, APathAlongOneLineIsAlignedByTranslation) {
    // 1 mm/s for 20 s: one straight piece of the path; ICP could slide along it and hide lag.
    const Trajectory robot = zigzag(1.0, 10.0, 20.0);
    const Trajectory measured = shifted_in_time(robot, 500'000'000, 50.0);  // 0.5 s late: 0.5 mm
    Trajectory moved;
    for (const auto& s : measured) moved.push_back({s.t_ns, s.p + Eigen::Vector3d(3, -2, 1)});
    auto e = evaluate(moved, robot);
    ASSERT_TRUE(e) << e.message();
    EXPECT_TRUE(e->alignment.translation_only);
    EXPECT_EQ(e->alignment.method, "translation across the line");
    // the offset across the line is removed, the lag along it is kept: s * tau = 0.5 mm behind
    // (-dir), plus the along-line part of the offset, (3, -2, 1) . (50, 50, 30)/|.| = 1.04 mm
    const Eigen::Vector3d dir = Eigen::Vector3d(50, 50, 30).normalized();
    EXPECT_NEAR(e->norm.rmse, std::abs(-0.5 + Eigen::Vector3d(3, -2, 1).dot(dir)), 0.02);
    Trajectory unmoved = measured;  // no offset: exactly the lag
    auto lag_only = evaluate(unmoved, robot);
    ASSERT_TRUE(lag_only);
    EXPECT_NEAR(lag_only->norm.rmse, 0.5, 0.02);
    // The offset from the robot's point unknown (a single marker; nirtrack-eval
    // --tool-offset-unknown): shifted along the line too. The offset is gone,
    // and with it the lag, which along a line looks the same.
    AlignOptions unknown;
    unknown.keep_along_line = false;
    auto free = evaluate(moved, robot, unknown);
    ASSERT_TRUE(free) << free.message();
    EXPECT_EQ(free->alignment.method, "translation (path along a line)");
    EXPECT_LT(free->norm.rmse, 0.02);
}

TEST(Metrics, ComponentsCanBeGivenInAnotherFrame) {
    const Trajectory robot = zigzag(10.0, 10.0, 40.0);
    Trajectory measured;
    for (size_t i = 0; i < robot.size(); i += 5)
        measured.push_back({robot[i].t_ns, robot[i].p + Eigen::Vector3d(0, 0, 0.5)});
    Eigen::Matrix3d swap;  // x <-> z
    swap << 0, 0, 1, 0, 1, 0, 1, 0, 0;
    AlignOptions none;
    none.icp = false;
    auto plain = evaluate(measured, robot, none);
    auto swapped = evaluate(measured, robot, none, 50'000'000, swap);
    ASSERT_TRUE(plain && swapped);
    EXPECT_NEAR(plain->x.rmse, swapped->z.rmse, 1e-9);
    EXPECT_NEAR(plain->z.rmse, swapped->x.rmse, 1e-9);
    EXPECT_NEAR(plain->norm.rmse, swapped->norm.rmse, 1e-9);
}

TEST(Metrics, BadInputIsAnError) {
    Trajectory robot = zigzag(10, 10, 5);
    EXPECT_FALSE(evaluate({}, robot));
    Trajectory late;
    for (int i = 0; i < 10; ++i) late.push_back({robot.back().t_ns + 10'000'000'000LL + i, {0, 0, 0}});
    auto e = evaluate(late, robot);
    ASSERT_FALSE(e);
    EXPECT_NE(e.message().find("overlap in time"), std::string::npos) << e.message();
}

// A measurement without any error, stamped halfway between the robot's
// samples (the bench's cameras: exposure middles at 25, 75, ... ms, the
// robot at 0, 10, 20, ... ms), against a robot with 0.05 mm of white noise:
// its RMSE is the reference's floor, noise and sampling (v * 5 ms), and the
// floor estimated from the robot's samples alone says so.
TEST(Metrics, APerfectMeasurementScoresTheReferencesFloor) {
    const double speed = 10.0, noise_mm = 0.05;
    const Trajectory truth = zigzag(speed, 10.0, 40.0);
    Trajectory robot = truth;
    std::mt19937_64 rng(11);
    std::normal_distribution<double> n(0.0, noise_mm / std::sqrt(3.0));
    for (Sample& s : robot) s.p += Eigen::Vector3d(n(rng), n(rng), n(rng));
    EXPECT_NEAR(reference_noise_mm(robot), noise_mm, 0.005);
    EXPECT_NEAR(reference_noise_mm(truth), 0.0, 1e-6);  // a smooth path has no noise, corners included

    const Trajectory between =
        zigzag(speed, 50.0, 39.0, 1'000'000'000, 0.025);  // exact, 5 ms off the robot's
    AlignOptions o;
    o.icp = false;
    auto e = evaluate(between, robot, o);
    ASSERT_TRUE(e) << e.message();
    const double sampling = speed * 0.005;  // 0.05 mm
    EXPECT_NEAR(e->floor.noise_mm, noise_mm, 0.005);
    EXPECT_NEAR(e->floor.sampling_mm, sampling, 0.003);
    EXPECT_NEAR(e->floor.floor_mm, std::hypot(noise_mm, sampling), 0.006);
    EXPECT_NEAR(e->norm.rmse, e->floor.floor_mm, 0.006);

    // On the robot's own sample times the sampling term vanishes.
    const Trajectory on_grid = zigzag(speed, 50.0, 39.0);
    auto g = evaluate(on_grid, robot, o);
    ASSERT_TRUE(g) << g.message();
    EXPECT_NEAR(g->floor.sampling_mm, 0.0, 1e-4);
    EXPECT_NEAR(g->norm.rmse, noise_mm, 0.006);
}
