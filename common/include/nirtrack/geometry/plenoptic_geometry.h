// Geometry of a focused plenoptic (Raytrix-type) camera: a thin main lens,
// a hexagonal micro-lens array (MLA) with three lens types, and the sensor.
// Shared by the virtual bench (rendering) and the depth service (matching).
//
// Camera frame: main lens centre at the origin, z forward into the scene
// (x right, y down, as every optical frame here). Behind the lens: the MLA at
// z = -D, the sensor at z = -(D + d). Sensor pixels (u, v) are read out
// upright like an ordinary camera's, so the physical sensor position of pixel
// (u, v) is -pixel_size * (u - u0, v - v0), with (u0, v0) the sensor centre on
// the optical axis.
//
// The MLA is described as a Raytrix calibration describes it: by the grid of
// *micro-image centres* on the sensor (pitch, rotation, offset of micro-image
// (0,0), odd rows shifted right by half a pitch). Micro-image centres are the
// projections of the main-lens centre through the micro-lens centres, so lens
// centres lie closer to the axis by D/(D+d) (REFERENCES: d_C = d_c (D+d)/D).
//
// Virtual depth: a scene point at distance z has its main-lens image at
// z_i = F z / (z - F) behind the lens, i.e. a = z_i - D behind the MLA, and
// v = a / d. Through the micro-lens with centre c (pinhole model) it appears
// on the sensor at s = c + (p' - c) / v, with p' the lateral position of the
// main-lens image. Two lenses k lens pitches apart therefore see it shifted by
// k * D_lens / v relative to their centres, with D_lens the lens pitch in
// pixels (REFERENCES: v = k D / Delta). Metric depth from v (thin lens):
// z = F (D + v d) / (D + v d - F).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

namespace nirtrack::geometry {

struct PlenopticGeometry {
    int sensor_width_px = 1024;
    int sensor_height_px = 768;
    double pixel_size_mm = 0.0055;
    double main_lens_focal_mm = 50.0;       // F
    double main_lens_to_mla_mm = 60.0;      // D
    double mla_to_sensor_mm = 0.325;        // d (Raytrix: B)
    double micro_image_pitch_px = 23.31;    // spacing of micro-image centres
    double micro_image_diameter_px = 22.0;  // usable part of each micro-image
    double mla_rotation_rad = 0.0;
    double mla_offset_x_px = 11.655;  // centre of micro-image (0, 0) on the sensor
    double mla_offset_y_px = 11.655;
    int mla_columns = 44;
    int mla_rows = 38;
    std::array<double, 3> lens_focal_mm{0.578, 0.505,
                                        0.552};  // 0: unknown (the depth service does not need them)

    double sensor_center_u() const { return 0.5 * sensor_width_px - 0.5; }
    double sensor_center_v() const { return 0.5 * sensor_height_px - 0.5; }
    // Micro-lens centre pitch in sensor pixels (D_lens above).
    double lens_pitch_px() const;
    // Sensor pixel of micro-image centre (column i, row j).
    Eigen::Vector2d micro_image_center_px(int i, int j) const;
    // Micro-lens centre (i, j) expressed in sensor pixel units (same flipped
    // frame as pixels, on the MLA plane).
    Eigen::Vector2d lens_center_px(int i, int j) const;
    // Lens type 0..2 of lens (i, j): ((-q mod 3) + r) mod 3 in axial hex
    // coordinates q = i - floor(j/2), r = j (PlenopticToolbox convention);
    // the six neighbours of a lens are never of its own type.
    int lens_type(int i, int j) const;
    // The lens whose micro-image centre is nearest to a sensor pixel; false if
    // outside the grid.
    bool nearest_lens(const Eigen::Vector2d& sensor_px, int& i, int& j) const;

    // Virtual depth of a scene point at distance z (along the axis, mm).
    double virtual_depth_of_z(double z_mm) const;
    // Thin-lens metric depth of a virtual depth.
    double z_of_virtual_depth(double v) const;

    // Where a scene point (camera frame, mm) appears on the sensor through
    // micro-lens (i, j). False if the point is behind the camera.
    bool project_through_lens(const Eigen::Vector3d& point_mm, int i, int j,
                              Eigen::Vector2d& sensor_px) const;
    // The object-space chief ray of sensor pixel `sensor_px` through micro-lens
    // (i, j): origin on the main lens (z = 0), unit direction into the scene.
    void pixel_ray(const Eigen::Vector2d& sensor_px, int i, int j, Eigen::Vector3d& origin_mm,
                   Eigen::Vector3d& direction) const;

    // Empty if consistent, else what is wrong (used to reject descriptions).
    std::string validate() const;
};

}  // namespace nirtrack::geometry
