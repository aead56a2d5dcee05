// The layout of the markers on no tool, learned from the depth frames.
//
// A tool's markers get a z in every NIR frame from the size of their known
// layout in the image (tool_fit.h, pnp_tool); markers glued to tissue have no
// layout file, so their z came from the 5 Hz, ~0.15 s late plenoptic depth
// alone, and a breathing or beating surface moved farther between two depth
// frames than any motion model could follow. Markers on one surface keep their
// arrangement while the surface moves (it deforms slowly next to how fast it
// moves), so that arrangement is learned here, as a tool's layout would be:
//
//   - each depth frame gives the 3D positions of the free markers it measured
//     (NIR frame, mm: the depth at the marker's centre at that exposure);
//   - the first such snapshot with enough markers is the layout (its points
//     about their centroid); each later one is fitted to it (a rigid fit,
//     geometry/rigid_fit.h), brought into the layout's frame, and averaged into
//     it over `tau_s` (each point the mean of its samples until that window is
//     full), so the layout follows a slow deformation and averages the depth's
//     noise (0.3-0.5 mm a frame) down;
//   - a point that a snapshot puts farther than `outlier_mm` from where the
//     others put it is not averaged in (an instrument's depth in front of the
//     marker); `restart_after` such snapshots in a row and the point starts
//     again from the latest (the tissue under it has moved).
//
// The layout's scale is the depth's (its points are depths times rays), so a
// pose of it in an NIR image has the depth's metric, not the NIR calibration's.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "nirtrack/tool/tool_definition.h"

namespace nirtrack::track {

struct FreeLayoutParams {
    double tau_s = 5.0;       // time constant of the average (a slow deformation is followed over it)
    int min_markers = 3;      // a snapshot fits the layout with at least this many of its points
    int min_samples = 3;      // a point is part of the layout (as_tool) after this many snapshots
    double outlier_mm = 2.0;  // a snapshot's point this far from its layout point is not averaged in
    int restart_after = 3;    // ... and after this many such snapshots in a row, starts again there
    double max_fit_rms_mm =
        1.5;  // a snapshot whose fit is worse (the markers are not on one surface): skipped
};

// What one snapshot did.
enum class FreeLayoutUpdate {
    kTooFew,    // fewer than min_markers points (or collinear): nothing changed
    kStarted,   // the layout (re)started from this snapshot
    kUpdated,   // fitted and averaged in
    kRejected,  // the fit was worse than max_fit_rms_mm: nothing changed
};

class FreeLayout {
public:
    explicit FreeLayout(FreeLayoutParams params = {}) : params_(params) {}

    // One depth frame's measured positions (NIR frame, mm) of the markers on
    // no tool at `stamp_ns`, by marker id. Stamps may come out of order.
    FreeLayoutUpdate add_snapshot(int64_t stamp_ns, const std::map<uint32_t, Eigen::Vector3d>& points);
    // Forgets the points of markers not in `alive` (ended tracks).
    void retain(const std::set<uint32_t>& alive);
    void clear() { points_.clear(); }

    // The layout as a tool definition (ids and points, layout frame), with
    // the points averaged from at least min_samples snapshots; nullopt with
    // fewer than 3 such points.
    std::optional<tool::ToolDefinition> as_tool(const std::string& name) const;
    bool contains(uint32_t id) const;  // one of as_tool's points
    size_t size() const { return points_.size(); }
    // RMS of the last fitted snapshot against the layout, mm.
    double last_fit_rms_mm() const { return last_fit_rms_mm_; }
    uint64_t outliers() const { return outliers_; }

private:
    struct Point {
        Eigen::Vector3d p{0, 0, 0};  // layout frame
        uint64_t samples = 0;
        int64_t stamp_ns = 0;  // of the newest sample
        int outlier_streak = 0;
    };
    FreeLayoutParams params_;
    std::map<uint32_t, Point> points_;
    double last_fit_rms_mm_ = 0;
    uint64_t outliers_ = 0;
};

}  // namespace nirtrack::track
