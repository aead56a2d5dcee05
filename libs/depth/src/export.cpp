#include "nirtrack/depth/export.h"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <tuple>
#include <variant>

#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/pgm.h"
#include "nirtrack/common/pixels.h"
#include "nirtrack/depth/depth_engine.h"
#include "nirtrack/depth/depth_image.h"
#include "nirtrack/depth/depth_maps.h"
#include "nirtrack/depth/description_source.h"
#include "nirtrack/depth/lens_type_check.h"
#include "nirtrack/depth/pixel_noise.h"
#include "nirtrack/record/player.h"

namespace nirtrack::depth {

namespace {

struct RecordedFrame {
    PgmImage image;
    msg::PlenopticDescription description;
    bool has_description = false;
    uint64_t index = 0;
    int64_t stamp_ns = 0;
    double gain = 0;  // the frame's camera gain
};

// Frame `index` (or, when index < 0, the one stamped `stamp`) of `topic` in a
// recording, with the last plenoptic/description recorded before it.
Status read_recorded_frame(const std::string& path, const std::string& topic, long long index,
                           long long stamp, RecordedFrame& out) {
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
            out.gain = im->gain();
            found = true;
        },
        [&](const record::PlayTime&) { return !found; });
    if (!played) return played.status().with_context(path);
    if (!error.empty())
        return Status::error(path + ": " + topic + " frame " + std::to_string(out.index) + ": " + error);
    if (!found)
        return Status::error(
            path + ": " + topic + " has only " + std::to_string(seen) + " frames" +
            (index >= 0 ? "; no frame " + std::to_string(index) : "; none stamped " + std::to_string(stamp)));
    return Status::ok();
}

void usage(std::FILE* f) {
    std::fprintf(
        f,
        "usage: nirtrack-depth export --raw FILE --description FILE --out FILE.pcd|FILE.ply\n"
        "       nirtrack-depth export --recording FILE.mcap [--frame N | --stamp NS] [--topic T]\n"
        "                             [--description FILE] --out FILE.pcd|FILE.ply\n"
        "  outputs:   [--total-focus FILE.pgm|.png] [--depth-map FILE.png] [--confidence-map FILE.png]\n"
        "             [--lenses FILE.csv] [--map-scale S] [--map-range LO,HI] [--write-description "
        "FILE.yaml]\n"
        "  cloud:     [--units mm|m] [--ascii] [--min-confidence C]\n"
        "  matching:  [--v-min V] [--v-max V] [--backend auto|cpu|cuda] [--threads N] [--noise-model "
        "off|description]\n"
        "  Raytrix:   [--pixel-size-mm P --main-lens-focal-mm F --main-lens-to-mla-mm D --mla-to-sensor-mm "
        "B]\n"
        "\n"
        "Estimates the depth of one raw plenoptic frame -- a binary PGM (8 or 16 bit; the bench writes one\n"
        "as <sim.output_dir>/plenoptic_raw.pgm) or any image OpenCV reads (PNG, TIFF, BMP; colour is\n"
        "converted to grey) -- or of frame N (from 0; default 0) or the frame with exposure stamp NS of\n"
        "topic T (default plenoptic/raw) of a recording made by nirtrack-record, with the camera\n"
        "description recorded before it unless --description is given.\n"
        "\n"
        "The description is a nirtrack description YAML (keys = IDL PlenopticDescription) or a Raytrix\n"
        "RayCalibData XML (told apart by content). A Raytrix file gives the micro-lens grid and the lens\n"
        "types' virtual-depth ranges (the search range unless --v-min/--v-max), not the main lens: with\n"
        "the four Raytrix options the cloud is metric (thin lens), without them it is in virtual space\n"
        "(x, y: raw-image pixels of the micro-image centre; z: virtual depth). Fields of the XML that are\n"
        "not used are listed on stderr.\n"
        "\n"
        "Writes the point cloud (one point per valid micro-lens: x y z, intensity 0..255) as PCD or PLY\n"
        "(by the extension; binary unless --ascii); optionally the total-focus image (PGM), the virtual\n"
        "depth and confidence maps over the raw image (colour-mapped PNG with a scale bar, at --map-scale\n"
        "of the raw size, default 0.5; colour range --map-range or the 2nd..98th percentile) and one CSV\n"
        "line per lens; and the description used, as nirtrack YAML (what a Raytrix file was mapped to).\n"
        "Units (metric clouds): mm (as on the DDS topics) or m. With --noise-model description and a\n"
        "description that gives the sensor's noise (sensor_noise), the matching cost is corrected for it\n"
        "at the recorded frame's gain (a raw file: the description's reference gain), as the service does\n"
        "with depth.noise.model description; default off, as the service.\n"
        "Exit code 0 on success, 1 on a bad input, 2 on usage.\n");
}

bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int run_export(int argc, char** argv) {
    std::string raw_path, description_path, out_path, focus_path, units = "mm", backend = "auto",
                                                                  noise_model = "off";
    std::string recording_path, raw_topic = "plenoptic/raw", frame_text, stamp_text;
    std::string depth_map_path, confidence_map_path, lenses_path, map_range, description_out;
    bool ascii = false;
    double min_confidence = 0.0, map_scale = 0.5, v_min = 0, v_max = 0;
    calibration::RaytrixCameraOptions optics;
    int threads = 2;
    struct NumberFlag {
        const char* name;
        double* target;
        double lo, hi;
    };
    double threads_d = 2;
    const NumberFlag numbers[] = {{"--min-confidence", &min_confidence, 0, 1},
                                  {"--threads", &threads_d, 1, 64},
                                  {"--map-scale", &map_scale, 0.05, 4},
                                  {"--v-min", &v_min, 1.0, 1000},
                                  {"--v-max", &v_max, 1.02, 1000},
                                  {"--pixel-size-mm", &optics.pixel_size_mm, 1e-5, 1},
                                  {"--main-lens-focal-mm", &optics.main_lens_focal_mm, 1, 10000},
                                  {"--main-lens-to-mla-mm", &optics.main_lens_to_mla_mm, 1, 10000},
                                  {"--mla-to-sensor-mm", &optics.mla_to_sensor_mm, 1e-3, 100}};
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
        const NumberFlag* number = nullptr;
        for (const auto& n : numbers) {
            if (a == n.name) number = &n;
        }
        if (a == "--help" || a == "-h") {
            usage(stdout);
            return 0;
        } else if (number) {
            std::string v;
            if (!value(v)) return 2;
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            if (end == v.c_str() || *end != '\0' || !std::isfinite(x)) {
                std::fprintf(stderr, "nirtrack-depth export: %s: '%s' is not a number\n", a.c_str(),
                             v.c_str());
                return 2;
            }
            if (x < number->lo || x > number->hi) {
                std::fprintf(stderr, "nirtrack-depth export: %s %s is outside [%g, %g]\n", a.c_str(),
                             v.c_str(), number->lo, number->hi);
                return 2;
            }
            *number->target = x;
        } else {
            std::string* target = a == "--raw"                 ? &raw_path
                                  : a == "--recording"         ? &recording_path
                                  : a == "--topic"             ? &raw_topic
                                  : a == "--frame"             ? &frame_text
                                  : a == "--stamp"             ? &stamp_text
                                  : a == "--description"       ? &description_path
                                  : a == "--out"               ? &out_path
                                  : a == "--total-focus"       ? &focus_path
                                  : a == "--depth-map"         ? &depth_map_path
                                  : a == "--confidence-map"    ? &confidence_map_path
                                  : a == "--lenses"            ? &lenses_path
                                  : a == "--write-description" ? &description_out
                                  : a == "--map-range"         ? &map_range
                                  : a == "--units"             ? &units
                                  : a == "--backend"           ? &backend
                                  : a == "--noise-model"       ? &noise_model
                                                               : nullptr;
            if (target) {
                if (!value(*target)) return 2;
            } else if (a == "--ascii") {
                ascii = true;
            } else {
                std::fprintf(stderr, "nirtrack-depth export: unknown argument '%s'\n", a.c_str());
                usage(stderr);
                return 2;
            }
        }
    }
    threads = static_cast<int>(threads_d);
    if (noise_model != "off" && noise_model != "description") {
        std::fprintf(stderr, "nirtrack-depth export: --noise-model takes off or description (not '%s')\n",
                     noise_model.c_str());
        return 2;
    }
    const bool noise_from_desc = noise_model == "description";
    if (recording_path.empty() ? (raw_path.empty() || description_path.empty() || out_path.empty())
                               : (!raw_path.empty() || out_path.empty())) {
        std::fprintf(stderr,
                     "nirtrack-depth export: give --raw and --description, or --recording; and --out\n");
        usage(stderr);
        return 2;
    }
    long long frame_index = 0, stamp_ns = 0;
    if (!frame_text.empty() && !stamp_text.empty()) {
        std::fprintf(stderr, "nirtrack-depth export: --frame and --stamp exclude each other\n");
        return 2;
    }
    for (auto [text, target, name] :
         {std::tuple{&frame_text, &frame_index, "--frame"}, std::tuple{&stamp_text, &stamp_ns, "--stamp"}}) {
        if (text->empty()) continue;
        char* end = nullptr;
        *target = std::strtoll(text->c_str(), &end, 10);
        if (end == text->c_str() || *end != '\0' || *target < 0) {
            std::fprintf(stderr, "nirtrack-depth export: %s: '%s' is not a non-negative integer\n", name,
                         text->c_str());
            return 2;
        }
    }
    if (!ends_with(out_path, ".pcd") && !ends_with(out_path, ".ply")) {
        std::fprintf(stderr, "nirtrack-depth export: --out %s: the extension must be .pcd or .ply\n",
                     out_path.c_str());
        return 2;
    }
    for (const std::string* png : {&depth_map_path, &confidence_map_path}) {
        if (!png->empty() && !ends_with(*png, ".png")) {
            std::fprintf(stderr, "nirtrack-depth export: %s: the map files are PNG (.png)\n", png->c_str());
            return 2;
        }
    }
    double range_lo = 0, range_hi = 0;
    if (!map_range.empty()) {
        char* end = nullptr;
        range_lo = std::strtod(map_range.c_str(), &end);
        const bool comma = end && *end == ',';
        char* end2 = nullptr;
        range_hi = comma ? std::strtod(end + 1, &end2) : 0;
        if (!comma || !end2 || *end2 != '\0' || !std::isfinite(range_lo) || !std::isfinite(range_hi) ||
            !(range_hi > range_lo)) {
            std::fprintf(stderr, "nirtrack-depth export: --map-range '%s': give LO,HI with LO < HI\n",
                         map_range.c_str());
            return 2;
        }
    }
    if (units != "mm" && units != "m") {
        std::fprintf(stderr, "nirtrack-depth export: --units must be mm or m, not '%s'\n", units.c_str());
        return 2;
    }
    if (backend != "auto" && backend != "cpu" && backend != "cuda") {
        std::fprintf(stderr, "nirtrack-depth export: --backend must be auto, cpu or cuda\n");
        return 2;
    }
    const int optics_given = (optics.pixel_size_mm > 0) + (optics.main_lens_focal_mm > 0) +
                             (optics.main_lens_to_mla_mm > 0) + (optics.mla_to_sensor_mm > 0);
    if (optics_given != 0 && optics_given != 4) {
        std::fprintf(stderr,
                     "nirtrack-depth export: give all four of --pixel-size-mm, --main-lens-focal-mm, "
                     "--main-lens-to-mla-mm and --mla-to-sensor-mm, or none\n");
        return 2;
    }

    std::optional<DescriptionFile> file;
    std::optional<msg::PlenopticDescription> d;
    Result<PgmImage> raw = Result<PgmImage>::error("no raw frame");
    double frame_gain = 0;  // a recorded frame's gain (a raw file has none: the description's reference gain)
    if (!description_path.empty()) {
        auto f = DescriptionFile::load(description_path, optics);
        if (!f) return std::fprintf(stderr, "nirtrack-depth export: %s\n", f.message().c_str()), 1;
        file = std::move(*f);
        for (const std::string& u : file->unused())
            std::fprintf(stderr, "nirtrack-depth export: %s: %s\n", description_path.c_str(), u.c_str());
    }
    if (!recording_path.empty()) {
        RecordedFrame rf;
        Status s =
            read_recorded_frame(recording_path, raw_topic,
                                frame_text.empty() && !stamp_text.empty() ? -1 : frame_index, stamp_ns, rf);
        if (!s) return std::fprintf(stderr, "nirtrack-depth export: %s\n", s.message().c_str()), 1;
        if (description_path.empty()) {
            if (!rf.has_description)
                return std::fprintf(
                           stderr,
                           "nirtrack-depth export: %s has no plenoptic/description before that frame; "
                           "give --description\n",
                           recording_path.c_str()),
                       1;
            d = rf.description;
            description_path = recording_path + " (plenoptic/description)";
        }
        raw = std::move(rf.image);
        frame_gain = rf.gain;
        raw_path = recording_path + " " + raw_topic + " #" + std::to_string(rf.index) + " (stamp " +
                   std::to_string(rf.stamp_ns) + ")";
    } else {
        std::string note;
        raw = read_image_file(raw_path, &note);
        if (!raw) return std::fprintf(stderr, "nirtrack-depth export: %s\n", raw.message().c_str()), 1;
        if (note != "PGM")
            std::fprintf(stderr, "nirtrack-depth export: %s: %s\n", raw_path.c_str(), note.c_str());
    }
    if (file) {
        auto fd = file->for_frame(static_cast<uint32_t>(raw->width), static_cast<uint32_t>(raw->height));
        if (!fd) return std::fprintf(stderr, "nirtrack-depth export: %s\n", fd.message().c_str()), 1;
        d = std::move(*fd);
    }
    auto g = geometry_from_description(*d);
    if (!g)
        return std::fprintf(stderr, "nirtrack-depth export: %s: %s\n", description_path.c_str(),
                            g.message().c_str()),
               1;
    if (!description_out.empty()) {
        if (Status st = calibration::write_plenoptic_description(
                description_out, *d, "nirtrack-depth export from " + description_path);
            !st) {
            return std::fprintf(stderr, "nirtrack-depth export: %s\n", st.message().c_str()), 1;
        }
    }
    if (raw->width != g->sensor_width_px || raw->height != g->sensor_height_px) {
        std::fprintf(stderr, "nirtrack-depth export: %s is %dx%d, the description's sensor is %dx%d\n",
                     raw_path.c_str(), raw->width, raw->height, g->sensor_width_px, g->sensor_height_px);
        return 1;
    }
    std::vector<uint8_t> mono8;
    RawView view{raw->data.data(), raw->width, raw->height, raw->width};
    if (raw->bytes_per_pixel == 2) {
        mono8.resize(static_cast<size_t>(raw->width) * raw->height);
        mono16_high_byte(raw->data.data(), raw->width, raw->height, static_cast<uint32_t>(raw->width * 2),
                         mono8.data());
        view.data = mono8.data();
    }
    MatchParams p;
    if (file && file->search_range()) std::tie(p.v_min, p.v_max) = *file->search_range();
    if (v_min > 0) p.v_min = v_min;
    if (v_max > 0) p.v_max = v_max;
    if (!(p.v_max > p.v_min)) {
        std::fprintf(stderr, "nirtrack-depth export: virtual depth search range [%g, %g] is empty\n", p.v_min,
                     p.v_max);
        return 2;
    }
    const MicroLensGrid grid(*g, 1.8, p.smooth_pitches);
    if (grid.lenses().empty()) {
        return std::fprintf(stderr,
                            "nirtrack-depth export: %s: no whole micro-image lies on the %dx%d frame\n",
                            description_path.c_str(), raw->width, raw->height),
               1;
    }
    const Vignetting vig = estimate_vignetting(view, grid);
    DepthEngine engine(p, threads, backend);
    // With --noise-model description, as the service with depth.noise.model description: the
    // description's sensor noise at the frame's gain.
    if (noise_from_desc) engine.set_noise_model(noise_from_description(*d, frame_gain, raw->bytes_per_pixel));
    if (engine.noise().valid) {
        std::fprintf(stderr,
                     "nirtrack-depth export: pixel noise model from the description: variance = %.4g DN + "
                     "%.3g DN^2%s\n",
                     engine.noise().dn_per_e, engine.noise().floor_dn2,
                     frame_gain > 0 ? " (the frame's gain)" : " (its reference gain)");
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto lenses = engine.estimate(view, grid, vig);
    DepthProducts prod;
    make_products(grid, lenses, view, vig, *d, 0.5, prod);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const bool metric = has_metric_model(*d);

    {
        bool consistent = true;
        const std::string line = check_lens_types(*d, view, grid, lenses, &consistent);
        std::fprintf(stderr, "nirtrack-depth export: %s%s\n", consistent ? "" : "WARNING: ", line.c_str());
    }

    pcl::PointCloud<pcl::PointXYZI> cloud;
    const double k = units == "m" ? 1e-3 : 1.0;
    if (metric) {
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
    } else {
        // Virtual space: micro-image centre (raw px), virtual depth.
        for (size_t i = 0; i < lenses.size(); ++i) {
            if (!std::isfinite(lenses[i].v) || lenses[i].confidence < min_confidence) continue;
            const Lens& L = grid.lenses()[i];
            pcl::PointXYZI q;
            q.x = static_cast<float>(L.image_center_px.x());
            q.y = static_cast<float>(L.image_center_px.y());
            q.z = lenses[i].v;
            q.intensity = view.at(static_cast<int>(std::lround(L.image_center_px.x())),
                                  static_cast<int>(std::lround(L.image_center_px.y())));
            cloud.push_back(q);
        }
    }
    cloud.width = static_cast<uint32_t>(cloud.size());
    cloud.height = 1;
    cloud.is_dense = true;
    int rc = -1;
    try {
        if (ends_with(out_path, ".pcd")) {
            rc = ascii ? pcl::io::savePCDFileASCII(out_path, cloud)
                       : pcl::io::savePCDFileBinary(out_path, cloud);
        } else {
            rc = pcl::io::savePLYFile(out_path, cloud, !ascii);
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "nirtrack-depth export: %s: %s\n", out_path.c_str(), e.what());
        return 1;
    }
    if (rc != 0) return std::fprintf(stderr, "nirtrack-depth export: cannot write %s\n", out_path.c_str()), 1;
    std::string written = out_path + (metric ? "" : " (virtual space: x, y raw px; z virtual depth)");
    if (!focus_path.empty()) {
        msg::Image focus;
        render_total_focus(grid, lenses, engine.prepared(), *d, 0.5, focus);
        PgmImage img;
        img.width = static_cast<int>(focus.width_px());
        img.height = static_cast<int>(focus.height_px());
        img.data = focus.data();
        if (Status st = write_grey_image(focus_path, img); !st) {
            return std::fprintf(stderr, "nirtrack-depth export: %s\n", st.message().c_str()), 1;
        }
        written += ", total focus " + focus_path;
    }
    if (!depth_map_path.empty() || !confidence_map_path.empty()) {
        std::vector<float> v(lenses.size()), c(lenses.size());
        for (size_t i = 0; i < lenses.size(); ++i) {
            v[i] = lenses[i].v;
            c[i] =
                std::isfinite(lenses[i].v) ? lenses[i].confidence : std::numeric_limits<float>::quiet_NaN();
        }
        if (!depth_map_path.empty()) {
            const LensMap m = interpolate_lens_values(grid, v, map_scale);
            if (Status st =
                    write_colour_map(depth_map_path, m, "virtual depth (grey: none)", range_lo, range_hi);
                !st) {
                return std::fprintf(stderr, "nirtrack-depth export: %s\n", st.message().c_str()), 1;
            }
            written += ", depth map " + depth_map_path;
        }
        if (!confidence_map_path.empty()) {
            const LensMap m = interpolate_lens_values(grid, c, map_scale);
            if (Status st =
                    write_colour_map(confidence_map_path, m, "confidence (grey: no estimate)", 0.0, 1.0);
                !st) {
                return std::fprintf(stderr, "nirtrack-depth export: %s\n", st.message().c_str()), 1;
            }
            written += ", confidence map " + confidence_map_path;
        }
    }
    if (!lenses_path.empty()) {
        if (Status st = write_lens_csv(lenses_path, grid, lenses); !st) {
            return std::fprintf(stderr, "nirtrack-depth export: %s\n", st.message().c_str()), 1;
        }
        written += ", lenses " + lenses_path;
    }
    std::printf("%s: %zu points (%d of %zu lenses valid, search v %.3g..%.3g, %s, %.0f ms) -> %s\n",
                raw_path.c_str(), cloud.size(), prod.valid_lenses, grid.lenses().size(), p.v_min, p.v_max,
                engine.backend().c_str(), ms, written.c_str());
    return 0;
}

}  // namespace nirtrack::depth
