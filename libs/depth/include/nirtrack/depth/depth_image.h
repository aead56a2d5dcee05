// From per-lens virtual depth to the products of the depth service: metric
// depth with the description's model, an organized depth image (and
// confidence, intensity) on the description's virtual-image pinhole grid, a
// point cloud; and the camera description from its message. Plain library.
#pragma once

#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/depth/virtual_depth.h"
#include "nirtrack/geometry/plenoptic_geometry.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"

namespace nirtrack::depth {

// The geometry of a PlenopticDescription; an error names what is impossible
// (non-positive sizes, D + d <= F, pitch < 2 px, no lens types, ...).
Result<geometry::PlenopticGeometry> geometry_from_description(const msg::PlenopticDescription& d);

// z (mm, plenoptic frame) of a virtual depth with the description's metric
// model z = (alpha v + beta) / (gamma v + 1); NaN outside valid_z (with a 10 % margin)
// and for the model kind "none" (virtual depth only: a Raytrix calibration
// file without the main lens).
double metric_z(const msg::MetricDepthModel& m, double v);
bool has_metric_model(const msg::PlenopticDescription& d);
// The virtual depth of z with the description's model (its inverse, whatever
// the valid range); NaN for the kind "none" or where it has no solution.
double metric_v(const msg::MetricDepthModel& m, double z);
// Empty, or why the virtual-depth search range [v_min, v_max] is too narrow
// for the model's valid range: it must reach beyond the range's virtual
// depths (by 10 % at the far end, 20 % at the near end), or estimates there
// pile up at the search range's end and are biased (docs/depth.md).
std::string search_range_warning(const msg::PlenopticDescription& d, double v_min, double v_max);

struct DepthProducts {
    msg::DepthImage image;  // depth_mm, virtual_depth, confidence, intensity on the virtual grid
    msg::PointCloud
        points;  // one point per valid lens: x, y, z, intensity, confidence (none without a metric model)
    int valid_lenses = 0;
};

// Fills a DepthImage on the description's virtual grid, scaled by `scale`
// (0.5: half resolution), with each valid lens's depth spread over its cell
// (nearest lens wins), and the point cloud. `raw` gives the intensity.
void make_products(const MicroLensGrid& grid, const std::vector<LensDepth>& lenses, const RawView& raw,
                   const Vignetting& vignetting, const msg::PlenopticDescription& d, double scale,
                   DepthProducts& out);

// Total-focus image (mono8) on the description's virtual grid scaled by
// `scale`: each pixel's object point -- its ray at the depth of the lens it
// belongs to (nearest micro-image centre ray), or at the frame's median depth
// where that lens has none -- is looked up in every nearby micro-image whose
// disc sees it, and those samples of the prepared image (vignetting removed)
// are averaged. Sharp wherever the depth is right; what calibration detects
// the checkerboard in and what a display shows. Fills header.frame_id,
// camera, size and encoding; the caller sets the stamp.
void render_total_focus(const MicroLensGrid& grid, const std::vector<LensDepth>& lenses,
                        const PreparedImage& image, const msg::PlenopticDescription& d, double scale,
                        msg::Image& out);

}  // namespace nirtrack::depth
