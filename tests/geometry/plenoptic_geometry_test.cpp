#include "nirtrack/geometry/plenoptic_geometry.h"

#include <gtest/gtest.h>

#include <set>

namespace nirtrack::geometry {
namespace {

PlenopticGeometry bench() {
    PlenopticGeometry g;
    g.mla_rotation_rad = 0.002;
    return g;
}

TEST(PlenopticGeometry, MicroImageCentresFormARowAlignedHexGrid) {
    PlenopticGeometry g;
    const Eigen::Vector2d c00 = g.micro_image_center_px(0, 0);
    EXPECT_NEAR(c00.x(), g.mla_offset_x_px, 1e-12);
    EXPECT_NEAR((g.micro_image_center_px(1, 0) - c00).norm(), g.micro_image_pitch_px, 1e-9);
    // Odd rows shifted right by half a pitch; all six neighbours one pitch away.
    const Eigen::Vector2d c = g.micro_image_center_px(5, 4);
    for (auto [i, j] : {std::pair{4, 4}, {6, 4}, {4, 3}, {5, 3}, {4, 5}, {5, 5}}) {
        EXPECT_NEAR((g.micro_image_center_px(i, j) - c).norm(), g.micro_image_pitch_px, 1e-9)
            << i << "," << j;
    }
}

TEST(PlenopticGeometry, NeighboursHaveOtherLensTypes) {
    PlenopticGeometry g;
    for (int j = 1; j < 10; ++j) {
        for (int i = 1; i < 10; ++i) {
            const int t = g.lens_type(i, j);
            const int odd = j & 1;
            const std::pair<int, int> neighbours[] = {{i - 1, j},           {i + 1, j},
                                                      {i - 1 + odd, j - 1}, {i + odd, j - 1},
                                                      {i - 1 + odd, j + 1}, {i + odd, j + 1}};
            std::set<int> types;
            for (auto [a, b] : neighbours) {
                EXPECT_NE(g.lens_type(a, b), t) << i << "," << j << " vs " << a << "," << b;
                types.insert(g.lens_type(a, b));
            }
            EXPECT_EQ(types.size(), 2u);
        }
    }
}

TEST(PlenopticGeometry, NearestLensFindsTheMicroImage) {
    const PlenopticGeometry g = bench();
    int i = 0, j = 0;
    const Eigen::Vector2d c = g.micro_image_center_px(7, 9);
    ASSERT_TRUE(g.nearest_lens(c + Eigen::Vector2d(5.0, -6.0), i, j));
    EXPECT_EQ(i, 7);
    EXPECT_EQ(j, 9);
    EXPECT_FALSE(g.nearest_lens({-100.0, -100.0}, i, j));
}

TEST(PlenopticGeometry, PointAtVirtualDepthShiftsByKDOverV) {
    const PlenopticGeometry g = bench();
    for (double v : {2.5, 3.0, 4.0, 6.0}) {
        const double z = g.z_of_virtual_depth(v);
        EXPECT_NEAR(g.virtual_depth_of_z(z), v, 1e-9);
        const Eigen::Vector3d p(0.3, -0.2, z);
        for (int k : {1, 2, 3}) {
            Eigen::Vector2d s0, sk;
            ASSERT_TRUE(g.project_through_lens(p, 20, 18, s0));
            ASSERT_TRUE(g.project_through_lens(p, 20 + k, 18, sk));
            const Eigen::Vector2d lens_step = g.lens_center_px(20 + k, 18) - g.lens_center_px(20, 18);
            const double shift = (lens_step - (sk - s0)).norm();
            EXPECT_NEAR(shift, k * g.lens_pitch_px() / v, 1e-9) << "v=" << v << " k=" << k;
        }
    }
}

TEST(PlenopticGeometry, PixelRayPassesThroughTheProjectedPoint) {
    const PlenopticGeometry g = bench();
    const Eigen::Vector2d px = g.micro_image_center_px(22, 19) + Eigen::Vector2d(4.0, -3.0);
    int i, j;
    ASSERT_TRUE(g.nearest_lens(px, i, j));
    Eigen::Vector3d origin, dir;
    g.pixel_ray(px, i, j, origin, dir);
    for (double t : {150.0, 180.0, 220.0}) {
        const Eigen::Vector3d p = origin + dir * t;
        Eigen::Vector2d back;
        ASSERT_TRUE(g.project_through_lens(p, i, j, back));
        EXPECT_NEAR((back - px).norm(), 0.0, 1e-6) << t;
    }
}

TEST(PlenopticGeometry, ValidateRejectsImpossibleGeometry) {
    PlenopticGeometry g;
    EXPECT_EQ(g.validate(), "");
    g.main_lens_to_mla_mm = 10.0;
    EXPECT_NE(g.validate(), "");
    g = PlenopticGeometry();
    g.micro_image_diameter_px = 40.0;
    EXPECT_NE(g.validate(), "");
}

}  // namespace
}  // namespace nirtrack::geometry
