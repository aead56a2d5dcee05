// The plenoptic camera description as a YAML file (keys = the IDL
// PlenopticDescription fields; what the bench writes as
// plenoptic_description.yaml). Errors name the file and the missing key.
#pragma once

#include <string>

#include "nirtrack/common/result.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::depth {

Result<msg::PlenopticDescription> read_description(const std::string& path);

}  // namespace nirtrack::depth
