// The 3D filter of a marker: depth late, out of order, gated; gaps; hidden markers.
#include "nirtrack/track/fusion3d.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "nirtrack/track/assignment.h"
#include "nirtrack/track/background_model.h"
#include "nirtrack/track/blob_detector.h"
#include "nirtrack/track/depth_index.h"
#include "nirtrack/track/motion_imm.h"
#include "nirtrack/track/reidentify.h"
#include "nirtrack/track/tool_fit.h"
#include "nirtrack/track/tracker2d.h"
#include "test_image.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

namespace {
FusionParams fusion_params() {
    FusionParams p;
    p.fx = p.fy = 2900;
    p.cx = 1024;
    p.cy = 544;
    return p;
}
Eigen::Vector2d project(const FusionParams& p, const Eigen::Vector3d& x) {
    return {p.fx * x.x() / x.z() + p.cx, p.fy * x.y() / x.z() + p.cy};
}
}  // namespace

TEST(Fusion3D, NoPositionBeforeDepthThenExact) {
    const FusionParams p = fusion_params();
    MarkerFilter3D f(p);
    const Eigen::Vector3d pos(5, -3, 250);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.01;
    for (int k = 0; k < 5; ++k) f.add_frame(k * 50'000'000LL, project(p, pos), R);
    EXPECT_FALSE(f.estimate().valid);
    ASSERT_TRUE(f.add_depth(100'000'000, 250.0, 0.3));
    const Estimate3D e = f.estimate();
    ASSERT_TRUE(e.valid);
    EXPECT_NEAR((e.position_mm - pos).norm(), 0, 0.05);
    EXPECT_EQ(e.depth_stamp_ns, 100'000'000);
}

TEST(Fusion3D, LateDepthRemovesLag) {
    // The marker moves at 10 mm/s along x and z; depth frames at 5 Hz arrive
    // 200 ms late. The estimate at each NIR stamp must follow the true path
    // (the paper's hybrid 2D/3D held a stale z).
    const FusionParams p = fusion_params();
    MarkerFilter3D f(p);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> n(0, 0.05);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
    auto truth = [](double t) { return Eigen::Vector3d(-10 + 10 * t, 2, 240 + 10 * t); };
    double worst = 0, worst_z_hold = 0;
    std::vector<int64_t> pending;
    for (int k = 0; k <= 60; ++k) {
        const int64_t stamp = k * 50'000'000LL;
        const double t = stamp * 1e-9;
        f.add_frame(stamp, project(p, truth(t)) + Eigen::Vector2d(n(rng), n(rng)), R);
        if (k % 4 == 0) pending.push_back(stamp);
        // Depth of the frame 4 NIR frames back arrives now (200 ms late).
        if (!pending.empty() && pending.front() + 200'000'000 <= stamp) {
            const int64_t d = pending.front();
            pending.erase(pending.begin());
            ASSERT_TRUE(f.add_depth(d, truth(d * 1e-9).z() + n(rng), 0.3));
        }
        if (k >= 20) {
            const Estimate3D e = f.estimate();
            ASSERT_TRUE(e.valid);
            worst = std::max(worst, (e.position_mm - truth(t)).norm());
            worst_z_hold =
                std::max(worst_z_hold, std::abs(truth(t).z() - truth((e.depth_stamp_ns) * 1e-9).z()));
        }
    }
    EXPECT_LT(worst, 0.6);         // fused estimate at the frame's own time
    EXPECT_GT(worst_z_hold, 3.0);  // what holding the last depth would have cost
}

TEST(Fusion3D, GapsPredictAndDepthMayArriveOutOfOrder) {
    FusionParams p = fusion_params();
    p.unseen_velocity_tau_s = 0;  // pure constant-velocity prediction through the gap
    MarkerFilter3D f(p);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
    auto truth = [](double t) { return Eigen::Vector3d(5 * t, 0, 250); };
    for (int k = 0; k <= 40; ++k) {
        const int64_t s = k * 50'000'000LL;
        const bool seen = k < 20 || k > 26;  // 7 frames occluded
        f.add_frame(s, seen ? std::optional<Eigen::Vector2d>(project(p, truth(s * 1e-9))) : std::nullopt, R);
        if (k == 12) {
            EXPECT_TRUE(f.add_depth(400'000'000, 250, 0.3));
            EXPECT_TRUE(f.add_depth(200'000'000, 250, 0.3));  // older than the one before
        }
        if (k == 24) {
            EXPECT_FALSE(f.add_depth(1'150'000'000, 250, 0.3));
        }  // marker hidden at that time: no (u,v)
        if (k > 20 && k <= 26) {
            EXPECT_NEAR((f.estimate().position_mm - truth(s * 1e-9)).norm(), 0, 0.3) << k;  // predicted
        }
    }
    EXPECT_FALSE(f.add_depth(-5'000'000'000, 250, 0.3));  // older than the history
    EXPECT_FALSE(f.add_depth(500'000'000, std::nan(""), 0.3));
    EXPECT_NEAR(f.predict_to(2'100'000'000).position_mm.x(), 5 * 2.1, 0.1);
}

TEST(Fusion3D, DepthOutliersAreGatedAndAPersistentChangeRestarts) {
    const FusionParams p = fusion_params();
    MarkerFilter3D f(p);
    const Eigen::Vector3d pos(0, 0, 250);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
    for (int k = 0; k <= 4; ++k) f.add_frame(k * 50'000'000LL, project(p, pos), R);
    ASSERT_TRUE(f.add_depth(0, 250, 0.3));
    // A tool 40 mm in front of the marker: rejected once ...
    EXPECT_FALSE(f.add_depth(100'000'000, 210, 0.3));
    EXPECT_TRUE(f.last_depth_outlier());
    EXPECT_NEAR(f.estimate().position_mm.z(), 250, 0.1);
    // ... but the same answer again means the filter was wrong: restart there.
    EXPECT_TRUE(f.add_depth(200'000'000, 210, 0.3));
    EXPECT_NEAR(f.estimate().position_mm.z(), 210, 0.5);
}

// An instrument 15-40 mm above the tissue passes over a free marker. The NIR camera sees the
// marker again while the depth camera, from its own viewpoint, still sees the instrument over it:
// its depth frames read the instrument, 16 mm in front, several in a row. Two of them restarted
// the filter there (the realistic bench's tissue runs: 16 mm off, then a z velocity); later ones,
// once the depth was stale and z's variance had grown, passed the gate. Within
// fusion.depth_cover_s of being hidden, a depth in front of the marker is the cover's. A marker
// that was not hidden still restarts there; a depth behind it is not a cover's.
TEST(Fusion3D, DepthOfTheCoverJustAfterTheMarkerWasHiddenIsRejected) {
    FusionParams p = fusion_params();
    p.accel_z_mm_s2 = 10;  // a marker on no tool (the tracker's fusion.free_accel_z_mm_s2)
    const Eigen::Vector3d pos(10, -5, 256);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
    const int64_t dt = 50'000'000;
    struct Run {
        int covers = 0;
        double worst_mm = 0;  // |z - 256| from the first cover frame on
    };
    const auto run = [&](bool hidden, double cover_z) {
        MarkerFilter3D f(p);
        Run r;
        int k = 0;
        for (; k <= 4; ++k) f.add_frame(k * dt, project(p, pos), R);
        EXPECT_TRUE(f.add_depth(4 * dt, 256, 0.5));
        for (; k <= 24; ++k) {  // hidden in frames 15..20 (or not)
            const bool seen = !hidden || k < 15 || k > 20;
            f.add_frame(k * dt, seen ? std::optional<Eigen::Vector2d>(project(p, pos)) : std::nullopt, R);
            if (k % 4 == 0 && seen) EXPECT_TRUE(f.add_depth(k * dt, 256, 0.5)) << k;
        }
        // Seen again; the depth frames (5 Hz) at frames 28 to 40 read the cover, then the marker.
        for (; k <= 50; ++k) {
            f.add_frame(k * dt, project(p, pos), R);
            if (k % 4 == 0) {
                f.add_depth(k * dt, k <= 40 ? cover_z : 256, 0.5);
                r.covers += f.last_depth_cover();
            }
            if (k >= 28) r.worst_mm = std::max(r.worst_mm, std::abs(f.estimate().position_mm.z() - 256));
        }
        return r;
    };
    const Run covered = run(true, 240);
    EXPECT_EQ(covered.covers, 4) << "every depth frame of the cover is the cover's";
    EXPECT_LT(covered.worst_mm, 0.3);
    const Run never_hidden = run(false, 240);
    EXPECT_EQ(never_hidden.covers, 0);
    EXPECT_GT(never_hidden.worst_mm, 10) << "not hidden: a persistent change restarts it";
    EXPECT_EQ(run(true, 266).covers, 0) << "behind the marker: not a cover";
}

// A tool's marker gets its z from the tool's pose in every frame. Depth frames disagreeing by
// 7 mm twice in a row restarted the filter from the depth, at its exposure, 6 ms before the newest
// frame and its tool z: the two, both precise, a few ms apart, became a z velocity of -290 mm/s
// that carried the marker 100 mm off in 0.4 s (the realistic bench's tissue runs). Now such a
// marker rides out fusion.depth_outlier_reset_tool - 1 depth outliers on its tool's z; the next
// restarts it from the depth, and the tool's z is left out (no velocity from it) until it agrees
// with the depth again (the tool's anchor to the depth has followed).
TEST(Fusion3D, AToolsMarkerRidesOutDepthOutliersAndARestartGivesNoVelocity) {
    const FusionParams p = fusion_params();
    MarkerFilter3D f(p);
    const Eigen::Vector3d pos(30, 20, 256);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
    const int64_t dt = 50'000'000;
    for (int k = 0; k <= 4; ++k) f.add_frame(k * dt, project(p, pos), R);
    ASSERT_TRUE(f.add_depth(4 * dt, 256, 0.5));
    int k = 4;
    const auto frames = [&](int n, double tool_z, bool accepted) {
        for (int j = 0; j < n; ++j) {
            ++k;
            f.add_frame(k * dt, project(p, pos), R);
            EXPECT_EQ(f.add_tool_z(k * dt, tool_z, 0.15), accepted) << k;
        }
    };
    frames(16, 256, true);
    for (int n = 1; n < p.depth_outlier_reset_tool; ++n) {
        EXPECT_FALSE(f.add_depth(k * dt - 6'000'000, 263, 0.5)) << n;
        EXPECT_TRUE(f.last_depth_outlier());
        frames(4, 256, true);
        EXPECT_LT(std::abs(f.estimate().velocity_mm_s.z()), 5);
        EXPECT_NEAR(f.estimate().position_mm.z(), 256, 0.5);
    }
    ASSERT_TRUE(f.add_depth(k * dt - 6'000'000, 263, 0.5));  // the restart
    for (int j = 0; j < 8; ++j) {
        frames(1, 256, false);  // the tool's old anchor: left out
        const Estimate3D e = f.estimate();
        EXPECT_LT(std::abs(e.velocity_mm_s.z()), 5) << j;
        EXPECT_NEAR(e.position_mm.z(), 263, 0.5) << j;
    }
    frames(4, 262.5, true);  // the anchor followed: the tool's z again
    EXPECT_NEAR(f.estimate().position_mm.z(), 262.5, 0.3);
}

TEST(Fusion3D, HiddenMarkerMotionFadesOut) {
    const FusionParams p = fusion_params();  // unseen_velocity_tau_s = 0.25
    MarkerFilter3D f(p);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
    auto truth = [](double t) { return Eigen::Vector3d(10 * t, 0, 250); };
    for (int k = 0; k <= 20; ++k) {
        const int64_t s = k * 50'000'000LL;
        f.add_frame(s, project(p, truth(s * 1e-9)), R);
        if (k == 4) {
            ASSERT_TRUE(f.add_depth(0, 250, 0.3));
        }
    }
    const double x_last = f.estimate().position_mm.x();
    for (int k = 21; k <= 60; ++k) f.add_frame(k * 50'000'000LL, std::nullopt, R);  // 2 s hidden
    // Coasts about v tau = 2.5 mm, not v t = 20 mm.
    EXPECT_NEAR(f.estimate().position_mm.x() - x_last, 10 * 0.25, 0.6);
}

// A hidden marker of a tool that its tool's pose places in each frame follows
// the tool (here at 40 mm/s across and 10 mm/s away) instead of coasting on
// its fading velocity; a frame with its own centre takes no placement.
TEST(Fusion3D, HiddenMarkerPlacedByItsToolFollowsIt) {
    const FusionParams p = fusion_params();
    MarkerFilter3D f(p);
    const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
    auto truth = [](double t) { return Eigen::Vector3d(40 * t, 0, 250 + 10 * t); };
    for (int k = 0; k <= 10; ++k) {
        const int64_t s = k * 50'000'000LL;
        f.add_frame(s, project(p, truth(s * 1e-9)), R);
        if (k == 4) {
            ASSERT_TRUE(f.add_depth(0, 250, 0.3));
        }
    }
    EXPECT_FALSE(f.add_tool_position(10 * 50'000'000LL, project(p, truth(0.5)), R, truth(0.5).z(), 0.15));
    for (int k = 11; k <= 30; ++k) {  // 1 s hidden, placed by the tool
        const int64_t s = k * 50'000'000LL;
        f.add_frame(s, std::nullopt, R);
        ASSERT_TRUE(f.add_tool_position(s, project(p, truth(s * 1e-9)), Eigen::Matrix2d::Identity() * 0.25,
                                        truth(s * 1e-9).z(), 0.15));
    }
    EXPECT_LT((f.estimate().position_mm - truth(1.5)).norm(), 0.3);
    // Where it was seen is not where it was placed: uv_at answers only from frames with its own centre.
    EXPECT_FALSE(f.uv_at(30 * 50'000'000LL).has_value());
}

// A marker on no tool (tissue): its z is the depth's alone, at 5 Hz with
// 0.25 mm of noise, while it breathes 1.5 mm in z over 4 s and drifts at
// 10 mm/s across. With the lateral acceleration noise along z too, each depth
// frame's noise passes into z, and the velocity it implies is extrapolated
// for 200 ms; with fusion's z noise low (the tracker's
// fusion.free_accel_z_mm_s2) z is smoothed, x and y follow as before.
TEST(Fusion3D, LowZAccelerationNoiseSmoothsADepthOnlyZ) {
    auto truth = [](double t) {
        return Eigen::Vector3d(-10 + 10 * t, 3, 250 + 0.75 * (1 - std::cos(2 * M_PI * t / 4.0)));
    };
    const auto run = [&](double accel_z, double* rms_xy) {
        FusionParams p = fusion_params();
        p.accel_z_mm_s2 = accel_z;
        MarkerFilter3D f(p);
        std::mt19937_64 rng(5);
        std::normal_distribution<double> uv_noise(0, 0.05), depth_noise(0, 0.25);
        const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
        double sz = 0, sxy = 0;
        int n = 0;
        for (int k = 0; k <= 400; ++k) {
            const int64_t s = k * 50'000'000LL;
            const double t = s * 1e-9;
            f.add_frame(s, project(p, truth(t)) + Eigen::Vector2d(uv_noise(rng), uv_noise(rng)), R);
            if (k % 4 == 0) f.add_depth(s, truth(t).z() + depth_noise(rng), 0.5);
            if (k >= 40) {
                const Eigen::Vector3d e = f.estimate().position_mm - truth(t);
                sz += e.z() * e.z();
                sxy += e.x() * e.x() + e.y() * e.y();
                ++n;
            }
        }
        *rms_xy = std::sqrt(sxy / n);
        return std::sqrt(sz / n);
    };
    double xy_default = 0, xy_low = 0;
    const double z_default = run(0.0, &xy_default);  // 0: fusion.accel_mm_s2 (100) along z too
    const double z_low = run(10.0, &xy_low);
    EXPECT_GT(z_default, 0.2);
    EXPECT_LT(z_low, 0.8 * z_default) << z_default;  // here 0.43 -> 0.30 mm
    EXPECT_LT(xy_low, 1.1 * xy_default + 0.005);
}

TEST(Fusion3D, StaleDepthHoldsZWhileTheMarkerManoeuvres) {
    // Depth for the first second, then none for 10 s (a depth service gone,
    // or a marker whose depth cannot be measured) while the marker, at a
    // constant z, zig-zags in x at 30 mm/s with sharp reversals. The 2D
    // motion the model cannot explain must not move the marker along its
    // ray: z stays where the last depth put it. Without the hold the same
    // input walks z away (the run-away seen under tissue in the experiments).
    auto truth = [](double t) {
        const double phase = std::fmod(t, 1.0);
        const double x = phase < 0.5 ? 30 * phase : 30 * (1.0 - phase);  // 0 -> 15 -> 0 mm each second
        return Eigen::Vector3d(20 + x, 5, 250);
    };
    const auto run = [&](const FusionParams& p, double* worst_z, double* last_sigma_z) {
        MarkerFilter3D f(p);
        std::mt19937_64 rng(11);
        std::normal_distribution<double> n(0, 0.05);
        const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.0025;
        *worst_z = 0;
        for (int k = 0; k <= 220; ++k) {
            const int64_t s = k * 50'000'000LL;
            f.add_frame(s, project(p, truth(s * 1e-9)) + Eigen::Vector2d(n(rng), n(rng)), R);
            if (k % 4 == 0 && k <= 20) f.add_depth(s, 250 + n(rng), 0.3);
            if (k > 30) *worst_z = std::max(*worst_z, std::abs(f.estimate().position_mm.z() - 250));
        }
        *last_sigma_z = std::sqrt(f.estimate().covariance(2, 2));
        return f.estimate();
    };
    double worst = 0, sigma = 0;
    const Estimate3D e = run(fusion_params(), &worst, &sigma);
    ASSERT_TRUE(e.valid);
    EXPECT_LT(worst, 0.3);
    EXPECT_GT(sigma, 2.0);                                 // honest: z is uncertain after 10 s without depth
    EXPECT_NEAR(e.position_mm.x(), truth(11.0).x(), 0.5);  // x, y still follow the image
    FusionParams no_hold = fusion_params();
    no_hold.depth_stale_s = 1e9;
    double worst_without = 0;
    run(no_hold, &worst_without, &sigma);
    EXPECT_GT(worst_without, 1.0);
}
