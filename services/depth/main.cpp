// nirtrack-depth (issue 6, first version, CPU): virtual depth from raw
// plenoptic frames (plenoptic/raw) by multi-baseline matching of the
// micro-images, metric depth with the camera description's model, and the
// organized depth image (plenoptic/depth) and point cloud (plenoptic/points),
// stamped with the raw frame's exposure. Dense (every lens) or targeted (only
// lenses near tracking/depth_requests). A bounded queue drops the oldest raw
// frame when the computation falls behind. Logic in depth_core.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>

#include "nirtrack/depth/depth_engine.h"
#include "nirtrack/depth/pixel_noise.h"
#include "nirtrack/depth/depth_image.h"
#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/depth/export.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/pixels.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"
#include "nirtrack/depth/description_source.h"
#include "nirtrack/depth/lens_type_check.h"
#include "nirtrack/depth/still_average.h"
#include "nirtrack/depth/virtual_depth.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::depth;

struct DepthOptions {
    std::string raw_topic = "plenoptic/raw";
    std::string description_file;
    bool use_calibration = true;
    std::string mode = "dense";
    double scale = 0.5;
    int threads = 2;
    int queue = 2;
    double max_ring = 1.8;
    std::string backend = "auto";
    bool total_focus = true;
    double total_focus_scale = 0.5;
    int total_focus_every = 5;
    double request_margin_px = 12.0;
    double request_max_age_ms = 1000.0;
    bool range_from_description = true;
    calibration::RaytrixCameraOptions raytrix;
    int raytrix_width = 0, raytrix_height = 0;
    MatchParams match;
    std::string noise_model = "off";
    msg::SensorNoise noise_override;  // dn_per_e > 0: replaces the description's
    int average_still = 1;
    double average_still_ratio = 2.0;

    void declare(ConfigSchema& s) {
        s.add("depth.raw_topic", &raw_topic, "raw plenoptic frames");
        s.add("depth.description_file", &description_file,
              "camera description: nirtrack YAML (keys = IDL PlenopticDescription fields) or a Raytrix RayCalibData XML; "
              "empty: the plenoptic/description topic");
        s.add("depth.raytrix.sensor_width_px", &raytrix_width, "Raytrix XML only: the frame size the calibration is for "
              "(its offsets are from the image centre); 0: the first raw frame's size", 0, 100000);
        s.add("depth.raytrix.sensor_height_px", &raytrix_height, "Raytrix XML only: see sensor_width_px", 0, 100000);
        s.add("depth.raytrix.pixel_size_mm", &raytrix.pixel_size_mm,
              "Raytrix XML only: sensor pixel size; with the three below a thin-lens metric model (0: virtual depth only)", 0.0, 1.0);
        s.add("depth.raytrix.main_lens_focal_mm", &raytrix.main_lens_focal_mm, "Raytrix XML only: main lens focal length F", 0.0, 10000.0);
        s.add("depth.raytrix.main_lens_to_mla_mm", &raytrix.main_lens_to_mla_mm, "Raytrix XML only: main lens to MLA distance D", 0.0, 10000.0);
        s.add("depth.raytrix.mla_to_sensor_mm", &raytrix.mla_to_sensor_mm, "Raytrix XML only: MLA to sensor distance B (d)", 0.0, 100.0);
        s.add("match.range_from_description", &range_from_description,
              "a description file with lens-type virtual-depth ranges (Raytrix XML) sets the search range to their union, "
              "replacing match.v_min/v_max");
        s.add("depth.calibration_topic", &use_calibration,
              "use the calibrated description from calibration/plenoptic (fitted metric model) when it is for this camera");
        s.add("depth.mode", &mode, "dense: every lens; targeted: only lenses near tracking/depth_requests", {"dense", "targeted"});
        s.add("depth.scale", &scale, "depth image size relative to the virtual image", 0.05, 1.0);
        s.add("depth.threads", &threads, "worker threads", 1, 64);
        s.add("depth.queue", &queue, "raw frames waiting at most (the oldest is dropped)", 1, 64);
        s.add("depth.backend", &backend, "matching backend: auto (CUDA when built and a device is present), cpu, cuda",
              {"auto", "cpu", "cuda"});
        s.add("depth.total_focus", &total_focus, "publish plenoptic/total_focus (dense mode only; mono8 on the virtual grid)");
        s.add("depth.total_focus_every", &total_focus_every, "total focus of every N-th raw frame (it costs about as much as the depth)", 1, 1000);
        s.add("depth.total_focus_scale", &total_focus_scale, "total-focus image size relative to the virtual image", 0.05, 1.0);
        s.add("depth.max_ring_pitches", &max_ring, "neighbours up to this many lens pitches away (multi-baseline)", 1.0, 4.0);
        s.add("depth.request_margin_px", &request_margin_px, "targeted: extra radius around each request, virtual px", 0.0, 1000.0);
        s.add("depth.request_max_age_ms", &request_max_age_ms, "targeted: requests older than this are ignored", 10.0, 60000.0);
        s.add("match.v_min", &match.v_min, "virtual depth search range: lowest; below the far end of the working range's (warned: estimates there are biased)", 1.01, 100.0);
        s.add("match.v_max", &match.v_max, "virtual depth search range: highest; above the near end of the working range's", 1.02, 1000.0);
        s.add("match.steps", &match.steps, "samples of 1/v over the range", 3, 1000);
        s.add("match.min_texture_dn", &match.min_texture_dn, "texture test: micro-image standard deviation, DN", 0.0, 255.0);
        s.add("match.min_confidence", &match.min_confidence, "estimates below this confidence are invalid", 0.0, 1.0);
        s.add("match.presmooth", &match.presmooth, "side weight of the [a, 1-2a, a] smoothing of each vignetting-corrected micro-image (0: none)", 0.0, 0.33);
        s.add("match.radius_fraction", &match.radius_fraction, "part of the usable micro-image radius matched (at most radius - 1 px)", 0.2, 1.0);
        s.add("match.min_overlap_px", &match.min_overlap_px, "a neighbour counts when both micro-images share this many pixels", 3, 10000);
        s.add("match.coarse_first_ring", &match.coarse_first_ring, "coarse sweep against the 6 first-ring neighbours only (fine sweep: all)");
        s.add("match.fixed_support", &match.fixed_support,
              "the fine sweep matches each neighbour over one set of pixels (its overlap at both ends of the sweep), "
              "so the window does not change within it (docs/depth.md)");
        s.add("match.edge_samples", &match.edge_samples,
              "the coarse sweep has one sample beyond each end of the range; only estimates refined outside it are dropped");
        s.add("match.median_filter", &match.median_filter, "median over each lens and its first ring, then the agreeing-neighbour mean");
        s.add("match.outlier_ratio", &match.outlier_ratio, "an estimate farther than this (relative) from its median is dropped", 0.0, 1.0);
        s.add("match.smooth_pitches", &match.smooth_pitches, "estimates this close (lens pitches) are averaged ...", 1.0, 6.0);
        s.add("match.smooth_ratio", &match.smooth_ratio, "... when within this (relative) of the median: no smoothing across depth edges", 0.0, 1.0);
        s.add("depth.noise.model", &noise_model,
              "pixel noise the fine sweep's cost is corrected for (docs/depth.md): off (the default: the correction "
              "lowers the dense depth's bias but makes each estimate noisier, and the tracker loses more than it gains), "
              "description (the camera description's sensor_noise at each frame's gain, or depth.noise.* below; none: no "
              "correction), auto (estimated from the frames; biased high on finely textured scenes)",
              {"description", "auto", "off"});
        s.add("match.noise_correction", &match.noise_correction,
              "with depth.noise.model on: share of the pixel noise's expected variance the fine sweep's cost removes (1: all; docs/depth.md)", 0.0, 1.0);
        s.add("depth.noise.dn_per_e", &noise_override.dn_per_e(),
              "with model description: the sensor's gain K in DN per electron at depth.noise.reference_gain (EMVA 1288 "
              "datasheet), replacing the description's; 0: the description's", 0.0, 1000.0);
        s.add("depth.noise.reference_gain", &noise_override.reference_gain(),
              "the gain (the frames' gain units, linear) depth.noise.dn_per_e is for", 0.0, 1e6);
        s.add("depth.noise.read_noise_e", &noise_override.read_noise_e(), "the sensor's dark noise, electrons rms", 0.0, 1e4);
        s.add("depth.average_still", &average_still,
              "while the scene is still, match the mean of up to this many raw frames (1: off, the default). For "
              "calibration (the metric model: the estimator's far-end bias grows with the pixel noise); never while "
              "tracking. Per 64 px block: where a frame differs from its mean by more than the pixel noise, the mean restarts "
              "(docs/depth.md)",
              1, 256);
        s.add("depth.average_still_ratio", &average_still_ratio,
              "with depth.average_still: a block is still while its mean squared difference from its mean is at most this "
              "many times the noise model's", 1.0, 100.0);
        s.add("match.smooth_sigmas", &match.smooth_sigmas,
              "... or within this many times the frame's single-lens noise (from neighbouring lenses), where that is larger", 0.0, 10.0);
    }
    Status validate() const {
        if (match.v_min >= match.v_max) return Status::error("match.v_min must be < match.v_max");
        const int optics = (raytrix.pixel_size_mm > 0) + (raytrix.main_lens_focal_mm > 0) + (raytrix.main_lens_to_mla_mm > 0) +
                           (raytrix.mla_to_sensor_mm > 0);
        if (optics != 0 && optics != 4) return Status::error("depth.raytrix.*: give all four of the main lens values, or none");
        if (noise_override.dn_per_e() > 0 && !(noise_override.reference_gain() > 0)) {
            return Status::error("depth.noise.dn_per_e needs depth.noise.reference_gain > 0");
        }
        if ((raytrix_width > 0) != (raytrix_height > 0)) {
            return Status::error("depth.raytrix.sensor_width_px and sensor_height_px: give both, or neither");
        }
        return Status::ok();
    }
};

DepthOptions g_options;


struct Camera {
    msg::PlenopticDescription description;
    std::unique_ptr<MicroLensGrid> grid;
    std::vector<Eigen::Vector2d> lens_virtual_px;  // at depth.scale = 1
};

// The micro-image vignetting is estimated from the raw frames themselves
// (no flat-field image): on the first frame after a description, then every
// `kVignettingEvery` frames -- it is a property of the optics, not the scene.
constexpr int kVignettingEvery = 50;

int run(ServiceContext& ctx) {
    DepthOptions o = g_options;
    StatusReporter& status = ctx.status;
    std::mutex mutex;
    std::condition_variable wake;
    std::shared_ptr<const Camera> camera;
    RateLimitedLog frame_log, description_log;
    bool lens_types_checked = false;  // the lens-type sharpness check, once per description

    auto set_description = [&](const msg::PlenopticDescription& d, const std::string& from) {
        auto g = geometry_from_description(d);
        if (!g) {
            description_log.log(LogLevel::kError, g.message() + " (from " + from + "); previous description kept");
            status.report_error(g.message());
            status.add_count("description.rejected");
            return;
        }
        auto cam = std::make_shared<Camera>();
        cam->description = d;
        cam->grid = std::make_unique<MicroLensGrid>(*g, o.max_ring, o.match.smooth_pitches);
        for (const Lens& l : cam->grid->lenses()) {
            // Micro-image centre rays pass through the main-lens centre: their virtual pixel is depth-independent.
            Eigen::Vector3d org, dir;
            g->pixel_ray(l.image_center_px, l.i, l.j, org, dir);
            cam->lens_virtual_px.emplace_back(d.virtual_fx_px() * dir.x() / dir.z() + d.virtual_cx_px(),
                                              d.virtual_fy_px() * dir.y() / dir.z() + d.virtual_cy_px());
        }
        log_info("camera description from " + from + ": " + std::to_string(g->sensor_width_px) + "x" +
                 std::to_string(g->sensor_height_px) + ", " + std::to_string(cam->grid->lenses().size()) + " lenses");
        if (!has_metric_model(d)) {
            log_warn("the description has no metric model (kind none): plenoptic/depth carries virtual depth only "
                     "(depth_mm NaN) and plenoptic/points stays empty");
        } else if (const std::string w = search_range_warning(d, o.match.v_min, o.match.v_max); !w.empty()) {
            log_warn(w);
        }
        std::lock_guard<std::mutex> lock(mutex);
        camera = std::move(cam);
        lens_types_checked = false;
    };
    // A description file: YAML is used at once; a Raytrix XML has no sensor
    // size and is placed on the first raw frame's.
    std::optional<DescriptionFile> description_file;
    if (!o.description_file.empty()) {
        auto f = DescriptionFile::load(o.description_file, o.raytrix);
        if (!f) return log_error(f.message()), 1;
        description_file = std::move(*f);
        for (const std::string& u : description_file->unused()) {
            (u.find("NOT applied") != std::string::npos ? log_warn : log_info)(o.description_file + ": " + u);
        }
        if (description_file->is_raytrix()) {
            if (o.range_from_description && description_file->search_range()) {
                std::tie(o.match.v_min, o.match.v_max) = *description_file->search_range();
                log_info("virtual depth search range " + std::to_string(o.match.v_min) + ".." + std::to_string(o.match.v_max) +
                         " from the lens types of " + o.description_file + " (match.range_from_description)");
            }
            if (o.raytrix_width > 0) {
                // Pinned size: placed now; frames of another size (a region of interest) are rejected.
                auto d = description_file->for_frame(static_cast<uint32_t>(o.raytrix_width), static_cast<uint32_t>(o.raytrix_height));
                if (!d) return log_error(d.message()), 1;
                set_description(*d, o.description_file + " (" + description_file->format() + ", placed on " +
                                        std::to_string(o.raytrix_width) + "x" + std::to_string(o.raytrix_height) +
                                        " frames: depth.raytrix.sensor_*_px)");
            } else {
                log_info(o.description_file + ": " + description_file->format() +
                         "; the grid is placed on the first raw frame's size (a Raytrix calibration is for the full "
                         "sensor: pin it with depth.raytrix.sensor_width_px/height_px if the camera may send a region)");
            }
        } else {
            auto d = description_file->for_frame(0, 0);
            if (!d) return log_error(d.message()), 1;
            set_description(*d, o.description_file);
        }
    }

    auto depth_writer = Writer<msg::DepthImage>::create(ctx.participant, "plenoptic/depth", QosClass::kStream);
    auto points_writer = Writer<msg::PointCloud>::create(ctx.participant, "plenoptic/points", QosClass::kStream);
    auto focus_writer = Writer<msg::Image>::create(ctx.participant, "plenoptic/total_focus", QosClass::kStream);
    if (!depth_writer || !points_writer || !focus_writer) return log_error("cannot create the depth writers"), 1;
    o.match.noise_auto = o.noise_model == "auto";
    DepthEngine engine(o.match, o.threads, o.backend);
    if (o.noise_model == "off") log_info("pixel noise model: off (depth.noise.model); the matching cost is not corrected");
    log_info("depth backend: " + engine.note());

    std::deque<msg::Image> queue;
    // Averaging needs every frame of a still scene: the queue then holds as many as are averaged.
    const int queue_bound = o.average_still > 1 ? std::max(o.queue, o.average_still) : o.queue;
    StillAverager averager(o.average_still, o.average_still_ratio);
    std::shared_ptr<const Camera> still_noise_camera;  // the camera still_noise_estimate is for
    PixelNoise still_noise_estimate;
    if (o.average_still > 1) {
        log_info("averaging still scenes: the mean of up to " + std::to_string(o.average_still) +
                 " raw frames is matched (depth.average_still; for calibration, not for tracking)");
    }
    std::optional<msg::DepthRequest> requests;
    int64_t requests_at = 0;
    auto raw_reader = Reader<msg::Image>::create(ctx.participant, o.raw_topic, QosClass::kStream,
                                                 [&](const msg::Image& image, const SampleMeta&) {
                                                     std::lock_guard<std::mutex> lock(mutex);
                                                     if (static_cast<int>(queue.size()) >= queue_bound) {
                                                         queue.pop_front();
                                                         status.add_count("frames.dropped");
                                                     }
                                                     queue.push_back(image);
                                                     wake.notify_one();
                                                 });
    // Descriptions arrive in DDS callbacks; the grid (a fraction of a second
    // to build) is made in the processing thread, never in a listener.
    std::mutex pending_mutex;
    std::optional<std::pair<msg::PlenopticDescription, std::string>> pending_description;
    auto queue_description = [&](const msg::PlenopticDescription& d, const std::string& from) {
        {
            std::lock_guard<std::mutex> lock(pending_mutex);
            pending_description.emplace(d, from);
        }
        wake.notify_one();
    };
    // The camera's own description (plenoptic/description), and the
    // calibrated one (calibration/plenoptic: the same camera with the fitted
    // metric model), which takes precedence once it arrives -- if it is for
    // the same sensor and micro-lens grid.
    std::unique_ptr<Reader<msg::PlenopticDescription>> description_reader, calibrated_reader;
    std::mutex calibrated_mutex;
    std::optional<msg::PlenopticDescription> calibrated, plain;
    auto same_camera = [](const msg::PlenopticDescription& a, const msg::PlenopticDescription& b) {
        return a.sensor_width_px() == b.sensor_width_px() && a.sensor_height_px() == b.sensor_height_px() &&
               a.mla_columns() == b.mla_columns() && a.mla_rows() == b.mla_rows() &&
               std::abs(a.micro_image_pitch_px() - b.micro_image_pitch_px()) < 1e-6 &&
               std::abs(a.mla_offset_x_px() - b.mla_offset_x_px()) < 1e-6 && std::abs(a.mla_offset_y_px() - b.mla_offset_y_px()) < 1e-6;
    };
    if (!description_file) {
        auto r = Reader<msg::PlenopticDescription>::create(
            ctx.participant, "plenoptic/description", QosClass::kState, [&](const msg::PlenopticDescription& d, const SampleMeta&) {
                std::lock_guard<std::mutex> lock(calibrated_mutex);
                plain = d;
                if (calibrated && same_camera(*calibrated, d)) return;  // the calibrated one stays in force
                queue_description(d, "plenoptic/description");
            });
        if (!r) return log_error(r.message()), 1;
        description_reader = std::move(*r);
    }
    if (o.use_calibration) {
        auto r = Reader<msg::PlenopticDescription>::create(
            ctx.participant, "calibration/plenoptic", QosClass::kState, [&](const msg::PlenopticDescription& d, const SampleMeta&) {
                std::lock_guard<std::mutex> lock(calibrated_mutex);
                std::shared_ptr<const Camera> cam;
                {
                    std::lock_guard<std::mutex> l2(mutex);
                    cam = camera;
                }
                const msg::PlenopticDescription* current = plain ? &*plain : (cam ? &cam->description : nullptr);
                if (current && !same_camera(*current, d)) {
                    const std::string m = "calibration/plenoptic is for another camera (sensor or micro-lens grid differs); ignored";
                    description_log.log(LogLevel::kError, m);
                    status.report_error(m);
                    status.add_count("calibration.rejected");
                    return;
                }
                calibrated = d;
                queue_description(d, "calibration/plenoptic (metric model " + d.metric().kind().to_string() + ", fit RMS " +
                                         std::to_string(d.metric().fit_rms_mm()) + " mm)");
                status.add_count("calibration.accepted");
            });
        if (!r) return log_error(r.message()), 1;
        calibrated_reader = std::move(*r);
    }
    auto request_reader = Reader<msg::DepthRequest>::create(ctx.participant, "tracking/depth_requests", QosClass::kTelemetry,
                                                            [&](const msg::DepthRequest& r, const SampleMeta&) {
                                                                std::lock_guard<std::mutex> lock(mutex);
                                                                requests = r;
                                                                requests_at = realtime_ns();
                                                            });
    if (!raw_reader || !request_reader) return log_error("cannot create the depth readers"), 1;
    status.set_state(msg::SERVICE_RUNNING);
    log_info("depth from " + o.raw_topic + " (" + o.mode + ", scale " + std::to_string(o.scale) + ", " +
             std::to_string(o.threads) + " threads)");

    std::shared_ptr<const Camera> vignetting_camera;
    Vignetting vig;
    int frames_since_vignetting = 0;
    PixelNoise noise_logged;  // the noise model last logged
    std::vector<uint8_t> mono8;  // Mono16 frames: their high bytes
    uint64_t frames_for_focus = 0;
    while (!stop_requested()) {
        {
            std::optional<std::pair<msg::PlenopticDescription, std::string>> d;
            {
                std::lock_guard<std::mutex> lock(pending_mutex);
                d.swap(pending_description);
            }
            if (d) set_description(d->first, d->second);
        }
        msg::Image image;
        std::shared_ptr<const Camera> cam;
        std::optional<msg::DepthRequest> req;
        {
            std::unique_lock<std::mutex> lock(mutex);
            wake.wait_for(lock, std::chrono::milliseconds(200), [&] { return !queue.empty(); });
            if (queue.empty()) continue;
            image = std::move(queue.front());
            queue.pop_front();
            cam = camera;
            if (requests && realtime_ns() - requests_at < static_cast<int64_t>(o.request_max_age_ms * 1e6)) req = requests;
        }
        const std::string what = "raw frame seq " + std::to_string(image.header().seq());
        if (!cam && description_file && description_file->is_raytrix()) {
            auto d = description_file->for_frame(image.width_px(), image.height_px());
            if (!d) {
                status.add_count("frames.rejected");
                frame_log.log(LogLevel::kError, what + ": " + d.message());
                continue;
            }
            set_description(*d, o.description_file + " (" + description_file->format() + ", placed on " +
                                    std::to_string(image.width_px()) + "x" + std::to_string(image.height_px()) + " frames)");
            std::lock_guard<std::mutex> lock(mutex);
            cam = camera;
        }
        if (!cam) {
            status.add_count("frames.no_description");
            frame_log.log(LogLevel::kWarn, what + ": no camera description yet (plenoptic/description or depth.description_file)");
            continue;
        }
        const auto& g = cam->grid->geometry();
        const std::string enc = image.encoding().to_string();
        const int bpp = enc == "mono8" ? 1 : enc == "mono16" ? 2 : 0;
        if (bpp == 0 || static_cast<int>(image.width_px()) != g.sensor_width_px ||
            static_cast<int>(image.height_px()) != g.sensor_height_px ||
            image.step_bytes() < image.width_px() * static_cast<uint32_t>(bpp) ||
            image.data().size() < static_cast<size_t>(image.step_bytes()) * image.height_px()) {
            status.add_count("frames.rejected");
            frame_log.log(LogLevel::kWarn, what + ": " + std::to_string(image.width_px()) + "x" + std::to_string(image.height_px()) +
                                               " " + enc + " does not match the description's " +
                                               std::to_string(g.sensor_width_px) + "x" + std::to_string(g.sensor_height_px) +
                                               " sensor (or its data size)");
            continue;
        }
        RawView view{image.data().data(), static_cast<int>(image.width_px()), static_cast<int>(image.height_px()),
                     static_cast<int>(image.step_bytes())};
        if (bpp == 2) {
            mono8.resize(static_cast<size_t>(view.width) * view.height);  // kept across frames
            mono16_high_byte(image.data().data(), view.width, view.height, image.step_bytes(), mono8.data());
            view = {mono8.data(), view.width, view.height, view.width};
        }
        // The sensor's noise at this frame's gain (depth.noise.* or the
        // description's): the still test and the description noise model.
        const PixelNoise sensor_noise = noise_from_sensor(
            o.noise_override.dn_per_e() > 0 ? o.noise_override : cam->description.sensor_noise(), image.gain(), bpp);
        if (o.average_still > 1) {
            // The sensor's noise decides what still means; without it, the
            // noise estimated from the frame.
            PixelNoise n = sensor_noise;
            if (!n.valid) {
                if (still_noise_camera != cam) {
                    still_noise_estimate = estimate_pixel_noise(view, *cam->grid);
                    still_noise_camera = cam;
                    log_info(still_noise_estimate.valid
                                 ? "depth.average_still: no sensor noise in the description; estimated from the frame: variance = " +
                                       std::to_string(still_noise_estimate.dn_per_e) + " DN + " +
                                       std::to_string(still_noise_estimate.floor_dn2) + " DN^2"
                                 : "depth.average_still: no sensor noise in the description and none estimated (" +
                                       still_noise_estimate.why + "): frames are not averaged");
                }
                n = still_noise_estimate;
            }
            const uint64_t restarts = averager.restarts();
            view = averager.add(view, n);
            status.set_count("average.frames_last", static_cast<uint64_t>(averager.frames()));
            if (averager.restarts() != restarts) {
                status.add_count("average.restarts");
                char line[200];
                std::snprintf(line, sizeof line,
                              "%s: %.0f %% of the frame moved (over the frame %.1f times the noise's squared difference): "
                              "the mean restarts there; median frames in the mean %d",
                              what.c_str(), 100 * averager.moved_share(), averager.last_ratio(), averager.frames());
                log_debug(line);
            }
            bool more = false;
            {
                std::lock_guard<std::mutex> lock(mutex);
                more = !queue.empty();
            }
            if (more) {
                // Only the latest frame is matched; the ones before it are in its mean.
                status.add_count("average.frames_only_averaged");
                continue;
            }
        }
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<uint8_t> selected;
        const bool targeted = o.mode == "targeted";
        if (targeted) {
            selected.assign(cam->grid->lenses().size(), 0);
            if (req) {
                for (size_t k = 0; k < selected.size(); ++k) {
                    for (const auto& r : req->regions()) {
                        const double rad = r.radius_px() + o.request_margin_px;
                        if ((cam->lens_virtual_px[k] - Eigen::Vector2d(r.u_px(), r.v_px())).squaredNorm() <= rad * rad) {
                            selected[k] = 1;
                            break;
                        }
                    }
                }
            }
        }
        if (cam != vignetting_camera || ++frames_since_vignetting >= kVignettingEvery) {
            vig = estimate_vignetting(view, *cam->grid);
            vignetting_camera = cam;
            frames_since_vignetting = 0;
        }
        if (o.noise_model == "description") engine.set_noise_model(sensor_noise);
        const auto lenses = engine.estimate(view, *cam->grid, vig, targeted ? &selected : nullptr);
        if (const PixelNoise& n = engine.noise(); n.valid != noise_logged.valid ||
                                                  std::abs(n.dn_per_e - noise_logged.dn_per_e) > 0.02 * noise_logged.dn_per_e) {
            // When the model changes (a gain change, a new description, auto's first estimate).
            noise_logged = n;
            char line[200];
            std::snprintf(line, sizeof line, "pixel noise model (%s): variance = %.4g DN + %.3g DN^2", o.noise_model.c_str(),
                          n.dn_per_e, n.floor_dn2);
            log_info(n.valid ? std::string(line) : "pixel noise model: none (" + n.why + "); the matching cost is not corrected");
        }
        if (!lens_types_checked && !targeted) {
            // Once per description: are its lens types the ones that are sharp where the scene is?
            lens_types_checked = true;
            if (std::any_of(lenses.begin(), lenses.end(), [](const LensDepth& l) { return std::isfinite(l.v); })) {
                bool consistent = true;
                const std::string line = check_lens_types(cam->description, view, *cam->grid, lenses, &consistent);
                if (consistent) {
                    log_info(line);
                } else {
                    log_warn(line);
                    status.add_count("description.lens_types_inconsistent");
                }
            }
        }
        DepthProducts out;
        make_products(*cam->grid, lenses, view, vig, cam->description, o.scale, out);
        const int64_t compute = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
        if (o.total_focus && !targeted && frames_for_focus++ % o.total_focus_every == 0) {
            msg::Image focus;
            render_total_focus(*cam->grid, lenses, engine.prepared(), cam->description, o.total_focus_scale, focus);
            focus.header().stamp_ns(image.header().stamp_ns());
            focus.header().seq(image.header().seq());
            focus.exposure_us(image.exposure_us());
            focus.gain(image.gain());
            focus.device_stamp_ns(image.device_stamp_ns());
            (*focus_writer)->write(focus);
        }
        out.image.header().stamp_ns(image.header().stamp_ns());
        out.image.source_seq(image.header().seq());
        out.image.compute_ns(compute);
        out.image.targeted(targeted);
        out.points.header().stamp_ns(image.header().stamp_ns());
        out.points.source_seq(image.header().seq());
        (*depth_writer)->write(out.image);
        (*points_writer)->write(out.points);
        status.add_count("frames.processed");
        status.set_count("lenses.valid_last", static_cast<uint64_t>(out.valid_lenses));
        if (engine.backend() == "cuda") status.set_count("gpu.kernel_us_last", static_cast<uint64_t>(engine.last_gpu_kernel_ms() * 1e3));
        status.record_latency_ns(compute);
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-depth";
    def.summary =
        "The plenoptic depth service: virtual depth of every micro-lens by multi-baseline matching of raw\n"
        "micro-images (CPU or CUDA backend), metric depth with the camera description's model, an organized\n"
        "depth image (plenoptic/depth), a point cloud (plenoptic/points) and a total-focus image\n"
        "(plenoptic/total_focus) per raw frame, stamped with its exposure. Dense or targeted (only near\n"
        "tracking/depth_requests).\n"
        "  nirtrack-depth export --raw FILE --description FILE --out FILE.pcd|.ply   writes a point cloud (PCL),\n"
        "  and optionally depth and confidence maps (PNG); the description is YAML or a Raytrix RayCalibData XML.\n"
        "See docs/depth.md.";
    def.declare = [](ConfigSchema& s) { g_options.declare(s); };
    def.validate = [] { return g_options.validate(); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& a) {
        args.alias_for_key("--mode", "depth.mode", &a, "MODE", "dense, targeted");
        args.alias_for_key("--description", "depth.description_file", &a, "FILE", "camera description YAML or Raytrix XML");
    };
    def.run = run;
    if (argc >= 2 && std::string(argv[1]) == "export") return nirtrack::depth::run_export(argc - 1, argv + 1);
    return run_service(argc, argv, def);
}
