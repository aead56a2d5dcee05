#include "export.h"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <tuple>
#include <variant>

#include "depth_engine.h"
#include "player.h"
#include "depth_image.h"
#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/pgm.h"
#include "nirtrack/common/pixels.h"

namespace nirtrack::depth {

namespace {

struct RecordedFrame {
    PgmImage image;
    msg::PlenopticDescription description;
    bool has_description = false;
    uint64_t index = 0;
    int64_t stamp_ns = 0;
};

// Frame `index` (or, when index < 0, the one stamped `stamp`) of `topic` in a
// recording, with the last plenoptic/description recorded before it.
Status read_recorded_frame(const std::string& path, const std::string& topic, long long index, long long stamp,
                           RecordedFrame& out) {
    record::Player player;
    Status s = player.open(path);
    if (!s) return s;
    record::PlayOptions po;
    po.rate = 0;
    bool have_topic = false, have_description = false;
    for (const auto& t : player.topics()) {
        have_topic = have_topic || t.dds_topic == topic;
        have_description = have_description || t.dds_topic == "plenoptic/description";
    }
    if (!have_topic) return Status::error(path + ": no topic " + topic + " in the recording");
    po.topics = {topic};
    if (have_description) po.topics.push_back("plenoptic/description");
    long long seen = 0;
    bool found = false;
    std::string error;
    auto played = player.play(
        po,
        [&](const record::DecodedSample& ds, uint64_t) {
            if (const auto* desc = std::get_if<msg::PlenopticDescription>(&ds.sample)) {
                out.description = *desc;
                out.has_description = true;
                return;
            }
            const auto* im = std::get_if<msg::Image>(&ds.sample);
            if (!im || ds.topic->dds_topic != topic) return;
            const long long n = seen++;
            if (index >= 0 ? n != index : im->header().stamp_ns() != stamp) return;
            const std::string enc = im->encoding().to_string();
            const int bpp = enc == "mono8" ? 1 : enc == "mono16" ? 2 : 0;
            if (bpp == 0) {
                error = "frame encoding '" + enc + "' is not mono8 or mono16";
            } else if (static_cast<uint64_t>(im->step_bytes()) * im->height_px() > im->data().size() ||
                       im->step_bytes() < im->width_px() * static_cast<uint32_t>(bpp)) {
                error = "frame data does not match its size";
            } else {
                out.image.width = static_cast<int>(im->width_px());
                out.image.height = static_cast<int>(im->height_px());
                out.image.bytes_per_pixel = bpp;
                out.image.data.resize(static_cast<size_t>(im->width_px()) * bpp * im->height_px());
                for (uint32_t y = 0; y < im->height_px(); ++y)
                    std::memcpy(out.image.data.data() + static_cast<size_t>(y) * im->width_px() * bpp,
                                im->data().data() + static_cast<size_t>(y) * im->step_bytes(),
                                static_cast<size_t>(im->width_px()) * bpp);
            }
            out.index = static_cast<uint64_t>(n);
            out.stamp_ns = im->header().stamp_ns();
            found = true;
        },
        [&](const record::PlayTime&) { return !found; });
    if (!played) return played.status().with_context(path);
    if (!error.empty()) return Status::error(path + ": " + topic + " frame " + std::to_string(out.index) + ": " + error);
    if (!found)
        return Status::error(path + ": " + topic + " has only " + std::to_string(seen) + " frames" +
                             (index >= 0 ? "; no frame " + std::to_string(index) : "; none stamped " + std::to_string(stamp)));
    return Status::ok();
}

void usage(std::FILE* f) {
    std::fprintf(f,
                 "usage: nirtrack-depth export --raw FILE.pgm --description FILE.yaml --out FILE.pcd|FILE.ply\n"
                 "       nirtrack-depth export --recording FILE.mcap [--frame N | --stamp NS] [--topic T]\n"
                 "                             [--description FILE.yaml] --out FILE.pcd|FILE.ply\n"
                 "                             [--total-focus FILE.pgm] [--units mm|m] [--ascii]\n"
                 "                             [--min-confidence C] [--backend auto|cpu|cuda] [--threads N]\n"
                 "\n"
                 "Estimates the depth of one raw plenoptic frame (binary PGM, 8 or 16 bit, the sensor size of\n"
                 "the description; the bench writes one as <sim.output_dir>/plenoptic_raw.pgm), or of frame N\n"
                 "(from 0; default 0) or the frame with exposure stamp NS of topic T (default plenoptic/raw) of a\n"
                 "recording made by nirtrack-record -- with the camera description recorded before it unless\n"
                 "--description is given -- and writes its\n"
                 "point cloud (one point per valid micro-lens: x y z in the plenoptic frame, intensity 0..255)\n"
                 "as PCD or PLY (by the extension; binary unless --ascii), optionally the total-focus image.\n"
                 "Units: mm (as on the DDS topics) or m. Exit code 0 on success, 1 on a bad input, 2 on usage.\n");
}

bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int run_export(int argc, char** argv) {
    std::string raw_path, description_path, out_path, focus_path, units = "mm", backend = "auto";
    std::string recording_path, raw_topic = "plenoptic/raw", frame_text, stamp_text;
    bool ascii = false;
    double min_confidence = 0.0;
    int threads = 2;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const auto value = [&](std::string& dst) {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "nirtrack-depth export: %s needs a value\n", a.c_str());
                return false;
            }
            dst = argv[++i];
            return true;
        };
        if (a == "--help" || a == "-h") {
            usage(stdout);
            return 0;
        } else if (a == "--raw") {
            if (!value(raw_path)) return 2;
        } else if (a == "--recording") {
            if (!value(recording_path)) return 2;
        } else if (a == "--topic") {
            if (!value(raw_topic)) return 2;
        } else if (a == "--frame") {
            if (!value(frame_text)) return 2;
        } else if (a == "--stamp") {
            if (!value(stamp_text)) return 2;
        } else if (a == "--description") {
            if (!value(description_path)) return 2;
        } else if (a == "--out") {
            if (!value(out_path)) return 2;
        } else if (a == "--total-focus") {
            if (!value(focus_path)) return 2;
        } else if (a == "--units") {
            if (!value(units)) return 2;
        } else if (a == "--backend") {
            if (!value(backend)) return 2;
        } else if (a == "--ascii") {
            ascii = true;
        } else if (a == "--min-confidence" || a == "--threads") {
            std::string v;
            if (!value(v)) return 2;
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            if (end == v.c_str() || *end != '\0' || !std::isfinite(x)) {
                std::fprintf(stderr, "nirtrack-depth export: %s: '%s' is not a number\n", a.c_str(), v.c_str());
                return 2;
            }
            if (a == "--threads") {
                threads = static_cast<int>(x);
            } else {
                min_confidence = x;
            }
        } else {
            std::fprintf(stderr, "nirtrack-depth export: unknown argument '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        }
    }
    if (recording_path.empty() ? (raw_path.empty() || description_path.empty() || out_path.empty())
                               : (!raw_path.empty() || out_path.empty())) {
        std::fprintf(stderr, "nirtrack-depth export: give --raw and --description, or --recording; and --out\n");
        usage(stderr);
        return 2;
    }
    long long frame_index = 0, stamp_ns = 0;
    if (!frame_text.empty() && !stamp_text.empty()) {
        std::fprintf(stderr, "nirtrack-depth export: --frame and --stamp exclude each other\n");
        return 2;
    }
    for (auto [text, target, name] : {std::tuple{&frame_text, &frame_index, "--frame"}, std::tuple{&stamp_text, &stamp_ns, "--stamp"}}) {
        if (text->empty()) continue;
        char* end = nullptr;
        *target = std::strtoll(text->c_str(), &end, 10);
        if (end == text->c_str() || *end != '\0' || *target < 0) {
            std::fprintf(stderr, "nirtrack-depth export: %s: '%s' is not a non-negative integer\n", name, text->c_str());
            return 2;
        }
    }
    if (!ends_with(out_path, ".pcd") && !ends_with(out_path, ".ply")) {
        std::fprintf(stderr, "nirtrack-depth export: --out %s: the extension must be .pcd or .ply\n", out_path.c_str());
        return 2;
    }
    if (units != "mm" && units != "m") {
        std::fprintf(stderr, "nirtrack-depth export: --units must be mm or m, not '%s'\n", units.c_str());
        return 2;
    }
    if (backend != "auto" && backend != "cpu" && backend != "cuda") {
        std::fprintf(stderr, "nirtrack-depth export: --backend must be auto, cpu or cuda\n");
        return 2;
    }
    if (threads < 1 || threads > 64) {
        std::fprintf(stderr, "nirtrack-depth export: --threads must be in [1, 64], not %d\n", threads);
        return 2;
    }

    Result<msg::PlenopticDescription> d = Result<msg::PlenopticDescription>::error("no camera description");
    Result<PgmImage> raw = Result<PgmImage>::error("no raw frame");
    if (!description_path.empty()) {
        d = calibration::read_plenoptic_description(description_path);
        if (!d) return std::fprintf(stderr, "nirtrack-depth export: %s\n", d.message().c_str()), 1;
    }
    if (!recording_path.empty()) {
        RecordedFrame rf;
        Status s = read_recorded_frame(recording_path, raw_topic, frame_text.empty() && !stamp_text.empty() ? -1 : frame_index,
                                       stamp_ns, rf);
        if (!s) return std::fprintf(stderr, "nirtrack-depth export: %s\n", s.message().c_str()), 1;
        if (description_path.empty()) {
            if (!rf.has_description)
                return std::fprintf(stderr, "nirtrack-depth export: %s has no plenoptic/description before that frame; "
                                            "give --description\n", recording_path.c_str()), 1;
            d = rf.description;
            description_path = recording_path + " (plenoptic/description)";
        }
        raw = std::move(rf.image);
        raw_path = recording_path + " " + raw_topic + " #" + std::to_string(rf.index) + " (stamp " +
                   std::to_string(rf.stamp_ns) + ")";
    } else {
        raw = read_pgm(raw_path);
        if (!raw) return std::fprintf(stderr, "nirtrack-depth export: %s\n", raw.message().c_str()), 1;
    }
    auto g = geometry_from_description(*d);
    if (!g) return std::fprintf(stderr, "nirtrack-depth export: %s: %s\n", description_path.c_str(), g.message().c_str()), 1;
    if (raw->width != g->sensor_width_px || raw->height != g->sensor_height_px) {
        std::fprintf(stderr, "nirtrack-depth export: %s is %dx%d, the description's sensor is %dx%d\n", raw_path.c_str(),
                     raw->width, raw->height, g->sensor_width_px, g->sensor_height_px);
        return 1;
    }
    std::vector<uint8_t> mono8;
    RawView view{raw->data.data(), raw->width, raw->height, raw->width};
    if (raw->bytes_per_pixel == 2) {
        mono8.resize(static_cast<size_t>(raw->width) * raw->height);
        mono16_high_byte(raw->data.data(), raw->width, raw->height, static_cast<uint32_t>(raw->width * 2), mono8.data());
        view.data = mono8.data();
    }
    MatchParams p;
    const MicroLensGrid grid(*g, 1.8, p.smooth_pitches);
    const Vignetting vig = estimate_vignetting(view, grid);
    DepthEngine engine(p, threads, backend);
    const auto t0 = std::chrono::steady_clock::now();
    const auto lenses = engine.estimate(view, grid, vig);
    DepthProducts prod;
    make_products(grid, lenses, view, vig, *d, 0.5, prod);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    pcl::PointCloud<pcl::PointXYZI> cloud;
    const double k = units == "m" ? 1e-3 : 1.0;
    const auto& f = prod.points.data();
    for (size_t i = 0; i + 5 <= f.size(); i += 5) {
        if (f[i + 4] < min_confidence) continue;
        pcl::PointXYZI q;
        q.x = static_cast<float>(f[i] * k);
        q.y = static_cast<float>(f[i + 1] * k);
        q.z = static_cast<float>(f[i + 2] * k);
        q.intensity = f[i + 3];
        cloud.push_back(q);
    }
    cloud.width = static_cast<uint32_t>(cloud.size());
    cloud.height = 1;
    cloud.is_dense = true;
    int rc = -1;
    try {
        if (ends_with(out_path, ".pcd")) {
            rc = ascii ? pcl::io::savePCDFileASCII(out_path, cloud) : pcl::io::savePCDFileBinary(out_path, cloud);
        } else {
            rc = pcl::io::savePLYFile(out_path, cloud, !ascii);
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "nirtrack-depth export: %s: %s\n", out_path.c_str(), e.what());
        return 1;
    }
    if (rc != 0) return std::fprintf(stderr, "nirtrack-depth export: cannot write %s\n", out_path.c_str()), 1;
    if (!focus_path.empty()) {
        msg::Image focus;
        render_total_focus(grid, lenses, engine.prepared(), *d, 0.5, focus);
        PgmImage img;
        img.width = static_cast<int>(focus.width_px());
        img.height = static_cast<int>(focus.height_px());
        img.data = focus.data();
        if (Status st = write_pgm(focus_path, img); !st) {
            return std::fprintf(stderr, "nirtrack-depth export: %s\n", st.message().c_str()), 1;
        }
    }
    std::printf("%s: %zu points (%d of %zu lenses valid, %s, %.0f ms) -> %s%s%s\n", raw_path.c_str(), cloud.size(),
                prod.valid_lenses, grid.lenses().size(), engine.backend().c_str(), ms, out_path.c_str(),
                focus_path.empty() ? "" : ", total focus -> ", focus_path.c_str());
    return 0;
}

}  // namespace nirtrack::depth
