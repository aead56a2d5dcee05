#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "nirtrack/capture/auto_exposure.h"
#include "nirtrack/capture/frame_timing.h"
#include "nirtrack/capture/gige_discovery.h"
#include "nirtrack/common/gige_link.h"

namespace nirtrack::capture {
namespace {

TEST(FrameClock, HostClockMovesTheStampToTheExposureMiddle) {
    FrameClock::Options o;
    o.reference = StampReference::kExposureStart;
    FrameClock start(o);
    EXPECT_EQ(start.stamp(1'000'000'000, 1'080'000'000, 50000.0), 1'025'000'000);
    o.reference = StampReference::kExposureEnd;
    FrameClock end(o);
    EXPECT_EQ(end.stamp(1'000'000'000, 1'080'000'000, 50000.0), 975'000'000);
    o.reference = StampReference::kExposureMiddle;
    FrameClock middle(o);
    EXPECT_EQ(middle.stamp(1'000'000'000, 1'080'000'000, 50000.0), 1'000'000'000);
}

TEST(FrameClock, EstimatedOffsetConvergesToTheFastestArrival) {
    FrameClock::Options o;
    o.mode = ClockMode::kEstimateOffset;
    o.reference = StampReference::kExposureMiddle;
    o.transfer_latency_ns = 2'000'000;  // known fixed delay: 2 ms
    o.window = 50;
    FrameClock clock(o);
    std::mt19937 rng(3);
    std::exponential_distribution<double> jitter(1.0 / 3e6);     // extra delay, mean 3 ms
    const int64_t device_to_host = 1'700'000'000'000'000'000LL;  // camera clock counts from 0
    int64_t last = 0;
    for (int k = 0; k < 200; ++k) {
        const int64_t device = 5'000'000'000LL + k * 50'000'000LL;
        // Arrives after the second half of the exposure (25 ms) and the fixed delay.
        const int64_t arrival =
            device + device_to_host + 25'000'000 + 2'000'000 + static_cast<int64_t>(jitter(rng));
        last = clock.stamp(device, arrival, 50000.0) - (device + device_to_host);
    }
    EXPECT_GE(last, 0);
    EXPECT_LT(last, 200'000);  // within 0.2 ms of the truth after a window of frames
}

TEST(FrameClock, TheMinimumDelayIsTheRestOfTheExposureAndTheTransfer) {
    // 2048 x 1088 Mono8 in 1500-byte packets on 1 GbE: 1523 packets of 1464 bytes of image, each
    // 1538 bytes on the line: 18.73 ms.
    EXPECT_EQ(gige_transfer_ns(2048 * 1088, 1500, 1000.0), 1523LL * 1538 * 8);
    EXPECT_EQ(gige_transfer_ns(2048 * 1088, 0, 1000.0), gige_transfer_ns(2048 * 1088, 1500, 1000.0));
    EXPECT_LT(gige_transfer_ns(2048 * 1088, 9000, 1000.0), gige_transfer_ns(2048 * 1088, 1500, 1000.0));
    EXPECT_EQ(gige_transfer_ns(2048 * 1088, 1500, 0.0), 0);
    FrameClock::Options o;
    o.link_mbit_s = 1000.0;
    o.packet_size = 1500;
    o.transfer_latency_ns = 100'000;
    const int64_t transfer = gige_transfer_ns(2048 * 1088, 1500, 1000.0);
    o.reference = StampReference::kExposureStart;
    EXPECT_EQ(FrameClock(o).minimum_delay_ns(50000.0, 2048 * 1088), 50'000'000 + transfer + 100'000);
    o.reference = StampReference::kExposureMiddle;
    EXPECT_EQ(FrameClock(o).minimum_delay_ns(50000.0, 2048 * 1088), 25'000'000 + transfer + 100'000);
    o.reference = StampReference::kExposureEnd;
    EXPECT_EQ(FrameClock(o).minimum_delay_ns(50000.0, 2048 * 1088), transfer + 100'000);
}

TEST(FrameClock, AFreeCameraClockThatDriftsIsMappedToTheExposureMiddle) {
    // A camera clock 8 h into its uptime, 23 ppm fast or 17 ppm slow, stamping exposure starts;
    // frames arrive after the exposure, the 1 GbE transfer and 0.2-1.2 ms of host jitter.
    for (const double ppm : {23.0, -17.0}) {
        FrameClock::Options o;
        o.mode = ClockMode::kEstimateOffset;
        o.reference = StampReference::kExposureStart;
        o.link_mbit_s = 1000.0;
        FrameClock clock(o);
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> jitter(0.2e6, 1.2e6);
        const int64_t host0 = 1'766'000'000'000'000'000LL, uptime = 29'817'000'000'000LL;
        const int64_t transfer = gige_transfer_ns(2048 * 1088, 0, 1000.0);
        double worst_ms = 0;
        for (int k = 0; k < 2000; ++k) {  // 100 s at 20 Hz
            const int64_t start_host = host0 + k * 50'000'000LL;
            const int64_t device =
                uptime + static_cast<int64_t>(std::llround((start_host - host0) * (1 + ppm * 1e-6)));
            const int64_t arrival = start_host + 50'000'000 + transfer + static_cast<int64_t>(jitter(rng));
            const int64_t error =
                clock.stamp(device, arrival, 50000.0, 2048 * 1088) - (start_host + 25'000'000);
            if (k >= 100) worst_ms = std::max(worst_ms, std::abs(error) * 1e-6);
        }
        // The fastest of 100 frames (jitter 0.2 ms at best) plus the drift over the window (0.1 ms).
        EXPECT_LT(worst_ms, 0.45) << ppm << " ppm";
        EXPECT_GT(worst_ms, 0.15) << ppm << " ppm: the estimate cannot beat the fastest arrival";
    }
}

TEST(FrameClock, FramesInFlightWhenTheExposureGrowsDoNotBiasTheOffset) {
    // The exposure goes from 20 to 50 ms at frame 100; the capture learns it at once, but the next
    // two frames were exposed for 20 ms and arrive 30 ms "early" for a 50 ms exposure.
    FrameClock::Options o;
    o.mode = ClockMode::kEstimateOffset;
    o.reference = StampReference::kExposureStart;
    FrameClock clock(o);
    const int64_t offset = 1'766'000'000'000'000'000LL;
    int64_t worst = 0;
    for (int k = 0; k < 200; ++k) {
        const int64_t device = k * 50'000'000LL;
        const double exposed_us = k < 102 ? 20000.0 : 50000.0;
        const double setting_us = k < 100 ? 20000.0 : 50000.0;
        const int64_t arrival = device + offset + static_cast<int64_t>(exposed_us * 1000) + 1'000'000;
        const int64_t error = clock.stamp(device, arrival, setting_us) -
                              (device + offset + static_cast<int64_t>(exposed_us * 500));
        if (k >= 102) worst = std::max(worst, std::abs(error));
    }
    EXPECT_LE(worst, 1'000'000);  // the 1 ms fixed delay, not the 30 ms of the frames in flight
}

TEST(FrameClock, AutoTrustsOnlyAPtpLockedCamera) {
    EXPECT_EQ(resolve_clock_mode(ClockMode::kAuto, "Slave"), ClockMode::kHostClock);
    EXPECT_EQ(resolve_clock_mode(ClockMode::kAuto, "Disabled"), ClockMode::kEstimateOffset);
    EXPECT_EQ(resolve_clock_mode(ClockMode::kAuto, "Listening"), ClockMode::kEstimateOffset);
    EXPECT_EQ(resolve_clock_mode(ClockMode::kAuto, ""), ClockMode::kEstimateOffset);
    EXPECT_EQ(resolve_clock_mode(ClockMode::kHostClock, "Disabled"), ClockMode::kHostClock);
    EXPECT_EQ(resolve_clock_mode(ClockMode::kEstimateOffset, "Slave"), ClockMode::kEstimateOffset);
    ClockMode m;
    EXPECT_TRUE(parse_clock_mode("auto", m));
    EXPECT_EQ(m, ClockMode::kAuto);
    EXPECT_FALSE(parse_clock_mode("ptp", m));
}

TEST(FrameIdTracker, CountsGapsButNotRestartsOrUnknownIds) {
    FrameIdTracker t;
    EXPECT_EQ(t.observe(10), 0u);
    EXPECT_EQ(t.observe(11), 0u);
    EXPECT_EQ(t.observe(15), 3u);
    EXPECT_EQ(t.observe(0), 0u);  // unknown id
    EXPECT_EQ(t.observe(3), 0u);  // camera restarted its counter
    EXPECT_EQ(t.observe(5), 1u);
    // 16-bit GigE Vision block ids wrap from 65535 to 1 (0 is never used).
    FrameIdTracker w;
    EXPECT_EQ(w.observe(65534), 0u);
    EXPECT_EQ(w.observe(65535), 0u);
    EXPECT_EQ(w.observe(1), 0u);
    EXPECT_EQ(w.observe(2), 0u);
    EXPECT_EQ(w.observe(65534), 65531u);  // a forward jump is a gap
    EXPECT_EQ(w.observe(3), 3u);          // 65535, 1, 2 missing across the wrap
}

TEST(AutoExposure, RaisesDimAndLowersBrightMarkersWithinLimits) {
    AutoExposure::Options o;
    o.interval_frames = 1;
    ASSERT_EQ(o.validate(), "");
    AutoExposure ae(o);
    // Dim (under tissue): exposure grows, at most max_step per change.
    auto next = ae.update({100.0f, 90.0f}, 50000.0);
    ASSERT_TRUE(next);
    EXPECT_NEAR(*next, 50000.0 * 1.5, 1e-6);
    // In the band: nothing.
    EXPECT_FALSE(ae.update({200.0f}, 50000.0));
    // Saturated: step down fully (the true brightness is unknown).
    next = ae.update({255.0f}, 50000.0);
    ASSERT_TRUE(next);
    EXPECT_NEAR(*next, 50000.0 / 1.5, 1e-6);
    // Slightly bright: proportional.
    next = ae.update({240.0f}, 50000.0);
    ASSERT_TRUE(next);
    EXPECT_NEAR(*next, 50000.0 * 200.0 / 240.0, 1e-6);
    // Limits.
    next = ae.update({10.0f}, 190000.0);
    ASSERT_TRUE(next);
    EXPECT_DOUBLE_EQ(*next, o.max_exposure_us);
    EXPECT_FALSE(ae.update({10.0f}, o.max_exposure_us));
    // Nothing tracked: leave the camera alone.
    EXPECT_FALSE(ae.update({}, 50000.0));
}

TEST(AutoExposure, WaitsIntervalFramesBetweenChanges) {
    AutoExposure::Options o;
    o.interval_frames = 3;
    AutoExposure ae(o);
    EXPECT_FALSE(ae.update({100.0f}, 50000.0));
    EXPECT_FALSE(ae.update({100.0f}, 50000.0));
    EXPECT_TRUE(ae.update({100.0f}, 50000.0));
    EXPECT_FALSE(ae.update({100.0f}, 75000.0));
}

TEST(AutoExposure, RejectsBadOptions) {
    AutoExposure::Options o;
    o.target_min_dn = 240;
    o.target_max_dn = 200;
    EXPECT_NE(o.validate(), "");
}

// A GigE Vision DISCOVERY_ACK as a camera sends it: 8-byte header, 248 bytes of bootstrap data.
std::vector<uint8_t> discovery_ack(const std::string& serial, const std::string& user_name) {
    std::vector<uint8_t> p(8 + 0xf8, 0);
    p[2] = 0x00, p[3] = 0x03;  // DISCOVERY_ACK
    p[4] = 0x00, p[5] = 0xf8;  // length
    p[6] = 0xff, p[7] = 0xff;  // request id
    uint8_t* d = p.data() + 8;
    const uint8_t mac[6] = {0x00, 0x30, 0x53, 0x01, 0x02, 0x03};
    std::copy(mac, mac + 2, d + 0x0a);
    std::copy(mac + 2, mac + 6, d + 0x0c);
    const uint8_t ip[4] = {192, 168, 10, 21};
    std::copy(ip, ip + 4, d + 0x24);
    const auto put = [&](size_t at, const std::string& s) { std::copy(s.begin(), s.end(), d + at); };
    put(0x48, "Basler");
    put(0x68, "acA2040-90umNIR");
    put(0xd8, serial);
    put(0xe8, user_name);
    return p;
}

TEST(GigeDiscovery, AnAckGivesTheAddressAndNamesOfTheCamera) {
    const std::vector<uint8_t> p = discovery_ack("23456789", "nir-left");
    const auto dev = parse_discovery_ack(p.data(), p.size());
    ASSERT_TRUE(dev);
    EXPECT_EQ(dev->address, "192.168.10.21");
    EXPECT_EQ(dev->mac, "00:30:53:01:02:03");
    EXPECT_EQ(dev->serial, "23456789");
    EXPECT_EQ(dev->user_name, "nir-left");
    EXPECT_EQ(dev->aravis_id(), "Basler-acA2040-90umNIR-23456789");
    for (const char* name : {"23456789", "nir-left", "00:30:53:01:02:03", "Basler-acA2040-90umNIR-23456789",
                             "Basler-23456789"}) {
        EXPECT_TRUE(dev->matches(name)) << name;
    }
    EXPECT_FALSE(dev->matches("2345678"));
    EXPECT_FALSE(dev->matches(""));
    // A serial that fills its 16 bytes has no NUL.
    const std::vector<uint8_t> full = discovery_ack("0123456789ABCDEF", "");
    EXPECT_EQ(parse_discovery_ack(full.data(), full.size())->serial, "0123456789ABCDEF");
}

TEST(GigeDiscovery, AnythingButAWholeAckIsRefused) {
    std::vector<uint8_t> p = discovery_ack("1", "");
    EXPECT_FALSE(parse_discovery_ack(p.data(), p.size() - 1));
    EXPECT_FALSE(parse_discovery_ack(nullptr, 0));
    std::vector<uint8_t> wrong = p;
    wrong[3] = 0x02;  // a DISCOVERY_CMD
    EXPECT_FALSE(parse_discovery_ack(wrong.data(), wrong.size()));
    wrong = p;
    wrong[1] = 0x01;  // an error status
    EXPECT_FALSE(parse_discovery_ack(wrong.data(), wrong.size()));
    wrong = p;
    wrong[5] = 0x10;  // announces less bootstrap data than an ack carries
    EXPECT_FALSE(parse_discovery_ack(wrong.data(), wrong.size()));
}

TEST(GigeDiscovery, ANameNobodyAnswersToIsNotFoundWithinTheTimeout) {
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_FALSE(find_gige_device("nirtrack-no-such-camera", 300, 100));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GE(s, 0.29);
    EXPECT_LT(s, 1.5);
}

}  // namespace
}  // namespace nirtrack::capture
