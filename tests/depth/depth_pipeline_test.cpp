// nirtrack-depth's per-frame work in process: a rendered bench raw frame
// through DepthPipeline, with the checks it makes on frames and descriptions.
#include "nirtrack/depth/depth_pipeline.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <string>

#include "nirtrack/common/clock.h"
#include "nirtrack/sim/bench_outputs.h"
#include "nirtrack/sim/plenoptic_renderer.h"
#include "nirtrack/sim/scene.h"

using namespace nirtrack;
using namespace nirtrack::depth;

namespace {

struct Bench {
    sim::ScenarioOptions s;
    sim::Rig rig;
    msg::PlenopticDescription description;
    msg::Image raw;
    Bench() {
        s.motion_path = "static";
        rig = sim::make_rig(s);
        description = sim::plenoptic_description(rig);
        const int w = static_cast<int>(description.sensor_width_px()),
                  h = static_cast<int>(description.sensor_height_px());
        std::vector<uint8_t> pixels(static_cast<size_t>(w) * h);
        sim::PlenopticRenderer r(s, rig);
        r.render(sim::scene_at(s, rig, 0.0), s.plenoptic_exposure_us, s.plenoptic_gain, 0, pixels.data(), w);
        raw.header().stamp_ns(123'000'000);
        raw.header().seq(7);
        raw.width_px(static_cast<uint32_t>(w));
        raw.height_px(static_cast<uint32_t>(h));
        raw.step_bytes(static_cast<uint32_t>(w));
        raw.encoding("mono8");
        raw.exposure_us(s.plenoptic_exposure_us);
        raw.gain(s.plenoptic_gain);
        raw.data(pixels);
    }
};

const Bench& bench() {
    static const Bench b;
    return b;
}

struct Counts {
    std::map<std::string, uint64_t> added, values;
    std::vector<std::string> errors;
    DepthPipeline make(DepthOptions o) {
        return DepthPipeline(
            std::move(o), [this](const std::string& n, uint64_t d) { added[n] += d; },
            [this](const std::string& n, uint64_t v) { values[n] = v; },
            [this](const std::string& m) { errors.push_back(m); });
    }
};

DepthOptions cpu_options() {
    DepthOptions o;
    o.backend = "cpu";
    o.threads = 2;
    return o;
}

size_t valid_depths(const msg::DepthImage& d) {
    size_t n = 0;
    for (float z : d.depth_mm()) n += std::isfinite(z);
    return n;
}

}  // namespace

TEST(DepthPipeline, ADenseFrameGivesItsDepthStampedWithTheExposure) {
    const Bench& b = bench();
    Counts c;
    DepthPipeline p = c.make(cpu_options());
    ASSERT_TRUE(p.start());
    EXPECT_NE(p.engine_note().find("CPU"), std::string::npos) << p.engine_note();
    DepthFrameOutputs out;
    // No description yet: the frame is counted and nothing comes out.
    p.push_frame(b.raw);
    EXPECT_FALSE(p.process_next(std::chrono::milliseconds(0), out));
    EXPECT_EQ(c.added["frames.no_description"], 1u);

    p.offer_description(b.description);
    p.push_frame(b.raw);
    ASSERT_TRUE(p.process_next(std::chrono::milliseconds(100), out));
    EXPECT_EQ(out.image.header().stamp_ns(), 123'000'000);
    EXPECT_EQ(out.image.source_seq(), 7u);
    EXPECT_FALSE(out.image.targeted());
    EXPECT_GT(out.compute_ns, 0);
    const size_t valid = valid_depths(out.image);
    EXPECT_GT(valid, out.image.depth_mm().size() / 2);
    ASSERT_TRUE(out.total_focus);  // the first dense frame has one
    EXPECT_EQ(out.total_focus->header().stamp_ns(), 123'000'000);
    EXPECT_EQ(c.added["frames.processed"], 1u);
    EXPECT_GT(c.values["lenses.valid_last"], 0u);
    // The next frame has no total focus (every 5th).
    p.push_frame(b.raw);
    ASSERT_TRUE(p.process_next(std::chrono::milliseconds(100), out));
    EXPECT_FALSE(out.total_focus);

    // Mono16 frames are matched on their high bytes: the same depth.
    msg::Image m16 = b.raw;
    m16.encoding("mono16");
    m16.step_bytes(2 * b.raw.width_px());
    std::vector<uint8_t> wide(2 * b.raw.data().size());
    for (size_t k = 0; k < b.raw.data().size(); ++k) {
        wide[2 * k] = 0x5a;                 // low byte: dropped
        wide[2 * k + 1] = b.raw.data()[k];  // little-endian high byte
    }
    m16.data(wide);
    DepthFrameOutputs out16;
    p.push_frame(m16);
    ASSERT_TRUE(p.process_next(std::chrono::milliseconds(100), out16));
    EXPECT_EQ(valid_depths(out16.image), valid_depths(out.image));
}

TEST(DepthPipeline, RefusesFramesAndCalibrationsOfAnotherCamera) {
    const Bench& b = bench();
    Counts c;
    DepthPipeline p = c.make(cpu_options());
    p.offer_description(b.description);
    DepthFrameOutputs out;
    msg::Image small = b.raw;
    small.width_px(b.raw.width_px() / 2);
    small.step_bytes(b.raw.width_px() / 2);
    p.push_frame(small);
    EXPECT_FALSE(p.process_next(std::chrono::milliseconds(100), out));
    msg::Image rgb = b.raw;
    rgb.encoding("rgb8");
    p.push_frame(rgb);
    EXPECT_FALSE(p.process_next(std::chrono::milliseconds(100), out));
    msg::Image cut = b.raw;
    cut.data().resize(cut.data().size() / 2);
    p.push_frame(cut);
    EXPECT_FALSE(p.process_next(std::chrono::milliseconds(100), out));
    EXPECT_EQ(c.added["frames.rejected"], 3u);
    EXPECT_EQ(c.added["frames.processed"], 0u);

    msg::PlenopticDescription other = b.description;
    other.mla_columns(other.mla_columns() + 1);
    p.offer_calibrated(other);
    EXPECT_EQ(c.added["calibration.rejected"], 1u);
    ASSERT_EQ(c.errors.size(), 1u);
    EXPECT_NE(c.errors[0].find("another camera"), std::string::npos);
    msg::PlenopticDescription calibrated = b.description;
    calibrated.metric().fit_rms_mm(0.2);
    p.offer_calibrated(calibrated);
    EXPECT_EQ(c.added["calibration.accepted"], 1u);
    // The camera's own description again does not replace the calibrated one.
    p.offer_description(b.description);
    p.push_frame(b.raw);
    EXPECT_TRUE(p.process_next(std::chrono::milliseconds(100), out));
}

TEST(DepthPipeline, TargetedMatchesOnlyNearFreshRequestsAndTheQueueDropsTheOldest) {
    const Bench& b = bench();
    Counts c;
    DepthOptions o = cpu_options();
    o.mode = DepthMode::kTargeted;
    o.queue = 1;
    DepthPipeline p = c.make(o);
    p.offer_description(b.description);
    DepthFrameOutputs out;
    p.push_frame(b.raw);
    ASSERT_TRUE(p.process_next(std::chrono::milliseconds(100), out));
    EXPECT_TRUE(out.image.targeted());
    EXPECT_EQ(valid_depths(out.image), 0u);  // no request: no lens
    EXPECT_FALSE(out.total_focus);
    msg::DepthRequest r;
    msg::DepthRegion region;
    region.u_px(0.5 * b.description.virtual_width_px());
    region.v_px(0.5 * b.description.virtual_height_px());
    region.radius_px(40);
    r.regions().push_back(region);
    p.set_requests(r, realtime_ns());
    msg::Image second = b.raw;
    second.header().seq(8);
    p.push_frame(b.raw);
    p.push_frame(second);  // the queue holds one: the first is dropped
    EXPECT_EQ(c.added["frames.dropped"], 1u);
    ASSERT_TRUE(p.process_next(std::chrono::milliseconds(100), out));
    EXPECT_EQ(out.image.source_seq(), 8u);
    const size_t near = valid_depths(out.image);
    EXPECT_GT(near, 0u);
    EXPECT_LT(near, out.image.depth_mm().size() / 4);
    // A stale request is ignored.
    p.set_requests(r, realtime_ns() - 5'000'000'000LL);
    p.push_frame(b.raw);
    ASSERT_TRUE(p.process_next(std::chrono::milliseconds(100), out));
    EXPECT_EQ(valid_depths(out.image), 0u);
}
