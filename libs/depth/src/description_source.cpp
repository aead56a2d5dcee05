#include "nirtrack/depth/description_source.h"

#include "nirtrack/calibration/plenoptic_description_file.h"

namespace nirtrack::depth {

Result<DescriptionFile> DescriptionFile::load(const std::string& path,
                                              const calibration::RaytrixCameraOptions& optics) {
    DescriptionFile f;
    f.path_ = path;
    f.optics_ = optics;
    if (calibration::is_raytrix_calibration_file(path)) {
        auto c = calibration::read_raytrix_calibration(path);
        if (!c) return Result<DescriptionFile>(c.status());
        f.raytrix_ = std::move(*c);
        // Check the mapping once now (bases, lens types), on a nominal frame
        // size, so a bad file fails at start and not on the first frame.
        if (auto d = f.for_frame(2000, 2000); !d) return Result<DescriptionFile>(d.status());
    } else {
        auto d = calibration::read_plenoptic_description(path);
        if (!d) return Result<DescriptionFile>(d.status());
        f.yaml_ = std::move(*d);
    }
    return f;
}

Result<msg::PlenopticDescription> DescriptionFile::for_frame(uint32_t width_px, uint32_t height_px) const {
    if (yaml_) return *yaml_;
    calibration::RaytrixCameraOptions o = optics_;
    o.sensor_width_px = width_px;
    o.sensor_height_px = height_px;
    return calibration::description_from_raytrix(*raytrix_, o);
}

const std::vector<std::string>& DescriptionFile::unused() const {
    static const std::vector<std::string> none;
    return raytrix_ ? raytrix_->unused : none;
}

std::optional<std::pair<double, double>> DescriptionFile::search_range() const {
    if (!raytrix_) return std::nullopt;
    return std::pair{raytrix_->virtual_depth_min(), raytrix_->virtual_depth_max()};
}

}  // namespace nirtrack::depth
