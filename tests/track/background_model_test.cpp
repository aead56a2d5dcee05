// The background model: what it learns, and what it leaves.
#include "nirtrack/track/background_model.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "nirtrack/track/assignment.h"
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

// The background model learns only what a marker does not cover: pixels in
// the band, below the blob threshold, outside every covered circle; a running
// mean of its views, restarted where a pixel was not seen for too long.
TEST(BackgroundModel, LearnsOnlyUncoveredDimPixels) {
    TestImage img(100, 100, 40);
    img.px[57 * 100 + 50] = 200;  // bright: a marker's pixel, never background
    BackgroundModel m;
    m.begin_frame(100, 100);
    const std::vector<BackgroundCircle> covered{{58, 50, 3}};
    m.learn(img.view(), 50, 50, 5, 10, 100, covered, 32, 10);
    EXPECT_TRUE(m.fresh(44, 50, 10));
    EXPECT_FLOAT_EQ(m.at(44, 50), 40.0f);
    EXPECT_FALSE(m.fresh(50, 50, 10)) << "inside the band's inner radius";
    EXPECT_FALSE(m.fresh(56, 50, 10)) << "inside a covered circle";
    EXPECT_FALSE(m.fresh(50, 57, 10)) << "above the threshold";
    EXPECT_FALSE(m.fresh(39, 50, 10)) << "outside the band";
    EXPECT_TRUE(m.fresh(45, 50, 10)) << "at the inner radius: in the band";
    EXPECT_TRUE(m.fresh(55, 50, 10)) << "at the inner radius, right: in the band";
    EXPECT_FALSE(m.fresh(40, 50, 10)) << "at the outer radius: not in the band";
    EXPECT_FALSE(m.fresh(60, 50, 10)) << "at the outer radius, right: not in the band";
    EXPECT_FALSE(m.fresh(50, 40, 10)) << "at the outer radius, above: not in the band";
    m.begin_frame(100, 100);
    img.px[50 * 100 + 44] = 44;
    m.learn(img.view(), 50, 50, 5, 10, 100, covered, 32, 10);
    EXPECT_FLOAT_EQ(m.at(44, 50), 42.0f) << "the mean of two views";
    for (int k = 0; k < 11; ++k) m.begin_frame(100, 100);
    EXPECT_FALSE(m.fresh(44, 50, 10)) << "11 frames old";
    img.px[50 * 100 + 44] = 50;
    m.learn(img.view(), 50, 50, 5, 10, 100, covered, 32, 10);
    EXPECT_FLOAT_EQ(m.at(44, 50), 50.0f) << "a stale pixel starts afresh";
    // Past max_count views, an exponential mean with that time constant.
    img.px[50 * 100 + 44] = 60;
    m.begin_frame(100, 100);
    m.learn(img.view(), 50, 50, 5, 10, 100, covered, 2, 10);
    EXPECT_FLOAT_EQ(m.at(44, 50), 55.0f) << "the second view";
    img.px[50 * 100 + 44] = 40;
    m.begin_frame(100, 100);
    m.learn(img.view(), 50, 50, 5, 10, 100, covered, 2, 10);
    EXPECT_FLOAT_EQ(m.at(44, 50), 47.5f) << "a third view weighs 1/2 with max_count 2";
    m.learn(img.view(), 50, 50, 5, 10, 100, covered, 2, 10);
    EXPECT_FLOAT_EQ(m.at(44, 50), 47.5f) << "a pixel is learned once per frame";
    m.begin_frame(80, 100);
    EXPECT_FALSE(m.fresh(44, 50, 10)) << "a new image size forgets everything";
}
