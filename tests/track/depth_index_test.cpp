// The depth lookup around a marker.
#include "nirtrack/track/depth_index.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "nirtrack/track/assignment.h"
#include "nirtrack/track/background_model.h"
#include "nirtrack/track/blob_detector.h"
#include "nirtrack/track/fusion3d.h"
#include "nirtrack/track/motion_imm.h"
#include "nirtrack/track/reidentify.h"
#include "nirtrack/track/tool_fit.h"
#include "nirtrack/track/tracker2d.h"
#include "test_image.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

TEST(DepthIndex, MedianNearTheMarkerIndependentOfCloudSize) {
    // A plane z = 200 + 0.05 x in the plenoptic frame, seen by a NIR camera
    // offset by 30 mm; a marker at a known NIR pixel.
    const int w = 400, h = 300;
    std::vector<float> depth(size_t(w) * h);
    DepthGrid g{depth.data(), nullptr, w, h, 600, 600, 200, 150};
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double xn = (x - g.cx) / g.fx;
            depth[size_t(y) * w + x] = float(200.0 / (1 - 0.05 * xn));  // z = 200 + 0.05 X
        }
    }
    depth[size_t(150) * w + 200] = std::nanf("");  // NaN never used
    Eigen::Isometry3d nir_T_plen = Eigen::Isometry3d::Identity();
    nir_T_plen.translation() = Eigen::Vector3d(30, 0, 0);
    const NirPinhole nir{2048, 1088, 2900, 2900, 1024, 544};
    DepthIndex index;
    index.build(g, nir_T_plen, nir, 5.0);
    EXPECT_EQ(index.stats().points_in, int64_t(w) * h - 1);
    // The NIR pixel of plenoptic point X = 10: z = 200.5, NIR x = 40.
    const Eigen::Vector3d p(10 + 30, 0, 200.5);
    const double u = 2900 * p.x() / p.z() + 1024, v = 544;
    const DepthQuery q = index.query(u, v, 5.0);
    ASSERT_TRUE(q.valid);
    EXPECT_NEAR(q.z_mm, 200.5, 0.02);
    EXPECT_GT(q.points, 3);
    EXPECT_FALSE(index.query(5, 5, 5.0).valid);  // no points there
}

TEST(DepthIndex, RingMeasuresTheSurfaceAroundTheMarkerNotItsDome) {
    // A tilted plane z = 200 + 0.1 X (plenoptic frame = NIR frame here) with a
    // marker at X = Y = 0 whose depth is wrong around it: a 2.5 mm dome read
    // 1.5 mm nearer than the plane up to 2 mm from its centre (the per-lens
    // estimate cannot follow it), and a few wild outliers in the ring.
    const int w = 400, h = 300;
    const double f = 600, c_x = 200, c_y = 150;
    std::vector<float> depth(size_t(w) * h);
    DepthGrid g{depth.data(), nullptr, w, h, f, f, c_x, c_y};
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double xn = (x - c_x) / f, yn = (y - c_y) / f;
            double z = 200.0 / (1 - 0.1 * xn);  // on the plane: z = 200 + 0.1 X
            if (std::hypot(xn * z, yn * z) < 2.0) z -= 1.5;
            depth[size_t(y) * w + x] = float(z);
        }
    }
    for (int k = 0; k < 8; ++k) depth[size_t(150 + 10) * w + 200 + 5 * k - 20] = 150.0f;  // outliers
    const NirPinhole nir{w, h, f, f, c_x, c_y};
    DepthIndex index;
    index.build(g, Eigen::Isometry3d::Identity(), nir, 5.0);
    const double px_per_mm = f / 200.0;
    const DepthQuery ring = index.query_ring(c_x, c_y, 2.5 * px_per_mm, 4.0 * px_per_mm);
    ASSERT_TRUE(ring.valid);
    EXPECT_NEAR(ring.z_mm, 200.0, 0.02);
    EXPECT_LT(ring.spread_mm, 0.05);
    EXPECT_GT(ring.points, 50);
    const DepthQuery centre = index.query(c_x, c_y, 5.0);  // the paper's: on the dome
    ASSERT_TRUE(centre.valid);
    EXPECT_NEAR(centre.z_mm, 198.5, 0.05);
    // Off a side of the grid: the ring lies on one side only -> no plane.
    EXPECT_FALSE(index.query_ring(w - 1, c_y, 2.5 * px_per_mm, 4.0 * px_per_mm).valid);
    EXPECT_FALSE(index.query_ring(c_x, c_y, 4.0, 3.0).valid);  // inner >= outer
}
