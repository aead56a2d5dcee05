#include "nirtrack/track/tracker2d.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>

#include "nirtrack/track/assignment.h"

namespace nirtrack::track {

const char* to_string(TrackState s) {
    switch (s) {
        case TrackState::kTracking:
            return "tracking";
        case TrackState::kOccluded:
            return "occluded";
        case TrackState::kLost:
            return "lost";
    }
    return "?";
}

namespace {
constexpr double kInitialVelocitySigma = 500.0;  // px/s: a new marker may already move
Eigen::Matrix2d blob_cov(const Blob& b) {
    Eigen::Matrix2d r;
    r << b.cov_xx, b.cov_xy, b.cov_xy, b.cov_yy;
    return r;
}
}  // namespace

Tracker2D::Tracker2D(Tracker2DParams params) : params_(params) {
    detector_.set_background_model(&background_);
}

void Tracker2D::start_track(const Blob& blob) {
    Track t;
    t.id = next_id_++;
    t.x << blob.u, blob.v, 0, 0;
    t.P.setZero();
    t.P.topLeftCorner<2, 2>() = blob_cov(blob);
    t.P(2, 2) = t.P(3, 3) = kInitialVelocitySigma * kInitialVelocitySigma;
    t.area = blob.area_px;
    t.contrast = blob.mean - blob.background;
    t.radius_px = std::sqrt(blob.area_px / M_PI);
    t.background_radius_px = blob.background_radius_px;
    t.last_seen = {blob.u, blob.v};
    markers_.push_back(t);
}

double Tracker2D::lost_half(const Track& t) const {
    return params_.lost_search_half_px + t.radius_px;
}

double Tracker2D::reacquire_half(const Track& t) const {
    return std::max(params_.search_min_half_px, 2.0 * t.radius_px) + t.radius_px;
}

bool Tracker2D::near_tracked(double u, double v) const {
    for (const Track& t : markers_) {
        const double r = std::max(params_.min_separation_px, t.radius_px * 1.5);
        if (std::hypot(t.x(0) - u, t.x(1) - v) < r) return true;
    }
    return false;
}

std::vector<MarkerObservation> Tracker2D::update(const ImageView8& image, int64_t stamp_ns) {
    double dt = last_stamp_ns_ != 0 ? static_cast<double>(stamp_ns - last_stamp_ns_) * 1e-9 : 0.05;
    dt = std::clamp(dt, 0.0, 1.0);
    last_stamp_ns_ = stamp_ns;
    detector_.begin_frame(image);
    if (params_.blob.background_model) background_.begin_frame(image.width, image.height);
    blobs_.clear();
    stats_ = {};

    // Predict and search.
    const double q = params_.accel_px_s2 * params_.accel_px_s2;
    Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
    F(0, 2) = F(1, 3) = dt;
    Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
    Q(0, 0) = Q(1, 1) = q * dt * dt * dt / 3;
    Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = q * dt * dt / 2;
    Q(2, 2) = Q(3, 3) = q * dt;
    for (Track& t : markers_) {
        PixelRect box;
        if (t.state == TrackState::kLost) {
            const double half = lost_half(t);
            box = PixelRect::around(t.last_seen.x(), t.last_seen.y(), half, half);
        } else {
            if (t.state == TrackState::kOccluded && !t.follows_neighbours)
                t.x.tail<2>() *= params_.occluded_velocity_decay;
            t.x = F * t.x;
            t.P = F * t.P * F.transpose() + Q;
            const double sigma = std::sqrt(std::max(t.P(0, 0), t.P(1, 1)) + 0.25);
            const double half = std::clamp(params_.search_sigma * sigma + 1.5 * t.radius_px,
                                           params_.search_min_half_px, params_.search_max_half_px);
            box = PixelRect::around(t.x(0), t.x(1), half, half);
            {  // also where it was last seen: a hidden marker, or one that stopped or turned sharply
                const double h2 = reacquire_half(t);
                detector_.detect(PixelRect::around(t.last_seen.x(), t.last_seen.y(), h2, h2), params_.blob,
                                 blobs_, &stats_);
            }
        }
        detector_.detect(box, params_.blob, blobs_, &stats_);
    }

    // Gated global assignment.
    const int rows = static_cast<int>(markers_.size()), cols = static_cast<int>(blobs_.size());
    std::vector<double> cost(static_cast<size_t>(rows) * cols, kInfeasible);
    const double gate2 = params_.gate_sigma * params_.gate_sigma;
    // A blob inside the square box of `half` around where the marker was last
    // seen: feasible, but costlier than any gated match of a predicted marker.
    // A hidden marker coming out from under blood, tissue or an instrument edge is small at first.
    const auto size_within = [&](const Track& t, const Blob& b, double low) {
        const double ratio = b.area_px / std::max(1.0, t.area);
        return ratio >= low && ratio <= params_.size_ratio_max;
    };
    // The relaxed test of a hidden marker holds only where it went under (where it was last seen,
    // or where it is predicted): a small blob far from there, which only its grown gate reaches,
    // is something else -- a glint of wet tissue, the edge of a neighbour coming out -- and
    // taking it sends the marker away from where it will reappear, for a neighbour to take.
    const auto in_box = [](const Blob& b, double u, double v, double half) {
        return std::abs(b.u - u) <= half && std::abs(b.v - v) <= half;
    };
    const auto where_it_went = [&](const Track& t, const Blob& b) {
        const double h = reacquire_half(t);
        return in_box(b, t.last_seen.x(), t.last_seen.y(), h) || in_box(b, t.x(0), t.x(1), h);
    };
    const auto size_matches = [&](const Track& t, const Blob& b) {
        if (t.state == TrackState::kTracking) return size_within(t, b, params_.size_ratio_min);
        return size_within(t, b,
                           where_it_went(t, b) ? params_.size_ratio_min_hidden : params_.size_ratio_min);
    };
    const auto box_cost = [&](const Track& t, const Blob& b, double half) {
        const double du = (b.u - t.last_seen.x()) / half, dv = (b.v - t.last_seen.y()) / half;
        return std::abs(du) <= 1 && std::abs(dv) <= 1 ? gate2 + 1 + du * du + dv * dv : kInfeasible;
    };
    for (int i = 0; i < rows; ++i) {
        const Track& t = markers_[i];
        for (int j = 0; j < cols; ++j) {
            const Blob& b = blobs_[j];
            if (!size_matches(t, b)) continue;
            double c = kInfeasible;
            if (t.state == TrackState::kLost) {
                c = box_cost(t, b, lost_half(t));
            } else {
                const Eigen::Vector2d nu(b.u - t.x(0), b.v - t.x(1));
                const Eigen::Matrix2d S = t.P.topLeftCorner<2, 2>() + blob_cov(b);
                const double d2 = nu.dot(S.ldlt().solve(nu));
                if (d2 <= gate2) {
                    c = d2;
                } else if (t.state == TrackState::kOccluded) {
                    c = box_cost(t, b, reacquire_half(t));
                }
            }
            cost[static_cast<size_t>(i) * cols + j] = c;
        }
    }
    // A hidden marker with a blob of its own where it went under takes a far one (which only its
    // grown gate or LOST box reaches) only if that is about as bright above its background as the
    // marker: taking a wet-tissue glint (as large as a marker, far dimmer), a marker hidden beside
    // its own returning blob let a neighbour hidden farther away have that blob (the assignment
    // takes the most pairs first), and the row shifted by one marker. With no blob where it went
    // under, a dim far blob may be its own (coming out from under blood, its prediction off). A
    // blob a seen marker has in its gate, where it was in the last frame, is that marker's.
    seen_blob_.assign(static_cast<size_t>(cols), 0);
    for (int k = 0; k < rows; ++k) {
        const Track& seen = markers_[k];
        if (seen.state != TrackState::kTracking) continue;
        const double h = reacquire_half(seen);
        for (int j = 0; j < cols; ++j) {
            if (cost[static_cast<size_t>(k) * cols + j] <= gate2 &&
                in_box(blobs_[j], seen.last_seen.x(), seen.last_seen.y(), h))
                seen_blob_[static_cast<size_t>(j)] = 1;
        }
    }
    for (int i = 0; i < rows; ++i) {
        const Track& t = markers_[i];
        if (t.state == TrackState::kTracking) continue;
        bool near_one = false;
        for (int j = 0; j < cols; ++j) {
            near_one = near_one ||
                       (!seen_blob_[static_cast<size_t>(j)] &&
                        cost[static_cast<size_t>(i) * cols + j] < kInfeasible && where_it_went(t, blobs_[j]));
        }
        if (!near_one) continue;
        for (int j = 0; j < cols; ++j) {
            const Blob& b = blobs_[j];
            if (!where_it_went(t, b) && b.mean - b.background < params_.far_contrast_ratio_min * t.contrast)
                cost[static_cast<size_t>(i) * cols + j] = kInfeasible;
        }
    }
    std::vector<int> match = solve_assignment(cost, rows, cols);
    // A marker seen in the last frame has the better claim on a blob near where it was than a
    // hidden one whose grown gate reaches it: a TRACKING marker left without a gated blob (it
    // turned sharply) takes such a blob back from a hidden marker. Otherwise a marker under a fold
    // of tissue, coasting while its visible neighbour turns, takes the neighbour's blob, and the
    // whole row shifts by one marker when the rest come back.
    for (int i = 0; i < rows; ++i) {
        const Track& t = markers_[i];
        if (t.state != TrackState::kTracking || match[i] >= 0) continue;
        int from = -1;
        double best = kInfeasible;
        for (int k = 0; k < rows; ++k) {
            if (match[k] < 0 || markers_[k].state == TrackState::kTracking) continue;
            const Blob& b = blobs_[match[k]];
            // Its own blob, partly hidden by the cover the other came out of, may be small.
            if (!size_within(t, b, params_.size_ratio_min_hidden)) continue;
            const double c = box_cost(t, b, reacquire_half(t));
            if (c < best) {
                best = c;
                from = k;
            }
        }
        if (from < 0) continue;
        match[i] = match[from];
        cost[static_cast<size_t>(i) * cols + match[i]] = best;
        match[from] = -1;
    }
    // Second stage: a TRACKING marker left without a blob may take one near
    // where it was last seen (a sudden stop or reversal), among the blobs no
    // marker took in the first stage -- so it can never take a neighbour's
    // gated blob, whatever the assignment's preference for more pairs.
    {
        std::vector<int> free_rows;
        std::vector<char> taken(static_cast<size_t>(cols), 0);
        for (int i = 0; i < rows; ++i) {
            if (match[i] >= 0)
                taken[static_cast<size_t>(match[i])] = 1;
            else if (markers_[i].state == TrackState::kTracking)
                free_rows.push_back(i);
        }
        std::vector<int> free_cols;
        for (int j = 0; j < cols; ++j) {
            if (!taken[static_cast<size_t>(j)]) free_cols.push_back(j);
        }
        if (!free_rows.empty() && !free_cols.empty()) {
            const int r2 = static_cast<int>(free_rows.size()), c2 = static_cast<int>(free_cols.size());
            std::vector<double> second(static_cast<size_t>(r2) * c2, kInfeasible);
            for (int a = 0; a < r2; ++a) {
                const Track& t = markers_[free_rows[a]];
                for (int b = 0; b < c2; ++b) {
                    const Blob& blob = blobs_[free_cols[b]];
                    if (!size_matches(t, blob)) continue;
                    second[static_cast<size_t>(a) * c2 + b] = box_cost(t, blob, reacquire_half(t));
                }
            }
            const std::vector<int> m2 = solve_assignment(second, r2, c2);
            for (int a = 0; a < r2; ++a) {
                if (m2[a] < 0) continue;
                const int i = free_rows[a], j = free_cols[m2[a]];
                match[i] = j;
                cost[static_cast<size_t>(i) * cols + j] = second[static_cast<size_t>(a) * c2 + m2[a]];
            }
        }
    }

    std::vector<MarkerObservation> out;
    out.reserve(markers_.size());
    moving_.clear();
    for (int i = 0; i < rows; ++i) {
        Track& t = markers_[i];
        MarkerObservation o;
        o.id = t.id;
        if (match[i] >= 0 && t.state != TrackState::kTracking) {
            for (int k = 0; k < rows; ++k) {
                if (k != i && match[k] < 0 && cost[static_cast<size_t>(k) * cols + match[i]] < kInfeasible) {
                    o.rivals.push_back(markers_[k].id);
                }
            }
        }
        t.blob = match[i];
        if (match[i] >= 0) {
            const Blob& b = blobs_[match[i]];
            Eigen::Matrix2d R = blob_cov(b);
            const double ratio = b.area_px / std::max(1.0, t.area);
            const bool partial = ratio < params_.partial_area_ratio;
            if (partial) {  // centre pulled away from the hiding edge by up to ~ the hidden part
                const double shift = (1.0 - ratio) * t.radius_px;
                R += Eigen::Matrix2d::Identity() * shift * shift;
            }
            const bool reacquired =
                t.state == TrackState::kLost || cost[static_cast<size_t>(i) * cols + match[i]] > gate2;
            if (reacquired) {
                t.x << b.u, b.v, 0, 0;
                t.P.setZero();
                t.P.topLeftCorner<2, 2>() = R;
                t.P(2, 2) = t.P(3, 3) = kInitialVelocitySigma * kInitialVelocitySigma;
            } else {
                Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
                H(0, 0) = H(1, 1) = 1;
                const Eigen::Matrix2d S = H * t.P * H.transpose() + R;
                const Eigen::Matrix<double, 4, 2> K = t.P * H.transpose() * S.inverse();
                t.x += K * (Eigen::Vector2d(b.u, b.v) - H * t.x);
                t.P = (Eigen::Matrix4d::Identity() - K * H) * t.P;
            }
            const uint32_t unseen = t.frames_unseen;
            // Tracked through this frame (not found again): its motion moves the hidden markers near it.
            if (t.state == TrackState::kTracking && !reacquired && unseen < 3) {
                moving_.emplace_back(t.last_seen, Eigen::Vector2d(b.u, b.v) - t.last_seen);
            }
            t.state = TrackState::kTracking;
            t.frames_unseen = 0;
            t.background_radius_px = b.background_radius_px;
            if (!partial) {
                t.area = 0.8 * t.area + 0.2 * b.area_px;
                t.contrast = 0.8 * t.contrast + 0.2 * (b.mean - b.background);
                t.radius_px = std::sqrt(t.area / M_PI);
            }
            t.last_seen = {b.u, b.v};
            o.measured = true;
            o.partial = partial;
            o.reacquired = reacquired || unseen >= 3;
            o.blob = b;
            o.u = b.u;
            o.v = b.v;
            o.cov_xx = R(0, 0);
            o.cov_xy = R(0, 1);
            o.cov_yy = R(1, 1);
        } else {
            ++t.frames_unseen;
            if (t.state != TrackState::kLost) {
                t.state = static_cast<int>(t.frames_unseen) > params_.occluded_max_frames
                              ? TrackState::kLost
                              : TrackState::kOccluded;
                if (t.state == TrackState::kLost) t.x.tail<2>().setZero();
            }
            const bool lost = t.state == TrackState::kLost;
            o.u = lost ? t.last_seen.x() : t.x(0);
            o.v = lost ? t.last_seen.y() : t.x(1);
            o.cov_xx = t.P(0, 0);
            o.cov_xy = t.P(0, 1);
            o.cov_yy = t.P(1, 1);
        }
        o.state = t.state;
        o.frames_unseen = t.frames_unseen;
        out.push_back(o);
    }
    follow_neighbours(dt);
    if (params_.blob.background_model) learn_background(image, dt);
    return out;
}

void Tracker2D::follow_neighbours(double dt) {
    const double s = params_.neighbour_scale_px;
    if (!(s > 0)) return;
    for (Track& t : markers_) {
        t.follows_neighbours = false;
        if (t.frames_unseen == 0 || moving_.empty()) continue;
        const Eigen::Vector2d at =
            t.state == TrackState::kLost ? t.last_seen : Eigen::Vector2d(t.x(0), t.x(1));
        double sum = 0;
        Eigen::Vector2d shift = Eigen::Vector2d::Zero();
        for (const auto& [from, d] : moving_) {
            const double w = std::exp(-0.5 * (from - at).squaredNorm() / (s * s));
            sum += w;
            shift += w * d;
        }
        if (sum < 1e-6) continue;
        // Its own motion (the velocity this frame's prediction moved it by) counts too, less the
        // longer it is hidden: a marker that moved unlike the ones seen keeps its way for a while.
        const bool lost = t.state == TrackState::kLost;
        const Eigen::Vector2d own = lost ? Eigen::Vector2d::Zero() : Eigen::Vector2d(t.x.tail<2>() * dt);
        const double w_own =
            lost ? 0.0 : std::pow(params_.occluded_velocity_decay, static_cast<double>(t.frames_unseen));
        shift = (shift + w_own * own) / (sum + w_own);
        t.last_seen += shift;
        if (!lost) {
            t.x.head<2>() += shift - own;  // its prediction moved it by `own`: replaced by the blend
        } else {
            t.x.head<2>() = t.last_seen;
        }
        if (dt > 0) t.x.tail<2>() = shift / dt;
        t.follows_neighbours = true;
    }
}

void Tracker2D::learn_background(const ImageView8& image, double dt) {
    // Not learned: inside any blob's background radius, and about every
    // marker not seen in this frame (hidden under a film, it is dim, not
    // background), where it is predicted and where it was last seen.
    const BlobParams& p = params_.blob;
    std::vector<BackgroundCircle>& covered = covered_;
    covered.clear();
    for (const Blob& b : blobs_) covered.push_back({b.u, b.v, b.background_radius_px});
    for (const Track& t : markers_) {
        if (t.frames_unseen == 0) continue;
        // Its last blob's background radius; never measured (box ring, model off
        // then): the circular ring's outer edge for its size.
        const double r = t.background_radius_px > 0
                             ? t.background_radius_px
                             : t.radius_px +
                                   std::max<double>(p.centroid_margin_px, p.ring_gap_factor * t.radius_px) +
                                   p.ring_px;
        covered.push_back({t.x(0), t.x(1), r});
        covered.push_back({t.last_seen.x(), t.last_seen.y(), r});
    }
    const uint32_t max_age = static_cast<uint32_t>(std::max(0, p.background_model_max_age_frames));
    // Around each tracked marker's blob, every other frame (markers take
    // turns, so the cost is even): the band at least two frames' travel wide,
    // so no pixel the marker will cover is skipped.
    for (const Track& t : markers_) {
        if (t.blob < 0 || (background_.frame() + t.id) % 2 != 0) continue;
        const Blob& b = blobs_[static_cast<size_t>(t.blob)];
        if (b.background_radius_px <= 0) continue;
        const double step_px = std::hypot(t.x(2), t.x(3)) * dt;
        const double band = std::max<double>(p.background_model_band_px, 2.0 * step_px + 2.0);
        background_.learn(image, b.u, b.v, b.background_radius_px, b.background_radius_px + band, p.gray_min,
                          covered, p.background_model_views, max_age);
    }
}

Tracker2D::AddResult Tracker2D::add_at_pixel(const ImageView8& image, int64_t stamp_ns, double u, double v) {
    AddResult r;
    if (!(u >= 0 && v >= 0 && u < image.width && v < image.height)) {
        r.error = "pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") is outside the " +
                  std::to_string(image.width) + "x" + std::to_string(image.height) + " image";
        return r;
    }
    if (static_cast<int>(markers_.size()) >= params_.max_markers) {
        r.error = "already tracking the maximum of " + std::to_string(params_.max_markers) + " markers";
        return r;
    }
    detector_.begin_frame(image);
    std::vector<Blob> found;
    const double half = params_.click_search_half_px;
    detector_.detect(PixelRect::around(u, v, half, half), params_.blob, found);
    const Blob* best = nullptr;
    double best_d = 1e300;
    for (const Blob& b : found) {
        const double d = std::hypot(b.u - u, b.v - v);
        if (d <= half * std::sqrt(2.0) && d < best_d && !near_tracked(b.u, b.v)) {
            best = &b;
            best_d = d;
        }
    }
    if (!best) {
        r.error = "no untracked blob passing the tests (gray " + std::to_string(params_.blob.gray_min) +
                  ".." + std::to_string(params_.blob.gray_max) + ") within " +
                  std::to_string(static_cast<int>(half)) + " px of (" + std::to_string(static_cast<int>(u)) +
                  ", " + std::to_string(static_cast<int>(v)) + ")";
        return r;
    }
    start_track(*best);
    if (last_stamp_ns_ == 0) last_stamp_ns_ = stamp_ns;
    r.id = markers_.back().id;
    return r;
}

std::vector<uint32_t> Tracker2D::auto_detect(const ImageView8& image, int64_t stamp_ns) {
    detector_.begin_frame(image);
    std::vector<Blob> found;
    detector_.detect(PixelRect{0, 0, image.width, image.height}, params_.blob, found);
    std::sort(found.begin(), found.end(), [](const Blob& a, const Blob& b) {
        const double ra = std::round(a.v / 16), rb = std::round(b.v / 16);  // same row band: left to right
        return ra != rb ? ra < rb : a.u < b.u;
    });
    const auto flux = [](const Blob& b) {
        return static_cast<double>(b.area_px) * std::max(0.0f, b.mean - b.background);
    };
    double strongest = 0;
    for (const Blob& b : found) strongest = std::max(strongest, flux(b));
    std::vector<uint32_t> ids;
    for (const Blob& b : found) {
        if (static_cast<int>(markers_.size()) >= params_.max_markers) break;
        if (flux(b) < params_.auto_min_flux_ratio * strongest) continue;
        if (near_tracked(b.u, b.v)) continue;
        start_track(b);
        ids.push_back(markers_.back().id);
    }
    if (last_stamp_ns_ == 0) last_stamp_ns_ = stamp_ns;
    return ids;
}

std::vector<Tracker2D::Track>::iterator Tracker2D::find_track(uint32_t id) {
    return std::find_if(markers_.begin(), markers_.end(), [&](const Track& t) { return t.id == id; });
}

bool Tracker2D::remove(uint32_t id) {
    const auto it = find_track(id);
    if (it == markers_.end()) return false;
    markers_.erase(it);
    return true;
}

std::optional<std::map<uint32_t, uint32_t>> Tracker2D::relabel(
    const std::map<uint32_t, uint32_t>& new_id_of) {
    std::set<uint32_t> targets;
    for (const auto& [from, to] : new_id_of) {
        if (find_track(from) == markers_.end() || find_track(to) == markers_.end() ||
            !targets.insert(to).second) {
            return std::nullopt;
        }
    }
    std::vector<uint32_t> given_up;  // keys that no track takes back
    for (const auto& [from, to] : new_id_of) {
        if (!targets.count(from)) given_up.push_back(from);
    }
    std::vector<Track*> displaced;  // hold a target's id and are not keys
    for (Track& t : markers_) {
        if (targets.count(t.id) && !new_id_of.count(t.id)) displaced.push_back(&t);
    }
    if (displaced.size() != given_up.size()) return std::nullopt;
    std::vector<std::pair<Track*, uint32_t>> moves;
    for (Track& t : markers_) {
        const auto it = new_id_of.find(t.id);
        if (it != new_id_of.end()) moves.emplace_back(&t, it->second);
    }
    for (size_t i = 0; i < displaced.size(); ++i) moves.emplace_back(displaced[i], given_up[i]);
    std::map<uint32_t, uint32_t> changed;
    for (auto& [t, id] : moves) {
        if (t->id != id) changed[t->id] = id;
    }
    for (auto& [t, id] : moves) t->id = id;
    return changed;
}

bool Tracker2D::reseed(uint32_t id, double u, double v, double sigma_px) {
    const auto it = find_track(id);
    if (it == markers_.end() || it->frames_unseen == 0) return false;
    it->x << u, v, 0, 0;
    it->P.setZero();
    it->P(0, 0) = it->P(1, 1) = sigma_px * sigma_px;
    it->P(2, 2) = it->P(3, 3) = kInitialVelocitySigma * kInitialVelocitySigma;
    it->last_seen = {u, v};
    return true;
}

void Tracker2D::reset() {
    markers_.clear();
    last_stamp_ns_ = 0;
}

}  // namespace nirtrack::track
