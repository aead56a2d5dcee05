#include "nirtrack/track/track_options.h"

namespace nirtrack::track {

void TrackOptions::declare(ConfigSchema& s) {
    PipelineOptions& p = pipeline;
    Tracker2DParams& t = p.tracker;
    BlobParams& b = t.blob;
    FusionParams& f = p.fusion;
    s.add("track.image_topic", &image_topic, "NIR frames to track");
    s.add("track.depth_topic", &depth_topic, "organized depth frames (plenoptic frame)");
    s.add("track.mode", &p.mode,
          "fused: 3D Kalman with late depth at its exposure time; hybrid: paper eq. 4 "
          "(latest z, x/y per frame); full_3d: markers once per depth frame",
          {{"fused", TrackMode::kFused}, {"hybrid", TrackMode::kHybrid}, {"full_3d", TrackMode::kFull3d}});
    s.add("track.reacquire", &p.reacquire,
          "auto: a marker that reappears is re-acquired by itself (a tool's once its layout confirms it, "
          "one on "
          "no tool once no hidden marker could be it); confirm: it stays MARKER_CANDIDATE until a "
          "TRACKER_CONFIRM command (nirtrack track confirm --id N) says it is that marker",
          {{"auto", Reacquire::kAuto}, {"confirm", Reacquire::kConfirm}});
    s.add("track.init", &p.init,
          "auto: start a marker on every blob of the first frame that has any; "
          "command: only tracking/commands start markers",
          {{"auto", TrackInit::kAuto}, {"command", TrackInit::kCommand}});
    s.add("track.predict_to_publish", &p.predict_to_publish,
          "fused: predict positions to the publish time (MarkerArray.predicted_stamp_ns) instead of the "
          "exposure");
    s.add("track.predict_z_from_pose", &p.predict_z_from_pose,
          "predict_to_publish: a tool marker's z extrapolated with its smoothed pose z's velocity, not "
          "the 3D filter's");
    s.add("track.max_markers", &t.max_markers, "most markers tracked at once", 1, 256);
    s.add("track.auto_min_flux_ratio", &t.auto_min_flux_ratio,
          "auto-detect: skip a blob whose signal above background (area x (mean - background)) is under "
          "this fraction of the strongest blob's (glints of wet tissue); 0: start every blob",
          0.0, 1.0);
    s.add("track.tool_file", &tool_file, "fixture definitions (YAML, see docs/tracking.md); empty: no tools");
    s.add("calibration.files", &calibration_files,
          "calibration files read at start (OpenCV YAML: camera intrinsics, registrations)");
    s.add("calibration.topics", &calibration_topics,
          "also take calibration from the durable calibration/* topics");
    s.add("calibration.camera", &p.camera, "calibration/camera key of the NIR camera");
    s.add("calibration.plenoptic_registration", &p.plenoptic_registration,
          "registration name of nir_T_plenoptic");
    s.add("calibration.base_registration", &p.base_registration,
          "registration giving base_T_nir for position_base_mm (empty: none)");
    s.add("blob.gray_min", &b.gray_min, "lowest gray level of a marker pixel (paper: 100)", 1, 255);
    s.add("blob.gray_max", &b.gray_max, "highest gray level of a marker pixel (paper: 255)", 1, 255);
    s.add("blob.area_min_px", &b.area_min_px, "size test: smallest blob, pixels", 1, 1000000);
    s.add("blob.area_max_px", &b.area_max_px, "size test: largest blob, pixels", 1, 1000000);
    s.add("blob.ellipse_tolerance", &b.ellipse_tolerance, "ellipse test: |area / ellipse area - 1| limit",
          0.01, 2.0);
    s.add("blob.max_axis_ratio", &b.max_axis_ratio, "ellipse test: longest / shortest axis limit", 1.0,
          100.0);
    s.add("blob.centroid_margin_px", &b.centroid_margin_px,
          "centroid window radius: the blob's equivalent radius plus this, px", 0, 64);
    s.add("blob.background_plane", &b.background_plane,
          "background under a blob: a plane fitted to a ring around it (false: the ring's median)");
    s.add("blob.background_annulus", &b.background_annulus,
          "... that ring a circle about the centre estimate, "
          "refitted at each re-centring (false: a box around "
          "the blob, fitted once)");
    s.add("blob.background_model", &b.background_model,
          "measure a blob against a per-pixel model of the static "
          "background (what each pixel showed uncovered) where it saw "
          "the whole window and still fits (else the plane)");
    s.add("blob.background_model_band_px", &b.background_model_band_px,
          "... learned in a band this wide outside each "
          "blob's background radius, px",
          1, 256);
    s.add("blob.background_model_max_age_frames", &b.background_model_max_age_frames,
          "... a pixel counts as seen for this many frames after its last view", 1, 1000000);
    s.add("blob.background_model_views", &b.background_model_views,
          "... views averaged per pixel (then an "
          "exponential mean with this time constant)",
          1, 255);
    s.add("blob.background_model_max_rms_ratio", &b.background_model_max_rms_ratio,
          "... used only where its residual on the blob's ring is at most this times the plane's", 1.0, 10.0);
    s.add("blob.background_model_extent_factor", &b.background_model_extent_factor,
          "a blob's tails reach this many times its rms radius: the model does not learn inside", 1.0, 20.0);
    s.add("blob.shot_noise_dn", &b.shot_noise_dn, "pixel noise variance per DN of signal (centre covariance)",
          0.0, 10.0);
    s.add("tracker.gate_sigma", &t.gate_sigma, "association gate, Mahalanobis distance", 1.0, 50.0);
    s.add("tracker.search_min_half_px", &t.search_min_half_px, "smallest search half size, px", 4.0, 1000.0);
    s.add("tracker.search_max_half_px", &t.search_max_half_px, "largest search half size, px", 4.0, 2000.0);
    s.add("tracker.lost_search_half_px", &t.lost_search_half_px,
          "LOST: re-search box half size around the last "
          "seen position, px",
          4.0, 2000.0);
    s.add("tracker.occluded_max_frames", &t.occluded_max_frames, "unseen frames before OCCLUDED becomes LOST",
          0, 100000);
    s.add("tracker.accel_px_s2", &t.accel_px_s2, "2D motion model: acceleration noise, px/s^2", 1.0, 1e7);
    s.add("tracker.size_ratio_min", &t.size_ratio_min, "size test: blob area / marker area lower limit", 0.0,
          1.0);
    s.add("tracker.size_ratio_max", &t.size_ratio_max, "size test: blob area / marker area upper limit", 1.0,
          100.0);
    s.add("tracker.partial_area_ratio", &t.partial_area_ratio,
          "blobs below this fraction of the marker's area are "
          "partly hidden: centre trusted less",
          0.0, 1.0);
    s.add("tracker.neighbour_scale_px", &t.neighbour_scale_px,
          "a hidden marker moves as the markers seen near it do, weighted by exp(-d^2 / 2 s^2) of their "
          "distance "
          "d, px (0: it coasts on its own fading velocity)",
          0.0, 1e5);
    s.add("tracker.size_ratio_min_hidden", &t.size_ratio_min_hidden,
          "an OCCLUDED or LOST marker takes a blob down to this share of its running area (one coming "
          "out from under blood, tissue or an instrument is small at first), where it went under: "
          "within its re-acquire box of where it was last seen or is predicted (farther, "
          "tracker.size_ratio_min holds)",
          0.0, 1.0);
    s.add("tracker.far_contrast_ratio_min", &t.far_contrast_ratio_min,
          "a hidden marker with a blob of its own where it went under (no seen marker's) takes a far "
          "blob (reached only by its grown gate or LOST box) only if its mean above its background is "
          "at least this share of the marker's running one (a glint of wet tissue is as large but far "
          "dimmer; 0: off)",
          0.0, 1.0);
    s.add("tracker.occluded_velocity_decay", &t.occluded_velocity_decay,
          "OCCLUDED: velocity factor per unseen frame", 0.0, 1.0);
    s.add("tracker.click_search_half_px", &t.click_search_half_px, "add-at-pixel: search half size, px", 2.0,
          500.0);
    s.add("fusion.accel_mm_s2", &f.accel_mm_s2, "3D motion model: acceleration noise, mm/s^2", 0.1, 1e6);
    s.add("fusion.free_accel_z_mm_s2", &p.free_accel_z_mm_s2,
          "3D motion model of a marker on no tool (its z the "
          "depth's alone): acceleration noise along z, mm/s^2 (0: fusion.accel_mm_s2)",
          0.0, 1e6);
    s.add("fusion.depth_sigma_mm", &f.depth_sigma_mm, "depth measurement noise, mm", 0.01, 100.0);
    s.add("fusion.depth_gate_sigma", &f.depth_gate_sigma, "depth outlier gate, sigmas of the predicted z",
          1.0, 100.0);
    s.add("fusion.depth_gate_min_mm", &f.depth_gate_min_mm, "depth outlier gate never tighter than this, mm",
          0.1, 1000.0);
    s.add("fusion.depth_outlier_reset", &f.depth_outlier_reset,
          "this many depth outliers in a row restart the "
          "filter from the depth",
          1, 1000);
    s.add("fusion.depth_outlier_reset_tool", &f.depth_outlier_reset_tool,
          "... for a tool's marker, whose tool gave it a z after the depth's exposure (its pose rides out "
          "a depth frame or two that are off; after a restart its z is left out until it agrees with "
          "the depth within fusion.depth_gate_min_mm)",
          1, 1000);
    s.add("fusion.depth_cover_s", &f.depth_cover_s,
          "for this long after an NIR frame in which a marker was hidden or partly hidden, a depth more "
          "than fusion.depth_gate_min_mm in front of it is the cover's (the depth camera, from its own "
          "viewpoint, may still see the instrument, fold or blood over it) and is rejected, s (0: never)",
          0.0, 10.0);
    s.add("fusion.unseen_velocity_tau_s", &f.unseen_velocity_tau_s,
          "unseen marker: velocity fades with this time "
          "constant, s (0: constant velocity)",
          0.0, 1000.0);
    s.add("fusion.history_s", &f.history_s, "how late a depth frame may arrive and still be fused, s", 0.1,
          30.0);
    s.add("fusion.depth_stale_s", &f.depth_stale_s, "no depth this long: z is held (no z velocity), s", 0.05,
          60.0);
    s.add("fusion.hold_z_diffusion_mm2_s", &f.hold_z_diffusion_mm2_s,
          "a held z's variance grows by this per "
          "second (widens the depth gate and search), "
          "mm^2/s",
          0.0, 1e6);
    s.add("depth.radius_px", &p.depth_radius_px,
          "marker depth: median of the points within this radius (paper: 5)", 0.5, 100.0);
    s.add("depth.min_points", &p.depth_min_points, "marker depth: fewest points for a depth", 1, 100000);
    s.add("depth.min_confidence", &p.depth_min_confidence, "depth points below this confidence are ignored",
          0.0, 1.0);
    s.add("depth.max_spread_mm", &p.depth_max_spread_mm,
          "points near a marker disagreeing more than this "
          "(median absolute deviation): no depth",
          0.01, 1000.0);
    s.add("depth.sample", &p.depth_sample,
          "where a marker's depth is measured: ring (a plane through the surface "
          "around it) or centre (the paper's median within depth.radius_px)",
          {{"ring", DepthSample::kRing}, {"centre", DepthSample::kCentre}});
    s.add("depth.ring_inner_mm", &p.depth_ring_inner_mm, "ring: inner radius, mm (outside the marker's dome)",
          0.0, 100.0);
    s.add("depth.ring_outer_mm", &p.depth_ring_outer_mm,
          "ring: outer radius, mm (inside the neighbours' rings)", 0.1, 100.0);
    s.add("depth.ring_min_points", &p.depth_ring_min_points,
          "ring: fewest points (outliers removed) for a plane", 3, 100000);
    s.add("depth.ring_offset_mm", &p.depth_ring_offset_mm,
          "ring: marker reference point this far behind the "
          "surface, mm",
          -50.0, 50.0);
    s.add("depth.marker_offset_mm", &p.depth_marker_offset_mm,
          "centre: marker reference point this far behind the "
          "measured surface (its dome's top), mm",
          -50.0, 50.0);
    s.add("depth.roi", &p.depth_roi,
          "project only the depth pixels around the markers (false: the whole frame, "
          "as the brief's plain design)");
    s.add("depth.roi_mm", &p.depth_roi_mm, "half size of the region around a marker's 3D estimate, mm", 0.5,
          1000.0);
    s.add("depth.search_sigma", &p.depth_search_sigma,
          "depth search (region and requests) stretched along the "
          "marker's ray by this many sigmas of its z",
          0.0, 100.0);
    s.add("depth.search_max_mm", &p.depth_search_max_mm, "... at most this far each way, mm", 0.0, 1000.0);
    s.add("depth.grid_step", &p.depth_grid_step,
          "project every n-th depth row and column (0: auto from "
          "depth.target_points)",
          0, 64);
    s.add("depth.max_points", &p.depth_max_points,
          "more depth pixels to project than this: every n-th row/column "
          "so the work stays bounded (0: no limit)",
          0, 100000000);
    s.add("depth.target_points", &p.depth_target_points,
          "auto grid step: aim at this many points within "
          "depth.radius_px of a marker",
          1, 10000);
    s.add("depth.stale_ms", &p.depth_stale_ms, "depth older than this is flagged stale in status", 10.0,
          600000.0);
    s.add("tools.depth", &p.tools_depth,
          "fused mode: a tool's marker that a depth frame missed (outside the "
          "plenoptic view, unmatched surface) gets its depth from the tool's other "
          "markers and its layout");
    s.add("tools.depth_sigma_mm", &p.tools_depth_sigma_mm,
          "... that depth's noise, added to fusion.depth_sigma_mm "
          "and the fit RMS, mm",
          0.0, 100.0);
    s.add("tools.depth_max_ray_distance_mm", &p.tools_depth_max_ray_distance_mm,
          "... none when the placed marker is farther than this from its ray, mm", 0.01, 100.0);
    s.add("tools.depth_prior_s", &p.tools_depth_prior_s,
          "... with only 2 measured markers: the rotation of a fit "
          "with >= 3 at most this old, s",
          0.0, 3600.0);
    s.add("tools.reidentify", &p.tools_reidentify,
          "fused mode: a tool's marker that reappears after being hidden gets its identity from the tool's "
          "layout in its last pose, and a blob the tracker gave the wrong marker is relabelled "
          "(docs/tracking.md)");
    s.add("track.reidentify_free", &p.reidentify_free,
          "a marker on no tool that comes back where another hidden marker could have been is "
          "MARKER_CANDIDATE "
          "until the markers' own arrangement in the last frame, or the other seen elsewhere, says who "
          "it is; a "
          "blob the tracker gave the wrong marker is relabelled (docs/tracking.md)");
    s.add("tools.pose_z", &p.tools_pose_z,
          "fused mode: every NIR frame, a tool's pose from its markers' centres "
          "(its layout's size in the image) gives each marker a z, anchored to the "
          "plenoptic depth by an averaged offset");
    s.add("free.pose_z", &p.free_pose_z,
          "fused mode: the markers on no tool get a layout learned from the depth frames, and its pose "
          "in every NIR frame gives each of them a z, as a tool's does (the tools.pose_* settings apply; "
          "docs/tracking.md)");
    s.add("free.tau_s", &p.free_layout.tau_s,
          "... the learned layout averages its depth frames over this time constant, s (a slower "
          "deformation is followed)",
          0.2, 3600.0);
    s.add("free.min_samples", &p.free_layout.min_samples,
          "... a marker is part of the layout after this many depth frames", 1, 1000);
    s.add("free.outlier_mm", &p.free_layout.outlier_mm,
          "... a depth frame's marker this far from its place in the layout is not averaged in, mm", 0.1,
          100.0);
    s.add("free.restart_after", &p.free_layout.restart_after,
          "... after this many such depth frames in a row, its place starts again from the latest", 1, 1000);
    s.add("free.max_fit_rms_mm", &p.free_layout.max_fit_rms_mm,
          "... a depth frame whose markers fit the layout worse than this (not on one surface) is "
          "skipped, mm",
          0.01, 100.0);
    s.add("free.offset_tau_s", &p.free_offset_tau_s,
          "... each marker's pose z is tied to its own plenoptic depth by an offset averaged over this time "
          "constant, s (0: no offset)",
          0.0, 3600.0);
    s.add("free.offset_outlier_mm", &p.free_offset_outlier_mm,
          "... a depth frame's sample this far from that average is not averaged in (after "
          "free.restart_after in a row, the average starts again), mm",
          0.01, 100.0);
    s.add("free.pose_sigma_from_depth", &p.free_pose_sigma_from_depth,
          "... a pose z is fused with at least the RMS by which the layout's pose z and the depth have "
          "disagreed of late (each marker's sample weighted as a 0.2 s step over free.tau_s)");
    s.add("free.pose_follow_s", &p.free_pose_follow_s,
          "... a marker of the layout whose pose is at most this old has a tool's z noise "
          "(fusion.accel_mm_s2), else fusion.free_accel_z_mm_s2, s",
          0.0, 60.0);
    s.add("tools.pose_min_markers", &p.tools_pose_min_markers, "... fewest markers seen for a pose", 3, 64);
    s.add("tools.pose_sigma_mm", &p.tools_pose_sigma_mm,
          "... a pose's z is fused with at least this noise, mm", 0.001, 100.0);
    s.add("tools.pose_max_rms_px", &p.tools_pose_max_rms_px,
          "... reprojection RMS above this: the pose is not used, "
          "px",
          0.01, 100.0);
    s.add("tools.pose_hold_rotation_s", &p.tools_pose_hold_rotation_s,
          "... fewer markers seen than pose_min_markers but 2 or more (an instrument over the others): the "
          "pose's translation alone, its rotation held from the last full pose if at most this old, s (0: "
          "off)",
          0.0, 60.0);
    s.add("tools.pose_hold_rate_deg_s", &p.tools_pose_hold_rate_deg_s,
          "... how fast the tool may turn meanwhile: each z's sigma grows by its lever arm x this x the "
          "hold's "
          "age, degrees/s",
          0.0, 1000.0);
    s.add("tools.pose_anchor", &p.tools_pose_anchor,
          "... depth: the pose z tied to the plenoptic depth by an averaged offset; calibration: the pose z "
          "as the NIR calibration and the layout give it (no offset); auto: per tool, depth when its "
          "fixture file's layout_tolerance_mm is over 0.1 % of the layout's size (markers placed by hand), "
          "else calibration",
          {{"depth", PoseAnchor::kDepth},
           {"calibration", PoseAnchor::kCalibration},
           {"auto", PoseAnchor::kAuto}});
    s.add("tools.pose_offset_tau_s", &p.tools_pose_offset_tau_s,
          "... time constant of the depth - pose z offset (the "
          "mean of all until then), s (0: the last depth "
          "frame's)",
          0.0, 3600.0);
    s.add("tools.pose_smooth", &p.tools_pose_smooth,
          "... each marker's pose z through a two-model IMM before it "
          "is fused (smooth model and fusion.accel_mm_s2)");
    s.add("tools.pose_smooth_accel_mm_s2", &p.tools_pose_smooth_accel_mm_s2,
          "... the smooth model's acceleration "
          "noise, mm/s^2",
          0.001, 1e6);
    s.add("tools.pose_smooth_switch", &p.tools_pose_smooth_switch,
          "... probability of switching model per frame", 0.0001, 0.5);
    s.add("requests.enabled", &p.requests_enabled, "publish tracking/depth_requests around the markers");
    s.add("requests.radius_px", &p.requests_radius_px, "request radius, plenoptic virtual-image pixels", 1.0,
          2000.0);
    s.add("requests.max_regions", &p.requests_max_regions,
          "regions per marker along its ray (more would be "
          "needed: wider ones)",
          1, 64);
    s.add("requests.nominal_distance_mm", &p.nominal_distance_mm,
          "before any depth: request along the ray at "
          "this distance",
          1.0, 100000.0);
}

Status TrackOptions::validate() const {
    if (pipeline.depth_ring_outer_mm <= pipeline.depth_ring_inner_mm) {
        return Status::error("depth.ring_outer_mm must be > depth.ring_inner_mm");
    }
    if (pipeline.tracker.blob.gray_min > pipeline.tracker.blob.gray_max) {
        return Status::error("blob.gray_min must be <= blob.gray_max");
    }
    if (pipeline.tracker.blob.area_min_px > pipeline.tracker.blob.area_max_px) {
        return Status::error("blob.area_min_px must be <= blob.area_max_px");
    }
    return Status::ok();
}

void TrackOptions::add_arguments(ArgParser& args, std::vector<std::string>& a) {
    args.alias_for_key("--mode", "track.mode", &a, "MODE", "fused, hybrid, full_3d");
    args.alias_for_key("--init", "track.init", &a, "INIT", "auto, command");
    args.alias_for_key("--tools", "track.tool_file", &a, "FILE", "fixture definitions");
}

}  // namespace nirtrack::track
