#include "nirtrack/probe/probe_traffic.h"

#include <gtest/gtest.h>

namespace nirtrack::probe {
namespace {

TEST(ProbeTraffic, StampedImagePassesItsCheck) {
    msg::Image image;
    init_test_image(image, 64, 16);
    stamp_test_image(image, 9, 1000);
    image.header().seq(9);
    EXPECT_EQ(check_test_image(image), "");
}

TEST(ProbeTraffic, CheckCatchesStaleTruncatedAndCorruptFrames) {
    msg::Image image;
    init_test_image(image, 64, 16);
    stamp_test_image(image, 9, 1000);
    image.header().seq(10);  // pixels of frame 9 under header 10
    EXPECT_NE(check_test_image(image).find("carries the pixels of frame 9"), std::string::npos);
    image.header().seq(9);
    image.data()[image.data().size() - 1] ^= 1;
    EXPECT_NE(check_test_image(image).find("last row corrupted"), std::string::npos);
    image.data().resize(100);
    EXPECT_NE(check_test_image(image).find("expected 1024"), std::string::npos);
}

TEST(ProbeTraffic, MarkersMatchTheirExpectedPositions) {
    msg::MarkerArray a;
    fill_test_markers(a, 4, 123456789);
    ASSERT_EQ(a.markers().size(), 4u);
    EXPECT_DOUBLE_EQ(marker_error_mm(a), 0.0);
    a.markers()[2].position_nir_mm().x(a.markers()[2].position_nir_mm().x() + 3.0);
    EXPECT_NEAR(marker_error_mm(a), 3.0, 1e-12);
}

TEST(LatencyStats, Percentiles) {
    LatencyStats s;
    for (int i = 1; i <= 100; ++i) s.samples_ns.push_back(i * 1'000'000);
    EXPECT_DOUBLE_EQ(s.percentile_ms(0.5), 51.0);
    EXPECT_DOUBLE_EQ(s.percentile_ms(0.99), 100.0);
    EXPECT_DOUBLE_EQ(s.max_ms(), 100.0);
}

}  // namespace
}  // namespace nirtrack::probe
