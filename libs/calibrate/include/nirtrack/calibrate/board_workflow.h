// The board workflow of nirtrack-calibrate, without DDS: a collection of
// checkerboard views from the NIR and plenoptic frames, and the solver that
// turns them into a calibration.
//
// BoardCollection takes frames from any thread (the service's readers) and
// works on them in step():
// - each camera keeps its own still, new views (intrinsics: the whole image
//   covered, which the other camera may not see);
// - a plenoptic total-focus frame is paired with the NIR frame of the same
//   exposure (the cameras are triggered together; stamps are exposure
//   middles, so the exposures must overlap by board.sync_tolerance_ms), and
//   the pair is kept when the board is still in the plenoptic frames around
//   it and new to the pairs (registration);
// - for the metric model, the depth frames of one still board pose are
//   grouped under that pose (the NIR corners when there is a NIR camera,
//   which need not see the whole board in the small plenoptic field);
// - NIR detections are cached by exposure stamp, so a frame is detected once.
// solve_board() then fits the intrinsics (Zhang), nir_T_plenoptic and the
// plenoptic metric model, and write_board_calibration() writes the files of
// a calibration version.
#pragma once

#include <chrono>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/calibrate/board.h"
#include "nirtrack/calibrate/extrinsics.h"
#include "nirtrack/calibrate/intrinsics.h"
#include "nirtrack/calibrate/options.h"
#include "nirtrack/calibrate/store.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/result.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"

namespace nirtrack::calibrate {

// What a collection tells the service around it (its status and the
// calibration/progress topic). The log lines it writes itself.
class BoardListener {
public:
    virtual ~BoardListener() = default;
    virtual void progress(const msg::CalibrationProgress&) {}
    virtual void frame_rejected() {}  // a malformed or resized image
    virtual void views(const std::string& /*key*/, uint64_t /*n*/) {
    }  // views.nir, views.plenoptic, views.pairs
};

// A depth frame as the metric model uses it.
struct DepthFrame {
    int64_t stamp_ns = 0;
    DepthGrid grid;  // its pointers are set where the frame is used
    std::vector<float> virtual_depth, confidence;
};

// One camera's side of the collection.
struct CameraViews {
    std::string name;
    std::optional<ViewCollector> collector;  // from its first frame on
    DetectOptions detect;                    // this camera's corner refinement
    BoardDetection previous;
    int width = 0, height = 0;
    uint64_t frames = 0, without_board = 0;
    std::string last_why;
};

// The depth frames of one still board pose, with its corners.
struct MetricView {
    std::vector<Eigen::Vector2d> nir_corners, plen_corners;
    std::vector<DepthFrame> depth;
};

class BoardCollection {
public:
    BoardCollection(const CalibrateOptions& o, LoadedCalibration current, BoardListener& listener);

    // Without the intrinsics step, the current calibration must have them.
    Status check() const;
    // Cameras, steps, views and board, for the log.
    std::string describe() const;

    // Inputs, from any thread.
    void add_nir(const msg::Image& im);
    void add_plenoptic(const msg::Image& im);
    void add_depth(const msg::DepthImage& d);  // malformed ones are counted, not kept
    void set_description(const msg::PlenopticDescription& d);

    // Works on the next plenoptic frame (with its NIR frame) or the newest
    // NIR frame; false when none was waiting. With the metric step it may
    // wait up to 0.5 s for the depth frame of a plenoptic frame's exposure.
    bool step();
    // Every camera and the pairs have what they need.
    bool done() const;

    // calibration/progress of every camera that has frames.
    void report(const std::string& workflow, const std::string& state,
                const std::map<std::string, double>& rms_px = {});

    const CalibrateOptions& options() const { return o_; }
    // What this collection is for (board.cameras, board.steps; registration needs both cameras).
    bool wants_nir() const { return want_nir_; }
    bool wants_plenoptic() const { return want_plen_; }
    bool does_intrinsics() const { return do_intr_; }
    bool does_registration() const { return do_reg_; }
    bool does_metric() const { return do_metric_; }
    const CameraViews& nir() const { return nir_; }
    const CameraViews& plenoptic() const { return plen_; }
    const std::vector<ViewPair>& pairs() const { return pairs_; }
    const std::vector<MetricView>& metric_views() const { return metric_views_; }
    std::optional<msg::PlenopticDescription> description() const;
    std::optional<CameraModel> current_camera(const std::string& name) const;
    uint64_t malformed_depth() const;

private:
    void publish_progress(const CameraViews& cam, const std::string& workflow, const std::string& state,
                          double rms);
    void init_camera(CameraViews& cam, const msg::Image& im);
    BoardDetection handle(CameraViews& cam, const msg::Image& im, bool* kept);
    void accepted_view(CameraViews& cam);
    BoardDetection detect_nir(const msg::Image& im, bool offer);
    void add_metric_frames(const msg::Image& p_frame, const std::optional<msg::Image>& n_sync,
                           const BoardDetection& pd);

    const CalibrateOptions& o_;
    LoadedCalibration current_;
    BoardListener& listener_;
    bool want_nir_, want_plen_, do_intr_, do_reg_, do_metric_;
    CollectOptions collect_;

    mutable std::mutex mutex_;             // guards what the inputs fill
    std::deque<msg::Image> nir_frames_;    // recent NIR frames (for the plenoptic frame of the same exposure)
    std::deque<msg::Image> plen_frames_;   // total-focus frames not yet processed
    std::deque<DepthFrame> depth_frames_;  // recent depth frames
    std::optional<msg::PlenopticDescription> description_;
    uint64_t malformed_depth_ = 0;

    CameraViews nir_, plen_;
    std::vector<ViewPair> pairs_;
    std::optional<ViewCollector> pair_views_;  // novelty of the simultaneous views (plenoptic corners)
    std::vector<MetricView> metric_views_;
    std::map<int64_t, BoardDetection> nir_detections_;  // recent NIR detections by exposure stamp
    int64_t last_nir_stamp_ = 0;
    std::chrono::steady_clock::time_point last_progress_;
    RateLimitedLog why_log_;
};

// A solved board workflow: what goes into the new version.
struct BoardCalibration {
    std::map<std::string, CameraModel> models;  // as used (the plenoptic one on the total-focus image)
    std::optional<CameraModel> nir_file;        // nir.yaml (intrinsics step)
    std::optional<CameraModel> plenoptic_file;  // plenoptic.yaml, on the description's full virtual grid
    std::optional<msg::Registration> nir_T_plenoptic;
    std::optional<msg::PlenopticDescription> plenoptic_description;  // with the fitted metric model
    std::map<std::string, std::string> quality;                      // the version's quality map
};

struct BoardSolution {
    std::optional<BoardCalibration> calibration;
    std::string failed_step, why;  // when there is none
};

// Solves what was collected. With metric.samples_file set, the metric
// model's samples are written there as CSV first (diagnosis, also when the
// fit then fails).
BoardSolution solve_board(const BoardCollection& c);

// The files of a solved board workflow in a calibration version's folder.
Status write_board_calibration(const BoardCalibration& cal, const std::string& dir);

}  // namespace nirtrack::calibrate
