// Raytrix RayCalibData XML: parsing, what is reported as unused, clear errors
// on bad files, and the mapping onto our PlenopticDescription (grid placed
// about the image centre, y up; lens types by grid position).
#include "nirtrack/calibration/raytrix_calibration.h"

#include <gtest/gtest.h>

#include <regex>

#include "nirtrack/geometry/plenoptic_geometry.h"

namespace nirtrack::calibration {
namespace {

// A calibration in the layout Raytrix writes (values of our own choosing).
std::string xml(const std::string& offset_x = "10.5", const std::string& extra = "") {
    return R"(<?xml version="1.0"?>
<RayCalibData version="1.0">
  <offset units="pix"><x>)" +
           offset_x + R"(</x><y>-7.25</y></offset>
  <diameter units="pix">30.0</diameter>
  <rotation units="rad">0.0</rotation>
  <lens_border units="pix">1.5</lens_border>
  <tcp units="virtual_depth">2.5</tcp>
  <lens_base_x units="lens"><x>1</x><y>0</y></lens_base_x>
  <lens_base_y units="lens"><x>0.5</x><y>-0.866025403784</y></lens_base_y>
  <sub_grid_base units="lens"><x>3</x><y>-1.732050807569</y></sub_grid_base>
  <distortion type="radial"><function>constant</function><parameter count="0">0</parameter>
    <offset units="pix"><x>0</x><y>0</y></offset></distortion>
  <lens_type id="0"><offset units="lens"><x>0</x><y>0</y></offset>
    <depth_range units="virtual_depth"><min>1</min><max>3</max></depth_range></lens_type>
  <lens_type id="1"><offset units="lens"><x>1</x><y>0</y></offset>
    <depth_range units="virtual_depth"><min>2.8</min><max>4</max></depth_range></lens_type>
  <lens_type id="2"><offset units="lens"><x>-1</x><y>0</y></offset>
    <depth_range units="virtual_depth"><min>3.8</min><max>100</max></depth_range></lens_type>)" +
           extra + "\n</RayCalibData>\n";
}

RaytrixCameraOptions frame_900x600() {
    RaytrixCameraOptions o;
    o.sensor_width_px = 900;
    o.sensor_height_px = 600;
    return o;
}

TEST(RaytrixCalibration, ParsesEveryField) {
    auto c = parse_raytrix_calibration(xml(), "cam.xml");
    ASSERT_TRUE(c) << c.message();
    EXPECT_EQ(c->version, "1.0");
    EXPECT_DOUBLE_EQ(c->offset_px.x(), 10.5);
    EXPECT_DOUBLE_EQ(c->offset_px.y(), -7.25);
    EXPECT_DOUBLE_EQ(c->diameter_px, 30.0);
    EXPECT_DOUBLE_EQ(c->lens_border_px, 1.5);
    EXPECT_DOUBLE_EQ(c->tcp_virtual_depth, 2.5);
    ASSERT_EQ(c->lens_types.size(), 3u);
    EXPECT_DOUBLE_EQ(c->lens_types[1].offset_lens.x(), 1.0);
    EXPECT_DOUBLE_EQ(c->lens_types[2].virtual_depth_max, 100.0);
    EXPECT_DOUBLE_EQ(c->virtual_depth_min(), 1.0);
    EXPECT_DOUBLE_EQ(c->virtual_depth_max(), 100.0);
}

TEST(RaytrixCalibration, ReportsWhatItDoesNotUse) {
    auto c = parse_raytrix_calibration(xml("10.5", "<serial>R42-123</serial>"), "cam.xml");
    ASSERT_TRUE(c) << c.message();
    std::string all;
    for (const auto& u : c->unused) all += u + "\n";
    EXPECT_NE(all.find("tcp = 2.5"), std::string::npos) << all;
    EXPECT_NE(all.find("distortion (radial, constant, 0 parameters): identity"), std::string::npos) << all;
    EXPECT_NE(all.find("<serial> (line 18): not a field this reader knows"), std::string::npos) << all;
    // A real distortion is reported as not applied.
    std::string d = xml();
    d = std::regex_replace(d, std::regex("<function>constant</function><parameter count=\"0\">0</parameter>"),
                           "<function>polynomial</function><parameter count=\"1\">0.002</parameter>");
    auto c2 = parse_raytrix_calibration(d, "cam.xml");
    ASSERT_TRUE(c2) << c2.message();
    bool warned = false;
    for (const auto& u : c2->unused) warned = warned || u.find("NOT applied") != std::string::npos;
    EXPECT_TRUE(warned);
}

TEST(RaytrixCalibration, BadFilesSayWhatAndWhere) {
    const auto error = [](const std::string& text) {
        auto c = parse_raytrix_calibration(text, "cam.xml");
        EXPECT_FALSE(c);
        return c ? std::string() : c.message();
    };
    const std::string malformed = error("<RayCalibData>\n<offset>\n</ofset>\n</RayCalibData>");
    EXPECT_NE(malformed.find("cam.xml:2: malformed XML"), std::string::npos)
        << malformed;  // the unclosed element
    EXPECT_NE(error("<Other/>").find("not a Raytrix calibration"), std::string::npos);
    EXPECT_NE(error("").find("malformed XML"), std::string::npos);
    const std::string good = xml();
    const auto with = [&](const std::string& from, const std::string& to) {
        return std::regex_replace(good, std::regex(from), to);
    };
    EXPECT_NE(error(with("<diameter units=\"pix\">30.0</diameter>", "")).find("has no <diameter>"),
              std::string::npos);
    EXPECT_NE(error(with("<diameter units=\"pix\">30.0</diameter>",
                         "<diameter>30</diameter><diameter>31</diameter>"))
                  .find("repeated"),
              std::string::npos);
    EXPECT_NE(error(with("units=\"rad\"", "units=\"deg\""))
                  .find("cam.xml:5: <rotation>: units 'deg', expected 'rad'"),
              std::string::npos);
    EXPECT_NE(error(with(">30.0<", ">thirty<")).find("'thirty' is not a finite number"), std::string::npos);
    EXPECT_NE(error(with(">30.0<", ">nan<")).find("not a finite number"), std::string::npos);
    EXPECT_NE(error(with(">30.0<", ">1.5<")).find("must exceed 2 px"), std::string::npos);
    EXPECT_NE(error(with("<lens_border units=\"pix\">1.5", "<lens_border units=\"pix\">14.5"))
                  .find("leaves no usable"),
              std::string::npos);
    EXPECT_NE(error(with("<min>3.8</min>", "<min>300</min>")).find("must have 0 < min < max"),
              std::string::npos);
    EXPECT_NE(error(with("id=\"2\"", "id=\"1\"")).find("given twice"), std::string::npos);
    EXPECT_NE(error(with("id=\"2\"", "id=\"5\"")).find("ids must be 0..2"), std::string::npos);
    EXPECT_NE(error(with("<rotation units=\"rad\">0.0", "<rotation units=\"rad\">1.2")).find("implausible"),
              std::string::npos);
}

TEST(RaytrixCalibration, DescriptionPlacesTheGridAboutTheImageCentreWithYUp) {
    auto c = parse_raytrix_calibration(xml(), "cam.xml");
    ASSERT_TRUE(c) << c.message();
    auto d = description_from_raytrix(*c, frame_900x600());
    ASSERT_TRUE(d) << d.message();
    EXPECT_EQ(d->sensor_width_px(), 900u);
    EXPECT_DOUBLE_EQ(d->micro_image_pitch_px(), 30.0);
    EXPECT_DOUBLE_EQ(d->micro_image_diameter_px(), 27.0);  // diameter - 2 borders
    EXPECT_EQ(d->metric().kind().to_string(), "none");
    geometry::PlenopticGeometry g;
    g.sensor_width_px = 900;
    g.sensor_height_px = 600;
    g.micro_image_pitch_px = d->micro_image_pitch_px();
    g.mla_offset_x_px = d->mla_offset_x_px();
    g.mla_offset_y_px = d->mla_offset_y_px();
    g.mla_rotation_rad = d->mla_rotation_rad();
    g.mla_columns = static_cast<int>(d->mla_columns());
    g.mla_rows = static_cast<int>(d->mla_rows());
    // The origin lens: image centre (449.5, 299.5) + (10.5, +7.25 because y is up).
    const Eigen::Vector2d origin(460.0, 306.75);
    int i = 0, j = 0;
    ASSERT_TRUE(g.nearest_lens(origin, i, j));
    EXPECT_LT((g.micro_image_center_px(i, j) - origin).norm(), 1e-9);
    // The grid covers the whole frame.
    int i0 = 0, j0 = 0, i1 = 0, j1 = 0;
    EXPECT_TRUE(g.nearest_lens({0, 0}, i0, j0));
    EXPECT_TRUE(g.nearest_lens({899, 599}, i1, j1));
    // Lens types by grid position: id 0 at the origin, id 1 one step along
    // base_x - base_y (the up-right neighbour), id 2 the down-left one.
    int iu = 0, ju = 0, idl = 0, jdl = 0;
    ASSERT_TRUE(g.nearest_lens(origin + Eigen::Vector2d(15.0, -25.98), iu, ju));
    ASSERT_TRUE(g.nearest_lens(origin + Eigen::Vector2d(-15.0, 25.98), idl, jdl));
    ASSERT_EQ(d->lens_types().size(), 3u);
    EXPECT_EQ(d->lens_types()[0].type_index(), static_cast<uint32_t>(g.lens_type(i, j)));
    EXPECT_EQ(d->lens_types()[1].type_index(), static_cast<uint32_t>(g.lens_type(iu, ju)));
    EXPECT_EQ(d->lens_types()[2].type_index(), static_cast<uint32_t>(g.lens_type(idl, jdl)));
    EXPECT_DOUBLE_EQ(d->lens_types()[2].virtual_depth_min(), 3.8);
}

TEST(RaytrixCalibration, MainLensOptionsGiveAThinLensModel) {
    auto c = parse_raytrix_calibration(xml(), "cam.xml");
    ASSERT_TRUE(c) << c.message();
    RaytrixCameraOptions o = frame_900x600();
    o.pixel_size_mm = 0.0055;
    o.main_lens_focal_mm = 50;
    o.main_lens_to_mla_mm = 60;
    o.mla_to_sensor_mm = 0.3;
    auto d = description_from_raytrix(*c, o);
    ASSERT_TRUE(d) << d.message();
    EXPECT_EQ(d->metric().kind().to_string(), "thin_lens");
    EXPECT_GT(d->metric().valid_z_max_mm(), d->metric().valid_z_min_mm());
    EXPECT_GT(d->metric().valid_z_min_mm(), 50.0);
}

TEST(RaytrixCalibration, UnsupportedLayoutsAreRefused) {
    const RaytrixCameraOptions o = frame_900x600();
    const auto refuse = [&](const std::string& text, const std::string& what) {
        auto c = parse_raytrix_calibration(text, "cam.xml");
        ASSERT_TRUE(c) << c.message();
        auto d = description_from_raytrix(*c, o);
        ASSERT_FALSE(d);
        EXPECT_NE(d.message().find(what), std::string::npos) << d.message();
    };
    const std::string good = xml();
    // A column-aligned grid.
    refuse(std::regex_replace(good, std::regex("<lens_base_x units=\"lens\"><x>1</x><y>0</y>"),
                              "<lens_base_x units=\"lens\"><x>0</x><y>1</y>"),
           "not a row-aligned hexagonal grid");
    // Two lens types on lenses of the same type (offset 3 along a row is the same type).
    refuse(std::regex_replace(good, std::regex("<x>1</x><y>0</y></offset>"), "<x>0</x><y>3</y></offset>"),
           "three different");
    // Half-integer offsets are no grid position.
    refuse(std::regex_replace(good, std::regex("<x>-1</x><y>0</y></offset>"), "<x>-0.5</x><y>0</y></offset>"),
           "not a lens grid position");
    // No frame size.
    auto c = parse_raytrix_calibration(good, "cam.xml");
    ASSERT_TRUE(c);
    EXPECT_FALSE(description_from_raytrix(*c, RaytrixCameraOptions{}));
}

}  // namespace
}  // namespace nirtrack::calibration
