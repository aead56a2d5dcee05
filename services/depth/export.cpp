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

#include "depth_engine.h"
#include "depth_image.h"
#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/pgm.h"
#include "nirtrack/common/pixels.h"

namespace nirtrack::depth {

namespace {

void usage(std::FILE* f) {
    std::fprintf(f,
                 "usage: nirtrack-depth export --raw FILE.pgm --description FILE.yaml --out FILE.pcd|FILE.ply\n"
                 "                             [--total-focus FILE.pgm] [--units mm|m] [--ascii]\n"
                 "                             [--min-confidence C] [--backend auto|cpu|cuda] [--threads N]\n"
                 "\n"
                 "Estimates the depth of one raw plenoptic frame (binary PGM, 8 or 16 bit, the sensor size of\n"
                 "the description; the bench writes one as <sim.output_dir>/plenoptic_raw.pgm) and writes its\n"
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
    if (raw_path.empty() || description_path.empty() || out_path.empty()) {
        std::fprintf(stderr, "nirtrack-depth export: --raw, --description and --out are required\n");
        usage(stderr);
        return 2;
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

    auto d = calibration::read_plenoptic_description(description_path);
    if (!d) return std::fprintf(stderr, "nirtrack-depth export: %s\n", d.message().c_str()), 1;
    auto g = geometry_from_description(*d);
    if (!g) return std::fprintf(stderr, "nirtrack-depth export: %s: %s\n", description_path.c_str(), g.message().c_str()), 1;
    auto raw = read_pgm(raw_path);
    if (!raw) return std::fprintf(stderr, "nirtrack-depth export: %s\n", raw.message().c_str()), 1;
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
