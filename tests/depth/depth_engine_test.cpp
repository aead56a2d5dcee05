// The matching kernel on synthetic micro-image pairs with a known shift, the
// backends (CPU engine = the library path; CUDA = CPU within tolerance, run
// only where a GPU is present), the total-focus image against the scene, and
// raw PGM files.
#include "nirtrack/depth/depth_engine.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>

#include "nirtrack/common/pgm.h"
#include "nirtrack/depth/cuda_backend.h"
#include "nirtrack/depth/depth_image.h"
#include "nirtrack/sim/bench_outputs.h"
#include "nirtrack/sim/plenoptic_renderer.h"
#include "nirtrack/sim/scene.h"

using namespace nirtrack;
using namespace nirtrack::depth;

namespace {
double pattern(double x, double y) {
    return 100 + 30 * std::sin(0.9 * x + 0.3) * std::cos(0.7 * y - 0.2) +
           20 * std::sin(0.45 * x - 1.1 * y + 1.0);
}
}  // namespace

TEST(MatchKernel, SyntheticPairWithKnownShift) {
    // Two discs of radius 6 px 20 px apart; N shows L's content shifted so
    // that L's pixel x appears at x + t in N, t = (20 + 2.35, 0.6).
    const int W = 60, H = 30;
    std::vector<float> img(W * H, 0.0f);
    const float lx = 15.2f, ly = 14.6f, nx = 35.2f, ny = 14.6f;
    const float tx = 22.35f, ty = 0.6f;
    for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W; ++x) {
            if (std::hypot(x - lx, y - ly) <= 6.5) img[y * W + x] = static_cast<float>(pattern(x, y));
            if (std::hypot(x - nx, y - ny) <= 6.5)
                img[y * W + x] = static_cast<float>(pattern(x - tx, y - ty));
        }
    }
    const kernel::Image view{img.data(), W, H};
    const kernel::PairSums at = kernel::pair_sums(view, lx, ly, nx, ny, tx, ty, 4.5f, 100.0f);
    const kernel::PairSums off = kernel::pair_sums(view, lx, ly, nx, ny, tx + 0.8f, ty, 4.5f, 100.0f);
    const auto ncc = [](const kernel::PairSums& s) {
        return (s.ab - s.a * s.b / s.n) / std::sqrt((s.aa - s.a * s.a / s.n) * (s.bb - s.b * s.b / s.n));
    };
    EXPECT_GT(at.n, 20);
    EXPECT_GT(ncc(at), 0.995);  // bilinear lookup of a smooth pattern: nearly exact
    EXPECT_LT(ncc(off), ncc(at) - 0.02);
    // The full per-lens search: t = b (1 - w), so a baseline b = t / 0.75
    // puts the match at w = 0.25, v = 4.
    const float bx = tx / 0.75f, by = ty / 0.75f;
    kernel::LensEntry lenses[2];
    lenses[0] = {lx, ly, 0, 1, 1, 1};
    lenses[1] = {nx, ny, 1, 0, 0, 0};
    kernel::NeighbourEntry nb[1] = {{1, bx, by}};
    kernel::Config c;
    c.w_min = 1.0f / 8;
    c.w_max = 1.0f / 2;
    c.coarse = 12;
    c.fine = 3;
    c.radius = 4.5f;
    c.min_overlap = 10;
    const kernel::Output out = kernel::match_lens(view, lenses, nb, c, 0);
    ASSERT_TRUE(std::isfinite(out.v)) << "confidence " << out.confidence << " texture " << out.texture;
    EXPECT_NEAR(out.v, 4.0, 0.04);
    EXPECT_EQ(out.neighbours_used, 1);
    // No texture: invalid, and says why (texture below the threshold).
    std::vector<float> flat(W * H, 80.0f);
    const kernel::Output none = kernel::match_lens({flat.data(), W, H}, lenses, nb, c, 0);
    EXPECT_TRUE(std::isnan(none.v));
    EXPECT_LT(none.texture, c.min_texture);
}

namespace {
struct BenchFrame {
    sim::ScenarioOptions s;
    sim::Rig rig;
    msg::PlenopticDescription d;
    geometry::PlenopticGeometry g;
    std::vector<uint8_t> raw;
    sim::SceneState scene;
    MatchParams p;
    std::unique_ptr<MicroLensGrid> grid;
    Vignetting vig;
    BenchFrame() {
        s.motion_path = "static";
        rig = sim::make_rig(s);
        d = sim::plenoptic_description(rig);
        g = *geometry_from_description(d);
        raw.resize(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px);
        scene = sim::scene_at(s, rig, 0.0);
        sim::PlenopticRenderer r(s, rig);
        r.render(scene, s.plenoptic_exposure_us, s.plenoptic_gain, 0, raw.data(), g.sensor_width_px);
        grid = std::make_unique<MicroLensGrid>(g, 1.8, p.smooth_pitches);
        vig = estimate_vignetting(view(), *grid);
    }
    RawView view() const { return {raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}; }
};
}  // namespace

TEST(DepthEngine, CpuBackendIsTheLibraryPathAndTargetedSelects) {
    const BenchFrame f;
    const MatchParams& p = f.p;
    const MicroLensGrid& grid = *f.grid;
    const Vignetting& vig = f.vig;
    DepthEngine engine(p, 2, "cpu");
    EXPECT_EQ(engine.backend(), "cpu");
    const auto a = engine.estimate(f.view(), grid, vig);
    const auto b = estimate_virtual_depth(f.view(), grid, p, 1, &vig);
    ASSERT_EQ(a.size(), b.size());
    int valid = 0;
    for (size_t k = 0; k < a.size(); ++k) {
        ASSERT_EQ(std::isfinite(a[k].v), std::isfinite(b[k].v)) << k;
        if (std::isfinite(a[k].v)) {
            EXPECT_FLOAT_EQ(a[k].v, b[k].v);
            ++valid;
        }
    }
    EXPECT_GT(valid, 3000);
    // Targeted: only the selected lenses (and those the filter keeps) are estimated.
    std::vector<uint8_t> sel(grid.lenses().size(), 0);
    for (size_t k = 0; k < sel.size(); ++k)
        sel[k] = (grid.lenses()[k].image_center_px - Eigen::Vector2d(510, 383)).norm() < 40;
    const auto t = engine.estimate(f.view(), grid, vig, &sel);
    int inside = 0;
    for (size_t k = 0; k < t.size(); ++k) {
        if (!sel[k]) {
            EXPECT_TRUE(std::isnan(t[k].v));
        } else if (std::isfinite(t[k].v)) {
            ++inside;
        }
    }
    EXPECT_GT(inside, 20);
}

TEST(DepthEngine, AutoFallsBackToCpuWithAReason) {
    DepthEngine engine(MatchParams{}, 1, "cuda");
    std::string why;
    if (cuda::available(&why)) GTEST_SKIP() << "a CUDA device is present";
    EXPECT_EQ(engine.backend(), "cpu");
    EXPECT_NE(engine.note().find("not usable"), std::string::npos) << engine.note();
}

TEST(CudaBackend, SameResultAsTheCpuWithinTolerance) {
    std::string why;
    if (!cuda::available(&why)) GTEST_SKIP() << why;
    const BenchFrame f;
    const MatchParams& p = f.p;
    const MicroLensGrid& grid = *f.grid;
    const Vignetting& vig = f.vig;
    DepthEngine gpu(p, 1, "cuda"), cpu(p, 1, "cpu");
    ASSERT_EQ(gpu.backend(), "cuda") << gpu.note();
    const auto a = gpu.estimate(f.view(), grid, vig);
    const auto b = cpu.estimate(f.view(), grid, vig);
    int both = 0, close = 0, differ = 0;
    for (size_t k = 0; k < a.size(); ++k) {
        if (std::isfinite(a[k].v) != std::isfinite(b[k].v)) {
            ++differ;
            continue;
        }
        if (!std::isfinite(a[k].v)) continue;
        ++both;
        close += std::abs(a[k].v - b[k].v) <= 1e-3f * b[k].v;
    }
    std::printf("CUDA vs CPU: %d lenses valid in both, %d within 0.1 %%, %d valid in one only (%s)\n", both,
                close, differ, gpu.note().c_str());
    EXPECT_GT(both, 3000);
    EXPECT_GE(close, both * 99 / 100);  // stated tolerance: 99 % of lenses within 0.1 % (float contraction)
    EXPECT_LE(differ, static_cast<int>(a.size()) / 100);
}

TEST(TotalFocus, LooksLikeTheScene) {
    const BenchFrame f;
    const MatchParams& p = f.p;
    const MicroLensGrid& grid = *f.grid;
    const Vignetting& vig = f.vig;
    DepthEngine engine(p, 2, "cpu");
    const auto lenses = engine.estimate(f.view(), grid, vig);
    msg::Image focus;
    render_total_focus(grid, lenses, engine.prepared(), f.d, 0.5, focus);
    ASSERT_EQ(focus.encoding().to_string(), "mono8");
    const int w = static_cast<int>(focus.width_px()), h = static_cast<int>(focus.height_px());
    ASSERT_EQ(focus.data().size(), static_cast<size_t>(w) * h);
    // Against the scene's albedo on the same grid (plate, domes, table).
    DepthProducts prod;
    make_products(grid, lenses, f.view(), vig, f.d, 0.5, prod);
    std::vector<float> z(focus.data().size());
    std::vector<uint8_t> albedo(z.size());
    sim::PlenopticRenderer r(f.s, f.rig);
    r.render_depth(f.scene, w, h, prod.image.fx_px(), prod.image.fy_px(), prod.image.cx_px(),
                   prod.image.cy_px(), z.data(), albedo.data());
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    int n = 0;
    for (int y = 20; y < h - 20; ++y) {
        for (int x = 20; x < w - 20; ++x) {
            const size_t i = static_cast<size_t>(y) * w + x;
            if (!(z[i] > 185 && z[i] < 215) || focus.data()[i] == 0) continue;
            const double a = focus.data()[i], b = albedo[i];
            sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b;
            ++n;
        }
    }
    ASSERT_GT(n, 10000);
    const double corr = (sab - sa * sb / n) / std::sqrt((saa - sa * sa / n) * (sbb - sb * sb / n));
    std::printf("total focus vs albedo: correlation %.3f over %d plate pixels\n", corr, n);
    EXPECT_GT(corr, 0.85);
}

TEST(Pgm, RoundTripAndBadFilesSayWhatIsWrong) {
    const std::string dir = ::testing::TempDir();
    PgmImage a;
    a.width = 5;
    a.height = 3;
    a.bytes_per_pixel = 2;
    a.data.resize(30);
    for (size_t i = 0; i < 15; ++i) {
        const auto v = static_cast<uint16_t>(i * 4000);
        std::memcpy(&a.data[2 * i], &v, 2);
    }
    ASSERT_TRUE(write_pgm(dir + "/a.pgm", a));
    auto b = read_pgm(dir + "/a.pgm");
    ASSERT_TRUE(b) << b.message();
    EXPECT_EQ(b->width, 5);
    EXPECT_EQ(b->bytes_per_pixel, 2);
    EXPECT_EQ(b->data, a.data);
    std::ofstream(dir + "/bad.pgm") << "P2\n5 3\n255\n";
    EXPECT_NE(read_pgm(dir + "/bad.pgm").message().find("not a binary PGM"), std::string::npos);
    std::ofstream(dir + "/short.pgm", std::ios::binary) << "P5\n# comment\n5 3\n255\n" << std::string(7, 'x');
    EXPECT_NE(read_pgm(dir + "/short.pgm").message().find("truncated PGM data (7 of 15"), std::string::npos);
    std::ofstream(dir + "/hdr.pgm", std::ios::binary) << "P5\nfive 3\n255\n";
    EXPECT_NE(read_pgm(dir + "/hdr.pgm").message().find("bad PGM header"), std::string::npos);
    EXPECT_NE(read_pgm(dir + "/missing.pgm").message().find("cannot open"), std::string::npos);
}
