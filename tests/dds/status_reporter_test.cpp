#include <gtest/gtest.h>

#include "nirtrack/dds/service.h"

namespace nirtrack::dds {
namespace {

TEST(StatusReporter, SnapshotCarriesIdentityStreamsCountersAndErrors) {
    ParticipantOptions po;
    po.domain_id = 45;
    po.profiles_file = std::string(NIRTRACK_SOURCE_DIR) + "/deploy/dds/profiles.xml";
    auto p = Participant::create(po);
    ASSERT_TRUE(p) << p.message();
    ServiceOptions so;
    so.instance = "track-1";
    StatusReporter reporter(**p, "nirtrack-track", so);
    auto writer = Writer<msg::MarkerArray>::create(**p, "tracking/markers", QosClass::kTelemetry);
    ASSERT_TRUE(writer);
    msg::MarkerArray m;
    (*writer)->write(m);
    reporter.add_count("frames.malformed", 2);
    reporter.record_latency_ns(1'000'000);
    reporter.record_latency_ns(3'000'000);
    reporter.report_error("no calibration yet");
    const msg::ServiceStatus s = reporter.snapshot();
    EXPECT_EQ(s.instance().to_string(), "track-1");
    EXPECT_EQ(s.service().to_string(), "nirtrack-track");
    EXPECT_EQ(s.state(), msg::SERVICE_DEGRADED);
    EXPECT_EQ(s.last_error().to_string(), "no calibration yet");
    ASSERT_EQ(s.outputs().size(), 1u);
    EXPECT_EQ(s.outputs()[0].topic().to_string(), "tracking/markers");
    EXPECT_EQ(s.outputs()[0].count(), 1u);
    bool found = false;
    for (const auto& c : s.counters()) {
        if (c.name().to_string() == "frames.malformed") found = c.value() == 2;
    }
    EXPECT_TRUE(found);
    EXPECT_DOUBLE_EQ(s.latency_p99_ms(), 3.0);
    // A condition that ended clears its own message, not a different, later one.
    reporter.set_count("commands.last_id", 42);
    reporter.clear_error("something else");
    EXPECT_EQ(reporter.snapshot().last_error().to_string(), "no calibration yet");
    reporter.clear_error("no calibration yet");
    const msg::ServiceStatus t = reporter.snapshot();
    EXPECT_EQ(t.last_error().to_string(), "");
    bool gauge = false;
    for (const auto& c : t.counters()) {
        if (c.name().to_string() == "commands.last_id") gauge = c.value() == 42;
    }
    EXPECT_TRUE(gauge);
}

}  // namespace
}  // namespace nirtrack::dds
