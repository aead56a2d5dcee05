#include "nirtrack/track/reidentify.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include "nirtrack/track/assignment.h"

namespace nirtrack::track {

namespace {

// No confirmed marker: every way of placing the seen markers on distinct slots
// is tried, each with the translation that fits it best (the mean offset).
// The placement is taken only if it fits within the gate and no other does:
// two markers of a square's row fit its other row as well, and stay
// candidates; three fit one place only.
ReidentifyResult placement_without_anchor(const std::vector<LayoutSlot>& slots,
                                          const std::map<uint32_t, Eigen::Vector2d>& measured,
                                          const std::vector<uint32_t>& open, double gate) {
    ReidentifyResult r;
    const size_t k = open.size();
    if (k < 2 || k > slots.size() || slots.size() > 8)
        return r;  // one point fits anywhere; 8! is the most we try
    r.checked = true;
    std::vector<size_t> pick(k), best_pick;
    std::vector<char> used(slots.size(), 0);
    double best = 1e300, second = 1e300;
    std::function<void(size_t)> place = [&](size_t i) {
        if (i == k) {
            Eigen::Vector2d offset = Eigen::Vector2d::Zero();
            for (size_t a = 0; a < k; ++a) offset += measured.at(open[a]) - slots[pick[a]].predicted;
            offset /= static_cast<double>(k);
            double worst = 0;
            for (size_t a = 0; a < k; ++a) {
                worst = std::max(worst, (measured.at(open[a]) - slots[pick[a]].predicted - offset).norm());
            }
            if (worst < best) {
                second = best;
                best = worst;
                best_pick = pick;
            } else if (worst < second) {
                second = worst;
            }
            return;
        }
        for (size_t j = 0; j < slots.size(); ++j) {
            if (used[j]) continue;
            used[j] = 1;
            pick[i] = j;
            place(i + 1);
            used[j] = 0;
        }
    };
    place(0);
    if (best > gate || second <= gate) return r;  // nothing fits, or more than one placement does
    r.offset_known = true;
    r.offset = Eigen::Vector2d::Zero();
    for (size_t a = 0; a < k; ++a) r.offset += measured.at(open[a]) - slots[best_pick[a]].predicted;
    r.offset /= static_cast<double>(k);
    for (size_t a = 0; a < k; ++a) {
        const uint32_t truly = slots[best_pick[a]].id;
        r.confirmed.insert(open[a]);
        if (truly != open[a]) r.relabel[open[a]] = truly;
    }
    return r;
}

// No confirmed marker on a layout too large to try every placement (more than
// 8 slots: a patch of many free markers under one fold): the translation that
// puts the most seen markers within the gate of a slot, from every seen
// marker on every slot; taken only if it places every seen marker (3 at
// least) and no translation farther than the gate from it places as many.
std::optional<Eigen::Vector2d> voted_offset(const std::vector<LayoutSlot>& slots,
                                            const std::map<uint32_t, Eigen::Vector2d>& measured,
                                            const std::vector<uint32_t>& open, double gate) {
    if (open.size() < 3 || !(gate > 0)) return std::nullopt;
    // Slots in cells of the gate's size: a point's near slots are in its cell and the 8 around.
    const auto cell = [&](const Eigen::Vector2d& p) {
        return std::make_pair(static_cast<int64_t>(std::floor(p.x() / gate)),
                              static_cast<int64_t>(std::floor(p.y() / gate)));
    };
    std::map<std::pair<int64_t, int64_t>, std::vector<size_t>> grid;
    for (size_t j = 0; j < slots.size(); ++j) grid[cell(slots[j].predicted)].push_back(j);
    const auto near_slot = [&](const Eigen::Vector2d& p) {
        const auto [cx, cy] = cell(p);
        for (int64_t dx = -1; dx <= 1; ++dx) {
            for (int64_t dy = -1; dy <= 1; ++dy) {
                const auto it = grid.find({cx + dx, cy + dy});
                if (it == grid.end()) continue;
                for (const size_t j : it->second) {
                    if ((slots[j].predicted - p).norm() <= gate) return true;
                }
            }
        }
        return false;
    };
    size_t best = 0, rival = 0;
    Eigen::Vector2d best_offset = Eigen::Vector2d::Zero();
    std::vector<std::pair<Eigen::Vector2d, size_t>> tried;
    for (const uint32_t a : open) {
        for (const LayoutSlot& sl : slots) {
            const Eigen::Vector2d o = measured.at(a) - sl.predicted;
            size_t inliers = 0;
            for (const uint32_t b : open) inliers += near_slot(measured.at(b) - o);
            tried.emplace_back(o, inliers);
            if (inliers > best) {
                best = inliers;
                best_offset = o;
            }
        }
    }
    for (const auto& [o, inliers] : tried) {
        if ((o - best_offset).norm() > gate) rival = std::max(rival, inliers);
    }
    if (best < open.size() || rival >= best) return std::nullopt;
    return best_offset;
}

}  // namespace

ReidentifyResult reidentify_on_layout(const std::vector<LayoutSlot>& slots,
                                      const std::map<uint32_t, Eigen::Vector2d>& measured,
                                      const std::set<uint32_t>& unconfirmed, double gate,
                                      const Eigen::Vector2d* predicted_offset) {
    ReidentifyResult r;
    std::map<uint32_t, size_t> slot_of;  // layout id -> slot index
    for (size_t k = 0; k < slots.size(); ++k) slot_of[slots[k].id] = k;
    // The image motion since the last pose, from the confirmed markers.
    Eigen::Vector2d offset = Eigen::Vector2d::Zero();
    int n = 0;
    std::vector<char> held(slots.size(), 0);  // a confirmed, measured marker sits there
    std::vector<uint32_t> open;               // the unconfirmed measured markers
    for (const auto& [id, uv] : measured) {
        const auto s = slot_of.find(id);
        if (s == slot_of.end()) continue;  // not one of the tool's
        if (unconfirmed.count(id)) {
            open.push_back(id);
            continue;
        }
        offset += uv - slots[s->second].predicted;
        held[s->second] = 1;
        ++n;
    }
    if (open.empty()) {  // nothing to check: the confirmed markers still give the tool's motion
        r.offset_known = n > 0;
        if (n > 0) r.offset = offset / n;
        return r;
    }
    if (n > 0) {
        offset /= n;
    } else if (predicted_offset != nullptr) {
        offset = *predicted_offset;
    } else if (slots.size() <= 8) {
        return placement_without_anchor(slots, measured, open, gate);
    } else if (const auto voted = voted_offset(slots, measured, open, gate)) {
        offset = *voted;
    } else {
        return r;
    }
    std::vector<size_t> free;
    for (size_t k = 0; k < slots.size(); ++k) {
        if (!held[k]) free.push_back(k);
    }
    if (free.empty()) return r;
    r.checked = true;
    r.offset_known = true;
    r.offset = offset;
    const int rows = static_cast<int>(open.size()), cols = static_cast<int>(free.size());
    std::vector<double> cost(static_cast<size_t>(rows) * cols, kInfeasible);
    const double gate2 = gate * gate;
    for (int i = 0; i < rows; ++i) {
        for (int j = 0; j < cols; ++j) {
            const double d2 = (measured.at(open[i]) - (slots[free[j]].predicted + offset)).squaredNorm();
            if (d2 <= gate2) cost[static_cast<size_t>(i) * cols + j] = d2;
        }
    }
    const std::vector<int> match = solve_assignment(cost, rows, cols);
    for (int i = 0; i < rows; ++i) {
        if (match[i] < 0) continue;  // no slot near it: stays a candidate
        const uint32_t truly = slots[free[match[i]]].id;
        r.confirmed.insert(open[i]);
        if (truly != open[i]) r.relabel[open[i]] = truly;
    }
    return r;
}

}  // namespace nirtrack::track
