// The blob detector: sub-pixel centres, blurred tails, rings, size and shape tests.
#include "nirtrack/track/blob_detector.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "nirtrack/track/assignment.h"
#include "nirtrack/track/background_model.h"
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

namespace {

std::vector<Blob> detect_all(const TestImage& img, const BlobParams& p = {},
                             DetectionStats* stats = nullptr) {
    BlobDetector d;
    d.begin_frame(img.view());
    std::vector<Blob> out;
    d.detect({0, 0, img.w, img.h}, p, out, stats);
    return out;
}

}  // namespace

namespace {

// Centre RMS error of a dome blurred like a marker under tissue (~5 px of
// scatter) on a flat background, at 16 sub-pixel positions; noise in DN (0:
// none), the noise seeds from seed + k. 1e9 if a frame does not give one blob.
double blurred_dome_rms(const BlobParams& p, double noise, uint64_t seed) {
    double sq = 0;
    int n = 0;
    for (int k = 0; k < 16; ++k) {
        const double cu = 150 + 0.13 * k, cv = 110.4 + 0.07 * k;
        TestImage img(320, 240, 30);
        img.blurred_dome(cu, cv, 12, 125, 5.0);
        if (noise > 0) img.noise(noise, seed + k);
        const auto blobs = detect_all(img, p);
        if (blobs.size() != 1u) return 1e9;
        sq += std::pow(blobs[0].u - cu, 2) + std::pow(blobs[0].v - cv, 2);
        ++n;
    }
    return std::sqrt(sq / n);
}

}  // namespace

TEST(BlobDetector, SubPixelCentroidOfADome) {
    for (double cu : {100.0, 100.25, 100.5, 100.8}) {
        TestImage img;
        img.dome(cu, 120.37, 12, 190);
        const auto blobs = detect_all(img);
        ASSERT_EQ(blobs.size(), 1u);
        EXPECT_NEAR(blobs[0].u, cu, 0.02);
        EXPECT_NEAR(blobs[0].v, 120.37, 0.02);
        EXPECT_NEAR(blobs[0].background, 40, 0.5);
        EXPECT_NEAR(blobs[0].fill, 1.0, 0.1);
        EXPECT_GT(blobs[0].cov_xx, 0);
    }
}

TEST(BlobDetector, CentroidDoesNotMoveWithThresholdUnderNoise) {
    TestImage img;
    img.dome(150.3, 110.6, 12, 190);
    img.noise(3.0, 7);
    for (int gmin : {80, 100, 140}) {
        BlobParams p;
        p.gray_min = gmin;
        const auto blobs = detect_all(img, p);
        ASSERT_EQ(blobs.size(), 1u) << gmin;
        EXPECT_NEAR(blobs[0].u, 150.3, 0.08) << gmin;
        EXPECT_NEAR(blobs[0].v, 110.6, 0.08) << gmin;
        // The stated uncertainty covers the error (3 sigma).
        EXPECT_LT(std::abs(blobs[0].u - 150.3), 3 * std::sqrt(blobs[0].cov_xx) + 0.03) << gmin;
    }
}

// A marker under tissue is blurred (the bench's 0.45 mm of scatter is ~5 px):
// its tails reach well beyond the thresholded area. The centroid window
// includes them (blob.centroid_margin_px 6); with the first version's 1 px the
// window cut the blob where it is steep, and the centre was ~2x noisier
// (tracking_bench: 0.049 -> 0.032 px under tissue, unoccluded unchanged).
TEST(BlobDetector, BlurredBlobCentreUsesItsTails) {
    BlobParams margin_1;
    margin_1.centroid_margin_px = 1;
    const double now = blurred_dome_rms(BlobParams{}, 2.0, 100),
                 before = blurred_dome_rms(margin_1, 2.0, 100);
    std::printf("blurred blob: centre RMS error %.4f px (margin 1: %.4f px)\n", now, before);
    EXPECT_LT(now, 0.06);
    EXPECT_LT(now, 0.85 * before);
}

// A blurred blob's tails reach the background ring. A rectangular ring
// around the blob's box samples them unevenly about the centre, the plane
// fitted to it tilts and pulls the centre; the circular ring about the
// centre estimate (refitted at each re-centring, the default) samples them
// evenly, and they only raise the plane.
TEST(BlobDetector, CircularRingIsNotTiltedByBlurredTails) {
    BlobParams box_ring;
    box_ring.background_annulus = false;
    const double circle = blurred_dome_rms(BlobParams{}, 0, 0), box = blurred_dome_rms(box_ring, 0, 0);
    const double circle_noisy = blurred_dome_rms(BlobParams{}, 2.0, 300),
                 box_noisy = blurred_dome_rms(box_ring, 2.0, 300);
    std::printf(
        "blurred blob, noise-free: centre RMS error %.4f px (box ring: %.4f px); noise 2 DN: %.4f (%.4f) "
        "px\n",
        circle, box, circle_noisy, box_noisy);
    EXPECT_LT(circle, 0.5 * box);
    EXPECT_LT(circle_noisy, box_noisy);
}

// Near the image border the circular ring is cut off; where too little of
// it is left the box ring's plane stands in. Either way the centre of a
// blurred blob close to the border stays right.
TEST(BlobDetector, CircularRingNearTheBorder) {
    for (const double cu : {14.3, 20.6, 30.2}) {
        TestImage img(320, 240, 30);
        img.blurred_dome(cu, 120.4, 10, 125, 3.0);
        const auto blobs = detect_all(img, BlobParams{});
        ASSERT_EQ(blobs.size(), 1u) << "at u " << cu;
        std::printf("blurred blob at u %.1f: centre error %+.4f, %+.4f px\n", cu, blobs[0].u - cu,
                    blobs[0].v - 120.4);
        EXPECT_NEAR(blobs[0].u, cu, 0.05) << "at u " << cu;
        EXPECT_NEAR(blobs[0].v, 120.4, 0.05) << "at u " << cu;
    }
}

TEST(BlobDetector, SizeAndShapeTests) {
    TestImage img;
    img.dome(60, 60, 12, 190);              // a marker
    img.dome(200, 60, 1.2, 190);            // too small
    img.dome(150, 180, 10, 190, 5.0, 0.6);  // a streak: axis ratio ~8
    DetectionStats stats;
    const auto blobs = detect_all(img, {}, &stats);
    ASSERT_EQ(blobs.size(), 1u);
    EXPECT_NEAR(blobs[0].u, 60, 0.05);
    EXPECT_EQ(stats.components, 3);
    EXPECT_EQ(stats.rejected_size, 1);
    EXPECT_EQ(stats.rejected_shape, 1);
}

TEST(BlobDetector, BlobOnTheSearchBorderIsNotCut) {
    TestImage img;
    img.dome(100, 100, 12, 190);
    BlobDetector d;
    d.begin_frame(img.view());
    std::vector<Blob> out;
    d.detect({100, 100, 140, 140}, {}, out);  // seeds only in the lower right quarter
    ASSERT_EQ(out.size(), 1u);
    EXPECT_NEAR(out[0].u, 100, 0.02);
    EXPECT_NEAR(out[0].v, 100, 0.02);
    d.detect({60, 60, 140, 140}, {}, out);  // same frame: already found
    EXPECT_EQ(out.size(), 1u);
}
