// The bench's time and the pacing of what it publishes.
//
// The simulation clock runs `speed` times the wall clock from a start; time
// stamps are the start plus simulation time. Every stream is paced on it:
// robot poses, optical tracker poses and (publishing frames straight on DDS)
// NIR frames in one ordered schedule, the plenoptic frames in their own
// thread. A camera never lags: when rendering falls more than a frame
// behind the clock, the frames in between are skipped (and counted), as a
// host that cannot keep up loses frames of a free-running camera.
#pragma once

#include <cmath>
#include <cstdint>

namespace nirtrack::sim {

// t_sim = (wall - start) * speed; stamps = start + t_sim.
struct SimClock {
    int64_t start_wall_ns = 0;
    double speed = 1.0;
    double t_of_wall(int64_t wall_ns) const {
        return static_cast<double>(wall_ns - start_wall_ns) * 1e-9 * speed;
    }
    int64_t stamp_of_t(double t_s) const {
        return start_wall_ns + static_cast<int64_t>(std::llround(t_s * 1e9));
    }
    int64_t wall_of_t(double t_s) const {
        return start_wall_ns + static_cast<int64_t>(std::llround(t_s * 1e9 / speed));
    }
};

// When the exposure of a frame a served camera was asked for at `wall_ns`
// ended, in simulation time. Free-running, the camera hands a frame over
// when it is read out, so its exposure lies before the request: it ends on
// the last grid point of the (wall) frame period at or before it. Triggered
// (or without a period), the exposure starts at the request.
double frame_end_time(const SimClock& clock, int64_t wall_ns, bool triggered, double frame_period_us,
                      double exposure_us);

// Frame k of a camera at `rate_hz` on the simulation clock.
class FramePacer {
public:
    explicit FramePacer(double rate_hz) : rate_hz_(rate_hz) {}
    uint64_t index() const { return k_; }
    double start_time() const { return static_cast<double>(k_) / rate_hz_; }  // of frame k's exposure
    void next() { ++k_; }
    // Frames more than one behind simulation time `now_s` are skipped: the
    // pacer moves to the frame due then and returns how many it skipped.
    uint64_t skip_behind(double now_s);

private:
    double rate_hz_;
    uint64_t k_ = 0;
};

// The streams of the main loop, in time order: robot and optical tracker
// samples at their rates (when the references are published) and direct
// NIR frames (when frames are published), each NIR frame once its
// exposure has ended. Ties go to the robot, then the tracker.
class ReferenceSchedule {
public:
    enum class Event { kRobot, kTracker, kNir, kNone };
    struct Due {
        Event event = Event::kNone;
        double t_s = 0;  // when it is due (a NIR frame: its exposure's end)
    };
    ReferenceSchedule(bool references, double robot_hz, double tracker_hz, bool nir_frames, double nir_hz,
                      double nir_exposure_us);

    Due next() const;
    double robot_time() const { return static_cast<double>(robot_k_) / robot_hz_; }
    double tracker_time() const { return static_cast<double>(tracker_k_) / tracker_hz_; }
    FramePacer& nir() { return nir_; }
    void done(Event e);  // the robot or tracker sample was published (NIR: nir().next())

private:
    bool references_, nir_frames_;
    double robot_hz_, tracker_hz_, nir_exposure_us_;
    uint64_t robot_k_ = 0, tracker_k_ = 0;
    FramePacer nir_;
};

}  // namespace nirtrack::sim
