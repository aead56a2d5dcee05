// The interacting-multiple-model filter of one coordinate.
#include "nirtrack/track/motion_imm.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "nirtrack/track/assignment.h"
#include "nirtrack/track/background_model.h"
#include "nirtrack/track/blob_detector.h"
#include "nirtrack/track/depth_index.h"
#include "nirtrack/track/fusion3d.h"
#include "nirtrack/track/reidentify.h"
#include "nirtrack/track/tool_fit.h"
#include "nirtrack/track/tracker2d.h"
#include "test_image.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

// The two-model filter of a tool's pose z: on a slow constant-speed motion it
// removes most of the measurement noise (a single constant-velocity filter
// with the manoeuvre model's 100 mm/s^2 passes most of it), and after a sharp
// reversal it follows within a few frames (a single filter with the smooth
// model's 2 mm/s^2 overshoots by 0.6 mm).
TEST(Imm1D, SmoothsSlowMotionAndFollowsAReversal) {
    std::mt19937_64 rng(5);
    std::normal_distribution<double> noise(0, 0.05);
    const auto run = [&](ImmParams p, double& slow_rms, double& turn_max) {
        Imm1D f(p);
        rng.seed(5);
        double sq = 0;
        int n = 0;
        turn_max = 0;
        for (int k = 0; k < 400; ++k) {
            const double t = k * 0.05;
            // 1 mm/s for 10 s, then -10 mm/s (a reversal at speed)
            const double z = t < 10 ? 250 + 1.0 * t : 260 - 10.0 * (t - 10);
            const ImmEstimate e = f.update(1'000'000'000LL + k * 50'000'000LL, z + noise(rng), 0.05);
            if (t > 2 && t < 10) {
                sq += (e.position_mm - z) * (e.position_mm - z);
                ++n;
            }
            if (t >= 10 && t < 12) turn_max = std::max(turn_max, std::abs(e.position_mm - z));
            if (t > 12) {
                EXPECT_NEAR(e.position_mm, z, 0.25) << t;
            }
        }
        slow_rms = std::sqrt(sq / n);
    };
    double imm_slow = 0, imm_turn = 0, high_slow = 0, high_turn = 0, low_slow = 0, low_turn = 0;
    run(ImmParams{}, imm_slow, imm_turn);
    ImmParams high;
    high.low_accel_mm_s2 = high.high_accel_mm_s2;
    run(high, high_slow, high_turn);
    ImmParams low;
    low.high_accel_mm_s2 = low.low_accel_mm_s2;
    run(low, low_slow, low_turn);
    std::printf(
        "slow rms: imm %.4f, high only %.4f, low only %.4f mm; reversal max error: imm %.3f, high %.3f, low "
        "%.3f mm\n",
        imm_slow, high_slow, low_slow, imm_turn, high_turn, low_turn);
    EXPECT_LT(imm_slow, 0.65 * high_slow);  // smooths like the low model ...
    EXPECT_LT(imm_slow, 0.03);
    EXPECT_LT(imm_turn, 0.5 * low_turn);  // ... and follows like the high one
    EXPECT_LT(imm_turn, 0.6);
}

TEST(Imm1D, RestartsAfterAGap) {
    Imm1D f;
    f.update(1'000'000'000, 250.0, 0.05);
    f.update(1'050'000'000, 250.0, 0.05);
    const ImmEstimate e = f.update(3'000'000'000, 262.0, 0.05);  // 2 s later: a new start, not a jump
    EXPECT_DOUBLE_EQ(e.position_mm, 262.0);
    EXPECT_DOUBLE_EQ(e.velocity_mm_s, 0.0);
}
