// 2D marker tracking in the NIR image: identities, states and a motion model
// on top of the blob detector.
//
// Per marker a constant-velocity Kalman filter in image pixels predicts where
// to look; the search rectangle grows with the prediction's uncertainty. All
// blobs found in all rectangles are associated to all markers at once by a
// gated minimum-cost assignment on the Mahalanobis distance of the
// innovation (no greedy "nearest blob wins", so close markers do not swap); a
// hidden marker's blob far from where it went under, which only its grown gate
// reaches, must be about as large as the marker, and as bright where it has a
// blob of its own where it went under.
// A blob much smaller than the marker's running area is a partly hidden
// marker (a tool edge over it): still associated, but its centre is trusted
// less, so the motion model does not learn the edge's motion. A TRACKING
// marker left without a gated blob may take, in a second assignment among the
// blobs no marker took, one close to where it was last seen, which restarts
// its motion (never a neighbour's gated blob): a sudden stop
// or reversal (a robot turning at 50 mm/s and more moves a marker tens of
// pixels per frame, so the prediction overshoots by twice that). A marker that
// is not seen is OCCLUDED (position predicted with a fading velocity, blended
// with the motion of the markers seen near it -- markers on one tissue move
// together --, search grows, and blobs near where it was last seen are
// accepted too) for up to occluded_max_frames, then LOST: its velocity is
// dropped and it is searched in a box around the last place it was seen
// (vpDot2's re-search, moved with the markers seen near it), and it resumes,
// with its identity, when a blob appears there that no other marker claims. A
// marker seen in the last frame keeps its claim on a blob near where it was
// against a hidden marker whose grown gate reaches it. A marker that comes
// back reports its rivals: markers left without a blob that could have taken
// it as well (the pipeline decides who it is).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nirtrack/track/blob_detector.h"

namespace nirtrack::track {

enum class TrackState { kTracking, kOccluded, kLost };
const char* to_string(TrackState s);

struct Tracker2DParams {
    BlobParams blob;
    double gate_sigma = 4.0;           // association gate: Mahalanobis distance
    double search_sigma = 5.0;         // search rectangle half size, in innovation sigmas ...
    double search_min_half_px = 24.0;  // ... plus the blob radius, clamped to [min, max]
    double search_max_half_px = 160.0;
    double lost_search_half_px = 120.0;  // LOST: box around the last seen position
    int occluded_max_frames = 40;        // unseen frames before LOST (2 s at 20 Hz)
    double accel_px_s2 = 400.0;          // white-acceleration process noise (sigma), px/s^2
    double size_ratio_min = 0.3;         // size test against the marker's running area
    double size_ratio_max = 3.0;
    double size_ratio_min_hidden =
        0.1;  // ... for an OCCLUDED or LOST marker, where it went under: one coming out is small at first
    // A hidden marker with a blob of its own where it went under (no seen marker's) takes a blob
    // far from there (only its grown gate or LOST box reaches it) only if it looks like the marker:
    // its mean above its background at least this share of the marker's running one (a glint of
    // wet tissue is as large as a marker but far dimmer). 0: off.
    double far_contrast_ratio_min = 0.5;
    double partial_area_ratio = 0.8;  // smaller blobs are partly hidden: centre trusted less, area kept
    double occluded_velocity_decay =
        0.8;  // per unseen frame: a hidden marker's predicted motion fades out ...
    // ... unless markers are seen near it: then it moves as they do (their
    // motion in this frame, weighted by exp(-d^2 / 2 s^2) of their distance d;
    // markers on one tissue move together), blended with its own fading
    // motion (weight occluded_velocity_decay ^ frames unseen). 0: never.
    double neighbour_scale_px = 200.0;
    double min_separation_px = 8.0;      // auto-detect / add: not on top of a tracked marker
    double click_search_half_px = 40.0;  // add-at-pixel: search box around the click
    int max_markers = 256;
    // auto-detect: a blob whose signal above its background (area x (mean -
    // background)) is under this fraction of the strongest blob's is not
    // started. The markers are the dominant blobs; wet tissue's glints of
    // the excitation light are small and faint next to them (a few percent
    // of a marker's signal) but pass the gray and shape tests. 0: every blob.
    double auto_min_flux_ratio = 0.1;
};

// One marker's result for a frame.
struct MarkerObservation {
    uint32_t id = 0;
    TrackState state = TrackState::kTracking;
    bool measured = false;    // a blob was assigned in this frame
    bool partial = false;     // ... much smaller than the marker: partly hidden
    bool reacquired = false;  // ... after being OCCLUDED or LOST (motion restarts)
    // Back after a gap: the markers left without a blob in this frame that could have taken its
    // blob as well (their gate or search box holds it): who it is cannot be told from them by
    // where it is.
    std::vector<uint32_t> rivals;
    double u = 0, v = 0;                        // measured (or predicted) centre, distorted px
    double cov_xx = 0, cov_xy = 0, cov_yy = 0;  // of (u, v): measurement if measured, else prediction
    Blob blob;                                  // valid if measured
    uint32_t frames_unseen = 0;
};

class Tracker2D {
public:
    explicit Tracker2D(Tracker2DParams params = {});
    // Not copied or moved: its detector points at its own background model.
    Tracker2D(const Tracker2D&) = delete;
    Tracker2D& operator=(const Tracker2D&) = delete;

    // Tracks all markers in a frame with the given exposure stamp.
    std::vector<MarkerObservation> update(const ImageView8& image, int64_t stamp_ns);

    // Start a marker on the blob nearest (u, v) within click_search_half_px in
    // `image`; the new id, or an error text.
    struct AddResult {
        std::optional<uint32_t> id;
        std::string error;
    };
    AddResult add_at_pixel(const ImageView8& image, int64_t stamp_ns, double u, double v);
    // Starts a marker on every blob of the whole image that passes the tests,
    // is not a tracked marker and has at least auto_min_flux_ratio of the
    // strongest blob's signal; returns the new ids (ordered by row, then
    // column of the blob).
    std::vector<uint32_t> auto_detect(const ImageView8& image, int64_t stamp_ns);
    bool remove(uint32_t id);
    // Gives the tracks of the keys the ids of their values (who is who after
    // a re-identification: reidentify.h). A track that holds a value's id and
    // is not itself a key takes an id a key gave up. The ids must exist and the
    // values be distinct; nothing (and nothing changed) if not. Returns every
    // change made, old id -> new id.
    std::optional<std::map<uint32_t, uint32_t>> relabel(const std::map<uint32_t, uint32_t>& new_id_of);
    // Where a hidden marker is, from elsewhere (its tool's layout and the tool's
    // other markers): its prediction and last-seen place move to (u, v), with
    // that uncertainty, and its velocity is dropped. False if no such hidden marker.
    bool reseed(uint32_t id, double u, double v, double sigma_px);
    // Forgets every marker. The background model stays: the camera and the
    // scene behind the markers are the same, and a model that no longer fits
    // a blob's ring is not used (blob.background_model).
    void reset();

    size_t size() const { return markers_.size(); }
    const Tracker2DParams& params() const { return params_; }
    const DetectionStats& last_stats() const { return stats_; }

private:
    struct Track {
        uint32_t id = 0;
        TrackState state = TrackState::kTracking;
        Eigen::Vector4d x;  // u, v, du/dt, dv/dt (px, px/s)
        Eigen::Matrix4d P;
        double area = 0;      // running area, px
        double contrast = 0;  // running mean above the background, gray levels
        double radius_px = 5;
        double background_radius_px = 0;  // the last blob's (background model: not learned inside it)
        int blob = -1;                    // its blob in this frame's blobs_, or -1
        Eigen::Vector2d last_seen{0, 0};
        uint32_t frames_unseen = 0;
        bool follows_neighbours = false;  // hidden, moved by the markers seen near it (no fading)
    };
    void start_track(const Blob& blob);
    void learn_background(const ImageView8& image,
                          double dt);  // blob.background_model: after the frame's assignment
    // A hidden marker moves as the markers seen near it do (params.neighbour_scale_px).
    void follow_neighbours(double dt);
    bool near_tracked(double u, double v) const;
    std::vector<Track>::iterator find_track(uint32_t id);  // markers_.end() if none
    double reacquire_half(const Track& t) const;           // OCCLUDED: box around the last seen position
    double lost_half(const Track& t) const;                // LOST: vpDot2's re-search box

    Tracker2DParams params_;
    std::vector<Track> markers_;
    uint32_t next_id_ = 0;
    int64_t last_stamp_ns_ = 0;
    BlobDetector detector_;
    BackgroundModel background_;  // blob.background_model
    std::vector<BackgroundCircle> covered_;
    std::vector<Blob> blobs_;
    std::vector<char> seen_blob_;  // this frame's blobs a seen marker has where it was (update)
    // This frame's tracked markers: where each was, and how far it went (follow_neighbours).
    std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> moving_;
    DetectionStats stats_;
};

}  // namespace nirtrack::track
