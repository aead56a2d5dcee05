// A Raytrix camera's micro-lens calibration (RayCalibData XML, the file a lab
// with a Raytrix camera already has) and its mapping onto the project's
// PlenopticDescription, so the depth service runs on a real camera's raw
// images without a calibration of our own.
//
// What the XML gives: the micro-image grid (offset of the grid's origin lens
// from the image centre, micro-image diameter = spacing of micro-image
// centres, rotation, lens border, lens grid bases), the total covering plane,
// the distortion and, per lens type, its offset in the grid and its
// virtual-depth range. Conventions (as Raytrix's and PlenopticToolbox's
// readers use them): lens units are micro-image diameters; offsets and bases
// have x to the right and y *up*; the origin lens lies at
// ((w - 1) / 2 + offset.x, (h - 1) / 2 - offset.y) in pixels; rotation is
// counter-clockwise as seen on the image; a lens type's offset (a, b) is in
// grid steps, a along lens_base_x - lens_base_y and b along lens_base_x.
//
// What it does not give: the sensor size (the raw frame's size is used), the
// pixel size and the main lens (F, D, B = d), nor a metric depth model. Those
// come from RaytrixCameraOptions; without them the description has the
// metric model kind "none": virtual depth only (Raytrix's own metric
// calibration is a separate file). Fields read but not used are listed in
// RaytrixCalibration::unused, to be reported once.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::calibration {

struct RaytrixLensType {
    int id = 0;
    Eigen::Vector2d offset_lens{0, 0};  // from the origin lens, grid steps (a, b): see the file comment
    double virtual_depth_min = 0;
    double virtual_depth_max = 0;
};

struct RaytrixCalibration {
    std::string source;               // file name (for messages)
    std::string version;              // RayCalibData version attribute
    Eigen::Vector2d offset_px{0, 0};  // origin lens from the image centre (x right, y up)
    double diameter_px = 0;           // micro-image diameter = spacing of micro-image centres
    double rotation_rad = 0;          // counter-clockwise on the image
    double lens_border_px = 0;        // not usable at the rim of each micro-image
    double tcp_virtual_depth = 0;     // total covering plane
    Eigen::Vector2d lens_base_x{1, 0}, lens_base_y{0.5, -0.8660254037844386}, sub_grid_base{0, 0};
    std::string distortion_type, distortion_function;
    std::vector<double> distortion_parameters;
    Eigen::Vector2d distortion_offset_px{0, 0};
    std::vector<RaytrixLensType> lens_types;
    // One line per field read but not used by the mapping, and per element
    // not known at all ("tcp = 2.18 (virtual depth): ..."); report them once.
    std::vector<std::string> unused;

    // Union of the lens types' virtual-depth ranges.
    double virtual_depth_min() const;
    double virtual_depth_max() const;
};

// Parses RayCalibData XML. Errors name the source, the line and the element:
// malformed XML, a missing or duplicated element, a number that is not one,
// unexpected units, impossible values (diameter <= 2 px, border >= radius,
// ranges with min >= max, lens types not 0..n-1).
Result<RaytrixCalibration> parse_raytrix_calibration(const std::string& xml, const std::string& source);
Result<RaytrixCalibration> read_raytrix_calibration(const std::string& path);
// True if `path` looks like a RayCalibData file (its root element), so that a
// description key can take either our YAML or Raytrix XML.
bool is_raytrix_calibration_file(const std::string& path);

struct RaytrixCameraOptions {
    std::string camera = "plenoptic";
    uint32_t sensor_width_px = 0;  // the raw frames' size (required)
    uint32_t sensor_height_px = 0;
    // Optional: with all four, the description gets a thin-lens metric model
    // over [valid_z_min_mm, valid_z_max_mm]; otherwise metric kind "none".
    double pixel_size_mm = 0;
    double main_lens_focal_mm = 0;                  // F
    double main_lens_to_mla_mm = 0;                 // D
    double mla_to_sensor_mm = 0;                    // d (Raytrix: B)
    double valid_z_min_mm = 0, valid_z_max_mm = 0;  // 0, 0: the lens types' virtual-depth union mapped to z
};

// The PlenopticDescription of the calibration on frames of the given size.
// The grid covers the whole frame (lenses off the frame are dropped by the
// depth service); lens types are mapped by their offsets onto the hex
// pattern the description uses, with their virtual-depth ranges. Errors: a
// lens grid basis that is not a row-aligned hexagonal grid, lens type offsets
// that are not grid positions of three different types, a sub-grid base that
// is not a same-type lattice vector, missing sizes, impossible optics.
Result<msg::PlenopticDescription> description_from_raytrix(const RaytrixCalibration& c,
                                                           const RaytrixCameraOptions& o);

}  // namespace nirtrack::calibration
