// TrackingPipeline: bad input is counted and reported, never used silently;
// calibration is validated and the previous one stays in force; commands.
#include "nirtrack/track/pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "nirtrack/geometry/msg_conversions.h"
#include "test_image.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

namespace {

struct Counters {
    std::map<std::string, uint64_t> values;
    TrackingPipeline::Counter fn() {
        return [this](const std::string& n, uint64_t d) { values[n] += d; };
    }
};

msg::Image frame(const TestImage& img, int64_t stamp) {
    msg::Image m;
    m.header().stamp_ns(stamp);
    m.camera("nir");
    m.encoding("mono8");
    m.width_px(static_cast<uint32_t>(img.w));
    m.height_px(static_cast<uint32_t>(img.h));
    m.step_bytes(static_cast<uint32_t>(img.w));
    m.data(img.px);
    return m;
}

msg::CameraCalibration calibration(int w, int h) {
    msg::CameraCalibration c;
    c.camera("nir");
    c.width_px(static_cast<uint32_t>(w));
    c.height_px(static_cast<uint32_t>(h));
    c.fx_px(600);
    c.fy_px(600);
    c.cx_px(w / 2.0 - 0.5);
    c.cy_px(h / 2.0 - 0.5);
    c.version("test");
    return c;
}

msg::Registration identity_registration(const std::string& name) {
    msg::Registration r;
    r.name(name);
    r.transform(geometry::to_msg(Eigen::Isometry3d::Identity(), "nir", "plenoptic"));
    r.version("test");
    return r;
}

// A flat plane at z (NIR frame = plenoptic frame here), same pinhole.
msg::DepthImage plane(int w, int h, float z, int64_t stamp) {
    msg::DepthImage d;
    d.header().stamp_ns(stamp);
    d.width_px(static_cast<uint32_t>(w));
    d.height_px(static_cast<uint32_t>(h));
    d.fx_px(600);
    d.fy_px(600);
    d.cx_px(w / 2.0 - 0.5);
    d.cy_px(h / 2.0 - 0.5);
    d.depth_mm().assign(static_cast<size_t>(w) * h, z);
    d.confidence().assign(static_cast<size_t>(w) * h, 1.0f);
    return d;
}

TestImage two_markers() {
    TestImage img(320, 240);
    img.dome(100, 120, 10, 190);
    img.dome(220, 120, 10, 190);
    return img;
}

}  // namespace

TEST(Pipeline, BadFramesAreRejectedAndCounted) {
    Counters c;
    TrackingPipeline p({}, {}, c.fn());
    FrameOutputs out;
    msg::Image f = frame(two_markers(), 1'000'000'000);
    f.encoding("rgb8");
    Status st = p.process_frame(f, 0, out);
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("encoding 'rgb8'"), std::string::npos);
    f = frame(two_markers(), 1'000'000'000);
    f.height_px(300);  // more rows than data
    st = p.process_frame(f, 0, out);
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("does not match"), std::string::npos);
    EXPECT_EQ(c.values["frames.rejected"], 2u);
    // A good frame, then one with an older stamp.
    ASSERT_TRUE(p.process_frame(frame(two_markers(), 2'000'000'000), 0, out));
    EXPECT_FALSE(p.process_frame(frame(two_markers(), 1'500'000'000), 0, out));
    EXPECT_EQ(c.values["frames.rejected"], 3u);
}

TEST(Pipeline, TwoDOnlyUntilCalibrationThenThreeD) {
    Counters c;
    TrackingPipeline p({}, {}, c.fn());
    int64_t t = 1'000'000'000;
    FrameOutputs out;
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t), 0, out));  // auto-detect
    out = {};
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out));
    ASSERT_EQ(out.markers.markers().size(), 2u);
    EXPECT_FALSE(out.markers.depth_available());
    for (const auto& m : out.markers.markers()) {
        EXPECT_EQ(m.state(), msg::MARKER_TRACKING);
        EXPECT_EQ(m.depth_source(), msg::DEPTH_NONE);  // 3D flagged unavailable
    }
    // Depth without calibration: refused, counted.
    DepthOutputs d;
    EXPECT_FALSE(p.process_depth(plane(320, 240, 200, t), d));
    EXPECT_EQ(c.values["depth.no_calibration"], 1u);
    // A calibration for another resolution is refused; the right one accepted.
    const Status wrong = p.set_camera_calibration(calibration(640, 480));
    ASSERT_FALSE(wrong);
    EXPECT_NE(wrong.message().find("640x480"), std::string::npos);
    EXPECT_NE(wrong.message().find("previous calibration stays"), std::string::npos);
    ASSERT_TRUE(p.set_camera_calibration(calibration(320, 240)));
    auto bad = calibration(320, 240);
    bad.fx_px(std::nan(""));
    EXPECT_FALSE(p.set_camera_calibration(bad));  // NaN: refused, the good one stays
    ASSERT_TRUE(p.set_registration(identity_registration("nir_T_plenoptic")));
    EXPECT_TRUE(p.calibration_ready());
    // Depth now fuses; markers get 3D.
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    ASSERT_TRUE(p.process_depth(plane(320, 240, 200, t), d = {}));
    EXPECT_EQ(d.fused, 2);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    EXPECT_TRUE(out.markers.depth_available());
    for (const auto& m : out.markers.markers()) {
        EXPECT_EQ(m.depth_source(), msg::DEPTH_HYBRID);
        EXPECT_EQ(m.depth_age_ns(), 50'000'000);
        EXPECT_NEAR(m.position_nir_mm().z(), 200, 0.05);  // the surface around the marker (depth.sample ring)
    }
}

// A depth frame exposed 40 ms after the newest NIR frame: no marker position at its time yet (the
// NIR frame after it is on its way). It was lost (on the realistic bench, 308 of 592 marker
// lookups of a 30 s run). It is kept and fused right after the next NIR frame; a newer one
// replaces a kept one.
TEST(Pipeline, ADepthFrameAheadOfTheNirFramesIsFusedAfterTheNextOne) {
    Counters c;
    TrackingPipeline p({}, {}, c.fn());
    ASSERT_TRUE(p.set_camera_calibration(calibration(320, 240)));
    ASSERT_TRUE(p.set_registration(identity_registration("nir_T_plenoptic")));
    int64_t t = 1'000'000'000;
    FrameOutputs out;
    for (int k = 0; k < 3; ++k)
        ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    DepthOutputs d;
    ASSERT_TRUE(p.process_depth(plane(320, 240, 200, t + 40'000'000), d));
    EXPECT_TRUE(d.deferred);
    EXPECT_EQ(d.fused + d.missed, 0);
    EXPECT_EQ(c.values["depth.deferred"], 1u);
    ASSERT_TRUE(p.process_depth(plane(320, 240, 210, t + 45'000'000), d = {}));  // a newer one
    EXPECT_EQ(c.values["depth.deferred_replaced"], 1u);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    EXPECT_TRUE(out.depth_processed);
    EXPECT_TRUE(out.depth_error.empty()) << out.depth_error;
    EXPECT_EQ(out.depth.fused, 2);
    EXPECT_FALSE(out.depth.deferred);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    EXPECT_FALSE(out.depth_processed);  // once
    ASSERT_EQ(out.markers.markers().size(), 2u);
    for (const auto& m : out.markers.markers()) {
        EXPECT_EQ(m.depth_source(), msg::DEPTH_HYBRID);
        EXPECT_NEAR(m.position_nir_mm().z(), 210, 0.05);
    }
    // Within fusion.uv_match_s of the newest frame: fused at once, from that frame's position.
    ASSERT_TRUE(p.process_depth(plane(320, 240, 210, t + 20'000'000), d = {}));
    EXPECT_FALSE(d.deferred);
    EXPECT_EQ(d.fused, 2);
}

TEST(Pipeline, NanAndMalformedDepthNeverUsed) {
    Counters c;
    TrackingPipeline p({}, {}, c.fn());
    ASSERT_TRUE(p.set_camera_calibration(calibration(320, 240)));
    ASSERT_TRUE(p.set_registration(identity_registration("nir_T_plenoptic")));
    int64_t t = 1'000'000'000;
    FrameOutputs out;
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t), 0, out));
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    DepthOutputs d;
    msg::DepthImage nan = plane(320, 240, std::nanf(""), t);
    ASSERT_TRUE(p.process_depth(nan, d));
    EXPECT_EQ(d.fused, 0);
    EXPECT_EQ(d.missed, 2);
    msg::DepthImage short_frame = plane(320, 240, 200, t);
    short_frame.depth_mm().resize(100);
    EXPECT_FALSE(p.process_depth(short_frame, d = {}));
    msg::DepthImage bad_conf = plane(320, 240, 200, t);
    bad_conf.confidence().resize(5);
    EXPECT_FALSE(p.process_depth(bad_conf, d = {}));
    msg::DepthImage bad_k = plane(320, 240, 200, t);
    bad_k.fx_px(std::nan(""));
    EXPECT_FALSE(p.process_depth(bad_k, d = {}));
    EXPECT_EQ(c.values["depth.rejected"], 3u);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    for (const auto& m : out.markers.markers()) EXPECT_EQ(m.depth_source(), msg::DEPTH_NONE);
}

TEST(Pipeline, CommandsAreAcknowledged) {
    PipelineOptions o;
    o.init = TrackInit::kCommand;
    Counters c;
    TrackingPipeline p(o, {}, c.fn());
    int64_t t = 1'000'000'000;
    auto cmd = [&](msg::TrackerCommandKind kind, uint64_t id, double u = 0, double v = 0,
                   uint32_t marker = 0) {
        msg::TrackerCommand m;
        m.command_id(id);
        m.kind(kind);
        m.u_px(u);
        m.v_px(v);
        m.marker_id(marker);
        m.issuer("test");
        p.queue_command(m);
    };
    FrameOutputs out;
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t), 0, out));
    EXPECT_EQ(p.marker_count(), 0u);  // init: command
    cmd(msg::TRACKER_ADD_AT_PIXEL, 1, 104, 118);
    cmd(msg::TRACKER_REMOVE, 2, 0, 0, 42);
    cmd(msg::TRACKER_ADD_AT_PIXEL, 3, 10, 10);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    ASSERT_EQ(out.commands.size(), 3u);
    EXPECT_TRUE(out.commands[0].accepted);
    EXPECT_NE(out.commands[0].message.find("added marker 0"), std::string::npos);
    EXPECT_FALSE(out.commands[1].accepted);
    EXPECT_NE(out.commands[1].message.find("unknown marker id 42"), std::string::npos);
    EXPECT_FALSE(out.commands[2].accepted);
    EXPECT_EQ(c.values["commands.unknown_id"], 1u);
    cmd(msg::TRACKER_AUTO_DETECT, 4);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    EXPECT_NE(out.commands[0].message.find("started 1 marker"), std::string::npos);  // the other one
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    EXPECT_EQ(out.markers.markers().size(), 2u);
    cmd(msg::TRACKER_RESET, 5);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    EXPECT_EQ(p.marker_count(), 0u);
    EXPECT_EQ(c.values["commands.accepted"], 3u);
    EXPECT_EQ(c.values["commands.rejected"], 2u);
}

// track.reacquire: confirm -- a marker that comes back is a candidate until
// a person confirms it; with the default (auto), it is TRACKING at once.
TEST(Pipeline, ReacquireConfirmKeepsACandidateUntilConfirmed) {
    for (const std::string mode : {"auto", "confirm"}) {
        PipelineOptions o;
        o.reacquire = mode == "auto" ? Reacquire::kAuto : Reacquire::kConfirm;
        Counters c;
        std::map<std::string, uint64_t> gauges;
        TrackingPipeline p(o, {}, c.fn(), [&](const std::string& n, uint64_t v) { gauges[n] = v; });
        int64_t t = 1'000'000'000;
        TestImage one(320, 240);
        one.dome(100, 120, 10, 190);
        const auto state_of = [](const FrameOutputs& out, uint32_t id) {
            for (const auto& m : out.markers.markers()) {
                if (m.id() == id) return m.state();
            }
            return msg::MARKER_LOST;
        };
        FrameOutputs out;
        ASSERT_TRUE(p.process_frame(frame(two_markers(), t), 0, out));
        ASSERT_EQ(p.marker_count(), 2u);
        for (int k = 0; k < 4; ++k) ASSERT_TRUE(p.process_frame(frame(one, t += 50'000'000), 0, out = {}));
        EXPECT_EQ(state_of(out, 1), msg::MARKER_OCCLUDED);
        ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
        msg::TrackerCommand confirm;
        confirm.command_id(7);
        confirm.kind(msg::TRACKER_CONFIRM);
        confirm.marker_id(0);
        p.queue_command(confirm);  // marker 0 never left: not a candidate
        if (mode == "auto") {
            EXPECT_EQ(state_of(out, 1), msg::MARKER_TRACKING) << "re-acquired at once, with no rival";
            EXPECT_EQ(gauges["tracking.candidates"], 0u);
            continue;
        }
        EXPECT_EQ(state_of(out, 1), msg::MARKER_CANDIDATE);
        EXPECT_EQ(gauges["tracking.candidates"], 1u);
        EXPECT_EQ(c.values["tracking.awaiting_confirmation"], 1u);
        ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
        ASSERT_EQ(out.commands.size(), 1u);
        EXPECT_FALSE(out.commands[0].accepted);
        EXPECT_NE(out.commands[0].message.find("not a candidate"), std::string::npos);
        EXPECT_EQ(state_of(out, 1), msg::MARKER_CANDIDATE);  // still: nobody said who it is
        confirm.command_id(8);
        confirm.marker_id(1);
        p.queue_command(confirm);
        ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
        ASSERT_EQ(out.commands.size(), 1u);
        EXPECT_TRUE(out.commands[0].accepted) << out.commands[0].message;
        EXPECT_EQ(state_of(out, 1), msg::MARKER_TRACKING);
        EXPECT_EQ(gauges["tracking.candidates"], 0u);
        EXPECT_EQ(c.values["tracking.confirmed_by_command"], 1u);
    }
}

// Two free markers 50 px apart are hidden; one blob comes back between where
// they were, in reach of both: it is a candidate (never claimed to be either)
// until the other is seen elsewhere.
TEST(Pipeline, FreeMarkerBackWhereAnotherCouldBeIsACandidate) {
    Counters c;
    TrackingPipeline p({}, {}, c.fn());
    int64_t t = 1'000'000'000;
    TestImage both(320, 240), none(320, 240), middle(320, 240);
    both.dome(100, 120, 10, 190);
    both.dome(150, 120, 10, 190);
    middle.dome(122, 120, 10, 190);
    FrameOutputs out;
    const auto states = [&] {
        std::map<uint32_t, msg::MarkerState> s;
        for (const auto& m : out.markers.markers()) s[m.id()] = m.state();
        return s;
    };
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(p.process_frame(frame(both, t += 50'000'000), 0, out = {}));
    ASSERT_EQ(p.marker_count(), 2u);
    for (int k = 0; k < 4; ++k) ASSERT_TRUE(p.process_frame(frame(none, t += 50'000'000), 0, out = {}));
    ASSERT_TRUE(p.process_frame(frame(middle, t += 50'000'000), 0, out = {}));
    auto s = states();
    const int candidates = (s[0] == msg::MARKER_CANDIDATE) + (s[1] == msg::MARKER_CANDIDATE);
    EXPECT_EQ(candidates, 1);
    EXPECT_EQ((s[0] == msg::MARKER_TRACKING) + (s[1] == msg::MARKER_TRACKING), 0);
    EXPECT_EQ(c.values["tracking.suspected_swaps"], 1u);
    // Both back where they were: each is seen, so the candidate is known again.
    TestImage back(320, 240);
    back.dome(122, 120, 10, 190);
    back.dome(160, 120, 10, 190);
    ASSERT_TRUE(p.process_frame(frame(back, t += 50'000'000), 0, out = {}));
    ASSERT_TRUE(p.process_frame(frame(back, t += 50'000'000), 0, out = {}));
    s = states();
    EXPECT_EQ(s[0], msg::MARKER_TRACKING);
    EXPECT_EQ(s[1], msg::MARKER_TRACKING);
    EXPECT_GE(c.values["tracking.identity_confirmed"], 1u);
}

TEST(Pipeline, Mono16FramesTrackOnTheHighByte) {
    TrackingPipeline p({}, {});
    const TestImage img = two_markers();
    msg::Image f = frame(img, 1'000'000'000);
    f.encoding("mono16");
    f.step_bytes(static_cast<uint32_t>(img.w * 2));
    f.data().resize(img.px.size() * 2);
    for (size_t i = 0; i < img.px.size(); ++i) {
        const uint16_t v = static_cast<uint16_t>(img.px[i] * 257);
        f.data()[2 * i] = static_cast<uint8_t>(v & 0xff);
        f.data()[2 * i + 1] = static_cast<uint8_t>(v >> 8);
    }
    FrameOutputs out;
    ASSERT_TRUE(p.process_frame(f, 0, out));
    f.header().stamp_ns(1'050'000'000);
    ASSERT_TRUE(p.process_frame(f, 0, out = {}));
    ASSERT_EQ(out.markers.markers().size(), 2u);
    EXPECT_NEAR(out.markers.markers()[0].u_px(), 100, 0.05);
}

TEST(Pipeline, DepthRequestsStretchAlongTheRayWhenDepthIsStale) {
    // Plenoptic camera 20 mm beside the NIR camera: a marker's ray projects
    // to a line in the plenoptic image. With fresh depth, one request per
    // marker around its 3D position; with depth stale for seconds (z held,
    // its uncertainty grown), the requests cover a segment of that line, so
    // the marker's depth is found again wherever along the ray it now is.
    Counters c;
    PipelineOptions options;
    options.requests_radius_px = 4;               // regions every 4 px along the segment ...
    options.depth_sample = DepthSample::kCentre;  // ... (a ring sample would need wider ones)
    TrackingPipeline p(options, {}, c.fn());
    ASSERT_TRUE(p.set_camera_calibration(calibration(320, 240)));
    msg::Registration r = identity_registration("nir_T_plenoptic");
    Eigen::Isometry3d nir_T_plenoptic = Eigen::Isometry3d::Identity();
    nir_T_plenoptic.translation() = Eigen::Vector3d(20, 0, 0);
    r.transform(geometry::to_msg(nir_T_plenoptic, "nir", "plenoptic"));
    ASSERT_TRUE(p.set_registration(r));
    msg::PlenopticDescription d;
    d.virtual_fx_px(600);
    d.virtual_fy_px(600);
    d.virtual_cx_px(160);
    d.virtual_cy_px(120);
    p.set_plenoptic_description(d);
    int64_t t = 1'000'000'000;
    FrameOutputs out;
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t), 0, out));  // auto-detect
    // The depth grid is the plenoptic camera's: a plane at z = 200 seen from 20 mm aside.
    DepthOutputs dout;
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    ASSERT_TRUE(p.process_depth(plane(320, 240, 200, t), dout));
    ASSERT_EQ(dout.fused, 2);
    ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    ASSERT_TRUE(out.publish_requests);
    const auto span_of = [](const msg::DepthRequest& q, uint32_t id, int* n) {
        float lo = 1e9f, hi = -1e9f;
        *n = 0;
        for (const auto& g : q.regions()) {
            if (g.marker_id() != id) continue;
            ++*n;
            lo = std::min(lo, g.u_px());
            hi = std::max(hi, g.u_px());
        }
        return hi - lo;
    };
    int fresh_n = 0;
    const float fresh_span = span_of(out.requests, 0, &fresh_n);
    EXPECT_LE(fresh_n, 3);
    EXPECT_LT(fresh_span, 8.0f);
    for (int k = 0; k < 100; ++k)
        ASSERT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
    int stale_n = 0;
    const float stale_span = span_of(out.requests, 0, &stale_n);
    // 5 s without depth: z's sigma ~6 mm, searched +-3 sigma (capped at 30
    // mm); at z = 200 mm and a 20 mm baseline that is f b (1/(z-h) - 1/(z+h))
    // ~ 12 px or more of the line (fresh: +-1.5 mm, ~ 1 px).
    EXPECT_GE(stale_n, 4);
    EXPECT_GT(stale_span, 10.0f);
    EXPECT_GT(stale_span, 3 * fresh_span);
    for (const auto& m : out.markers.markers()) {
        EXPECT_NEAR(m.position_nir_mm().z(), 201.25,
                    0.3);  // z held at the last depth (centre: + the dome offset)
    }
}

// A tool's markers that a depth frame misses (here: the right half of the
// depth grid is empty, as when the tool's corner leaves the plenoptic view)
// follow the tool's depth through its other markers and its layout; without
// that (tools.depth false) they keep their old z while the tool moves.
TEST(Pipeline, MissedMarkersOfAToolFollowTheToolsDepth) {
    const auto run = [](bool tools_depth, Counters& c) {
        PipelineOptions options;
        options.tools_depth = tools_depth;
        options.tools_pose_z = false;  // the frames do not shrink as the tool moves away: no pose z here
        tool::ToolDefinition tool;
        tool.name = "square";
        tool.auto_match = true;
        // 120 x 80 px at 600 px focal length and 200 mm
        tool.layout_mm = {{-20, -40.0 / 3, 0}, {20, -40.0 / 3, 0}, {-20, 40.0 / 3, 0}, {20, 40.0 / 3, 0}};
        TrackingPipeline p(options, {tool}, c.fn());
        EXPECT_TRUE(p.set_camera_calibration(calibration(320, 240)));
        EXPECT_TRUE(p.set_registration(identity_registration("nir_T_plenoptic")));
        TestImage img(320, 240);
        for (double u : {100.0, 220.0}) {
            for (double v : {80.0, 160.0}) img.dome(u, v, 10, 190);
        }
        int64_t t = 1'000'000'000;
        FrameOutputs out;
        DepthOutputs d;
        for (int k = 0; k < 40; ++k) {  // static at 200 mm, every marker measured
            EXPECT_TRUE(p.process_frame(frame(img, t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                EXPECT_TRUE(p.process_depth(plane(320, 240, 200, t), d = {}));
            }
        }
        float z = 200;
        for (int k = 0; k < 40; ++k) {  // moving away at 2.5 mm/s; the right half has no depth
            EXPECT_TRUE(p.process_frame(frame(img, t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                z += 0.5f;
                msg::DepthImage half = plane(320, 240, z, t);
                for (int row = 0; row < 240; ++row) {
                    for (int col = 160; col < 320; ++col)
                        half.depth_mm()[static_cast<size_t>(row) * 320 + col] = NAN;
                }
                EXPECT_TRUE(p.process_depth(half, d = {}));
                EXPECT_EQ(d.fused, tools_depth ? 4 : 2);
                EXPECT_EQ(d.from_tool, tools_depth ? 2 : 0);
            }
        }
        std::map<int, double> right_z;
        for (const auto& m : out.markers.markers()) {
            if (m.u_px() > 160) right_z[static_cast<int>(m.v_px())] = m.position_nir_mm().z();
        }
        EXPECT_EQ(right_z.size(), 2u);
        return std::make_pair(right_z, static_cast<double>(z));
    };
    Counters with, without;
    const auto [zs, z_true] = run(true, with);
    for (const auto& [v, z] : zs) EXPECT_NEAR(z, z_true, 0.5) << "marker at v " << v;
    EXPECT_EQ(with.values["depth.marker_from_tool"], 20u);  // 2 markers x 10 depth frames
    const auto [zs_off, z_true_off] = run(false, without);
    for (const auto& [v, z] : zs_off) EXPECT_GT(std::abs(z - z_true_off), 2.0) << "marker at v " << v;
    EXPECT_EQ(without.values["depth.marker_from_tool"], 0u);
}

namespace {

// The 40 x 30 mm square tool of the pose-z tests, auto-matched, seen by a
// 320 x 240 camera (f 600 px) with the identity registration.
tool::ToolDefinition square_tool() {
    tool::ToolDefinition tool;
    tool.name = "square";
    tool.auto_match = true;
    tool.layout_mm = {{-20, -15, 0}, {20, -15, 0}, {-20, 15, 0}, {20, 15, 0}};
    return tool;
}

// The square's four domes at distance z on the optical axis.
TestImage square_image(const tool::ToolDefinition& tool, double z) {
    const double cx = 159.5, cy = 119.5, f = 600;
    TestImage img(320, 240);
    for (const auto& m : tool.layout_mm) img.dome(cx + f * m.x() / z, cy + f * m.y() / z, 10 * 200 / z, 190);
    return img;
}

PipelineOptions square_options() {
    PipelineOptions options;
    options.tools_pose_offset_tau_s = 2.0;  // the depth offset settles within the run
    return options;
}

void calibrate_for_square(TrackingPipeline& p) {
    EXPECT_TRUE(p.set_camera_calibration(calibration(320, 240)));
    EXPECT_TRUE(p.set_registration(identity_registration("nir_T_plenoptic")));
}

}  // namespace

// A tool moving along the optical axis, its image shrinking as it goes:
// with the tool's pose in every frame (tools.pose_z), each marker's z
// follows between the 5 Hz depth frames, which here are 0.4 mm biased and
// 0.3 mm noisy; without, z is only as good as those depth frames and the
// motion model between them. Anchored to the depth (tools.pose_anchor:
// depth), z takes the depth's level (+0.4 mm); as the calibration and the
// layout give it, the true z. With auto (the default), a layout placed by hand
// (its file's layout_tolerance_mm 0.1 mm: 0.4 % of the square's 25 mm) is
// anchored to the depth, one known to 0.01 mm (0.04 %) by the calibration.
TEST(Pipeline, ToolPoseGivesEveryFrameAZ) {
    // level: what z is compared with, above the true z.
    const auto run = [](bool pose_z, Counters& c, PoseAnchor anchor = PoseAnchor::kDepth, double level = 0.4,
                        double tolerance_mm = 0.0) {
        PipelineOptions options = square_options();
        options.tools_pose_z = pose_z;
        options.tools_pose_anchor = anchor;
        tool::ToolDefinition tool = square_tool();
        tool.layout_tolerance_mm = tolerance_mm;
        TrackingPipeline p(options, {tool}, c.fn());
        calibrate_for_square(p);
        std::mt19937 rng(7);
        std::normal_distribution<float> noise(0.0f, 0.3f);
        int64_t t = 1'000'000'000;
        FrameOutputs out;
        DepthOutputs d;
        double sq = 0;
        int n = 0;
        for (int k = 0; k < 120; ++k) {
            // Still for 2 s, then away from the camera at 5 mm/s.
            const double z = 200 + (k < 40 ? 0.0 : 0.25 * (k - 40));
            TestImage img = square_image(tool, z);
            EXPECT_TRUE(p.process_frame(frame(img, t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                EXPECT_TRUE(
                    p.process_depth(plane(320, 240, static_cast<float>(z + 0.4) + noise(rng), t), d = {}));
            }
            if (k >= 60) {
                for (const auto& m : out.markers.markers()) {
                    const double e = m.position_nir_mm().z() - (z + level);
                    sq += e * e;
                    ++n;
                }
            }
        }
        EXPECT_EQ(n, 4 * 60);
        return std::sqrt(sq / std::max(1, n));
    };
    Counters with, without, calibrated;
    const double rms_with = run(true, with), rms_without = run(false, without);
    EXPECT_LT(rms_with, 0.12);
    EXPECT_LT(rms_with, 0.6 * rms_without) << "without the tool's pose: " << rms_without;
    EXPECT_GT(with.values["tools.pose_z"], 4u * 100);
    EXPECT_EQ(without.values["tools.pose_z"], 0u);
    const double rms_calibrated = run(true, calibrated, PoseAnchor::kCalibration, 0.0);
    std::printf(
        "z RMS: anchored to the depth %.3f mm (to its level), by the calibration %.3f mm (to the truth), "
        "without the pose %.3f mm\n",
        rms_with, rms_calibrated, rms_without);
    EXPECT_LT(rms_calibrated, 0.12);
    // Anchored to depth, pose z waits for the offset's first sample (a depth frame with a pose at its
    // stamp: the second one here); by the calibration it starts once the first depth frame started the
    // markers' 3D filters.
    EXPECT_GE(calibrated.values["tools.pose_z"], with.values["tools.pose_z"]);
    Counters by_hand, machined;
    EXPECT_LT(run(true, by_hand, PoseAnchor::kAuto, 0.4, 0.1), 0.12);    // follows the depth's level
    EXPECT_LT(run(true, machined, PoseAnchor::kAuto, 0.0, 0.01), 0.12);  // the true z
    EXPECT_EQ(machined.values["tools.pose_z"], calibrated.values["tools.pose_z"]);
}

// Four markers on no tool, on one surface that breathes along the optical axis
// (10 mm peak to peak, 4 s): depth frames at 5 Hz, 3 NIR frames late, 0.3 mm
// noisy. With the layout learned from the depth frames (track.free_pose_z), its
// pose in each NIR frame gives every marker a z; without, z between depth
// frames is the motion model's, which cannot follow the breathing.
TEST(Pipeline, FreeMarkersOnOneSurfaceGetAZInEveryFrame) {
    const auto run = [](bool free_pose, Counters& c) {
        PipelineOptions options;
        options.free_pose_z = free_pose;
        tool::ToolDefinition square = square_tool();
        TrackingPipeline p(options, {}, c.fn());  // no tool: the square's markers are free
        calibrate_for_square(p);
        std::mt19937 rng(9);
        std::normal_distribution<float> noise(0.0f, 0.3f);
        int64_t t = 1'000'000'000;
        std::vector<std::pair<int64_t, double>> exposures;  // stamp, true z
        FrameOutputs out;
        DepthOutputs d;
        double sq = 0;
        int n = 0;
        for (int k = 0; k < 240; ++k) {
            const double z = 200 + 5 * std::sin(2 * M_PI * 0.05 * k / 4.0);
            EXPECT_TRUE(p.process_frame(frame(square_image(square, z), t += 50'000'000), 0, out = {}));
            exposures.emplace_back(t, z);
            if (k % 4 == 1 && k >= 3) {  // the depth frame of 3 NIR frames ago
                const auto& [stamp, zd] = exposures[static_cast<size_t>(k - 3)];
                EXPECT_TRUE(
                    p.process_depth(plane(320, 240, static_cast<float>(zd) + noise(rng), stamp), d = {}));
            }
            if (k < 100) continue;  // the layout's average settles
            for (const auto& m : out.markers.markers()) {
                sq += std::pow(m.position_nir_mm().z() - z, 2);
                ++n;
            }
        }
        EXPECT_EQ(n, 4 * 140);
        return std::sqrt(sq / std::max(1, n));
    };
    Counters with, without;
    const double rms_with = run(true, with), rms_without = run(false, without);
    std::printf(
        "free markers on a breathing surface, z RMS: %.3f mm with the learned layout, %.3f mm without\n",
        rms_with, rms_without);
    EXPECT_LT(rms_with, 0.25);
    EXPECT_LT(rms_with, 0.3 * rms_without);
    EXPECT_GT(with.values["free.pose_z"], 4u * 140);
    EXPECT_EQ(with.values["free.layout_started"], 1u);
    EXPECT_EQ(without.values["free.pose_z"], 0u);
}

// Two depth frames 2 mm nearer than the markers (an instrument over part of each
// marker's ring: inside the filter's 3 mm gate) while the surface is still: each
// marker's depth offset skips them (free.offset_outlier_mm, 1 mm): z moves by
// 0.16 mm at most; without that gate the 0.5 s average takes a share of them into
// every frame's z (1.5 mm).
TEST(Pipeline, AFreeMarkersDepthOffsetSkipsADepthThatIsNotItsOwn) {
    const auto worst_after = [](double outlier_mm, Counters& c) {
        PipelineOptions options;
        options.free_offset_outlier_mm = outlier_mm;
        tool::ToolDefinition square = square_tool();
        TrackingPipeline p(options, {}, c.fn());
        calibrate_for_square(p);
        int64_t t = 1'000'000'000;
        FrameOutputs out;
        DepthOutputs d;
        double worst = 0;
        for (int k = 0; k < 120; ++k) {
            EXPECT_TRUE(p.process_frame(frame(square_image(square, 200.0), t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                const float z = (k == 81 || k == 85) ? 198.0f : 200.0f;
                EXPECT_TRUE(p.process_depth(plane(320, 240, z, t), d = {}));
            }
            if (k < 80) continue;
            for (const auto& m : out.markers.markers())
                worst = std::max(worst, std::abs(m.position_nir_mm().z() - 200.0));
        }
        return worst;
    };
    Counters gated, open;
    const double with_gate = worst_after(1.0, gated), without = worst_after(100.0, open);
    std::printf("free markers' z after two depth frames 2 mm off: at most %.3f mm gated, %.3f mm without\n",
                with_gate, without);
    // What is left gated is the depth measurement's own share in the 3D filter (sigma 0.5 mm
    // against the pose's 0.15 mm at 20 Hz).
    EXPECT_LT(with_gate, 0.25);
    EXPECT_GT(without, 4 * with_gate);
    EXPECT_EQ(gated.values["free.offset_outliers"], 2u * 4);
}

// The pose z of each marker goes through the two-model IMM (tools.pose_smooth)
// before it is fused: with noisy centres and a slow, steady motion the
// published z is much less noisy from frame to frame than without it, and it
// still follows the motion (no lag beyond the noise).
TEST(Pipeline, ToolPoseZIsSmoothedWhereTheMotionIsSmooth) {
    const auto run = [](bool smooth, double& mean_error) {
        PipelineOptions options = square_options();
        options.tools_pose_smooth = smooth;
        const tool::ToolDefinition tool = square_tool();
        Counters c;
        TrackingPipeline p(options, {tool}, c.fn());
        calibrate_for_square(p);
        int64_t t = 1'000'000'000;
        FrameOutputs out;
        DepthOutputs d;
        std::vector<double> errors;
        for (int k = 0; k < 160; ++k) {
            const double z = 200 + 0.05 * k;  // 1 mm/s away from the camera
            TestImage img = square_image(tool, z);
            img.noise(4.0, 1000 + static_cast<uint64_t>(k));
            EXPECT_TRUE(p.process_frame(frame(img, t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                EXPECT_TRUE(p.process_depth(plane(320, 240, static_cast<float>(z), t), d = {}));
            }
            if (k >= 60 && out.markers.markers().size() == 4u) {
                double sum = 0;
                for (const auto& m : out.markers.markers()) sum += m.position_nir_mm().z() - z;
                errors.push_back(sum / 4);
            }
        }
        EXPECT_GT(errors.size(), 90u);
        double diff2 = 0, mean = 0;
        for (size_t i = 1; i < errors.size(); ++i) diff2 += std::pow(errors[i] - errors[i - 1], 2);
        for (double e : errors) mean += e;
        mean_error = mean / std::max<size_t>(1, errors.size());
        return std::sqrt(diff2 / std::max<size_t>(1, errors.size() - 1) / 2);  // frame-to-frame noise
    };
    double mean_with = 0, mean_without = 0;
    const double with = run(true, mean_with), without = run(false, mean_without);
    std::printf("frame-to-frame z noise: %.4f mm smoothed, %.4f mm without (mean error %.3f / %.3f mm)\n",
                with, without, mean_with, mean_without);
    EXPECT_LT(with, 0.5 * without);
    EXPECT_LT(std::abs(mean_with - mean_without), 0.05);  // no lag of its own on a steady motion
}

// track.predict_to_publish: each frame's positions are predicted to the
// publish time (MarkerArray.predicted_stamp_ns), and the tools' poses with
// them (their header stamp is that time). The square tool moves sideways at
// 5 mm/s and away from the camera at 1 mm/s in noisy images; 40 ms after
// each exposure the published positions are where the markers are then,
// not 0.2 mm behind. A tool marker's z is extrapolated with its smoothed
// pose z's velocity (track.predict_z_from_pose), which passes less of the
// pose's noise than the 3D filter's z velocity.
TEST(Pipeline, PredictToPublishGivesThePositionsAtThePublishTime) {
    struct Errors {
        double x_rms = 0, z_rms = 0;
        int n = 0;
    };
    const auto run = [](bool predict, bool z_from_pose) {
        const int64_t lead_ns = 40'000'000;
        int64_t t = 1'000'000'000;
        PipelineOptions options = square_options();
        options.predict_to_publish = predict;
        options.predict_z_from_pose = z_from_pose;
        options.publish_clock = [&t, lead_ns] { return t + lead_ns; };
        const tool::ToolDefinition tool = square_tool();
        Counters c;
        TrackingPipeline p(options, {tool}, c.fn());
        calibrate_for_square(p);
        const auto x_at = [](double s) { return -12.0 + 5.0 * s; };
        const auto z_at = [](double s) { return 200.0 + 1.0 * s; };
        FrameOutputs out;
        DepthOutputs d;
        Errors e;
        for (int k = 0; k < 100; ++k) {
            const double s = 0.05 * k;
            const double cx = 159.5, cy = 119.5, f = 600, z = z_at(s);
            TestImage img(320, 240);
            for (const auto& m : tool.layout_mm)
                img.dome(cx + f * (m.x() + x_at(s)) / z, cy + f * m.y() / z, 10 * 200 / z, 190);
            img.noise(2.0, 500 + static_cast<uint64_t>(k));
            EXPECT_TRUE(p.process_frame(frame(img, t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                EXPECT_TRUE(p.process_depth(plane(320, 240, static_cast<float>(z), t), d = {}));
            }
            if (k < 40 || out.markers.markers().size() != 4u) continue;
            EXPECT_EQ(out.markers.predicted_stamp_ns(), predict ? t + lead_ns : 0);
            EXPECT_TRUE(out.publish_tools);
            EXPECT_EQ(out.tools.header().stamp_ns(), predict ? t + lead_ns : t);
            // The markers' mean against the tool's centre at the publish time.
            const double then = s + 1e-9 * static_cast<double>(lead_ns);
            Eigen::Vector3d mean(0, 0, 0);
            for (const auto& m : out.markers.markers()) mean += geometry::from_msg(m.position_nir_mm());
            mean /= 4;
            e.x_rms += std::pow(mean.x() - x_at(then), 2);
            e.z_rms += std::pow(mean.z() - z_at(then), 2);
            ++e.n;
        }
        EXPECT_EQ(e.n, 60);
        e.x_rms = std::sqrt(e.x_rms / std::max(1, e.n));
        e.z_rms = std::sqrt(e.z_rms / std::max(1, e.n));
        return e;
    };
    const Errors late = run(false, true), predicted = run(true, true), filter_z = run(true, false);
    std::printf(
        "40 ms after the exposure: x error %.4f mm at the exposure's estimate, %.4f mm predicted; z %.4f / "
        "%.4f mm (predicted with the pose z's velocity / the filter's)\n",
        late.x_rms, predicted.x_rms, predicted.z_rms, filter_z.z_rms);
    EXPECT_NEAR(late.x_rms, 0.2, 0.03);  // 5 mm/s x 40 ms behind
    EXPECT_LT(predicted.x_rms, 0.03);
    EXPECT_LT(predicted.z_rms, 0.1);
    EXPECT_LT(predicted.z_rms, filter_z.z_rms);
}

// fusion.free_accel_z_mm_s2: a marker on no tool has only the depth for its z
// (5 Hz, here 0.3 mm noisy); its filter's low acceleration noise along z
// smooths that z. A tool's markers (z from the pose every frame) keep
// fusion.accel_mm_s2: their positions do not depend on the setting at all.
TEST(Pipeline, MarkersOnNoToolHaveTheirOwnZNoise) {
    const auto free_markers = [](double free_accel_z) {
        PipelineOptions options;
        options.free_accel_z_mm_s2 = free_accel_z;
        TrackingPipeline p(options, {}, {});
        EXPECT_TRUE(p.set_camera_calibration(calibration(320, 240)));
        EXPECT_TRUE(p.set_registration(identity_registration("nir_T_plenoptic")));
        std::mt19937_64 rng(21);
        std::normal_distribution<double> noise(0, 0.3);
        int64_t t = 1'000'000'000;
        FrameOutputs out;
        DepthOutputs d;
        double sq = 0;
        int n = 0;
        for (int k = 0; k < 200; ++k) {
            EXPECT_TRUE(p.process_frame(frame(two_markers(), t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                EXPECT_TRUE(
                    p.process_depth(plane(320, 240, static_cast<float>(200 + noise(rng)), t), d = {}));
            }
            if (k < 40) continue;
            for (const auto& m : out.markers.markers()) {
                if (m.depth_source() == msg::DEPTH_NONE) continue;
                sq += std::pow(m.position_nir_mm().z() - 200, 2);
                ++n;
            }
        }
        EXPECT_GT(n, 250);
        return std::sqrt(sq / std::max(1, n));
    };
    const double same = free_markers(0.0), own = free_markers(10.0);
    std::printf(
        "markers on no tool, z RMSE: %.3f mm with fusion.accel_mm_s2 along z, %.3f mm with 10 mm/s^2\n", same,
        own);
    EXPECT_LT(own, 0.8 * same);

    const auto tool_z = [](double free_accel_z) {
        PipelineOptions options = square_options();
        options.free_accel_z_mm_s2 = free_accel_z;
        const tool::ToolDefinition tool = square_tool();
        TrackingPipeline p(options, {tool}, {});
        calibrate_for_square(p);
        std::mt19937_64 rng(22);
        std::normal_distribution<double> noise(0, 0.3);
        int64_t t = 1'000'000'000;
        FrameOutputs out;
        DepthOutputs d;
        std::vector<double> z;
        for (int k = 0; k < 80; ++k) {
            const double depth = 200 + 0.05 * k;
            TestImage img = square_image(tool, depth);
            img.noise(4.0, 500 + static_cast<uint64_t>(k));
            EXPECT_TRUE(p.process_frame(frame(img, t += 50'000'000), 0, out = {}));
            if (k % 4 == 1) {
                EXPECT_TRUE(
                    p.process_depth(plane(320, 240, static_cast<float>(depth + noise(rng)), t), d = {}));
            }
            if (k >= 20) {
                for (const auto& m : out.markers.markers()) z.push_back(m.position_nir_mm().z());
            }
        }
        EXPECT_GT(z.size(), 200u);
        return z;
    };
    const std::vector<double> a = tool_z(0.0), b = tool_z(10.0);
    ASSERT_EQ(a.size(), b.size());
    double worst = 0;
    for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
    EXPECT_LT(worst, 1e-9);  // the same to rounding (the match is made before the first depth)
}
