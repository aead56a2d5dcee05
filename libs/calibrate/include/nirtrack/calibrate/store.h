// The calibration directory: every calibration is kept as a version, with
// its time and quality, and one of them is current.
//
//   DIR/versions/<version>/   a complete calibration (every file, not a diff):
//       nir.yaml, plenoptic.yaml               intrinsics (OpenCV YAML)
//       nir.camera_info.yaml, ...              the same as ROS camera_info
//       nir_T_plenoptic.yaml, world_T_nir.yaml registrations
//       plenoptic_description.yaml             the plenoptic description with the fitted metric model
//       report.yaml                            version, time, workflow, quality figures
//   DIR/current -> versions/<version>          what services load
//
// A new version starts as a copy of the current one, gets the new results,
// and becomes current only when complete (rename + atomic symlink swap), so
// a failed or interrupted calibration never changes what is in force.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::calibrate {

struct VersionInfo {
    std::string version;
    std::string path;
    std::string created_utc;
    std::string workflow;
    std::map<std::string, std::string> quality;  // report.yaml "quality" entries
    bool current = false;
};

// Everything a version holds, validated (files that fail validation are
// reported in `errors` and left out).
struct LoadedCalibration {
    std::string version;
    std::vector<msg::CameraCalibration> cameras;
    std::vector<msg::Registration> registrations;
    bool has_plenoptic = false;
    msg::PlenopticDescription plenoptic;  // calibrated description (fitted metric model)
    std::vector<std::string> errors;
};

class CalibrationStore {
public:
    explicit CalibrationStore(std::string dir) : dir_(std::move(dir)) {}

    const std::string& dir() const { return dir_; }
    std::string current_path() const { return dir_ + "/current"; }
    // Empty when there is no current version.
    std::string current_version() const;

    // A staging folder holding a copy of the current version's files.
    Result<std::string> begin() const;
    // Writes report.yaml, moves the staging folder to versions/<version> and
    // points `current` at it. Returns the version name (UTC time, unique).
    Result<std::string> commit(const std::string& staging, const std::string& workflow,
                               const std::map<std::string, std::string>& quality) const;
    // Drops a staging folder (failed workflow).
    void abandon(const std::string& staging) const;

    std::vector<VersionInfo> list() const;
    // Makes an existing version current (roll back / forward).
    Status use(const std::string& version) const;

    static LoadedCalibration load(const std::string& version_dir);

private:
    std::string dir_;
};

// Follows `current` for the service that publishes it: each version it
// points to is returned once, loaded (with its files' errors).
class CurrentVersionFollower {
public:
    explicit CurrentVersionFollower(const CalibrationStore& store) : store_(store) {}
    // The calibration of a version `current` points to that was not returned
    // yet; none when unchanged, or when there is no version (then none_yet()).
    std::optional<LoadedCalibration> poll();
    bool none_yet() const { return none_yet_; }

private:
    const CalibrationStore& store_;
    std::string served_;
    bool none_yet_ = false;
};

}  // namespace nirtrack::calibrate
