// Where the depth service's camera description comes from when it is a file:
// our YAML (keys = IDL PlenopticDescription) or a Raytrix RayCalibData XML,
// told apart by content. A Raytrix file has no sensor size, so its
// description is made for the size of the frames it is used on.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "nirtrack/calibration/raytrix_calibration.h"
#include "nirtrack/common/result.h"
#include "nirtrack/depth/virtual_depth.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::depth {

class DescriptionFile {
public:
    // `optics`: the main lens for a Raytrix file (see RaytrixCameraOptions;
    // its sensor size is ignored here); unused for YAML.
    static Result<DescriptionFile> load(const std::string& path,
                                        const calibration::RaytrixCameraOptions& optics = {});

    const std::string& path() const { return path_; }
    bool is_raytrix() const { return raytrix_.has_value(); }
    std::string format() const {
        return is_raytrix() ? "Raytrix RayCalibData XML" : "nirtrack description YAML";
    }
    // The description for frames of this size: the YAML one as it is (the
    // caller checks the size against the frames), the Raytrix one made for it.
    Result<msg::PlenopticDescription> for_frame(uint32_t width_px, uint32_t height_px) const;
    // Fields of the file that are not used, one line each (report them once).
    const std::vector<std::string>& unused() const;
    // The virtual-depth search range the file asks for: a Raytrix file's lens
    // type ranges (their union); nullopt for YAML (match.v_min/v_max stand).
    std::optional<std::pair<double, double>> search_range() const;

private:
    std::string path_;
    std::optional<msg::PlenopticDescription> yaml_;
    std::optional<calibration::RaytrixCalibration> raytrix_;
    calibration::RaytrixCameraOptions optics_;
};

}  // namespace nirtrack::depth
