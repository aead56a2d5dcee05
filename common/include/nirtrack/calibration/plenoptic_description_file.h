// The plenoptic camera description as a YAML file (keys = the IDL
// PlenopticDescription fields): what the bench writes as
// plenoptic_description.yaml, what the calibration service writes with the
// fitted metric model (calibration/plenoptic), and what the depth service
// reads. Errors name the file and the missing key.
#pragma once

#include <string>

#include "nirtrack/common/result.h"
#include "nirtrack/geometry/plenoptic_geometry.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::calibration {

Result<msg::PlenopticDescription> read_plenoptic_description(const std::string& path);

// The description of a geometry: sensor, grid, main lens, the thin-lens metric
// model (kind thin_lens; the caller sets its valid range) and the virtual
// image grid (sensor size, fx = fy = (D + d) / pixel, centred). No lens types:
// the caller adds them with their ranges.
msg::PlenopticDescription describe_plenoptic_geometry(const geometry::PlenopticGeometry& g,
                                                      const std::string& camera);
std::string plenoptic_description_yaml(const msg::PlenopticDescription& d, const std::string& written_by);
// Atomic (temporary file, then rename).
Status write_plenoptic_description(const std::string& path, const msg::PlenopticDescription& d,
                                   const std::string& written_by);

}  // namespace nirtrack::calibration
