#include "nirtrack/depth/options.h"

namespace nirtrack::depth {

void DepthOptions::declare(ConfigSchema& s) {
    s.add("depth.raw_topic", &raw_topic, "raw plenoptic frames");
    s.add("depth.description_file", &description_file,
          "camera description: nirtrack YAML (keys = IDL PlenopticDescription fields) or a Raytrix "
          "RayCalibData XML; "
          "empty: the plenoptic/description topic");
    s.add("depth.raytrix.sensor_width_px", &raytrix_sensor_width_px,
          "Raytrix XML only: the frame size the calibration is for "
          "(its offsets are from the image centre); 0: the first raw frame's size",
          0, 100000);
    s.add("depth.raytrix.sensor_height_px", &raytrix_sensor_height_px,
          "Raytrix XML only: see sensor_width_px", 0, 100000);
    s.add("depth.raytrix.pixel_size_mm", &raytrix.pixel_size_mm,
          "Raytrix XML only: sensor pixel size; with the three below a thin-lens metric model (0: virtual "
          "depth only)",
          0.0, 1.0);
    s.add("depth.raytrix.main_lens_focal_mm", &raytrix.main_lens_focal_mm,
          "Raytrix XML only: main lens focal length F", 0.0, 10000.0);
    s.add("depth.raytrix.main_lens_to_mla_mm", &raytrix.main_lens_to_mla_mm,
          "Raytrix XML only: main lens to MLA distance D", 0.0, 10000.0);
    s.add("depth.raytrix.mla_to_sensor_mm", &raytrix.mla_to_sensor_mm,
          "Raytrix XML only: MLA to sensor distance B (d)", 0.0, 100.0);
    s.add("match.range_from_description", &range_from_description,
          "a description file with lens-type virtual-depth ranges (Raytrix XML) sets the search range to "
          "their union, "
          "replacing match.v_min/v_max");
    s.add("depth.calibration_topic", &calibration_topic,
          "use the calibrated description from calibration/plenoptic (fitted metric model) when it is for "
          "this camera");
    s.add("depth.mode", &mode, "dense: every lens; targeted: only lenses near tracking/depth_requests",
          {{"dense", DepthMode::kDense}, {"targeted", DepthMode::kTargeted}});
    s.add("depth.scale", &scale, "depth image size relative to the virtual image", 0.05, 1.0);
    s.add("depth.threads", &threads, "worker threads", 1, 64);
    s.add("depth.queue", &queue, "raw frames waiting at most (the oldest is dropped)", 1, 64);
    s.add("depth.backend", &backend,
          "matching backend: auto (CUDA when built and a device is present), cpu, cuda",
          {"auto", "cpu", "cuda"});
    s.add("depth.total_focus", &total_focus,
          "publish plenoptic/total_focus (dense mode only; mono8 on the virtual grid)");
    s.add("depth.total_focus_every", &total_focus_every,
          "total focus of every N-th raw frame (it costs about as much as the depth)", 1, 1000);
    s.add("depth.total_focus_scale", &total_focus_scale,
          "total-focus image size relative to the virtual image", 0.05, 1.0);
    s.add("depth.max_ring_pitches", &max_ring_pitches,
          "neighbours up to this many lens pitches away (multi-baseline)", 1.0, 4.0);
    s.add("depth.request_margin_px", &request_margin_px,
          "targeted: extra radius around each request, virtual px", 0.0, 1000.0);
    s.add("depth.request_max_age_ms", &request_max_age_ms, "targeted: requests older than this are ignored",
          10.0, 60000.0);
    s.add("match.v_min", &match.v_min,
          "virtual depth search range: lowest; below the far end of the working range's (warned: estimates "
          "there are biased)",
          1.01, 100.0);
    s.add("match.v_max", &match.v_max,
          "virtual depth search range: highest; above the near end of the working range's", 1.02, 1000.0);
    s.add("match.steps", &match.steps, "samples of 1/v over the range", 3, 1000);
    s.add("match.min_texture_dn", &match.min_texture_dn, "texture test: micro-image standard deviation, DN",
          0.0, 255.0);
    s.add("match.min_confidence", &match.min_confidence, "estimates below this confidence are invalid", 0.0,
          1.0);
    s.add("match.presmooth", &match.presmooth,
          "side weight of the [a, 1-2a, a] smoothing of each vignetting-corrected micro-image (0: none)", 0.0,
          0.33);
    s.add("match.radius_fraction", &match.radius_fraction,
          "part of the usable micro-image radius matched (at most radius - 1 px)", 0.2, 1.0);
    s.add("match.min_overlap_px", &match.min_overlap_px,
          "a neighbour counts when both micro-images share this many pixels", 3, 10000);
    s.add("match.coarse_first_ring", &match.coarse_first_ring,
          "coarse sweep against the 6 first-ring neighbours only (fine sweep: all)");
    s.add("match.fixed_support", &match.fixed_support,
          "the fine sweep matches each neighbour over one set of pixels (its overlap at both ends of the "
          "sweep), "
          "so the window does not change within it (docs/depth.md)");
    s.add("match.edge_samples", &match.edge_samples,
          "the coarse sweep has one sample beyond each end of the range; only estimates refined outside it "
          "are dropped");
    s.add("match.median_filter", &match.median_filter,
          "median over each lens and its first ring, then the agreeing-neighbour mean");
    s.add("match.outlier_ratio", &match.outlier_ratio,
          "an estimate farther than this (relative) from its median is dropped", 0.0, 1.0);
    s.add("match.smooth_pitches", &match.smooth_pitches,
          "estimates this close (lens pitches) are averaged ...", 1.0, 6.0);
    s.add("match.smooth_ratio", &match.smooth_ratio,
          "... when within this (relative) of the median: no smoothing across depth edges", 0.0, 1.0);
    s.add(
        "depth.noise.model", &noise_model,
        "pixel noise the fine sweep's cost is corrected for (docs/depth.md): off (the default: the "
        "correction "
        "lowers the dense depth's bias but makes each estimate noisier, and the tracker loses more than it "
        "gains), "
        "description (the camera description's sensor_noise at each frame's gain, or depth.noise.* below; "
        "none: no "
        "correction), auto (estimated from the frames; biased high on finely textured scenes)",
        {{"description", NoiseModel::kDescription}, {"auto", NoiseModel::kAuto}, {"off", NoiseModel::kOff}});
    s.add("match.noise_correction", &match.noise_correction,
          "with depth.noise.model on: share of the pixel noise's expected variance the fine sweep's cost "
          "removes (1: all; docs/depth.md)",
          0.0, 1.0);
    s.add("depth.noise.dn_per_e", &noise_override.dn_per_e(),
          "with model description: the sensor's gain K in DN per electron at depth.noise.reference_gain "
          "(EMVA 1288 "
          "datasheet), replacing the description's; 0: the description's",
          0.0, 1000.0);
    s.add("depth.noise.reference_gain", &noise_override.reference_gain(),
          "the gain (the frames' gain units, linear) depth.noise.dn_per_e is for", 0.0, 1e6);
    s.add("depth.noise.read_noise_e", &noise_override.read_noise_e(),
          "the sensor's dark noise, electrons rms", 0.0, 1e4);
    s.add("depth.average_still", &average_still,
          "while the scene is still, match the mean of up to this many raw frames (1: off, the default). For "
          "calibration (the metric model: the estimator's far-end bias grows with the pixel noise); never "
          "while "
          "tracking. Per 64 px block: where a frame differs from its mean by more than the pixel noise, the "
          "mean restarts "
          "(docs/depth.md)",
          1, 256);
    s.add("depth.average_still_ratio", &average_still_ratio,
          "with depth.average_still: a block is still while its mean squared difference from its mean is at "
          "most this "
          "many times the noise model's",
          1.0, 100.0);
    s.add("match.smooth_sigmas", &match.smooth_sigmas,
          "... or within this many times the frame's single-lens noise (from neighbouring lenses), where "
          "that is larger",
          0.0, 10.0);
}

Status DepthOptions::validate() const {
    if (match.v_min >= match.v_max) return Status::error("match.v_min must be < match.v_max");
    const int optics = (raytrix.pixel_size_mm > 0) + (raytrix.main_lens_focal_mm > 0) +
                       (raytrix.main_lens_to_mla_mm > 0) + (raytrix.mla_to_sensor_mm > 0);
    if (optics != 0 && optics != 4)
        return Status::error("depth.raytrix.*: give all four of the main lens values, or none");
    if (noise_override.dn_per_e() > 0 && !(noise_override.reference_gain() > 0)) {
        return Status::error("depth.noise.dn_per_e needs depth.noise.reference_gain > 0");
    }
    if ((raytrix_sensor_width_px > 0) != (raytrix_sensor_height_px > 0)) {
        return Status::error("depth.raytrix.sensor_width_px and sensor_height_px: give both, or neither");
    }
    return Status::ok();
}

void DepthOptions::add_arguments(ArgParser& args, std::vector<std::string>& a) {
    args.alias_for_key("--mode", "depth.mode", &a, "MODE", "dense, targeted");
    args.alias_for_key("--description", "depth.description_file", &a, "FILE",
                       "camera description YAML or Raytrix XML");
}

}  // namespace nirtrack::depth
