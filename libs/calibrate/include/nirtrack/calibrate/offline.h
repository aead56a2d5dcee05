// The commands of nirtrack-calibrate that need no DDS:
//   list [--dir DIR]           versions with time, workflow and quality; * = current
//   use VERSION [--dir DIR]    make an existing version current (roll back); refused if its files are invalid
//   check FILE...              validate calibration files (camera, registration, camera_info, description)
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace nirtrack::calibrate {

// Runs `command` (list, use or check) with its arguments; returns the exit
// code (0 ok, 1 invalid or failed, 2 usage).
int offline_command(const std::string& command, const std::vector<std::string>& args, std::ostream& out,
                    std::ostream& err);

}  // namespace nirtrack::calibrate
