// The bench's clock and pacing, its reference messages and the region a
// served camera copies.
#include "nirtrack/sim/schedule.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/sim/bench_outputs.h"
#include "nirtrack/sim/gige_camera_server.h"
#include "nirtrack/sim/reference_messages.h"

using namespace nirtrack;
using namespace nirtrack::sim;

TEST(SimClock, StampsAreSimulationTimeAndWallRunsAtTheSpeedFactor) {
    const SimClock clock{1'000'000'000'000, 2.0};
    EXPECT_EQ(clock.stamp_of_t(1.5), 1'001'500'000'000);
    EXPECT_EQ(clock.wall_of_t(1.5), 1'000'750'000'000);  // twice as fast as the wall clock
    EXPECT_DOUBLE_EQ(clock.t_of_wall(clock.wall_of_t(3.0)), 3.0);
}

TEST(SimClock, AServedFrameEndsOnItsPeriodOrAfterItsTrigger) {
    const SimClock clock{0, 1.0};
    // Free running at 20 Hz: a request 70 ms in has the frame that ended at 50 ms.
    EXPECT_NEAR(frame_end_time(clock, 70'000'000, false, 50'000, 25'000), 0.05, 1e-12);
    EXPECT_NEAR(frame_end_time(clock, 100'000'000, false, 50'000, 25'000), 0.10, 1e-12);  // on the grid
    // Triggered: the exposure starts at the trigger.
    EXPECT_NEAR(frame_end_time(clock, 70'000'000, true, 50'000, 25'000), 0.095, 1e-12);
    // At speed 2 the camera's wall period is half the simulation period.
    const SimClock fast{0, 2.0};
    EXPECT_NEAR(frame_end_time(fast, 35'000'000, false, 25'000, 25'000), 0.05, 1e-12);
}

TEST(FramePacer, FramesMoreThanOneBehindAreSkipped) {
    FramePacer p(20.0);
    EXPECT_EQ(p.skip_behind(0.07), 0u);  // frame 1 is due: not behind
    EXPECT_EQ(p.index(), 0u);
    p.next();
    EXPECT_DOUBLE_EQ(p.start_time(), 0.05);
    EXPECT_EQ(p.skip_behind(0.26), 4u);  // frame 5 is due: 1..4 skipped
    EXPECT_EQ(p.index(), 5u);
    EXPECT_DOUBLE_EQ(p.start_time(), 0.25);
}

TEST(ReferenceSchedule, StreamsInTimeOrderAtTheirRates) {
    ReferenceSchedule s(true, 100.0, 60.0, true, 20.0, 25'000);
    int robot = 0, tracker = 0, nir = 0;
    double last = -1;
    std::vector<ReferenceSchedule::Event> first;
    for (;;) {
        const auto due = s.next();
        ASSERT_NE(due.event, ReferenceSchedule::Event::kNone);
        if (due.t_s >= 1.0) break;
        EXPECT_GE(due.t_s, last);
        last = due.t_s;
        if (first.size() < 2) first.push_back(due.event);
        robot += due.event == ReferenceSchedule::Event::kRobot;
        tracker += due.event == ReferenceSchedule::Event::kTracker;
        nir += due.event == ReferenceSchedule::Event::kNir;
        s.done(due.event);
    }
    EXPECT_EQ(robot, 100);
    EXPECT_EQ(tracker, 60);
    EXPECT_EQ(nir, 20);  // each once its 25 ms exposure has ended: 0.025, 0.075, ..., 0.975
    ASSERT_EQ(first.size(), 2u);
    EXPECT_EQ(first[0],
              ReferenceSchedule::Event::kRobot);  // a tie at t = 0 goes to the robot, then the tracker
    EXPECT_EQ(first[1], ReferenceSchedule::Event::kTracker);
    ReferenceSchedule none(false, 100.0, 60.0, false, 20.0, 25'000);
    EXPECT_EQ(none.next().event, ReferenceSchedule::Event::kNone);
    ReferenceSchedule frames_only(false, 100.0, 60.0, true, 20.0, 25'000);
    EXPECT_EQ(frames_only.next().event, ReferenceSchedule::Event::kNir);
    EXPECT_NEAR(frames_only.next().t_s, 0.025, 1e-12);
}

TEST(ReferenceMessages, TheTrackerIsCoveredByBloodAndAShaftOverTheMarkers) {
    ScenarioOptions s;
    const Rig rig = make_rig(s);
    const SceneState scene = scene_at(s, rig, 0.0);
    std::mt19937_64 rng(1), before(1);
    msg::OpticalTrackerPose p = tracker_pose_message(scene, s, 1.0, 42, 0.35, rng);
    EXPECT_TRUE(p.visible());
    EXPECT_EQ(p.header().stamp_ns(), 42);
    EXPECT_DOUBLE_EQ(p.rms_mm(), 0.35);
    EXPECT_NE(rng(), before());  // the noise was drawn
    s.occlusion_kind = "blood";
    std::mt19937_64 a(5), b(5);
    p = tracker_pose_message(scene, s, 1.0, 43, 0.35, a);
    EXPECT_FALSE(p.visible());
    EXPECT_EQ(a(), b());  // a covered pose draws no noise
    // The robot's pose: the fixture's, within its noise.
    std::mt19937_64 r(3);
    const msg::RobotPose robot = robot_pose_message(scene, 7, 0.05, r);
    const Eigen::Vector3d t(robot.base_T_tool().translation_mm().x(),
                            robot.base_T_tool().translation_mm().y(),
                            robot.base_T_tool().translation_mm().z());
    EXPECT_LT((t - scene.world_T_tool.translation()).norm(), 0.5);
    EXPECT_GT((t - scene.world_T_tool.translation()).norm(), 0.0);
    EXPECT_EQ(robot.base_T_tool().child_frame().to_string(), "tool/fixture");
}

// Realistic: the robot reports its flange; the fixture sits on it at the configured offset.
TEST(ReferenceMessages, TheRobotReportsItsFlangeWithTheFixtureAtItsOffset) {
    ScenarioOptions s;
    RobotModel robot;
    ASSERT_TRUE(robot_model(s, robot));
    EXPECT_NEAR(robot.flange_T_fixture.translation().norm(), Eigen::Vector3d(10, -6, 42).norm(), 1e-9);
    EXPECT_NEAR(robot.latency_s, 0.004, 1e-12);
    const Rig rig = make_rig(s);
    const SceneState scene = scene_at(s, rig, 3.0);
    std::mt19937_64 r(3);
    const msg::RobotPose pose = robot_pose_message(scene, 7, 0.0, r, robot.flange_T_fixture);
    EXPECT_EQ(pose.base_T_tool().child_frame().to_string(), "tool/flange");
    const Eigen::Isometry3d base_T_flange = geometry::from_msg(pose.base_T_tool());
    EXPECT_TRUE((base_T_flange * robot.flange_T_fixture).isApprox(scene.world_T_tool, 1e-9));
    s.realism.robot_flange_T_fixture = "1 2 3";
    EXPECT_FALSE(robot_model(s, robot));
    EXPECT_FALSE(s.validate());
    s.preset = "ideal";
    s.realism.robot_flange_T_fixture = "10 -6 42 4 -3 15";
    ASSERT_TRUE(robot_model(s, robot));
    EXPECT_TRUE(robot.flange_T_fixture.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(ReferenceMessages, OracleDepthIsTheTrueDepthWithItsStamp) {
    ScenarioOptions s;
    s.motion_path = "static";
    const Rig rig = make_rig(s);
    const msg::PlenopticDescription d = plenoptic_description(rig);
    OracleDepth exact(s, rig, d, 0.25, 0.0);
    const msg::DepthImage& a = exact.render(3, 0.1, 555);
    EXPECT_EQ(a.header().stamp_ns(), 555);
    EXPECT_EQ(a.source_seq(), 3u);
    EXPECT_EQ(a.width_px(), static_cast<uint32_t>(std::lround(d.virtual_width_px() * 0.25)));
    size_t finite = 0;
    for (size_t i = 0; i < a.depth_mm().size(); ++i) {
        const bool ok = std::isfinite(a.depth_mm()[i]);
        finite += ok;
        EXPECT_EQ(a.confidence()[i], ok ? 1.0f : 0.0f);
    }
    EXPECT_GT(finite, a.depth_mm().size() / 2);
    const std::vector<float> truth = a.depth_mm();
    OracleDepth noisy(s, rig, d, 0.25, 0.2);
    const msg::DepthImage& b = noisy.render(3, 0.1, 555);
    double sq = 0;
    size_t n = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
        if (!std::isfinite(truth[i])) continue;
        sq += std::pow(b.depth_mm()[i] - truth[i], 2);
        ++n;
    }
    EXPECT_NEAR(std::sqrt(sq / n), 0.2, 0.02);
}

TEST(GigeCamera, ARegionIsCopiedAndMono16HoldsTheEightBitValues) {
    const int w = 8, h = 6;
    std::vector<uint8_t> full(w * h);
    for (int i = 0; i < w * h; ++i) full[i] = static_cast<uint8_t>(i);
    std::vector<uint8_t> out(3 * 2);
    FrameRequest r{out.data(), 3, 2, 4, 3, 1000, 1, 0, 0, false, MonoFormat::kMono8};
    copy_region(full, w, h, r);
    EXPECT_EQ(out, (std::vector<uint8_t>{28, 29, 30, 36, 37, 38}));
    std::vector<uint8_t> wide(3 * 2 * 2);
    FrameRequest r16{wide.data(), 3, 2, 4, 3, 1000, 1, 0, 0, false, MonoFormat::kMono16};
    copy_region(full, w, h, r16);
    EXPECT_EQ(wide[0] | (wide[1] << 8), 28 * 257);
    // A region past the sensor's edge repeats its last row and column.
    FrameRequest edge{out.data(), 3, 2, 6, 5, 1000, 1, 0, 0, false, MonoFormat::kMono8};
    copy_region(full, w, h, edge);
    EXPECT_EQ(out, (std::vector<uint8_t>{46, 47, 47, 46, 47, 47}));
}

// A 12-bit sensor image served in each format: Mono8 its top 8 bits, Mono12 as it is, Mono12Packed
// packed, Mono16 over the full 16-bit range.
TEST(GigeCamera, ATwelveBitReadoutInEachFormat) {
    const int w = 4, h = 2;
    const std::vector<uint16_t> full = {0xABC, 0x123, 0xFFF, 0x000, 0x010, 0x7FF, 0x800, 0x001};
    std::vector<uint8_t> out(w * h * 2);
    FrameRequest r{out.data(), w, h, 0, 0, 1000, 1, 0, 0, false, MonoFormat::kMono8};
    copy_region12(full, w, h, r);
    EXPECT_EQ(std::vector<uint8_t>(out.begin(), out.begin() + 8),
              (std::vector<uint8_t>{0xAB, 0x12, 0xFF, 0x00, 0x01, 0x7F, 0x80, 0x00}));
    r.format = MonoFormat::kMono12;
    copy_region12(full, w, h, r);
    for (int i = 0; i < w * h; ++i) EXPECT_EQ(out[2 * i] | out[2 * i + 1] << 8, full[i]);
    r.format = MonoFormat::kMono16;
    copy_region12(full, w, h, r);
    EXPECT_EQ(out[0] | out[1] << 8, 0xABCA);
    EXPECT_EQ(out[4] | out[5] << 8, 0xFFFF);
    r.format = MonoFormat::kMono12Packed;
    copy_region12(full, w, h, r);
    EXPECT_EQ(std::vector<uint8_t>(out.begin(), out.begin() + 6),
              (std::vector<uint8_t>{0xAB, 0x3C, 0x12, 0xFF, 0x0F, 0x00}));
    std::vector<uint16_t> back(w * h);
    mono_to_mono16(MonoFormat::kMono12Packed, out.data(), w * h, back.data());
    for (int i = 0; i < w * h; ++i) EXPECT_EQ(back[i], full[i] << 4);
    // An 8-bit render served as Mono12: 16 codes per 8-bit code.
    const std::vector<uint8_t> full8 = {0, 1, 200, 255, 0, 0, 0, 0};
    r.format = MonoFormat::kMono12;
    copy_region(full8, w, h, r);
    EXPECT_EQ(out[4] | out[5] << 8, 200 * 16);
}
