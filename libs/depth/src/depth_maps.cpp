#include "nirtrack/depth/depth_maps.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace nirtrack::depth {

namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

LensMap interpolate_lens_values(const MicroLensGrid& grid, const std::vector<float>& per_lens, double scale) {
    const auto& g = grid.geometry();
    const auto& lenses = grid.lenses();
    LensMap map;
    map.scale = scale;
    map.width = std::max(1, static_cast<int>(std::lround(g.sensor_width_px * scale)));
    map.height = std::max(1, static_cast<int>(std::lround(g.sensor_height_px * scale)));
    map.value.assign(static_cast<size_t>(map.width) * map.height, std::numeric_limits<float>::quiet_NaN());
    if (per_lens.size() != lenses.size()) return map;
    // The six first-ring neighbours of every lens, by direction: slot s is at
    // the grid's rotation + s * 60 degrees.
    std::vector<std::array<int, 6>> ring(lenses.size());
    for (size_t k = 0; k < lenses.size(); ++k) {
        ring[k].fill(-1);
        for (const LensNeighbour& nb : lenses[k].nearby) {
            if (nb.distance_pitches > 1.01) break;
            const Eigen::Vector2d b =
                lenses[static_cast<size_t>(nb.index)].image_center_px - lenses[k].image_center_px;
            const double a = std::atan2(b.y(), b.x()) - g.mla_rotation_rad;
            const int s = ((static_cast<int>(std::lround(a / (kPi / 3))) % 6) + 6) % 6;
            ring[k][static_cast<size_t>(s)] = nb.index;
        }
    }
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int y = 0; y < map.height; ++y) {
        for (int x = 0; x < map.width; ++x) {
            const Eigen::Vector2d q((x + 0.5) / scale - 0.5, (y + 0.5) / scale - 0.5);
            int i = 0, j = 0;
            if (!g.nearest_lens(q, i, j)) continue;
            const int k = grid.index_of(i, j);
            if (k < 0 || !std::isfinite(per_lens[static_cast<size_t>(k)])) continue;
            const Eigen::Vector2d c0 = lenses[static_cast<size_t>(k)].image_center_px;
            const Eigen::Vector2d d = q - c0;
            double a = std::atan2(d.y(), d.x()) - g.mla_rotation_rad;
            a -= 2 * kPi * std::floor(a / (2 * kPi));
            const int s = std::min(5, static_cast<int>(a / (kPi / 3)));
            const int ka = ring[static_cast<size_t>(k)][static_cast<size_t>(s)];
            const int kb = ring[static_cast<size_t>(k)][static_cast<size_t>((s + 1) % 6)];
            double sum = per_lens[static_cast<size_t>(k)], wsum = 1.0;
            if (ka >= 0 && kb >= 0) {
                // Barycentric weights of q in (c0, ca, cb).
                const Eigen::Vector2d e1 = lenses[static_cast<size_t>(ka)].image_center_px - c0;
                const Eigen::Vector2d e2 = lenses[static_cast<size_t>(kb)].image_center_px - c0;
                const double det = e1.x() * e2.y() - e1.y() * e2.x();
                if (std::abs(det) > 1e-9) {
                    const double wa = std::clamp((d.x() * e2.y() - d.y() * e2.x()) / det, 0.0, 1.0);
                    const double wb = std::clamp((e1.x() * d.y() - e1.y() * d.x()) / det, 0.0, 1.0);
                    const double w0 = std::max(0.0, 1.0 - wa - wb);
                    sum = w0 * per_lens[static_cast<size_t>(k)];
                    wsum = w0;
                    for (auto [kk, w] : {std::pair{ka, wa}, std::pair{kb, wb}}) {
                        const float v = per_lens[static_cast<size_t>(kk)];
                        if (!std::isfinite(v)) continue;
                        sum += w * v;
                        wsum += w;
                    }
                }
            }
            map.value[static_cast<size_t>(y) * map.width + x] =
                wsum > 0 ? static_cast<float>(sum / wsum) : nan;
        }
    }
    return map;
}

Status write_colour_map(const std::string& path, const LensMap& map, const std::string& title, double lo,
                        double hi) {
    if (map.width <= 0 || map.height <= 0) return Status::error(path + ": empty map");
    if (!(lo < hi)) {
        std::vector<float> known;
        for (float v : map.value) {
            if (std::isfinite(v)) known.push_back(v);
        }
        if (known.empty()) {
            lo = 0;
            hi = 1;
        } else {
            std::sort(known.begin(), known.end());
            lo = known[known.size() * 2 / 100];
            hi = known[std::min(known.size() - 1, known.size() * 98 / 100)];
            if (!(hi > lo)) hi = lo + 1e-3;
        }
    }
    cv::Mat grey(map.height, map.width, CV_8UC1);
    cv::Mat unknown(map.height, map.width, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < map.height; ++y) {
        for (int x = 0; x < map.width; ++x) {
            const float v = map.at(x, y);
            if (!std::isfinite(v)) {
                unknown.at<uint8_t>(y, x) = 255;
                grey.at<uint8_t>(y, x) = 0;
            } else {
                grey.at<uint8_t>(y, x) =
                    static_cast<uint8_t>(std::clamp((v - lo) / (hi - lo) * 255.0 + 0.5, 0.0, 255.0));
            }
        }
    }
    cv::Mat colour;
    cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
    colour.setTo(cv::Scalar(48, 48, 48), unknown);
    // Canvas: title above, scale bar to the right.
    const int top = 30, right = 110, bottom = 10;
    const int h = std::max(map.height, 160);
    cv::Mat canvas(top + h + bottom, map.width + right, CV_8UC3, cv::Scalar(255, 255, 255));
    colour.copyTo(canvas(cv::Rect(0, top, map.width, map.height)));
    const auto font = cv::FONT_HERSHEY_SIMPLEX;
    cv::putText(canvas, title, cv::Point(4, 20), font, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const int bar_x = map.width + 12, bar_w = 18, bar_top = top + 6, bar_h = std::max(40, map.height - 12);
    cv::Mat ramp(bar_h, 1, CV_8UC1);
    for (int r = 0; r < bar_h; ++r)
        ramp.at<uint8_t>(r, 0) = static_cast<uint8_t>(255 - (255 * r) / std::max(1, bar_h - 1));
    cv::Mat ramp_colour;
    cv::applyColorMap(ramp, ramp_colour, cv::COLORMAP_TURBO);
    cv::resize(ramp_colour, ramp_colour, cv::Size(bar_w, bar_h), 0, 0, cv::INTER_NEAREST);
    ramp_colour.copyTo(canvas(cv::Rect(bar_x, bar_top, bar_w, bar_h)));
    cv::rectangle(canvas, cv::Rect(bar_x, bar_top, bar_w, bar_h), cv::Scalar(0, 0, 0));
    for (int t = 0; t <= 4; ++t) {
        const int yy = bar_top + (bar_h - 1) * t / 4;
        const double v = hi - (hi - lo) * t / 4.0;
        char label[32];
        std::snprintf(label, sizeof label, "%.3g", v);
        cv::line(canvas, cv::Point(bar_x + bar_w, yy), cv::Point(bar_x + bar_w + 4, yy), cv::Scalar(0, 0, 0));
        cv::putText(canvas, label, cv::Point(bar_x + bar_w + 7, yy + 4), font, 0.4, cv::Scalar(0, 0, 0), 1,
                    cv::LINE_AA);
    }
    try {
        if (!cv::imwrite(path, canvas)) return Status::error(path + ": cannot write the PNG");
    } catch (const cv::Exception& e) {
        return Status::error(path + ": " + e.what());
    }
    return Status::ok();
}

Status write_lens_csv(const std::string& path, const MicroLensGrid& grid,
                      const std::vector<LensDepth>& depth) {
    if (depth.size() != grid.lenses().size())
        return Status::error(path + ": estimates do not match the grid");
    std::ofstream f(path);
    if (!f) return Status::error(path + ": cannot write");
    f << "i,j,type,x_px,y_px,virtual_depth,confidence,texture_dn,neighbours_used\n";
    char line[160];
    for (size_t k = 0; k < depth.size(); ++k) {
        const Lens& l = grid.lenses()[k];
        const LensDepth& d = depth[k];
        char v[24] = "";
        if (std::isfinite(d.v)) std::snprintf(v, sizeof v, "%.5f", d.v);
        std::snprintf(line, sizeof line, "%d,%d,%d,%.3f,%.3f,%s,%.4f,%.3f,%d\n", l.i, l.j, l.type,
                      l.image_center_px.x(), l.image_center_px.y(), v, d.confidence, d.texture,
                      d.neighbours_used);
        f << line;
    }
    f.close();
    if (!f) return Status::error(path + ": write failed");
    return Status::ok();
}

}  // namespace nirtrack::depth
