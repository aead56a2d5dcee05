// Re-identification of reappearing markers on a known layout.
#include "nirtrack/track/reidentify.h"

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
#include "nirtrack/track/tool_fit.h"
#include "nirtrack/track/tracker2d.h"
#include "test_image.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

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
    std::map<uint32_t, Eigen::Vector2d> measured = {{0, slots[0].predicted + moved},
                                                    {1, slots[1].predicted + moved},
                                                    {3, slots[2].predicted + moved},
                                                    {2, slots[3].predicted + moved}};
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
        {0, slots[0].predicted},
        {1, slots[1].predicted},
        {2, slots[2].predicted},
        {3, slots[3].predicted + Eigen::Vector2d(0.5 * 8.0 / 200, 0)}};  // half a spacing off: not sure
    const ReidentifyResult r = reidentify_on_layout(slots, measured, {3}, kGate);
    ASSERT_TRUE(r.checked);
    EXPECT_TRUE(r.relabel.empty());
    EXPECT_TRUE(r.confirmed.empty());
    // Nothing unconfirmed: nothing to do.
    EXPECT_FALSE(reidentify_on_layout(slots, measured, {}, kGate).checked);
}
