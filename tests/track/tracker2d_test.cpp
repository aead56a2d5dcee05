// The 2D tracker: identities through crossings, occlusion and loss; the background model in use.
#include "nirtrack/track/tracker2d.h"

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

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

namespace {

// A textured background that a plane fits only roughly over a marker's ring
// (features of 47 to 113 px, +-18 DN; the bench's are 37 to 300 px),
// optionally moving by (su, sv).
void textured(TestImage& img, double su = 0, double sv = 0) {
    for (int y = 0; y < img.h; ++y) {
        for (int x = 0; x < img.w; ++x) {
            const double X = x - su, Y = y - sv;
            const double t = 40 + 8 * std::sin(2 * M_PI * X / 67 + 1) * std::sin(2 * M_PI * Y / 89) +
                             6 * std::sin(2 * M_PI * (X + Y) / 113 + 2) +
                             4 * std::cos(2 * M_PI * (X - 0.6 * Y) / 47);
            img.px[size_t(y) * img.w + x] = uint8_t(std::round(t));
        }
    }
}

struct TextureRun {
    double rms_px = 0;         // centre error, frames 90..159
    int from_model = 0;        // of those frames
    int early_from_model = 0;  // frames 1..40 (the marker has not left where it started)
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
        if (texture_moves)
            textured(img, 0.7 * k, 0.45 * k);
        else
            textured(img);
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

TEST(Tracker2D, AutoDetectSkipsGlintsButNotADimMarker) {
    // Four markers (one dim, as under blood: peak 120 over 40) and six glints
    // of wet tissue (radius 3.5 px, peak 140): every blob passes the gray and
    // shape tests, but the glints' signal is ~1 % of a marker's.
    auto scene = [] {
        TestImage img(640, 320);
        img.dome(100, 100, 12, 190);
        img.dome(300, 100, 12, 190);
        img.dome(500, 100, 12, 190);
        img.dome(300, 240, 12, 80);
        for (int k = 0; k < 6; ++k) img.dome(60 + 100 * k, 180 + 20 * (k % 2), 3.5, 100);
        return img;
    };
    const TestImage img = scene();
    BlobDetector detector;
    detector.begin_frame(img.view());
    std::vector<Blob> all;
    detector.detect(PixelRect{0, 0, img.w, img.h}, BlobParams{}, all);
    ASSERT_EQ(all.size(), 10u) << "every glint passes the blob tests: the flux test is what rejects them";
    Tracker2D tracker;
    const auto ids = tracker.auto_detect(img.view(), 1'000'000'000);
    ASSERT_EQ(ids.size(), 4u);
    const auto obs = tracker.update(img.view(), 1'050'000'000);
    ASSERT_EQ(obs.size(), 4u);
    int dim = 0;
    for (const auto& o : obs) dim += std::hypot(o.u - 300, o.v - 240) < 1.0;
    EXPECT_EQ(dim, 1) << "the dim marker is started";
    Tracker2DParams every;
    every.auto_min_flux_ratio = 0;
    Tracker2D all_blobs(every);
    EXPECT_EQ(all_blobs.auto_detect(img.view(), 1'000'000'000).size(), 10u);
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

// Over a static textured background, once the marker has moved off where it
// started, every pixel under it was seen uncovered: measured against what it
// showed then, the centre is not pulled by the texture, as it is with the
// ring's plane. Until then (nothing seen under it) the plane stands in.
TEST(Tracker2D, BackgroundModelRemovesTheTextureUnderAMovingMarker) {
    const TextureRun with = run_over_texture(true, false), without = run_over_texture(false, false);
    std::printf(
        "marker over a static texture: centre RMS %.4f px with the background model (used in %d of 70 "
        "frames; "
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
    std::printf(
        "marker moving with its texture: centre RMS %.4f px with the background model on (used in %d of 70 "
        "frames), %.4f px with it off\n",
        with.rms_px, with.from_model, without.rms_px);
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

TEST(Tracker2D, AHiddenMarkerTakesASmallBlobOnlyWhereItWentUnder) {
    // A marker moving 2 px a frame is hidden for 6 frames; a glint of wet tissue (a fifth of its
    // area) lies 75 px ahead of where it went under, inside its grown gate. The relaxed size test
    // of a hidden marker holds only where it went under: it must stay hidden rather than run to
    // the glint (where a neighbour's blob could later be taken in its place). Coming out small
    // where it went under, it is taken at once. A tracker whose size test is as relaxed
    // everywhere takes the glint: the gate does reach it.
    const auto run = [](Tracker2DParams p, bool* took_glint, bool* back_small) {
        Tracker2D tracker(p);
        int64_t t = 1'000'000'000;
        double u = 80;
        const double glint_u = 80 + 2 * 20 + 75, glint_v = 100;
        *took_glint = *back_small = false;
        for (int k = 0; k <= 28; ++k) {
            TestImage img(400, 200);
            const bool hidden = k >= 20 && k < 26;
            if (!hidden) img.dome(u, 100, k == 26 ? 6 : 12, 190);  // out from under: small at first
            if (k >= 20) img.dome(glint_u, glint_v, 5.5, 110);
            if (k == 0) {
                EXPECT_EQ(tracker.auto_detect(img.view(), t).size(), 1u);
            } else {
                const auto obs = tracker.update(img.view(), t);
                EXPECT_EQ(obs.size(), 1u);
                if (hidden && obs[0].measured && std::hypot(obs[0].u - glint_u, obs[0].v - glint_v) < 2) {
                    *took_glint = true;
                }
                if (k == 26) *back_small = obs[0].measured && std::abs(obs[0].u - u) < 2;
            }
            t += 50'000'000;
            if (!hidden) u += 2;
        }
    };
    bool took_glint = false, back_small = false;
    run(Tracker2DParams{}, &took_glint, &back_small);
    EXPECT_FALSE(took_glint);
    EXPECT_TRUE(back_small);
    Tracker2DParams everywhere;
    everywhere.size_ratio_min = everywhere.size_ratio_min_hidden;
    run(everywhere, &took_glint, &back_small);
    EXPECT_TRUE(took_glint) << "the glint is inside the hidden marker's gate";
}

TEST(Tracker2D, AHiddenMarkerNeverTakesAFarGlintSoThatANeighbourTakesItsBlob) {
    // Two static markers 90 px apart, both hidden for 5 frames (their gates grow past 90 px). The
    // left one comes back where it went under, and a glint as large as a marker but far dimmer
    // appears 90 px to its left, which only the left one's grown gate reaches. The assignment
    // takes the most pairs first: the left marker took the glint and the right one the left
    // one's blob (the realistic bench's tissue under a shaft: the row shifted by one marker).
    // A far blob must be about as bright as the marker (tracker.far_contrast_ratio_min); with
    // the test off, the swap is there.
    const auto run = [](Tracker2DParams p, bool* left_ok, bool* right_took_it) {
        Tracker2D tracker(p);
        int64_t t = 1'000'000'000;
        const auto frame = [&](bool visible, bool back) {
            TestImage img(480, 200);
            if (visible || back) img.dome(250, 100, 12, 190);
            if (visible) img.dome(340, 100, 12, 190);
            if (back) img.dome(160, 100, 12, 75);  // the glint
            return img;
        };
        TestImage img0 = frame(true, false);
        EXPECT_EQ(tracker.auto_detect(img0.view(), t).size(), 2u);  // ids 0 (left), 1 (right)
        std::vector<MarkerObservation> obs;
        for (int k = 1; k <= 26; ++k) {
            t += 50'000'000;
            TestImage img = frame(k < 20, k == 26);
            obs = tracker.update(img.view(), t);
        }
        *left_ok = obs[0].measured && std::abs(obs[0].u - 250) < 1;
        *right_took_it = obs[1].measured && std::abs(obs[1].u - 250) < 1;
    };
    bool left_ok = false, right_took_it = false;
    run(Tracker2DParams{}, &left_ok, &right_took_it);
    EXPECT_TRUE(left_ok);
    EXPECT_FALSE(right_took_it);
    Tracker2DParams off;
    off.far_contrast_ratio_min = 0;
    run(off, &left_ok, &right_took_it);
    EXPECT_TRUE(right_took_it)
        << "without the test the glint is taken and the right marker has the left one's blob";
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
