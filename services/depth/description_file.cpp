#include "description_file.h"

#include <yaml-cpp/yaml.h>

#include <stdexcept>

namespace nirtrack::depth {

Result<msg::PlenopticDescription> read_description(const std::string& path) {
    using R = Result<msg::PlenopticDescription>;
    try {
        const YAML::Node n = YAML::LoadFile(path);
        msg::PlenopticDescription d;
        auto num = [&](const char* k) {
            if (!n[k]) throw std::runtime_error(std::string("missing '") + k + "'");
            return n[k].as<double>();
        };
        d.camera(n["camera"] ? n["camera"].as<std::string>() : std::string("plenoptic"));
        d.header().frame_id("plenoptic");
        d.sensor_width_px(static_cast<uint32_t>(num("sensor_width_px")));
        d.sensor_height_px(static_cast<uint32_t>(num("sensor_height_px")));
        d.pixel_size_mm(num("pixel_size_mm"));
        d.mla_columns(static_cast<uint32_t>(num("mla_columns")));
        d.mla_rows(static_cast<uint32_t>(num("mla_rows")));
        d.micro_image_pitch_px(num("micro_image_pitch_px"));
        d.micro_image_diameter_px(num("micro_image_diameter_px"));
        d.mla_rotation_rad(num("mla_rotation_rad"));
        d.mla_offset_x_px(num("mla_offset_x_px"));
        d.mla_offset_y_px(num("mla_offset_y_px"));
        d.odd_rows_shifted_right(!n["odd_rows_shifted_right"] || n["odd_rows_shifted_right"].as<bool>());
        if (n["lens_types"]) {
            for (const auto& t : n["lens_types"]) {
                msg::MicroLensType m;
                m.type_index(t["type_index"].as<uint32_t>());
                m.focal_length_mm(t["focal_length_mm"].as<double>());
                m.virtual_depth_min(t["virtual_depth_min"] ? t["virtual_depth_min"].as<double>() : 0.0);
                m.virtual_depth_max(t["virtual_depth_max"] ? t["virtual_depth_max"].as<double>() : 0.0);
                d.lens_types().push_back(m);
            }
        }
        d.main_lens_focal_mm(num("main_lens_focal_mm"));
        d.main_lens_to_mla_mm(num("main_lens_to_mla_mm"));
        d.mla_to_sensor_mm(num("mla_to_sensor_mm"));
        const YAML::Node m = n["metric"];
        if (!m) throw std::runtime_error("missing 'metric'");
        d.metric().kind(m["kind"] ? m["kind"].as<std::string>() : std::string("thin_lens"));
        for (const char* k : {"alpha", "beta", "gamma", "valid_z_min_mm", "valid_z_max_mm"}) {
            if (!m[k]) throw std::runtime_error(std::string("missing 'metric.") + k + "'");
        }
        d.metric().alpha(m["alpha"].as<double>());
        d.metric().beta(m["beta"].as<double>());
        d.metric().gamma(m["gamma"].as<double>());
        d.metric().valid_z_min_mm(m["valid_z_min_mm"].as<double>());
        d.metric().valid_z_max_mm(m["valid_z_max_mm"].as<double>());
        d.virtual_width_px(static_cast<uint32_t>(num("virtual_width_px")));
        d.virtual_height_px(static_cast<uint32_t>(num("virtual_height_px")));
        d.virtual_fx_px(num("virtual_fx_px"));
        d.virtual_fy_px(num("virtual_fy_px"));
        d.virtual_cx_px(num("virtual_cx_px"));
        d.virtual_cy_px(num("virtual_cy_px"));
        return R(std::move(d));
    } catch (const std::exception& e) {
        return R(Status::error(path + ": " + e.what()));
    }
}

}  // namespace nirtrack::depth
