// Runs the services of a deployment as child processes and keeps them
// running: starts them in file order once their start_after services have run
// for start_delay_s, restarts one that exits (by its restart policy) after a
// back-off that doubles per quick failure, and stops them all in reverse order
// (SIGINT to each process group, SIGKILL after the deployment's
// stop_timeout_s). Each child gets its own process group (a Ctrl-C at the
// terminal reaches only the launcher, which stops them in order) and dies
// with the launcher (PR_SET_PDEATHSIG), and its output is appended to
// LOG_DIR/<name>.log. No DDS. Used by `nirtrack launch`.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "nirtrack/launch/deployment.h"

namespace nirtrack::launch {

enum class ProcessState { kWaiting, kRunning, kBackoff, kExited, kFailed, kStopped };

const char* process_state_name(ProcessState s);  // "waiting", "running", ...

struct ProcessStatus {
    std::string name;
    ProcessState state = ProcessState::kWaiting;
    pid_t pid = 0;            // while running
    int starts = 0;           // 1 after the first start
    int64_t started_ns = 0;   // realtime of the current (or last) start
    double uptime_s = 0;      // of the current run (0 when not running)
    std::string last_exit;    // "exit 3", "signal 9 (Killed)", "" before the first exit
    double restart_in_s = 0;  // kBackoff: time to the next start
    std::string log_file;
};

class Supervisor {
public:
    // `events` gets one line per start, exit and restart decision.
    Supervisor(const Deployment& deployment, std::vector<const ServiceEntry*> services,
               std::function<void(const std::string&)> events);
    ~Supervisor();

    // Creates the log folder. Nothing is started before step().
    Status prepare();
    // One round: reaps exited children, starts what is due. Call every ~100 ms.
    void step();
    // Stops every child (blocking, at most stop_timeout_s plus a moment).
    void stop();

    std::vector<ProcessStatus> status() const;
    // True when nothing runs and nothing will start again (every service
    // exited and its policy does not restart it).
    bool finished() const;
    // A fixed-width table of status() for people.
    std::string table() const;
    // status() as JSON (written to the state file that `nirtrack launch --show` reads).
    std::string json() const;

private:
    struct Child;
    bool start(Child& c);
    void on_exit(Child& c, int wait_status);
    const Deployment& deployment_;
    std::vector<Child> children_;
    std::function<void(const std::string&)> events_;
    bool stopping_ = false;
};

}  // namespace nirtrack::launch
