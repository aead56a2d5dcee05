#include "nirtrack/calibration/plenoptic_description_file.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "nirtrack/common/text_file.h"

namespace nirtrack::calibration {

Result<msg::PlenopticDescription> read_plenoptic_description(const std::string& path) {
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
        d.metric().fit_rms_mm(m["fit_rms_mm"] ? m["fit_rms_mm"].as<double>() : 0.0);
        d.virtual_width_px(static_cast<uint32_t>(num("virtual_width_px")));
        d.virtual_height_px(static_cast<uint32_t>(num("virtual_height_px")));
        d.virtual_fx_px(num("virtual_fx_px"));
        d.virtual_fy_px(num("virtual_fy_px"));
        d.virtual_cx_px(num("virtual_cx_px"));
        d.virtual_cy_px(num("virtual_cy_px"));
        if (const YAML::Node sn = n["sensor_noise"]) {
            auto val = [&](const char* k) {
                if (!sn[k]) throw std::runtime_error(std::string("missing 'sensor_noise.") + k + "'");
                const double v = sn[k].as<double>();
                if (!std::isfinite(v) || v < 0) {
                    throw std::runtime_error(std::string("'sensor_noise.") + k +
                                             "' must be a finite number >= 0");
                }
                return v;
            };
            d.sensor_noise().dn_per_e(val("dn_per_e"));
            d.sensor_noise().reference_gain(val("reference_gain"));
            d.sensor_noise().read_noise_e(val("read_noise_e"));
            if (d.sensor_noise().dn_per_e() > 0 && !(d.sensor_noise().reference_gain() > 0)) {
                throw std::runtime_error("'sensor_noise.reference_gain' must be > 0 when dn_per_e is set");
            }
        }
        return R(std::move(d));
    } catch (const std::exception& e) {
        return R(Status::error(path + ": " + e.what()));
    }
}

msg::PlenopticDescription describe_plenoptic_geometry(const geometry::PlenopticGeometry& g,
                                                      const std::string& camera) {
    msg::PlenopticDescription d;
    d.header().frame_id("plenoptic");
    d.camera(camera);
    d.sensor_width_px(static_cast<uint32_t>(g.sensor_width_px));
    d.sensor_height_px(static_cast<uint32_t>(g.sensor_height_px));
    d.pixel_size_mm(g.pixel_size_mm);
    d.mla_columns(static_cast<uint32_t>(g.mla_columns));
    d.mla_rows(static_cast<uint32_t>(g.mla_rows));
    d.micro_image_pitch_px(g.micro_image_pitch_px);
    d.micro_image_diameter_px(g.micro_image_diameter_px);
    d.mla_rotation_rad(g.mla_rotation_rad);
    d.mla_offset_x_px(g.mla_offset_x_px);
    d.mla_offset_y_px(g.mla_offset_y_px);
    d.odd_rows_shifted_right(true);
    const double F = g.main_lens_focal_mm, D = g.main_lens_to_mla_mm, dd = g.mla_to_sensor_mm;
    d.main_lens_focal_mm(F);
    d.main_lens_to_mla_mm(D);
    d.mla_to_sensor_mm(dd);
    d.metric().kind("thin_lens");
    d.metric().alpha(F * dd / (D - F));
    d.metric().beta(F * D / (D - F));
    d.metric().gamma(dd / (D - F));
    d.metric().fit_rms_mm(0.0);
    d.virtual_width_px(static_cast<uint32_t>(g.sensor_width_px));
    d.virtual_height_px(static_cast<uint32_t>(g.sensor_height_px));
    d.virtual_fx_px((D + dd) / g.pixel_size_mm);
    d.virtual_fy_px((D + dd) / g.pixel_size_mm);
    d.virtual_cx_px(g.sensor_center_u());
    d.virtual_cy_px(g.sensor_center_v());
    return d;
}

std::string plenoptic_description_yaml(const msg::PlenopticDescription& d, const std::string& written_by) {
    std::ostringstream o;
    o << std::setprecision(12);
    o << "# nirtrack plenoptic camera description (written by " << written_by
      << "; keys = IDL PlenopticDescription)\n";
    o << "camera: " << d.camera().to_string() << "\n";
    o << "sensor_width_px: " << d.sensor_width_px() << "\nsensor_height_px: " << d.sensor_height_px() << "\n";
    o << "pixel_size_mm: " << d.pixel_size_mm() << "\n";
    o << "mla_columns: " << d.mla_columns() << "\nmla_rows: " << d.mla_rows() << "\n";
    o << "micro_image_pitch_px: " << d.micro_image_pitch_px() << "\n";
    o << "micro_image_diameter_px: " << d.micro_image_diameter_px() << "\n";
    o << "mla_rotation_rad: " << d.mla_rotation_rad() << "\n";
    o << "mla_offset_x_px: " << d.mla_offset_x_px() << "\nmla_offset_y_px: " << d.mla_offset_y_px() << "\n";
    o << "odd_rows_shifted_right: " << (d.odd_rows_shifted_right() ? "true" : "false") << "\n";
    o << "lens_types:\n";
    for (const auto& t : d.lens_types()) {
        o << "  - {type_index: " << t.type_index() << ", focal_length_mm: " << t.focal_length_mm()
          << ", virtual_depth_min: " << t.virtual_depth_min()
          << ", virtual_depth_max: " << t.virtual_depth_max() << "}\n";
    }
    o << "main_lens_focal_mm: " << d.main_lens_focal_mm() << "\n";
    o << "main_lens_to_mla_mm: " << d.main_lens_to_mla_mm() << "\n";
    o << "mla_to_sensor_mm: " << d.mla_to_sensor_mm() << "\n";
    o << "metric:\n  kind: " << d.metric().kind().to_string() << "\n  alpha: " << d.metric().alpha()
      << "\n  beta: " << d.metric().beta() << "\n  gamma: " << d.metric().gamma()
      << "\n  valid_z_min_mm: " << d.metric().valid_z_min_mm()
      << "\n  valid_z_max_mm: " << d.metric().valid_z_max_mm()
      << "\n  fit_rms_mm: " << d.metric().fit_rms_mm() << "\n";
    o << "virtual_width_px: " << d.virtual_width_px() << "\nvirtual_height_px: " << d.virtual_height_px()
      << "\n";
    o << "virtual_fx_px: " << d.virtual_fx_px() << "\nvirtual_fy_px: " << d.virtual_fy_px() << "\n";
    o << "virtual_cx_px: " << d.virtual_cx_px() << "\nvirtual_cy_px: " << d.virtual_cy_px() << "\n";
    if (d.sensor_noise().dn_per_e() > 0) {
        o << "sensor_noise:\n  dn_per_e: " << d.sensor_noise().dn_per_e()
          << "\n  reference_gain: " << d.sensor_noise().reference_gain()
          << "\n  read_noise_e: " << d.sensor_noise().read_noise_e() << "\n";
    }
    return o.str();
}

Status write_plenoptic_description(const std::string& path, const msg::PlenopticDescription& d,
                                   const std::string& written_by) {
    return write_text_file(path, plenoptic_description_yaml(d, written_by));
}

}  // namespace nirtrack::calibration
