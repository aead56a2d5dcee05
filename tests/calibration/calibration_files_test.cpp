#include "nirtrack/calibration/calibration_files.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/geometry/rigid.h"

using namespace nirtrack;

namespace {
msg::CameraCalibration nir_calibration() {
    msg::CameraCalibration c;
    c.camera("nir");
    c.width_px(2048);
    c.height_px(1088);
    c.fx_px(2909.1);
    c.fy_px(2908.7);
    c.cx_px(1023.2);
    c.cy_px(544.9);
    c.distortion_model("plumb_bob");
    c.distortion({-0.08, 0.02, 0.0004, -0.0003, 0.0});
    c.reprojection_rms_px(0.12);
    c.view_count(25);
    c.version("2026-12-13T10:00:00Z");
    c.header().stamp_ns(1765600000123456789LL);
    return c;
}
std::string temp(const std::string& name) {
    return ::testing::TempDir() + "/" + name;
}
void write(const std::string& path, const std::string& text) {
    std::ofstream(path) << text;
}
}  // namespace

TEST(CalibrationFiles, CameraRoundTrip) {
    const auto c = nir_calibration();
    ASSERT_TRUE(calibration::write_camera_calibration(temp("nir.yaml"), c));
    auto r = calibration::read_camera_calibration(temp("nir.yaml"));
    ASSERT_TRUE(r) << r.message();
    EXPECT_EQ(r->camera(), "nir");
    EXPECT_EQ(r->width_px(), 2048u);
    EXPECT_DOUBLE_EQ(r->fx_px(), 2909.1);
    EXPECT_DOUBLE_EQ(r->cy_px(), 544.9);
    ASSERT_EQ(r->distortion().size(), 5u);
    EXPECT_DOUBLE_EQ(r->distortion()[2], 0.0004);
    EXPECT_EQ(r->header().stamp_ns(), 1765600000123456789LL);
    auto any = calibration::read_calibration_file(temp("nir.yaml"));
    ASSERT_TRUE(any);
    EXPECT_TRUE(any->is_camera);
}

TEST(CalibrationFiles, RegistrationRoundTripAndChecks) {
    msg::Registration reg;
    reg.name("nir_T_plenoptic");
    Eigen::Isometry3d t = geometry::rotation(Eigen::Vector3d(0, 1, 0), 0.2356);
    t.translation() = Eigen::Vector3d(-60, 1, 5);
    reg.transform(geometry::to_msg(t, "nir", "plenoptic"));
    reg.residual_rms_mm(0.2);
    ASSERT_TRUE(calibration::write_registration(temp("reg.yaml"), reg));
    auto r = calibration::read_registration(temp("reg.yaml"));
    ASSERT_TRUE(r) << r.message();
    EXPECT_TRUE(geometry::from_msg(r->transform()).isApprox(t, 1e-12));
    EXPECT_EQ(r->transform().child_frame(), "plenoptic");

    // A non-orthonormal rotation is refused, saying so.
    write(temp("bad.yaml"),
          "%YAML:1.0\n---\nname: x\nparent_frame: nir\nchild_frame: plenoptic\n"
          "transform: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
          "   data: [ 1.1, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]\n");
    auto bad = calibration::read_registration(temp("bad.yaml"));
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.message().find("orthonormal"), std::string::npos);
    write(temp("nan.yaml"),
          "%YAML:1.0\n---\nname: x\nparent_frame: nir\nchild_frame: plenoptic\n"
          "transform: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
          "   data: [ .nan, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]\n");
    EXPECT_FALSE(calibration::read_registration(temp("nan.yaml")));
}

TEST(CalibrationFiles, CorruptAndMismatchedFiles) {
    write(temp("garbage.yaml"), "this: is: not: [opencv");
    auto g = calibration::read_calibration_file(temp("garbage.yaml"));
    ASSERT_FALSE(g);
    EXPECT_NE(g.message().find("garbage.yaml"), std::string::npos);
    EXPECT_FALSE(calibration::read_calibration_file(temp("missing.yaml")));
    auto c = nir_calibration();
    c.cx_px(4000);  // outside the image
    EXPECT_FALSE(calibration::validate(c));
    EXPECT_FALSE(calibration::write_camera_calibration(temp("c.yaml"), c));
    c = nir_calibration();
    c.fx_px(std::nan(""));
    EXPECT_NE(calibration::validate(c).message().find("NaN"), std::string::npos);
    msg::Registration r;
    r.name("x");
    r.transform().parent_frame("a");
    r.transform().child_frame("b");
    r.transform().rotation().w(0.5);
    EXPECT_NE(calibration::validate(r).message().find("norm"), std::string::npos);
}
