#include "nirtrack/geometry/pinhole_camera.h"

#include <gtest/gtest.h>

#include "nirtrack/geometry/rigid.h"

namespace nirtrack::geometry {
namespace {

PinholeCamera distorted() {
    PinholeCamera c;
    c.k1 = -0.08;
    c.k2 = 0.02;
    c.p1 = 0.0005;
    c.p2 = -0.0003;
    c.k3 = 0.001;
    return c;
}

TEST(PinholeCamera, ProjectsKnownPointsAnalytically) {
    PinholeCamera c;
    Eigen::Vector2d px;
    ASSERT_TRUE(c.project({10.0, -5.0, 250.0}, px));
    EXPECT_NEAR(px.x(), 2909.0 * 10.0 / 250.0 + 1023.5, 1e-9);
    EXPECT_NEAR(px.y(), 2909.0 * -5.0 / 250.0 + 543.5, 1e-9);
    EXPECT_FALSE(c.project({0, 0, -1}, px));
}

TEST(PinholeCamera, DistortionMatchesTheFormula) {
    const PinholeCamera c = distorted();
    const double x = 0.2, y = -0.1, r2 = x * x + y * y;
    const double radial = 1 + c.k1 * r2 + c.k2 * r2 * r2 + c.k3 * r2 * r2 * r2;
    const Eigen::Vector2d d = c.distort({x, y});
    EXPECT_NEAR(d.x(), x * radial + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x), 1e-15);
    EXPECT_NEAR(d.y(), y * radial + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y, 1e-15);
}

TEST(PinholeCamera, UndistortInvertsDistortAcrossTheImage) {
    const PinholeCamera c = distorted();
    for (double u = 0; u <= c.width_px; u += 256) {
        for (double v = 0; v <= c.height_px; v += 136) {
            const Eigen::Vector2d px(u, v);
            const Eigen::Vector3d r = c.ray(px);
            Eigen::Vector2d back;
            ASSERT_TRUE(c.project(r * 200.0, back));
            EXPECT_NEAR((back - px).norm(), 0.0, 1e-8) << u << "," << v;
        }
    }
}

TEST(Rigid, LookAtGivesAnOpticalFrame) {
    const Transform t = look_at({0, 0, 300}, {0, 0, 0}, {0, 1, 0});
    // z forward points from the eye to the target; the frame is right-handed.
    EXPECT_NEAR((t.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-12);
    EXPECT_NEAR(t.linear().determinant(), 1.0, 1e-12);
    // "up" (world +y) appears as image up, i.e. camera -y.
    EXPECT_LT(t.linear().col(1).dot(Eigen::Vector3d(0, 1, 0)), -0.99);
    const Eigen::Vector3d in_camera = t.inverse() * Eigen::Vector3d(0, 0, 0);
    EXPECT_NEAR(in_camera.z(), 300.0, 1e-9);
}

}  // namespace
}  // namespace nirtrack::geometry
