// How sharp each lens type's micro-images are, to check a camera
// description's lens types against the raw image: a focused plenoptic camera's
// three micro-lens types are sharp at different virtual depths, so where the
// scene's virtual depth lies in one type's range, that type's micro-images
// have the most fine detail. A description whose types are mapped onto the
// wrong lenses (a misread calibration file) shows up as the wrong type being
// sharpest. Plain library, no DDS.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "nirtrack/depth/virtual_depth.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::depth {

struct LensTypeSharpness {
    // Per pattern type (Lens::type): mean over textured micro-images of the
    // band-pass energy (3x3 minus 7x7 box mean) relative to the micro-image
    // variance; 0 where no micro-image of that type is textured.
    std::array<double, 3> sharpness{0, 0, 0};
    std::array<int, 3> lenses{0, 0, 0};
    int sharpest() const;
};

// Over the inner 60 % of the radius of every micro-image with a standard
// deviation of at least `min_texture_dn`; `only` (optional): just those lenses.
LensTypeSharpness lens_type_sharpness(const RawView& raw, const MicroLensGrid& grid,
                                      double min_texture_dn = 10.0,
                                      const std::vector<uint8_t>* only = nullptr);

// Compares the description's lens types with the image: the type whose
// virtual-depth range holds `median_v` (the frame's median estimate) should
// be the sharpest. Returns a line for the log; `consistent` is false when
// another type is clearly sharper (by more than 5 %), true otherwise --
// also when no single type's range holds median_v, where there is nothing to
// check (`checked` false then).
std::string check_lens_types(const msg::PlenopticDescription& d, const LensTypeSharpness& s, double median_v,
                             bool* consistent, bool* checked = nullptr);

// The check on one frame: the sharpness of `raw`'s micro-images against the
// median of its estimates `depth` (what the service and the export tool run).
std::string check_lens_types(const msg::PlenopticDescription& d, const RawView& raw,
                             const MicroLensGrid& grid, const std::vector<LensDepth>& depth,
                             bool* consistent);

}  // namespace nirtrack::depth
