// Known-answer tests of the tracking core: centroid, association, 3D fusion
// with gaps and late depth, depth lookup, tool fit.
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
#include "nirtrack/track/motion_imm.h"
#include "nirtrack/track/reidentify.h"
#include "nirtrack/track/tool_fit.h"
#include "test_image.h"
#include "nirtrack/track/tracker2d.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

namespace {

std::vector<Blob> detect_all(const TestImage& img, const BlobParams& p = {}, DetectionStats* stats = nullptr) {
    BlobDetector d;
    d.begin_frame(img.view());
    std::vector<Blob> out;
    d.detect({0, 0, img.w, img.h}, p, out, stats);
    return out;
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

// A marker under tissue is blurred (the bench's 0.45 mm of scatter is ~5 px):
// its tails reach well beyond the thresholded area. The centroid window
// includes them (blob.centroid_margin_px 6); with the first version's 1 px the
// window cut the blob where it is steep, and the centre was ~2x noisier
// (tracking_bench: 0.049 -> 0.032 px under tissue, unoccluded unchanged).
TEST(BlobDetector, BlurredBlobCentreUsesItsTails) {
    BlobParams margin_1;
    margin_1.centroid_margin_px = 1;
    const double now = blurred_dome_rms(BlobParams{}, 2.0, 100), before = blurred_dome_rms(margin_1, 2.0, 100);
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
    const double circle_noisy = blurred_dome_rms(BlobParams{}, 2.0, 300), box_noisy = blurred_dome_rms(box_ring, 2.0, 300);
    std::printf("blurred blob, noise-free: centre RMS error %.4f px (box ring: %.4f px); noise 2 DN: %.4f (%.4f) px\n",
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
        std::printf("blurred blob at u %.1f: centre error %+.4f, %+.4f px\n", cu, blobs[0].u - cu, blobs[0].v - 120.4);
        EXPECT_NEAR(blobs[0].u, cu, 0.05) << "at u " << cu;
        EXPECT_NEAR(blobs[0].v, 120.4, 0.05) << "at u " << cu;
    }
}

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
    std::printf("slow rms: imm %.4f, high only %.4f, low only %.4f mm; reversal max error: imm %.3f, high %.3f, low %.3f mm\n",
                imm_slow, high_slow, low_slow, imm_turn, high_turn, low_turn);
    EXPECT_LT(imm_slow, 0.65 * high_slow);  // smooths like the low model ...
    EXPECT_LT(imm_slow, 0.03);
    EXPECT_LT(imm_turn, 0.5 * low_turn);    // ... and follows like the high one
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

TEST(BlobDetector, SizeAndShapeTests) {
    TestImage img;
    img.dome(60, 60, 12, 190);               // a marker
    img.dome(200, 60, 1.2, 190);             // too small
    img.dome(150, 180, 10, 190, 5.0, 0.6);   // a streak: axis ratio ~8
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

TEST(Tracker2D, CrossingMarkersKeepIdentities) {
    // Two markers 60 px apart (>= 5 mm at the bench's scale) moving towards
    // each other and past, one 4 px/frame, the other back: no swap.
    Tracker2D tracker;
    int64_t t = 1'000'000'000;
    auto frame = [&](double u0, double u1) {
        TestImage img(400, 200);
        img.dome(u0, 100, 12, 190);
        img.dome(u1, 100, 12, 190);
        return img;
    };
    TestImage first = frame(100, 300);
    const auto ids = tracker.auto_detect(first.view(), t);
    ASSERT_EQ(ids.size(), 2u);
    double u0 = 100, u1 = 300;
    for (int k = 1; k <= 20; ++k) {
        t += 50'000'000;
        u0 += 4;
        u1 -= 4;
        TestImage img = frame(u0, u1);
        const auto obs = tracker.update(img.view(), t);
        ASSERT_EQ(obs.size(), 2u);
        for (const auto& o : obs) {
            ASSERT_TRUE(o.measured) << "frame " << k;
            EXPECT_NEAR(o.u, o.id == ids[0] ? u0 : u1, 0.1) << "frame " << k;
        }
    }
}

// Two free markers whose paths cross at right angles, one 6 px a frame
// along x, the other along y, through the same point 6 frames apart (at
// closest 25 px, four radii): each keeps its id, measured in every
// frame; then the same with one of them hidden for 4 frames just after the
// crossing, where the other passed: it comes back with its own id.
TEST(Tracker2D, FreeMarkersWhosePathsCrossKeepTheirIds) {
    for (const bool hide : {false, true}) {
        Tracker2D tracker;
        int64_t t = 1'000'000'000;
        const auto a = [](int k) { return Eigen::Vector2d(100 + 6.0 * k, 200); };
        const auto b = [](int k) { return Eigen::Vector2d(220, 44 + 6.0 * k); };
        const auto frame = [&](int k, bool show_b) {
            TestImage img(400, 400);
            img.dome(a(k).x(), a(k).y(), 6, 190);
            if (show_b) img.dome(b(k).x(), b(k).y(), 6, 190);
            return img;
        };
        TestImage first = frame(0, true);
        const auto ids = tracker.auto_detect(first.view(), t);
        ASSERT_EQ(ids.size(), 2u);
        const uint32_t id_b = ids[0], id_a = ids[1];  // reading order: b's row (44) first
        for (int k = 1; k <= 40; ++k) {
            const bool show_b = !(hide && k >= 27 && k < 31);
            TestImage img = frame(k, show_b);
            const auto obs = tracker.update(img.view(), t += 50'000'000);
            ASSERT_EQ(obs.size(), 2u);
            for (const auto& o : obs) {
                if (o.id == id_b && !show_b) {
                    EXPECT_FALSE(o.measured) << "frame " << k;
                    continue;
                }
                ASSERT_TRUE(o.measured) << "frame " << k << (hide ? " (b hidden after the crossing)" : "");
                const Eigen::Vector2d want = o.id == id_a ? a(k) : b(k);
                EXPECT_NEAR(o.u, want.x(), 0.3) << "frame " << k;
                EXPECT_NEAR(o.v, want.y(), 0.3) << "frame " << k;
            }
        }
    }
}

// Three markers on one tissue move together at 6 px a frame; one is hidden
// for 20 frames (under a splash). It is predicted where its neighbours' motion
// takes it, not left where its fading velocity stops (70 px behind by then),
// and comes back with its id; with tracker.neighbour_scale_px 0 it lags.
TEST(Tracker2D, HiddenMarkerMovesAsItsNeighboursDo) {
    for (const double scale : {200.0, 0.0}) {
        Tracker2DParams params;
        params.neighbour_scale_px = scale;
        Tracker2D tracker(params);
        int64_t t = 1'000'000'000;
        const auto at = [](int k, int m) { return Eigen::Vector2d(60 + 90 * m + 6.0 * k, 150 + 2.0 * k); };
        const auto frame = [&](int k, bool hide) {
            TestImage img(500, 300);
            for (int m = 0; m < 3; ++m) {
                if (!(hide && m == 1)) img.dome(at(k, m).x(), at(k, m).y(), 8, 190);
            }
            return img;
        };
        TestImage first = frame(0, false);
        const auto ids = tracker.auto_detect(first.view(), t);
        ASSERT_EQ(ids.size(), 3u);
        double worst = 0;
        for (int k = 1; k <= 40; ++k) {
            const bool hide = k >= 10 && k < 30;
            TestImage img = frame(k, hide);
            const auto obs = tracker.update(img.view(), t += 50'000'000);
            for (const auto& o : obs) {
                if (o.id != ids[1]) continue;
                if (hide) {
                    worst = std::max(worst, (Eigen::Vector2d(o.u, o.v) - at(k, 1)).norm());
                } else if (scale > 0) {
                    ASSERT_TRUE(o.measured) << "frame " << k;
                    EXPECT_EQ(o.state, TrackState::kTracking);
                    EXPECT_NEAR(o.u, at(k, 1).x(), 0.3) << "frame " << k;
                }
            }
        }
        if (scale > 0) {
            EXPECT_LT(worst, 2.0);
        } else {
            EXPECT_GT(worst, 50.0);
        }
    }
}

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

namespace {

// A textured background that a plane fits only roughly over a marker's ring
// (features of 47 to 113 px, +-18 DN; the bench's are 37 to 300 px),
// optionally moving by (su, sv).
void textured(TestImage& img, double su = 0, double sv = 0) {
    for (int y = 0; y < img.h; ++y) {
        for (int x = 0; x < img.w; ++x) {
            const double X = x - su, Y = y - sv;
            const double t = 40 + 8 * std::sin(2 * M_PI * X / 67 + 1) * std::sin(2 * M_PI * Y / 89) +
                             6 * std::sin(2 * M_PI * (X + Y) / 113 + 2) + 4 * std::cos(2 * M_PI * (X - 0.6 * Y) / 47);
            img.px[size_t(y) * img.w + x] = uint8_t(std::round(t));
        }
    }
}

struct TextureRun {
    double rms_px = 0;       // centre error, frames 90..159
    int from_model = 0;      // of those frames
    int early_from_model = 0; // frames 1..40 (the marker has not left where it started)
};

// A marker moving 0.7 px per frame diagonally over the texture (moving with
// it where `texture_moves`), 1.5 DN of noise.
TextureRun run_over_texture(bool model, bool texture_moves) {
    Tracker2DParams tp;
    tp.blob.background_model = model;
    Tracker2D tracker(tp);
    TextureRun r;
    double sq = 0;
    int n = 0;
    int64_t t = 1'000'000'000;
    for (int k = 0; k < 160; ++k) {
        const double u = 80.3 + 0.7 * k, v = 70.6 + 0.45 * k;
        TestImage img(400, 240);
        if (texture_moves) textured(img, 0.7 * k, 0.45 * k);
        else textured(img);
        img.dome(u, v, 10, 150);
        img.noise(1.5, 900 + static_cast<uint64_t>(k));
        t += 50'000'000;
        if (k == 0) {
            EXPECT_EQ(tracker.auto_detect(img.view(), t).size(), 1u);
            continue;
        }
        const auto obs = tracker.update(img.view(), t);
        if (obs.size() != 1u || !obs[0].measured) {
            ADD_FAILURE() << "frame " << k << ": not measured";
            continue;
        }
        if (k <= 40) r.early_from_model += obs[0].blob.background_from_model ? 1 : 0;
        if (k >= 90) {
            sq += (obs[0].u - u) * (obs[0].u - u) + (obs[0].v - v) * (obs[0].v - v);
            ++n;
            r.from_model += obs[0].blob.background_from_model ? 1 : 0;
        }
    }
    r.rms_px = std::sqrt(sq / std::max(1, n));
    return r;
}

}  // namespace

// Over a static textured background, once the marker has moved off where it
// started, every pixel under it was seen uncovered: measured against what it
// showed then, the centre is not pulled by the texture, as it is with the
// ring's plane. Until then (nothing seen under it) the plane stands in.
TEST(Tracker2D, BackgroundModelRemovesTheTextureUnderAMovingMarker) {
    const TextureRun with = run_over_texture(true, false), without = run_over_texture(false, false);
    std::printf("marker over a static texture: centre RMS %.4f px with the background model (used in %d of 70 frames; "
                "%d of the first 40), %.4f px with the plane\n",
                with.rms_px, with.from_model, with.early_from_model, without.rms_px);
    EXPECT_GE(with.from_model, 66);  // all 70 here; a margin for other libm / noise generators
    EXPECT_EQ(with.early_from_model, 0);
    EXPECT_LT(with.rms_px, 0.6 * without.rms_px);
}

// A background that moves with the marker (tissue carrying it) does not match
// what the model saw: the model is not used and the plane gives the centre.
TEST(Tracker2D, BackgroundModelStepsAsideWhereTheBackgroundMoves) {
    const TextureRun with = run_over_texture(true, true), without = run_over_texture(false, true);
    std::printf("marker moving with its texture: centre RMS %.4f px with the background model on (used in %d of 70 "
                "frames), %.4f px with it off\n", with.rms_px, with.from_model, without.rms_px);
    EXPECT_LE(with.from_model, 7);  // 10 %: where the motion has only just moved the texture
    EXPECT_LT(with.rms_px, 1.1 * without.rms_px);
}

TEST(Tracker2D, OcclusionPredictsThenRecoversSameIdentity) {
    Tracker2DParams p;
    p.occluded_max_frames = 5;
    Tracker2D tracker(p);
    int64_t t = 1'000'000'000;
    double u = 100;
    auto image = [&](bool visible) {
        TestImage img(480, 200);
        if (visible) img.dome(u, 100, 12, 190);
        img.dome(400, 60, 12, 190);  // a second, static marker
        return img;
    };
    TestImage img0 = image(true);
    const auto ids = tracker.auto_detect(img0.view(), t);
    ASSERT_EQ(ids.size(), 2u);
    const uint32_t moving = ids[1];  // ordered by row: the static marker (v = 60) first
    for (int k = 1; k <= 30; ++k) {
        t += 50'000'000;
        u += 3;
        const bool visible = k < 10 || k >= 14;  // hidden for 4 frames
        TestImage img = image(visible);
        const auto obs = tracker.update(img.view(), t);
        const auto& o = obs[0].id == moving ? obs[0] : obs[1];
        if (visible) {
            EXPECT_TRUE(o.measured) << k;
            EXPECT_EQ(o.state, TrackState::kTracking) << k;
            EXPECT_NEAR(o.u, u, 0.1) << k;
        } else {
            EXPECT_EQ(o.state, TrackState::kOccluded) << k;
            // Predicted with a fading velocity: ahead of where it was last
            // seen (u = 127), not beyond where it really is.
            EXPECT_GT(o.u, 128.0) << k;
            EXPECT_LT(o.u, u + 0.5) << k;
        }
    }
}

TEST(Tracker2D, LostMarkerIsFoundAgainInItsBox) {
    Tracker2DParams p;
    p.occluded_max_frames = 2;
    Tracker2D tracker(p);
    int64_t t = 1;
    TestImage a(320, 240);
    a.dome(100, 100, 12, 190);
    ASSERT_EQ(tracker.auto_detect(a.view(), t).size(), 1u);
    TestImage empty(320, 240);
    for (int k = 0; k < 5; ++k) {
        const auto obs = tracker.update(empty.view(), t += 50'000'000);
        ASSERT_EQ(obs.size(), 1u);
        EXPECT_EQ(obs[0].state, k < 2 ? TrackState::kOccluded : TrackState::kLost) << k;
    }
    TestImage back(320, 240);
    back.dome(160, 130, 12, 190);  // reappears 67 px away, inside the lost box
    const auto obs = tracker.update(back.view(), t += 50'000'000);
    EXPECT_EQ(obs[0].state, TrackState::kTracking);
    EXPECT_EQ(obs[0].id, 0u);
    EXPECT_NEAR(obs[0].u, 160, 0.1);
}

TEST(Tracker2D, AddAtPixelAndErrors) {
    Tracker2D tracker;
    TestImage img;
    img.dome(100, 100, 12, 190);
    const auto miss = tracker.add_at_pixel(img.view(), 1, 250, 200);
    EXPECT_FALSE(miss.id);
    EXPECT_NE(miss.error.find("no untracked blob"), std::string::npos);
    const auto outside = tracker.add_at_pixel(img.view(), 1, -5, 10);
    EXPECT_NE(outside.error.find("outside"), std::string::npos);
    const auto hit = tracker.add_at_pixel(img.view(), 1, 110, 95);
    ASSERT_TRUE(hit.id);
    const auto twice = tracker.add_at_pixel(img.view(), 1, 100, 100);
    EXPECT_FALSE(twice.id);  // already tracked
    EXPECT_TRUE(tracker.remove(*hit.id));
    EXPECT_FALSE(tracker.remove(*hit.id));
}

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
            worst_z_hold = std::max(worst_z_hold, std::abs(truth(t).z() - truth((e.depth_stamp_ns) * 1e-9).z()));
        }
    }
    EXPECT_LT(worst, 0.6);           // fused estimate at the frame's own time
    EXPECT_GT(worst_z_hold, 3.0);    // what holding the last depth would have cost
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

TEST(DepthIndex, MedianNearTheMarkerIndependentOfCloudSize) {
    // A plane z = 200 + 0.05 x in the plenoptic frame, seen by a NIR camera
    // offset by 30 mm; a marker at a known NIR pixel.
    const int w = 400, h = 300;
    std::vector<float> depth(size_t(w) * h);
    DepthGrid g{depth.data(), nullptr, w, h, 600, 600, 200, 150};
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double xn = (x - g.cx) / g.fx;
            depth[size_t(y) * w + x] = float(200.0 / (1 - 0.05 * xn));  // z = 200 + 0.05 X
        }
    }
    depth[size_t(150) * w + 200] = std::nanf("");  // NaN never used
    Eigen::Isometry3d nir_T_plen = Eigen::Isometry3d::Identity();
    nir_T_plen.translation() = Eigen::Vector3d(30, 0, 0);
    const NirPinhole nir{2048, 1088, 2900, 2900, 1024, 544};
    DepthIndex index;
    index.build(g, nir_T_plen, nir, 5.0);
    EXPECT_EQ(index.stats().points_in, int64_t(w) * h - 1);
    // The NIR pixel of plenoptic point X = 10: z = 200.5, NIR x = 40.
    const Eigen::Vector3d p(10 + 30, 0, 200.5);
    const double u = 2900 * p.x() / p.z() + 1024, v = 544;
    const DepthQuery q = index.query(u, v, 5.0);
    ASSERT_TRUE(q.valid);
    EXPECT_NEAR(q.z_mm, 200.5, 0.02);
    EXPECT_GT(q.points, 3);
    EXPECT_FALSE(index.query(5, 5, 5.0).valid);  // no points there
}

TEST(ToolFit, KnownPoseAndOneMarkerMissing) {
    const std::vector<Eigen::Vector3d> layout{{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 1}};
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(10, -20, 250);
    std::vector<Eigen::Vector3d> measured;
    for (const auto& m : layout) measured.push_back(pose * m);
    const geometry::RigidFit f = geometry::fit_rigid(layout, measured);
    ASSERT_TRUE(f.valid);
    EXPECT_LT(f.rms_mm, 1e-9);
    EXPECT_TRUE(f.pose.isApprox(pose, 1e-9));

    tool::ToolDefinition d;
    d.name = "fixture";
    d.marker_ids = {7, 8, 9, 10};
    d.layout_mm = layout;
    ToolEstimator est({d});
    std::map<uint32_t, Eigen::Vector3d> pos{{7, measured[0]}, {9, measured[2]}, {10, measured[3]}};
    const auto r = est.update(pos);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_TRUE(r[0].fit.valid);
    EXPECT_EQ(r[0].markers_used, 3);
    EXPECT_EQ(r[0].markers_expected, 4);
    EXPECT_TRUE(r[0].fit.pose.isApprox(pose, 1e-9));
    pos.erase(9);
    EXPECT_FALSE(est.update(pos)[0].fit.valid);  // 2 markers: no pose
}

TEST(ToolFit, AutoMatchFindsTheCorrespondence) {
    tool::ToolDefinition d;
    d.name = "t";
    d.auto_match = true;
    d.layout_mm = {{0, 0, 0}, {10, 0, 0}, {0, 6, 0}, {3, 3, 2}};
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(1, 2, 200);
    std::map<uint32_t, Eigen::Vector3d> pos{{3, pose * d.layout_mm[1]}, {1, pose * d.layout_mm[0]},
                                            {5, pose * d.layout_mm[3]}, {2, pose * d.layout_mm[2]}};
    ToolEstimator est({d});
    const auto r = est.update(pos);
    ASSERT_TRUE(r[0].fit.valid);
    EXPECT_EQ(est.tools()[0].marker_ids, (std::vector<int>{1, 3, 2, 5}));
}

// A tool's markers that a depth frame missed get their depth from the others:
// exact from 3 measured markers, from 2 with the tool's earlier rotation (it
// fixes the turn about their line, which 2 points leave free), none when the
// placed marker is not on its ray or too few markers were measured.
TEST(ToolFit, DepthOfMissedMarkersFromTheToolsOtherMarkers) {
    tool::ToolDefinition d;
    d.name = "fixture";
    d.marker_ids = {0, 1, 2, 3};
    d.layout_mm = {{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 0}};
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 0.3, 0).normalized()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(12, -7, 240);
    std::vector<Eigen::Vector3d> truth;
    for (const auto& m : d.layout_mm) truth.push_back(pose * m);
    const auto ray = [](const Eigen::Vector3d& p) { return Eigen::Vector3d(p.x() / p.z(), p.y() / p.z(), 1.0); };

    // 3 measured, 1 missed: the rigid fit places it; the fit's rotation is the next prior.
    ToolDepthResult r = depth_from_tool(d, {{0, truth[0]}, {1, truth[1]}, {2, truth[2]}}, {{3, ray(truth[3])}},
                                        std::nullopt, 2.0);
    EXPECT_EQ(r.measured, 3);
    ASSERT_EQ(r.z_mm.count(3), 1u);
    EXPECT_NEAR(r.z_mm.at(3), truth[3].z(), 1e-9);
    ASSERT_TRUE(r.rotation);
    EXPECT_TRUE(r.rotation->isApprox(pose.linear(), 1e-9));

    // 2 measured (one side of the square), 2 missed: without a prior, nothing.
    const std::map<uint32_t, Eigen::Vector3d> pair{{0, truth[0]}, {2, truth[2]}};
    const std::map<uint32_t, Eigen::Vector3d> rays{{1, ray(truth[1])}, {3, ray(truth[3])}};
    EXPECT_TRUE(depth_from_tool(d, pair, rays, std::nullopt, 2.0).z_mm.empty());
    // With the right rotation: exact. The tool has moved since (a translation).
    r = depth_from_tool(d, pair, rays, pose.linear(), 2.0);
    ASSERT_EQ(r.z_mm.size(), 2u);
    EXPECT_NEAR(r.z_mm.at(1), truth[1].z(), 1e-9);
    EXPECT_NEAR(r.z_mm.at(3), truth[3].z(), 1e-9);
    EXPECT_FALSE(r.rotation);
    // A prior 0.02 rad off about an axis across the pair: the pair is lined up again,
    // and the missed side is still within 0.2 mm (the turn about the pair's own line is
    // what the prior alone fixes).
    const Eigen::Matrix3d off = Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX()).toRotationMatrix() * pose.linear();
    r = depth_from_tool(d, pair, rays, off, 2.0);
    ASSERT_EQ(r.z_mm.size(), 2u);
    EXPECT_NEAR(r.z_mm.at(1), truth[1].z(), 0.2);
    EXPECT_NEAR(r.z_mm.at(3), truth[3].z(), 0.2);

    // The missed marker is seen somewhere else than the layout puts it: no depth.
    const Eigen::Vector3d elsewhere = truth[3] + Eigen::Vector3d(5, 0, 0);
    EXPECT_TRUE(depth_from_tool(d, {{0, truth[0]}, {1, truth[1]}, {2, truth[2]}}, {{3, ray(elsewhere)}},
                                std::nullopt, 2.0)
                    .z_mm.empty());
    // One measured marker: nothing, prior or not.
    EXPECT_TRUE(depth_from_tool(d, {{0, truth[0]}}, rays, pose.linear(), 2.0).z_mm.empty());
}

namespace {
// The bench fixture's 8 mm square, tilted and off the axis at 250 mm.
tool::ToolDefinition square_fixture() {
    tool::ToolDefinition d;
    d.name = "fixture";
    d.marker_ids = {0, 1, 2, 3};
    d.layout_mm = {{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 0}};
    return d;
}
Eigen::Isometry3d tilted_pose() {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(15, -10, 250);
    return pose;
}
}  // namespace

// One image of a known layout is its pose: each marker's z from the
// layout's size and shape in the image, from a rough start; with centres
// 0.02 px noisy (the bench's) z scatters by ~0.05 mm at 250 mm, and the
// reported sigma says so.
TEST(ToolFit, PoseFromOneImageGivesEachMarkersZ) {
    const tool::ToolDefinition d = square_fixture();
    const Eigen::Isometry3d pose = tilted_pose();
    const double fx = 2909;
    const auto image = [&](double noise_px, uint32_t seed) {
        std::map<uint32_t, Eigen::Vector2d> n;
        uint32_t state = seed;
        const auto gauss = [&] {  // Box-Muller on a small LCG: the test is deterministic
            const auto uni = [&] {
                state = state * 1664525u + 1013904223u;
                return (static_cast<double>(state >> 8) + 0.5) / 16777216.0;
            };
            return std::sqrt(-2 * std::log(uni())) * std::cos(2 * M_PI * uni());
        };
        for (size_t i = 0; i < 4; ++i) {
            const Eigen::Vector3d X = pose * d.layout_mm[i];
            n[static_cast<uint32_t>(i)] = Eigen::Vector2d(X.x() / X.z() + noise_px / fx * gauss(),
                                                          X.y() / X.z() + noise_px / fx * gauss());
        }
        return n;
    };
    Eigen::Isometry3d start = pose;
    start.translation() += Eigen::Vector3d(1, -1, 5);
    start.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
    ToolPnP r = pnp_tool(d, image(0, 1), start, 0.02 / fx);
    ASSERT_TRUE(r.valid) << r.why_invalid;
    EXPECT_LT(r.rms * fx, 1e-6);
    for (uint32_t i = 0; i < 4; ++i) EXPECT_NEAR(r.z_mm.at(i), (pose * d.layout_mm[i]).z(), 1e-6);
    EXPECT_TRUE(r.pose.isApprox(pose, 1e-6));

    double sq = 0, reported = 0;
    const int trials = 200;
    for (int k = 0; k < trials; ++k) {
        r = pnp_tool(d, image(0.02, 100 + k), start, 0.02 / fx);
        ASSERT_TRUE(r.valid);
        double mean_err = 0;
        for (uint32_t i = 0; i < 4; ++i) mean_err += (r.z_mm.at(i) - (pose * d.layout_mm[i]).z()) / 4;
        sq += mean_err * mean_err;
        reported += r.z_sigma_mm.at(0);
    }
    const double rms = std::sqrt(sq / trials);
    EXPECT_LT(rms, 0.1);
    EXPECT_GT(rms, 0.01);
    EXPECT_GT(reported / trials, 0.5 * rms);  // the sigma of one marker's z is no smaller than the tool's spread
    // Three markers seen, four required: no pose.
    auto three = image(0, 1);
    three.erase(3);
    EXPECT_FALSE(pnp_tool(d, three, start, 0.02 / fx).valid);
    EXPECT_TRUE(pnp_tool(d, three, start, 0.02 / fx, 3).valid);
}

// Two of the four markers hidden (an instrument over them): with the rotation
// held from the last full pose, the other two give the translation, so every
// marker's z, the hidden ones' too; a rotation since then shows in the sigma.
TEST(ToolFit, TranslationWithHeldRotationFromTwoMarkers) {
    const tool::ToolDefinition d = square_fixture();
    const Eigen::Isometry3d pose = tilted_pose();
    const double fx = 2909;
    std::map<uint32_t, Eigen::Vector2d> seen;
    for (uint32_t i : {0u, 3u}) {
        const Eigen::Vector3d X = pose * d.layout_mm[i];
        seen[i] = X.head<2>() / X.z();
    }
    Eigen::Isometry3d last = pose;  // the last full pose: the same rotation, 6 mm elsewhere
    last.translation() += Eigen::Vector3d(2, -3, 5);
    ToolPnP r = pnp_tool_translation(d, seen, last, 0.02 / fx, 0.0);
    ASSERT_TRUE(r.valid) << r.why_invalid;
    EXPECT_LT(r.rms * fx, 1e-6);
    EXPECT_NEAR((r.pose.translation() - pose.translation()).norm(), 0.0, 1e-6);
    EXPECT_TRUE(r.pose.linear().isApprox(pose.linear(), 1e-12));
    for (uint32_t i : {0u, 3u}) EXPECT_NEAR(r.z_mm.at(i), (pose * d.layout_mm[i]).z(), 1e-6);
    EXPECT_EQ(r.z_mm.count(1), 0u);  // only the seen markers' z: the caller places the hidden ones
    const double still = r.z_sigma_mm.at(0);
    EXPECT_GT(still, 0.0);
    EXPECT_LT(still, 0.2);
    // Allowed to have turned by 0.05 rad since: the sigma grows by the lever arm (5.7 mm) x 0.05.
    r = pnp_tool_translation(d, seen, last, 0.02 / fx, 0.05);
    ASSERT_TRUE(r.valid);
    EXPECT_NEAR(r.z_sigma_mm.at(0), std::sqrt(still * still + std::pow(std::sqrt(32.0) * 0.05, 2)), 1e-6);
    // One marker gives no distance.
    seen.erase(3);
    EXPECT_FALSE(pnp_tool_translation(d, seen, last, 0.02 / fx, 0.0).valid);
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
    EXPECT_GT(sigma, 2.0);  // honest: z is uncertain after 10 s without depth
    EXPECT_NEAR(e.position_mm.x(), truth(11.0).x(), 0.5);  // x, y still follow the image
    FusionParams no_hold = fusion_params();
    no_hold.depth_stale_s = 1e9;
    double worst_without = 0;
    run(no_hold, &worst_without, &sigma);
    EXPECT_GT(worst_without, 1.0);
}

TEST(Tracker2D, SharpReversalAtSpeedKeepsTrackingAndIdentities) {
    // Two markers 88 px apart (8 mm at the bench's scale) at 30 px per frame
    // (about 50 mm/s), reversing instantly: the constant-velocity prediction
    // overshoots by 60 px, yet both stay TRACKING, measured, with their ids.
    Tracker2D tracker;
    int64_t t = 1'000'000'000;
    auto frame = [&](double u) {
        TestImage img(900, 200);
        img.dome(u, 100, 10, 190);
        img.dome(u + 88, 100, 10, 190);
        return img;
    };
    double u = 200, du = 30;
    TestImage first = frame(u);
    const auto ids = tracker.auto_detect(first.view(), t);
    ASSERT_EQ(ids.size(), 2u);
    for (int k = 1; k <= 40; ++k) {
        if (k % 10 == 0) du = -du;  // reversal
        u += du;
        t += 50'000'000;
        TestImage img = frame(u);
        const auto obs = tracker.update(img.view(), t);
        ASSERT_EQ(obs.size(), 2u);
        for (const auto& o : obs) {
            EXPECT_TRUE(o.measured) << "frame " << k;
            EXPECT_EQ(o.state, TrackState::kTracking) << "frame " << k;
            EXPECT_NEAR(o.u, o.id == ids[0] ? u : u + 88, 0.2) << "frame " << k;
        }
    }
}

TEST(DepthIndex, RingMeasuresTheSurfaceAroundTheMarkerNotItsDome) {
    // A tilted plane z = 200 + 0.1 X (plenoptic frame = NIR frame here) with a
    // marker at X = Y = 0 whose depth is wrong around it: a 2.5 mm dome read
    // 1.5 mm nearer than the plane up to 2 mm from its centre (the per-lens
    // estimate cannot follow it), and a few wild outliers in the ring.
    const int w = 400, h = 300;
    const double f = 600, c_x = 200, c_y = 150;
    std::vector<float> depth(size_t(w) * h);
    DepthGrid g{depth.data(), nullptr, w, h, f, f, c_x, c_y};
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double xn = (x - c_x) / f, yn = (y - c_y) / f;
            double z = 200.0 / (1 - 0.1 * xn);  // on the plane: z = 200 + 0.1 X
            if (std::hypot(xn * z, yn * z) < 2.0) z -= 1.5;
            depth[size_t(y) * w + x] = float(z);
        }
    }
    for (int k = 0; k < 8; ++k) depth[size_t(150 + 10) * w + 200 + 5 * k - 20] = 150.0f;  // outliers
    const NirPinhole nir{w, h, f, f, c_x, c_y};
    DepthIndex index;
    index.build(g, Eigen::Isometry3d::Identity(), nir, 5.0);
    const double px_per_mm = f / 200.0;
    const DepthQuery ring = index.query_ring(c_x, c_y, 2.5 * px_per_mm, 4.0 * px_per_mm);
    ASSERT_TRUE(ring.valid);
    EXPECT_NEAR(ring.z_mm, 200.0, 0.02);
    EXPECT_LT(ring.spread_mm, 0.05);
    EXPECT_GT(ring.points, 50);
    const DepthQuery centre = index.query(c_x, c_y, 5.0);  // the paper's: on the dome
    ASSERT_TRUE(centre.valid);
    EXPECT_NEAR(centre.z_mm, 198.5, 0.05);
    // Off a side of the grid: the ring lies on one side only -> no plane.
    EXPECT_FALSE(index.query_ring(w - 1, c_y, 2.5 * px_per_mm, 4.0 * px_per_mm).valid);
    EXPECT_FALSE(index.query_ring(c_x, c_y, 4.0, 3.0).valid);  // inner >= outer
}

TEST(Tracker2D, LastSeenBoxNeverTakesANeighboursGatedBlob) {
    // A and B 30 px apart; in one frame A is hidden and a spurious blob shows
    // up 30 px beyond B. B's own blob lies within A's last-seen box, the
    // spurious one within B's: an assignment that prefers more pairs would
    // give A B's blob and B the spurious one. B keeps its blob; A is OCCLUDED.
    Tracker2D tracker;
    int64_t t = 1'000'000'000;
    TestImage first(320, 200);
    first.dome(100, 100, 8, 190);
    first.dome(130, 100, 8, 190);
    const auto ids = tracker.auto_detect(first.view(), t);
    ASSERT_EQ(ids.size(), 2u);
    for (int k = 0; k < 3; ++k) {  // settle, static
        TestImage img = first;
        ASSERT_EQ(tracker.update(img.view(), t += 50'000'000).size(), 2u);
    }
    TestImage img(320, 200);
    img.dome(130, 100, 8, 190);  // B
    img.dome(160, 100, 8, 190);  // spurious
    const auto obs = tracker.update(img.view(), t += 50'000'000);
    ASSERT_EQ(obs.size(), 2u);
    for (const auto& o : obs) {
        if (o.id == ids[1]) {
            EXPECT_TRUE(o.measured);
            EXPECT_NEAR(o.u, 130, 0.2);
        } else {
            EXPECT_FALSE(o.measured);
            EXPECT_EQ(o.state, TrackState::kOccluded);
        }
    }
}

// --- who is who on a tool after its markers reappear (reidentify.h)

namespace {
// The square 8 mm fixture at 200 mm, face on, in normalised coordinates (slot k: id k).
std::vector<LayoutSlot> square_slots(double cx = 0, double cy = 0) {
    const double h = 4.0 / 200.0;
    return {{0, {cx - h, cy - h}}, {1, {cx + h, cy - h}}, {2, {cx - h, cy + h}}, {3, {cx + h, cy + h}}};
}
const double kGate = 0.35 * 8.0 / 200.0;
}  // namespace

TEST(Reidentify, ConfirmedMarkersGiveTheMotionAndTheOthersTheirSlots) {
    // The tool moved by (+6, +2) mm since its last pose; markers 0 and 1 were
    // tracked throughout; the tracker gave marker 2's blob to id 3 and 3's to 2.
    const auto slots = square_slots();
    const Eigen::Vector2d moved(6.0 / 200, 2.0 / 200);
    std::map<uint32_t, Eigen::Vector2d> measured = {
        {0, slots[0].predicted + moved}, {1, slots[1].predicted + moved},
        {3, slots[2].predicted + moved}, {2, slots[3].predicted + moved}};
    const ReidentifyResult r = reidentify_on_layout(slots, measured, {2, 3}, kGate);
    ASSERT_TRUE(r.checked);
    EXPECT_EQ(r.relabel, (std::map<uint32_t, uint32_t>{{2, 3}, {3, 2}}));
    EXPECT_EQ(r.confirmed, (std::set<uint32_t>{2, 3}));
    // Right as they are: confirmed, nothing relabelled.
    std::swap(measured[2], measured[3]);
    const ReidentifyResult ok = reidentify_on_layout(slots, measured, {2, 3}, kGate);
    EXPECT_TRUE(ok.relabel.empty());
    EXPECT_EQ(ok.confirmed, (std::set<uint32_t>{2, 3}));
}

TEST(Reidentify, AllReappearedUseTheCentroidAndAMoveLargerThanTheSpacingIsNoProblem) {
    // Every marker hidden, the tool moved 20 mm (two and a half spacings) meanwhile, and the
    // tracker's ids are rotated by one slot: the centroid gives the motion.
    const auto slots = square_slots();
    const Eigen::Vector2d moved(20.0 / 200, -3.0 / 200);
    std::map<uint32_t, Eigen::Vector2d> measured;
    for (uint32_t k = 0; k < 4; ++k) measured[(k + 1) % 4] = slots[k].predicted + moved;
    const ReidentifyResult r = reidentify_on_layout(slots, measured, {0, 1, 2, 3}, kGate);
    ASSERT_TRUE(r.checked);
    EXPECT_EQ(r.relabel, (std::map<uint32_t, uint32_t>{{1, 0}, {2, 1}, {3, 2}, {0, 3}}));
    EXPECT_EQ(r.confirmed.size(), 4u);
    // Three of the four seen, none confirmed: only one placement of the three fits the square.
    measured.erase(0);  // the blob on slot 3
    const ReidentifyResult three = reidentify_on_layout(slots, measured, {1, 2, 3}, kGate);
    ASSERT_TRUE(three.checked);
    EXPECT_EQ(three.relabel, (std::map<uint32_t, uint32_t>{{1, 0}, {2, 1}, {3, 2}}));
    EXPECT_EQ(three.confirmed.size(), 3u);
    // Two of a row: the other row fits as well, so nobody is confirmed.
    measured.erase(3);  // the blobs on slots 0 and 1 remain
    const ReidentifyResult row = reidentify_on_layout(slots, measured, {1, 2}, kGate);
    EXPECT_TRUE(row.confirmed.empty());
    EXPECT_TRUE(row.relabel.empty());
}

// 64 markers on an 8 x 8 grid, 90 px apart, all hidden under a fold and back
// 130 px further, with the tracker's ids a row off: too many slots to try
// every placement, so the translation that places every seen marker is voted
// for. All 64 back fit one way only; a 3 x 3 block of them fits a column or a
// row over as well (the grid repeats), and stays candidates.
TEST(Reidentify, ManyMarkersAllBackAreVotedIntoPlace) {
    std::vector<LayoutSlot> slots;
    for (uint32_t k = 0; k < 64; ++k) slots.push_back({k, Eigen::Vector2d(90.0 * (k % 8), 90.0 * (k / 8))});
    const Eigen::Vector2d moved(130, -40);
    const auto seen_block = [&](uint32_t size) {
        std::map<uint32_t, Eigen::Vector2d> measured;
        std::set<uint32_t> open;
        for (uint32_t r = 0; r < size; ++r) {
            for (uint32_t c = 0; c < size; ++c) {
                const uint32_t truly = r * 8 + c, guess = (truly + 8) % 64;  // the tracker's: a row off
                measured[guess] = slots[truly].predicted + moved + Eigen::Vector2d(0.3, -0.2);
                open.insert(guess);
            }
        }
        return reidentify_on_layout(slots, measured, open, 0.35 * 90);
    };
    const ReidentifyResult all = seen_block(8);
    ASSERT_TRUE(all.offset_known);
    EXPECT_NEAR((all.offset - moved).norm(), 0.0, 0.5);
    EXPECT_EQ(all.confirmed.size(), 64u);
    EXPECT_EQ(all.relabel.size(), 64u);
    for (const auto& [guess, truly] : all.relabel) EXPECT_EQ(truly, (guess + 56) % 64);
    const ReidentifyResult block = seen_block(3);
    EXPECT_TRUE(block.confirmed.empty());
    EXPECT_TRUE(block.relabel.empty());
}

TEST(Reidentify, ABlobFarFromEveryFreeSlotStaysACandidate) {
    const auto slots = square_slots();
    std::map<uint32_t, Eigen::Vector2d> measured = {
        {0, slots[0].predicted}, {1, slots[1].predicted}, {2, slots[2].predicted},
        {3, slots[3].predicted + Eigen::Vector2d(0.5 * 8.0 / 200, 0)}};  // half a spacing off: not sure
    const ReidentifyResult r = reidentify_on_layout(slots, measured, {3}, kGate);
    ASSERT_TRUE(r.checked);
    EXPECT_TRUE(r.relabel.empty());
    EXPECT_TRUE(r.confirmed.empty());
    // Nothing unconfirmed: nothing to do.
    EXPECT_FALSE(reidentify_on_layout(slots, measured, {}, kGate).checked);
}

TEST(Tracker2D, RelabelSwapsAndMovesTheIdsOfHiddenMarkers) {
    Tracker2D tracker;
    TestImage img(480, 200);
    img.dome(60, 100, 10, 190);
    img.dome(200, 100, 10, 190);
    img.dome(340, 100, 10, 190);
    const auto ids = tracker.auto_detect(img.view(), 1'000'000'000);
    ASSERT_EQ(ids, (std::vector<uint32_t>{0, 1, 2}));
    const auto uv_of = [&](uint32_t id) {
        const auto obs = tracker.update(img.view(), 1'050'000'000 + 50'000'000 * int64_t(id));
        for (const auto& o : obs) {
            if (o.id == id) return o.u;
        }
        return -1.0;
    };
    // 0 <-> 2: a swap.
    auto changed = tracker.relabel({{0, 2}, {2, 0}});
    ASSERT_TRUE(changed);
    EXPECT_EQ(*changed, (std::map<uint32_t, uint32_t>{{0, 2}, {2, 0}}));
    EXPECT_NEAR(uv_of(0), 340, 0.5);
    EXPECT_NEAR(uv_of(2), 60, 0.5);
    // 1 -> 0 only: the track that held 0 takes the id 1 gave up.
    changed = tracker.relabel({{1, 0}});
    ASSERT_TRUE(changed);
    EXPECT_EQ(*changed, (std::map<uint32_t, uint32_t>{{0, 1}, {1, 0}}));
    EXPECT_NEAR(uv_of(0), 200, 0.5);
    EXPECT_NEAR(uv_of(1), 340, 0.5);
    // Unknown ids, or two tracks onto one id: refused, nothing changed.
    EXPECT_FALSE(tracker.relabel({{7, 0}}));
    EXPECT_FALSE(tracker.relabel({{0, 2}, {1, 2}}));
    EXPECT_NEAR(uv_of(1), 340, 0.5);
}

TEST(Tracker2D, AHiddenMarkerReseededWhereItsToolSaysIsFoundThere) {
    // A marker hidden for a few frames reappears 150 px from where it was last seen, outside
    // every box it searches; reseeded there (its tool's layout says so), it is found at once,
    // with its id. A marker that is seen cannot be reseeded.
    Tracker2DParams p;
    Tracker2D tracker(p);
    TestImage first(480, 200);
    first.dome(100, 100, 10, 190);
    ASSERT_EQ(tracker.auto_detect(first.view(), 1'000'000'000).size(), 1u);
    EXPECT_FALSE(tracker.reseed(0, 250, 100, 5));
    int64_t t = 1'000'000'000;
    for (int k = 0; k < 3; ++k) {
        t += 50'000'000;
        TestImage empty(480, 200);
        ASSERT_FALSE(tracker.update(empty.view(), t)[0].measured);
    }
    EXPECT_TRUE(tracker.reseed(0, 250, 100, 5));
    EXPECT_FALSE(tracker.reseed(7, 250, 100, 5));
    TestImage back(480, 200);
    back.dome(252, 101, 10, 190);
    t += 50'000'000;
    const auto obs = tracker.update(back.view(), t);
    ASSERT_EQ(obs.size(), 1u);
    EXPECT_EQ(obs[0].id, 0u);
    EXPECT_TRUE(obs[0].measured);
    EXPECT_NEAR(obs[0].u, 252, 0.5);
}
