// What nirtrack-depth does with each raw plenoptic frame, without DDS.
//
// - The camera description comes from depth.description_file (YAML at
//   once; a Raytrix XML placed on the first raw frame's size unless
//   depth.raytrix.sensor_*_px pins it), else from plenoptic/description.
//   A calibrated description (calibration/plenoptic: the same camera with
//   the fitted metric model) takes precedence once it arrives, if it is for
//   the same sensor and micro-lens grid; one for another camera is refused.
//   Descriptions are offered from any thread; the grid (a fraction of a
//   second to build) is made in the processing thread.
// - Raw frames wait in a bounded queue (the oldest is dropped). A frame is
//   checked against the description (size, encoding, data); Mono16 frames
//   are matched on their high bytes.
// - With depth.average_still, the mean of a still scene's frames is matched
//   (only the latest frame of those waiting).
// - Dense (every lens) or targeted (lenses near the tracker's requests,
//   while they are fresh); the micro-image vignetting is estimated from the
//   frames themselves, on the first frame of a description and every 50th.
// - The outputs: the organized depth image, the point cloud and, every
//   depth.total_focus_every-th dense frame, the total-focus image, all
//   stamped with the raw frame's exposure.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/common/log.h"
#include "nirtrack/common/result.h"
#include "nirtrack/depth/depth_engine.h"
#include "nirtrack/depth/description_source.h"
#include "nirtrack/depth/options.h"
#include "nirtrack/depth/pixel_noise.h"
#include "nirtrack/depth/still_average.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"

namespace nirtrack::depth {

// The products of one raw frame.
struct DepthFrameOutputs {
    msg::DepthImage image;
    msg::PointCloud points;
    std::optional<msg::Image> total_focus;
    int64_t compute_ns = 0;
};

class DepthPipeline {
public:
    using Counter = std::function<void(const std::string& name, uint64_t delta)>;
    using Gauge = std::function<void(const std::string& name, uint64_t value)>;  // a value now, not a count
    using ErrorReport = std::function<void(const std::string& message)>;         // the service's error state

    DepthPipeline(DepthOptions options, Counter counter = {}, Gauge gauge = {}, ErrorReport error = {});
    ~DepthPipeline();

    // Reads depth.description_file if set and makes the matching engine; an
    // error means the service cannot start. process_next() calls it if needed.
    Status start();
    // A description file is in use: the plenoptic/description topic is not needed.
    bool has_description_file() const { return description_file_.has_value(); }
    // The backend the engine runs on and why (after start()).
    std::string engine_note() const { return engine_ ? engine_->note() : std::string(); }

    // Inputs, from any thread.
    void offer_description(const msg::PlenopticDescription& d);  // plenoptic/description
    void offer_calibrated(const msg::PlenopticDescription& d);   // calibration/plenoptic
    void set_requests(const msg::DepthRequest& r, int64_t now_ns);
    void push_frame(const msg::Image& raw);

    // Waits up to `wait` for a raw frame and processes it. True when `out`
    // holds the products of one; false when none came, or the frame was
    // refused or only averaged (counted).
    bool process_next(std::chrono::milliseconds wait, DepthFrameOutputs& out);

private:
    struct Camera;
    void set_description(const msg::PlenopticDescription& d, const std::string& from);
    Status load_description_file();
    void count(const std::string& name, uint64_t delta = 1) const {
        if (counter_) counter_(name, delta);
    }
    void gauge(const std::string& name, uint64_t value) const {
        if (gauge_) gauge_(name, value);
    }
    void error(const std::string& message) const {
        if (error_) error_(message);
    }

    DepthOptions o_;
    Counter counter_;
    Gauge gauge_;
    ErrorReport error_;
    std::unique_ptr<DepthEngine> engine_;
    std::optional<DescriptionFile> description_file_;
    RateLimitedLog frame_log_, description_log_;

    mutable std::mutex mutex_;  // guards the queue, the camera and the requests
    std::condition_variable wake_;
    std::deque<msg::Image> queue_;
    int queue_bound_;
    std::shared_ptr<const Camera> camera_;
    bool lens_types_checked_ = false;  // the lens-type sharpness check, once per description
    std::optional<msg::DepthRequest> requests_;
    int64_t requests_at_ = 0;

    std::mutex pending_mutex_;  // descriptions waiting for the processing thread
    std::optional<std::pair<msg::PlenopticDescription, std::string>> pending_description_;
    std::mutex calibrated_mutex_;
    std::optional<msg::PlenopticDescription> calibrated_, plain_;

    // Processing thread only.
    StillAverager averager_;
    std::shared_ptr<const Camera> still_noise_camera_;  // the camera still_noise_estimate_ is for
    PixelNoise still_noise_estimate_;
    std::shared_ptr<const Camera> vignetting_camera_;
    Vignetting vignetting_;
    int frames_since_vignetting_ = 0;
    PixelNoise noise_logged_;     // the noise model last logged
    std::vector<uint8_t> mono8_;  // Mono16 frames: their high bytes
    uint64_t frames_for_focus_ = 0;
};

}  // namespace nirtrack::depth
