// The global assignment of blobs to tracks, with gates.
#include "nirtrack/track/assignment.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "nirtrack/track/background_model.h"
#include "nirtrack/track/blob_detector.h"
#include "nirtrack/track/depth_index.h"
#include "nirtrack/track/fusion3d.h"
#include "nirtrack/track/motion_imm.h"
#include "nirtrack/track/reidentify.h"
#include "nirtrack/track/tool_fit.h"
#include "nirtrack/track/tracker2d.h"
#include "test_image.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

TEST(Assignment, GlobalOptimumNotGreedy) {
    // Greedy would give row 0 column 0 (cost 1) and row 1 nothing feasible.
    const double X = kInfeasible;
    const std::vector<double> cost{1, 2, 1.5, X};
    const auto m = solve_assignment(cost, 2, 2);
    EXPECT_EQ(m[0], 1);
    EXPECT_EQ(m[1], 0);
}

TEST(Assignment, GatesAndRectangles) {
    const double X = kInfeasible;
    const std::vector<double> cost{X, X, X, 0.5, X, 3};  // 2 rows x 3 cols
    const auto m = solve_assignment(cost, 2, 3);
    EXPECT_EQ(m[0], -1);
    EXPECT_EQ(m[1], 0);
    const auto t = solve_assignment({2, 1, 3}, 3, 1);  // 3 rows x 1 col
    EXPECT_EQ(t[0], -1);
    EXPECT_EQ(t[1], 0);
    EXPECT_EQ(t[2], -1);
}
