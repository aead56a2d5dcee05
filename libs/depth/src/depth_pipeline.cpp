#include "nirtrack/depth/depth_pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/pixels.h"
#include "nirtrack/depth/depth_image.h"
#include "nirtrack/depth/lens_type_check.h"
#include "nirtrack/depth/virtual_depth.h"

namespace nirtrack::depth {

struct DepthPipeline::Camera {
    msg::PlenopticDescription description;
    std::unique_ptr<MicroLensGrid> grid;
    std::vector<Eigen::Vector2d> lens_virtual_px;  // at depth.scale = 1
};

namespace {

// The micro-image vignetting is estimated from the raw frames themselves
// (no flat-field image): on the first frame after a description, then every
// `kVignettingEvery` frames -- it is a property of the optics, not the scene.
constexpr int kVignettingEvery = 50;

bool same_camera(const msg::PlenopticDescription& a, const msg::PlenopticDescription& b) {
    return a.sensor_width_px() == b.sensor_width_px() && a.sensor_height_px() == b.sensor_height_px() &&
           a.mla_columns() == b.mla_columns() && a.mla_rows() == b.mla_rows() &&
           std::abs(a.micro_image_pitch_px() - b.micro_image_pitch_px()) < 1e-6 &&
           std::abs(a.mla_offset_x_px() - b.mla_offset_x_px()) < 1e-6 &&
           std::abs(a.mla_offset_y_px() - b.mla_offset_y_px()) < 1e-6;
}

}  // namespace

DepthPipeline::DepthPipeline(DepthOptions options, Counter counter, Gauge gauge, ErrorReport error)
    : o_(std::move(options)),
      counter_(std::move(counter)),
      gauge_(std::move(gauge)),
      error_(std::move(error)),
      // Averaging needs every frame of a still scene: the queue then holds as many as are averaged.
      queue_bound_(o_.average_still > 1 ? std::max(o_.queue, o_.average_still) : o_.queue),
      averager_(o_.average_still, o_.average_still_ratio) {
    o_.match.noise_auto = o_.noise_model == NoiseModel::kAuto;
    if (o_.noise_model == NoiseModel::kOff)
        log_info("pixel noise model: off (depth.noise.model); the matching cost is not corrected");
    if (o_.average_still > 1) {
        log_info("averaging still scenes: the mean of up to " + std::to_string(o_.average_still) +
                 " raw frames is matched (depth.average_still; for calibration, not for tracking)");
    }
}

DepthPipeline::~DepthPipeline() = default;

void DepthPipeline::set_description(const msg::PlenopticDescription& d, const std::string& from) {
    auto g = geometry_from_description(d);
    if (!g) {
        description_log_.log(LogLevel::kError,
                             g.message() + " (from " + from + "); previous description kept");
        error(g.message());
        count("description.rejected");
        return;
    }
    auto cam = std::make_shared<Camera>();
    cam->description = d;
    cam->grid = std::make_unique<MicroLensGrid>(*g, o_.max_ring_pitches, o_.match.smooth_pitches);
    for (const Lens& l : cam->grid->lenses()) {
        // Micro-image centre rays pass through the main-lens centre: their virtual pixel is
        // depth-independent.
        Eigen::Vector3d org, dir;
        g->pixel_ray(l.image_center_px, l.i, l.j, org, dir);
        cam->lens_virtual_px.emplace_back(d.virtual_fx_px() * dir.x() / dir.z() + d.virtual_cx_px(),
                                          d.virtual_fy_px() * dir.y() / dir.z() + d.virtual_cy_px());
    }
    log_info("camera description from " + from + ": " + std::to_string(g->sensor_width_px) + "x" +
             std::to_string(g->sensor_height_px) + ", " + std::to_string(cam->grid->lenses().size()) +
             " lenses");
    if (!has_metric_model(d)) {
        log_warn(
            "the description has no metric model (kind none): plenoptic/depth carries virtual depth only "
            "(depth_mm NaN) and plenoptic/points stays empty");
    } else if (const std::string w = search_range_warning(d, o_.match.v_min, o_.match.v_max); !w.empty()) {
        log_warn(w);
    }
    std::lock_guard<std::mutex> lock(mutex_);
    camera_ = std::move(cam);
    lens_types_checked_ = false;
}

Status DepthPipeline::start() {
    if (Status st = load_description_file(); !st) return st;
    // The matching parameters are final now (a Raytrix file may set the search range).
    engine_ = std::make_unique<DepthEngine>(o_.match, o_.threads, o_.backend);
    return Status::ok();
}

Status DepthPipeline::load_description_file() {
    if (o_.description_file.empty()) return Status::ok();
    auto f = DescriptionFile::load(o_.description_file, o_.raytrix);
    if (!f) return f.status();
    description_file_ = std::move(*f);
    for (const std::string& u : description_file_->unused()) {
        (u.find("NOT applied") != std::string::npos ? log_warn : log_info)(o_.description_file + ": " + u);
    }
    if (!description_file_->is_raytrix()) {
        auto d = description_file_->for_frame(0, 0);
        if (!d) return d.status();
        set_description(*d, o_.description_file);
        return Status::ok();
    }
    if (o_.range_from_description && description_file_->search_range()) {
        std::tie(o_.match.v_min, o_.match.v_max) = *description_file_->search_range();
        log_info("virtual depth search range " + std::to_string(o_.match.v_min) + ".." +
                 std::to_string(o_.match.v_max) + " from the lens types of " + o_.description_file +
                 " (match.range_from_description)");
    }
    if (o_.raytrix_sensor_width_px > 0) {
        // Pinned size: placed now; frames of another size (a region of interest) are rejected.
        auto d = description_file_->for_frame(static_cast<uint32_t>(o_.raytrix_sensor_width_px),
                                              static_cast<uint32_t>(o_.raytrix_sensor_height_px));
        if (!d) return d.status();
        set_description(*d, o_.description_file + " (" + description_file_->format() + ", placed on " +
                                std::to_string(o_.raytrix_sensor_width_px) + "x" +
                                std::to_string(o_.raytrix_sensor_height_px) +
                                " frames: depth.raytrix.sensor_*_px)");
    } else {
        log_info(
            o_.description_file + ": " + description_file_->format() +
            "; the grid is placed on the first raw frame's size (a Raytrix calibration is for the full "
            "sensor: pin it with depth.raytrix.sensor_width_px/height_px if the camera may send a region)");
    }
    return Status::ok();
}

void DepthPipeline::offer_description(const msg::PlenopticDescription& d) {
    std::lock_guard<std::mutex> lock(calibrated_mutex_);
    plain_ = d;
    if (calibrated_ && same_camera(*calibrated_, d)) return;  // the calibrated one stays in force
    {
        std::lock_guard<std::mutex> l2(pending_mutex_);
        pending_description_.emplace(d, "plenoptic/description");
    }
    wake_.notify_one();
}

void DepthPipeline::offer_calibrated(const msg::PlenopticDescription& d) {
    std::lock_guard<std::mutex> lock(calibrated_mutex_);
    std::shared_ptr<const Camera> cam;
    {
        std::lock_guard<std::mutex> l2(mutex_);
        cam = camera_;
    }
    const msg::PlenopticDescription* current = plain_ ? &*plain_ : (cam ? &cam->description : nullptr);
    if (current && !same_camera(*current, d)) {
        const std::string m =
            "calibration/plenoptic is for another camera (sensor or micro-lens grid differs); ignored";
        description_log_.log(LogLevel::kError, m);
        error(m);
        count("calibration.rejected");
        return;
    }
    calibrated_ = d;
    {
        std::lock_guard<std::mutex> l2(pending_mutex_);
        pending_description_.emplace(d, "calibration/plenoptic (metric model " +
                                            d.metric().kind().to_string() + ", fit RMS " +
                                            std::to_string(d.metric().fit_rms_mm()) + " mm)");
    }
    wake_.notify_one();
    count("calibration.accepted");
}

void DepthPipeline::set_requests(const msg::DepthRequest& r, int64_t now_ns) {
    std::lock_guard<std::mutex> lock(mutex_);
    requests_ = r;
    requests_at_ = now_ns;
}

void DepthPipeline::push_frame(const msg::Image& raw) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (static_cast<int>(queue_.size()) >= queue_bound_) {
        queue_.pop_front();
        count("frames.dropped");
    }
    queue_.push_back(raw);
    wake_.notify_one();
}

bool DepthPipeline::process_next(std::chrono::milliseconds wait, DepthFrameOutputs& out) {
    if (!engine_) {
        if (Status st = start(); !st) {
            error(st.message());
            return false;
        }
    }
    {
        std::optional<std::pair<msg::PlenopticDescription, std::string>> d;
        {
            std::lock_guard<std::mutex> lock(pending_mutex_);
            d.swap(pending_description_);
        }
        if (d) set_description(d->first, d->second);
    }
    msg::Image image;
    std::shared_ptr<const Camera> cam;
    std::optional<msg::DepthRequest> req;
    {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait_for(lock, wait, [&] { return !queue_.empty(); });
        if (queue_.empty()) return false;
        image = std::move(queue_.front());
        queue_.pop_front();
        cam = camera_;
        if (requests_ && realtime_ns() - requests_at_ < static_cast<int64_t>(o_.request_max_age_ms * 1e6))
            req = requests_;
    }
    const std::string what = "raw frame seq " + std::to_string(image.header().seq());
    if (!cam && description_file_ && description_file_->is_raytrix()) {
        auto d = description_file_->for_frame(image.width_px(), image.height_px());
        if (!d) {
            count("frames.rejected");
            frame_log_.log(LogLevel::kError, what + ": " + d.message());
            return false;
        }
        set_description(*d, o_.description_file + " (" + description_file_->format() + ", placed on " +
                                std::to_string(image.width_px()) + "x" + std::to_string(image.height_px()) +
                                " frames)");
        std::lock_guard<std::mutex> lock(mutex_);
        cam = camera_;
    }
    if (!cam) {
        count("frames.no_description");
        frame_log_.log(
            LogLevel::kWarn,
            what + ": no camera description yet (plenoptic/description or depth.description_file)");
        return false;
    }
    const auto& g = cam->grid->geometry();
    const std::string enc = image.encoding().to_string();
    const int bpp = enc == "mono8" ? 1 : enc == "mono16" ? 2 : 0;
    if (bpp == 0 || static_cast<int>(image.width_px()) != g.sensor_width_px ||
        static_cast<int>(image.height_px()) != g.sensor_height_px ||
        image.step_bytes() < image.width_px() * static_cast<uint32_t>(bpp) ||
        image.data().size() < static_cast<size_t>(image.step_bytes()) * image.height_px()) {
        count("frames.rejected");
        frame_log_.log(LogLevel::kWarn,
                       what + ": " + std::to_string(image.width_px()) + "x" +
                           std::to_string(image.height_px()) + " " + enc +
                           " does not match the description's " + std::to_string(g.sensor_width_px) + "x" +
                           std::to_string(g.sensor_height_px) + " sensor (or its data size)");
        return false;
    }
    RawView view{image.data().data(), static_cast<int>(image.width_px()), static_cast<int>(image.height_px()),
                 static_cast<int>(image.step_bytes())};
    if (bpp == 2) {
        mono8_.resize(static_cast<size_t>(view.width) * view.height);  // kept across frames
        mono16_high_byte(image.data().data(), view.width, view.height, image.step_bytes(), mono8_.data());
        view = {mono8_.data(), view.width, view.height, view.width};
    }
    // The sensor's noise at this frame's gain (depth.noise.* or the
    // description's): the still test and the description noise model.
    const PixelNoise sensor_noise = noise_from_sensor(
        o_.noise_override.dn_per_e() > 0 ? o_.noise_override : cam->description.sensor_noise(), image.gain(),
        bpp);
    if (o_.average_still > 1) {
        // The sensor's noise decides what still means; without it, the
        // noise estimated from the frame.
        PixelNoise n = sensor_noise;
        if (!n.valid) {
            if (still_noise_camera_ != cam) {
                still_noise_estimate_ = estimate_pixel_noise(view, *cam->grid);
                still_noise_camera_ = cam;
                log_info(
                    still_noise_estimate_.valid
                        ? "depth.average_still: no sensor noise in the description; estimated from the "
                          "frame: variance = " +
                              std::to_string(still_noise_estimate_.dn_per_e) + " DN + " +
                              std::to_string(still_noise_estimate_.floor_dn2) + " DN^2"
                        : "depth.average_still: no sensor noise in the description and none estimated (" +
                              still_noise_estimate_.why + "): frames are not averaged");
            }
            n = still_noise_estimate_;
        }
        const uint64_t restarts = averager_.restarts();
        view = averager_.add(view, n);
        gauge("average.frames_last", static_cast<uint64_t>(averager_.frames()));
        if (averager_.restarts() != restarts) {
            count("average.restarts");
            char line[200];
            std::snprintf(
                line, sizeof line,
                "%s: %.0f %% of the frame moved (over the frame %.1f times the noise's squared difference): "
                "the mean restarts there; median frames in the mean %d",
                what.c_str(), 100 * averager_.moved_share(), averager_.last_ratio(), averager_.frames());
            log_debug(line);
        }
        bool more = false;
        {
            std::lock_guard<std::mutex> lock(mutex_);
            more = !queue_.empty();
        }
        if (more) {
            // Only the latest frame is matched; the ones before it are in its mean.
            count("average.frames_only_averaged");
            return false;
        }
    }
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<uint8_t> selected;
    const bool targeted = o_.mode == DepthMode::kTargeted;
    if (targeted) {
        selected.assign(cam->grid->lenses().size(), 0);
        if (req) {
            for (size_t k = 0; k < selected.size(); ++k) {
                for (const auto& r : req->regions()) {
                    const double rad = r.radius_px() + o_.request_margin_px;
                    if ((cam->lens_virtual_px[k] - Eigen::Vector2d(r.u_px(), r.v_px())).squaredNorm() <=
                        rad * rad) {
                        selected[k] = 1;
                        break;
                    }
                }
            }
        }
    }
    if (cam != vignetting_camera_ || ++frames_since_vignetting_ >= kVignettingEvery) {
        vignetting_ = estimate_vignetting(view, *cam->grid);
        vignetting_camera_ = cam;
        frames_since_vignetting_ = 0;
    }
    if (o_.noise_model == NoiseModel::kDescription) engine_->set_noise_model(sensor_noise);
    const auto lenses = engine_->estimate(view, *cam->grid, vignetting_, targeted ? &selected : nullptr);
    if (const PixelNoise& n = engine_->noise();
        n.valid != noise_logged_.valid ||
        std::abs(n.dn_per_e - noise_logged_.dn_per_e) > 0.02 * noise_logged_.dn_per_e) {
        // When the model changes (a gain change, a new description, auto's first estimate).
        noise_logged_ = n;
        char line[200];
        std::snprintf(line, sizeof line, "pixel noise model (%s): variance = %.4g DN + %.3g DN^2",
                      to_string(o_.noise_model), n.dn_per_e, n.floor_dn2);
        log_info(n.valid ? std::string(line)
                         : "pixel noise model: none (" + n.why + "); the matching cost is not corrected");
    }
    bool check_lens_types_now = false;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!lens_types_checked_ && !targeted) check_lens_types_now = lens_types_checked_ = true;
    }
    if (check_lens_types_now) {
        // Once per description: are its lens types the ones that are sharp where the scene is?
        if (std::any_of(lenses.begin(), lenses.end(),
                        [](const LensDepth& l) { return std::isfinite(l.v); })) {
            bool consistent = true;
            const std::string line =
                check_lens_types(cam->description, view, *cam->grid, lenses, &consistent);
            if (consistent) {
                log_info(line);
            } else {
                log_warn(line);
                count("description.lens_types_inconsistent");
            }
        }
    }
    DepthProducts products;
    make_products(*cam->grid, lenses, view, vignetting_, cam->description, o_.scale, products);
    out.compute_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
    out.total_focus.reset();
    if (o_.total_focus && !targeted && frames_for_focus_++ % o_.total_focus_every == 0) {
        msg::Image focus;
        render_total_focus(*cam->grid, lenses, engine_->prepared(), cam->description, o_.total_focus_scale,
                           focus);
        focus.header().stamp_ns(image.header().stamp_ns());
        focus.header().seq(image.header().seq());
        focus.exposure_us(image.exposure_us());
        focus.gain(image.gain());
        focus.device_stamp_ns(image.device_stamp_ns());
        out.total_focus = std::move(focus);
    }
    out.image = std::move(products.image);
    out.points = std::move(products.points);
    out.image.header().stamp_ns(image.header().stamp_ns());
    out.image.source_seq(image.header().seq());
    out.image.compute_ns(out.compute_ns);
    out.image.targeted(targeted);
    out.points.header().stamp_ns(image.header().stamp_ns());
    out.points.source_seq(image.header().seq());
    count("frames.processed");
    gauge("lenses.valid_last", static_cast<uint64_t>(products.valid_lenses));
    if (engine_->backend() == "cuda")
        gauge("gpu.kernel_us_last", static_cast<uint64_t>(engine_->last_gpu_kernel_ms() * 1e3));
    return true;
}

}  // namespace nirtrack::depth
