// The plenoptic camera description as a YAML file (keys = the IDL
// PlenopticDescription fields): what the bench writes as
// plenoptic_description.yaml, what the calibration service writes with the
// fitted metric model (calibration/plenoptic), and what the depth service
// reads. Errors name the file and the missing key.
#pragma once

#include <string>

#include "nirtrack/common/result.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::calibration {

Result<msg::PlenopticDescription> read_plenoptic_description(const std::string& path);
std::string plenoptic_description_yaml(const msg::PlenopticDescription& d, const std::string& written_by);
// Atomic (temporary file, then rename).
Status write_plenoptic_description(const std::string& path, const msg::PlenopticDescription& d, const std::string& written_by);

}  // namespace nirtrack::calibration
