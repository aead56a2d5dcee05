// The raw frame's pixel noise as a function of its level (photon transfer:
// variance = dn_per_e * DN + floor), estimated from the frame itself: the
// matching cost is corrected for it (docs/depth.md, "The noise-corrected
// cost"). No camera model is needed, so it follows gain changes.
#pragma once

#include <string>

#include "nirtrack/depth/virtual_depth.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::depth {

struct PixelNoise {
    double dn_per_e = 0;   // slope: DN^2 of variance per DN (the camera's gain in DN per electron)
    double floor_dn2 = 0;  // variance at 0 DN (dark and quantisation noise)
    int levels = 0;        // intensity levels the fit used
    long samples = 0;      // pixels behind it
    bool valid = false;
    std::string why;  // when not valid: what was missing
};

// Immerkaer's operator ([1 -2 1] x [1 -2 1], 36 sigma^2 on white noise, zero
// on any locally quadratic signal) on the pixels within `radius_fraction`
// of every selected micro-image's usable radius (the vignetting roll-off at
// the rim is not quadratic), binned by the local mean level; per bin the
// median of the squared response (robust to texture edges), then a weighted
// line fit.
// On the bench it is within 5 % of the truth on the calibration board, but
// 25-40 % high on the textured tracking fixture (fine texture passes the
// operator): prefer the camera's own figures (noise_from_description).
PixelNoise estimate_pixel_noise(const RawView& raw, const MicroLensGrid& grid, double radius_fraction = 0.7);

// The description's sensor noise (IDL SensorNoise, EMVA 1288 figures) for a
// frame taken at `gain` (<= 0: the reference gain), in the DN the matching
// sees (mono16 frames: their high byte). Invalid if the description has none.
PixelNoise noise_from_sensor(const msg::SensorNoise& s, double gain, int bytes_per_pixel = 1);
PixelNoise noise_from_description(const msg::PlenopticDescription& d, double gain, int bytes_per_pixel = 1);

}  // namespace nirtrack::depth
