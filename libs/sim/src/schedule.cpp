#include "nirtrack/sim/schedule.h"

#include <algorithm>

namespace nirtrack::sim {

double frame_end_time(const SimClock& clock, int64_t wall_ns, bool triggered, double frame_period_us,
                      double exposure_us) {
    const double t = clock.t_of_wall(wall_ns);
    if (triggered || frame_period_us <= 0) return t + 1e-6 * exposure_us;
    const double period_s = frame_period_us * 1e-6 * clock.speed;  // simulation seconds
    return std::floor(t / period_s + 1e-9) * period_s;
}

uint64_t FramePacer::skip_behind(double now_s) {
    const uint64_t due_k = static_cast<uint64_t>(std::max(0.0, std::floor(now_s * rate_hz_)));
    if (due_k <= k_ + 1) return 0;
    const uint64_t skipped = due_k - k_;
    k_ = due_k;
    return skipped;
}

ReferenceSchedule::ReferenceSchedule(bool references, double robot_hz, double tracker_hz, bool nir_frames,
                                     double nir_hz, double nir_exposure_us)
    : references_(references),
      nir_frames_(nir_frames),
      robot_hz_(robot_hz),
      tracker_hz_(tracker_hz),
      nir_exposure_us_(nir_exposure_us),
      nir_(nir_hz) {}

ReferenceSchedule::Due ReferenceSchedule::next() const {
    const double t_robot = references_ ? robot_time() : 1e300;
    const double t_tracker = references_ ? tracker_time() : 1e300;
    // A frame exists only once its exposure has ended: published then (stamped at its middle).
    const double t_nir = nir_frames_ ? nir_.start_time() + 1e-6 * nir_exposure_us_ : 1e300;
    const double t_next = std::min({t_robot, t_tracker, t_nir});
    if (t_next >= 1e300) return {};
    if (t_next == t_robot) return {Event::kRobot, t_next};
    if (t_next == t_tracker) return {Event::kTracker, t_next};
    return {Event::kNir, t_next};
}

void ReferenceSchedule::done(Event e) {
    if (e == Event::kRobot) ++robot_k_;
    if (e == Event::kTracker) ++tracker_k_;
    if (e == Event::kNir) nir_.next();
}

}  // namespace nirtrack::sim
