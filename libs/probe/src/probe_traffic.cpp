#include "nirtrack/probe/probe_traffic.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "nirtrack/common/percentile.h"

namespace nirtrack::probe {

void init_test_image(msg::Image& image, uint32_t width_px, uint32_t height_px) {
    image.width_px(width_px);
    image.height_px(height_px);
    image.step_bytes(width_px);
    image.encoding("mono8");
    image.camera("probe");
    image.header().frame_id("nir");
    image.exposure_us(50000.0);
    image.gain(40.0);
    image.data().assign(static_cast<size_t>(width_px) * height_px, 0);
    // A fixed gradient so compression or copies cannot cheat on zeros.
    for (size_t i = 0; i < image.data().size(); ++i) image.data()[i] = static_cast<uint8_t>(i * 31 % 251);
}

void stamp_test_image(msg::Image& image, uint64_t seq, int64_t stamp_ns) {
    image.header().stamp_ns(stamp_ns);
    image.device_stamp_ns(stamp_ns);
    auto& data = image.data();
    if (data.size() < 8 + image.step_bytes()) return;
    std::memcpy(data.data(), &seq, sizeof seq);
    std::memset(data.data() + data.size() - image.step_bytes(), static_cast<int>(seq & 0xff),
                image.step_bytes());
}

std::string check_test_image(const msg::Image& image) {
    const auto& data = image.data();
    const size_t expected = static_cast<size_t>(image.step_bytes()) * image.height_px();
    if (data.size() != expected) {
        return "frame " + std::to_string(image.header().seq()) + ": " + std::to_string(data.size()) +
               " bytes, expected " + std::to_string(expected);
    }
    if (data.size() < 8 + image.step_bytes()) return "";
    uint64_t seq = 0;
    std::memcpy(&seq, data.data(), sizeof seq);
    if (seq != image.header().seq()) {
        return "frame " + std::to_string(image.header().seq()) + " carries the pixels of frame " +
               std::to_string(seq);
    }
    const uint8_t mark = static_cast<uint8_t>(seq & 0xff);
    const uint8_t* last_row = data.data() + data.size() - image.step_bytes();
    for (size_t i = 0; i < image.step_bytes(); ++i) {
        if (last_row[i] != mark) return "frame " + std::to_string(seq) + ": last row corrupted";
    }
    return "";
}

msg::Vector3 expected_marker_position(uint32_t id, int64_t stamp_ns) {
    const double t = static_cast<double>(stamp_ns % 1'000'000'000'000LL) * 1e-9;
    const double phase = 2.0 * M_PI * (t / 10.0) + id * (M_PI / 2.0);  // one turn per 10 s
    msg::Vector3 p;
    p.x(-15.0 + 10.0 * id + 10.0 * std::cos(phase));
    p.y(10.0 * std::sin(phase));
    p.z(150.0 + 5.0 * std::sin(phase * 0.5));
    return p;
}

void fill_test_markers(msg::MarkerArray& markers, uint32_t count, int64_t stamp_ns) {
    markers.header().stamp_ns(stamp_ns);
    markers.header().frame_id("nir");
    markers.base_frame("nir");
    markers.depth_available(true);
    markers.markers().resize(count);
    for (uint32_t i = 0; i < count; ++i) {
        msg::Marker& m = markers.markers()[i];
        m.id(i);
        m.state(msg::MARKER_TRACKING);
        m.position_nir_mm(expected_marker_position(i, stamp_ns));
        m.position_base_mm(m.position_nir_mm());
        m.base_valid(true);
        m.depth_source(msg::DEPTH_FULL_3D);
        // A pinhole projection with f = 2000 px, c = (1024, 544), for display.
        m.u_px(1024.0 + 2000.0 * m.position_nir_mm().x() / m.position_nir_mm().z());
        m.v_px(544.0 + 2000.0 * m.position_nir_mm().y() / m.position_nir_mm().z());
        m.u_undistorted_px(m.u_px());
        m.v_undistorted_px(m.v_px());
        m.peak_intensity(220.0f);
        m.mean_intensity(180.0f);
        m.area_px(40);
    }
}

double marker_error_mm(const msg::MarkerArray& markers) {
    double worst = 0.0;
    for (const auto& m : markers.markers()) {
        const msg::Vector3 e = expected_marker_position(m.id(), markers.header().stamp_ns());
        const double dx = m.position_nir_mm().x() - e.x();
        const double dy = m.position_nir_mm().y() - e.y();
        const double dz = m.position_nir_mm().z() - e.z();
        worst = std::max(worst, std::sqrt(dx * dx + dy * dy + dz * dz));
    }
    return worst;
}

double LatencyStats::percentile_ms(double p) const {
    if (samples_ns.empty()) return std::nan("");
    std::vector<int64_t> sorted = samples_ns;
    return static_cast<double>(percentile_in_place(sorted, p)) / 1e6;
}

double LatencyStats::max_ms() const {
    if (samples_ns.empty()) return std::nan("");
    return static_cast<double>(*std::max_element(samples_ns.begin(), samples_ns.end())) / 1e6;
}

}  // namespace nirtrack::probe
