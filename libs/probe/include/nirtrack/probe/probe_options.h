// The options of nirtrack-probe, each declared beside its field.
// `nirtrack-probe --print-config` prints them with their documentation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/probe/probe_traffic.h"

namespace nirtrack::probe {

struct ProbeOptions {
    std::string mode = "publish";
    std::string image_topic = "nir/image";
    std::string marker_topic = "tracking/markers";
    double image_rate_hz = 20.0;   // 0: no images
    double marker_rate_hz = 20.0;  // 0: no markers
    uint32_t width_px = 2048;
    uint32_t height_px = 1088;
    uint32_t marker_count = 4;
    int64_t count = 0;        // frames to publish / expect; 0: until stopped
    double duration_s = 0.0;  // 0: no limit
    int wait_readers = 0;     // publish: wait for this many readers per topic first
    double wait_timeout_s = 10.0;
    int linger_ms = 500;               // publish: keep the writers after the last sample
    int settle_ms = 250;               // publish: after readers matched, before the first sample
    std::string registration;          // publish: a Registration with this name on calibration/registration
    bool expect_registration = false;  // subscribe: wait for the durable registration
    std::string reader_profile;        // subscribe: QoS profile override (tests of mismatches)
    std::string report_file;           // subscribe: JSON summary; empty: stdout
    bool print_markers = false;        // subscribe: print every marker array as a line
    bool check_pixels = true;          // subscribe: frames carry the probe's marks (false: any camera)

    void declare(ConfigSchema& s) {
        s.add("probe.mode", &mode, "publish test traffic or subscribe and check it",
              {"publish", "subscribe"});
        s.add("probe.image_topic", &image_topic, "topic for frames");
        s.add("probe.marker_topic", &marker_topic, "topic for marker arrays");
        s.add("probe.image_rate_hz", &image_rate_hz, "frame rate, Hz (0: no frames)", 0.0, 1000.0);
        s.add("probe.marker_rate_hz", &marker_rate_hz, "marker array rate, Hz (0: none)", 0.0, 1000.0);
        s.add("probe.width_px", &width_px, "frame width, px", 8, 16384);
        s.add("probe.height_px", &height_px, "frame height, px", 2, 16384);
        s.add("probe.marker_count", &marker_count, "markers per array", 0, 256);
        s.add("probe.count", &count, "samples per stream to publish / expect (0: until stopped)", 0,
              INT64_MAX);
        s.add("probe.duration_s", &duration_s, "stop after this long, s (0: no limit)", 0.0, 1e6);
        s.add("probe.wait_readers", &wait_readers, "publish: wait for this many matched readers per topic", 0,
              100);
        s.add("probe.wait_timeout_s", &wait_timeout_s, "how long to wait for readers / the registration, s",
              0.0, 600.0);
        s.add("probe.linger_ms", &linger_ms, "publish: keep writers alive after the last sample, ms", 0,
              60000);
        s.add("probe.settle_ms", &settle_ms,
              "publish: wait after the readers matched before the first sample, ms (a data-sharing reader "
              "that matches a moment after the writer does would miss the first samples)",
              0, 60000);
        s.add("probe.registration", &registration, "publish: name of a durable Registration to publish once");
        s.add("probe.expect_registration", &expect_registration, "subscribe: also wait for a Registration");
        s.add("probe.reader_profile", &reader_profile,
              "subscribe: QoS profile for the frame reader (empty: stream class)");
        s.add("probe.report_file", &report_file, "subscribe: write the JSON summary here (empty: stdout)");
        s.add("probe.print_markers", &print_markers, "subscribe: print each marker array received");
        s.add("probe.check_pixels", &check_pixels,
              "subscribe: check the probe's marks in each frame (false: count frames of any camera)");
    }
};

}  // namespace nirtrack::probe
