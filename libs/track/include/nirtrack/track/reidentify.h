// Who is who on a tool after its markers reappear: the 2D tracker gives a
// reappearing blob to whichever hidden marker was searched near it, which
// during fast motion (a heart beat moves a marker tens of pixels per frame)
// may be a neighbour. The tool's layout, seen in its last pose, fixes it.
//
// Each layout slot's centre in the image is predicted from the tool's last
// pose (normalised image coordinates, x/z and y/z). The markers whose identity
// is confirmed (tracked without a gap since a check) give the tool's image
// motion since that pose: their mean offset from their slots. The unconfirmed
// markers are then assigned to the remaining slots by minimum total squared
// distance (assignment.h). A marker within `gate` of its slot is confirmed
// with that slot's id; one farther from every free slot stays unconfirmed (a
// candidate: its identity is not known). Without any confirmed marker, every
// placement of the seen markers on distinct slots is tried with its own best
// translation, and one is taken only if it alone fits within the gate: two
// markers of a square's row fit its other row too, and stay candidates. With
// more than 8 slots (too many placements to try: a patch of many free markers)
// the translation is voted for instead: the one that puts every seen marker
// (3 at least) within the gate of a slot, if no translation farther than the
// gate from it does as well (a repeating grid fits a row over unless all of
// it is seen).
//
// Only translation is modelled between the last pose and now, so a tool that
// turns by more than about (gate / marker spacing) radians between its last
// pose and the check is left unconfirmed, never relabelled.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <set>
#include <vector>

namespace nirtrack::track {

struct LayoutSlot {
    uint32_t id = 0;            // the marker id the layout gives this slot
    Eigen::Vector2d predicted;  // its centre in the tool's last pose (normalised coordinates)
};

struct ReidentifyResult {
    bool checked = false;                  // enough was measured to check
    std::map<uint32_t, uint32_t> relabel;  // tracker id -> the id its blob really is (only changes)
    std::set<uint32_t> confirmed;          // tracker ids (before relabelling) whose identity is now known
    // The tool's image motion since its last pose, when the check (or, with
    // nothing to check, the confirmed markers) found it: a hidden marker of
    // slot k is at slots[k].predicted + offset.
    bool offset_known = false;
    Eigen::Vector2d offset = Eigen::Vector2d::Zero();
};

// measured: tracker id -> measured centre (normalised) of the tool's markers seen in this frame;
// unconfirmed: which of them are not confirmed; gate: the largest distance from a slot (normalised).
// predicted_offset, if given, is the tool's image motion predicted from a
// frame just before (its offset and rate then): used as the anchor when no
// seen marker is confirmed.
ReidentifyResult reidentify_on_layout(const std::vector<LayoutSlot>& slots,
                                      const std::map<uint32_t, Eigen::Vector2d>& measured,
                                      const std::set<uint32_t>& unconfirmed, double gate,
                                      const Eigen::Vector2d* predicted_offset = nullptr);

}  // namespace nirtrack::track
