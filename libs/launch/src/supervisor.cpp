#include "nirtrack/launch/supervisor.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "nirtrack/common/clock.h"

extern char** environ;

namespace nirtrack::launch {

namespace {

double seconds_since(int64_t mono_ns) {
    return static_cast<double>(monotonic_ns() - mono_ns) * 1e-9;
}

std::string describe_exit(int wait_status) {
    if (WIFEXITED(wait_status)) return "exit " + std::to_string(WEXITSTATUS(wait_status));
    if (WIFSIGNALED(wait_status)) {
        const int sig = WTERMSIG(wait_status);
        return "signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
    }
    return "status " + std::to_string(wait_status);
}

}  // namespace

const char* process_state_name(ProcessState s) {
    switch (s) {
        case ProcessState::kWaiting:
            return "waiting";
        case ProcessState::kRunning:
            return "running";
        case ProcessState::kBackoff:
            return "restarting";
        case ProcessState::kExited:
            return "exited";
        case ProcessState::kFailed:
            return "failed";
        case ProcessState::kStopped:
            return "stopped";
    }
    return "?";
}

struct Supervisor::Child {
    const ServiceEntry* entry = nullptr;
    ProcessStatus status;
    int64_t started_mono_ns = 0;
    int64_t restart_at_mono_ns = 0;
    int consecutive_failures = 0;
};

Supervisor::Supervisor(const Deployment& deployment, std::vector<const ServiceEntry*> services,
                       std::function<void(const std::string&)> events)
    : deployment_(deployment), events_(std::move(events)) {
    for (const ServiceEntry* e : services) {
        Child c;
        c.entry = e;
        c.status.name = e->name;
        c.status.log_file = deployment.log_dir + "/" + e->name + ".log";
        children_.push_back(c);
    }
}

Supervisor::~Supervisor() {
    stop();
}

Status Supervisor::prepare() {
    std::error_code ec;
    std::filesystem::create_directories(deployment_.log_dir, ec);
    if (ec) return Status::error("cannot create the log folder " + deployment_.log_dir + ": " + ec.message());
    return Status::ok();
}

bool Supervisor::start(Child& c) {
    const ServiceEntry& e = *c.entry;
    std::vector<std::string> argv = {e.exec_path};
    argv.insert(argv.end(), e.args.begin(), e.args.end());
    if (e.nirtrack) {
        argv.insert(argv.end(), {"--domain", std::to_string(deployment_.domain), "--instance", e.name});
    }
    std::string command;
    for (const auto& a : argv) command += (command.empty() ? "" : " ") + a;
    int log = ::open(c.status.log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0640);
    if (log < 0) {
        events_(e.name + ": cannot open " + c.status.log_file + ": " + std::strerror(errno));
        return false;
    }
    if (log <= STDERR_FILENO) {  // the launcher ran with a standard stream closed: keep the log above them
        const int moved = ::fcntl(log, F_DUPFD_CLOEXEC, 3);
        ::close(log);
        if (moved < 0) return false;
        log = moved;
    }
    // Everything the child needs is made here, before fork(): between fork and
    // exec the child may only call async-signal-safe functions (no malloc, no
    // setenv), as other threads of the launcher may hold locks at the fork.
    const std::string banner = "=== nirtrack launch " + format_utc(realtime_ns()) + ": " + command + "\n";
    const std::string no_dir = "nirtrack launch: cannot chdir to " + deployment_.working_dir + "\n";
    const std::string no_exec = "nirtrack launch: cannot run " + e.exec_path + "\n";
    std::map<std::string, std::string> env_map;
    for (char** v = environ; *v != nullptr; ++v) {
        const std::string kv = *v;
        const size_t eq = kv.find('=');
        if (eq != std::string::npos) env_map[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    for (const auto& [k, v] : deployment_.env) env_map[k] = v;
    for (const auto& [k, v] : e.env) env_map[k] = v;
    std::vector<std::string> env_strings;
    for (const auto& [k, v] : env_map) env_strings.push_back(k + "=" + v);
    std::vector<char*> cargv, cenv;
    for (auto& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    for (auto& v : env_strings) cenv.push_back(v.data());
    cenv.push_back(nullptr);
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
        ::close(log);
        events_(e.name + ": fork failed: " + std::strerror(errno));
        return false;
    }
    if (pid == 0) {
        // The child: own process group, dies with the launcher, output to its log.
        ::setpgid(0, 0);
        ::prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (::getppid() != parent) ::_exit(127);  // the launcher is already gone
        ::dup2(log, STDOUT_FILENO);
        ::dup2(log, STDERR_FILENO);
        ::close(STDIN_FILENO);
        ::open("/dev/null", O_RDONLY);
        (void)!::write(STDOUT_FILENO, banner.data(), banner.size());
        if (::chdir(deployment_.working_dir.c_str()) != 0) {
            (void)!::write(STDERR_FILENO, no_dir.data(), no_dir.size());
            ::_exit(127);
        }
        struct sigaction dfl {};
        dfl.sa_handler = SIG_DFL;
        ::sigaction(SIGPIPE, &dfl, nullptr);
        sigset_t none;
        sigemptyset(&none);
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        ::execve(e.exec_path.c_str(), cargv.data(), cenv.data());
        (void)!::write(STDERR_FILENO, no_exec.data(), no_exec.size());
        ::_exit(127);
    }
    ::close(log);
    ::setpgid(pid, pid);  // also from here, so that a stop right after the fork finds the group
    c.status.pid = pid;
    c.status.state = ProcessState::kRunning;
    c.status.starts += 1;
    c.status.started_ns = realtime_ns();
    c.started_mono_ns = monotonic_ns();
    events_(e.name + ": started (pid " + std::to_string(pid) +
            (c.status.starts > 1 ? ", start " + std::to_string(c.status.starts) : std::string()) +
            "): " + command);
    return true;
}

void Supervisor::on_exit(Child& c, int wait_status) {
    const double ran = seconds_since(c.started_mono_ns);
    c.status.last_exit = describe_exit(wait_status);
    c.status.pid = 0;
    c.status.uptime_s = 0;
    const RestartOptions& r = c.entry->restart;
    const bool failed = !(WIFEXITED(wait_status) && WEXITSTATUS(wait_status) == 0);
    char ran_text[32];
    std::snprintf(ran_text, sizeof ran_text, "%.1f", ran);
    std::string line = c.entry->name + ": " + c.status.last_exit + " after " + ran_text + " s";
    if (stopping_) {
        c.status.state = ProcessState::kStopped;
    } else if (r.policy == RestartPolicy::kAlways || (r.policy == RestartPolicy::kOnFailure && failed)) {
        if (ran >= r.stable_after_s) c.consecutive_failures = 0;
        const double delay = backoff_delay_s(r, c.consecutive_failures);
        ++c.consecutive_failures;
        c.status.state = ProcessState::kBackoff;
        c.restart_at_mono_ns = monotonic_ns() + static_cast<int64_t>(delay * 1e9);
        char d[32];
        std::snprintf(d, sizeof d, "%.1f", delay);
        line += "; restart in " + std::string(d) + " s (" + restart_policy_name(r.policy) + ")";
    } else {
        c.status.state = failed ? ProcessState::kFailed : ProcessState::kExited;
        line += failed ? "; not restarted (" + std::string(restart_policy_name(r.policy)) + ")" : "";
    }
    events_(line);
}

void Supervisor::step() {
    for (Child& c : children_) {
        if (c.status.state != ProcessState::kRunning) continue;
        int ws = 0;
        const pid_t r = ::waitpid(c.status.pid, &ws, WNOHANG);
        if (r == c.status.pid) {
            on_exit(c, ws);
        } else if (r < 0 && errno == ECHILD) {  // reaped elsewhere: gone, status unknown
            on_exit(c, 0xff00);                 // shown as "exit 255"
        } else {
            c.status.uptime_s = seconds_since(c.started_mono_ns);
        }
    }
    if (stopping_) return;
    const int64_t now = monotonic_ns();
    for (Child& c : children_) {
        if (c.status.state == ProcessState::kBackoff) {
            c.status.restart_in_s = std::max(0.0, static_cast<double>(c.restart_at_mono_ns - now) * 1e-9);
            if (now >= c.restart_at_mono_ns && !start(c)) {
                c.restart_at_mono_ns =
                    now +
                    static_cast<int64_t>(backoff_delay_s(c.entry->restart, c.consecutive_failures++) * 1e9);
            }
            continue;
        }
        if (c.status.state != ProcessState::kWaiting) continue;
        // Dependencies on this host must have run for start_delay_s; those of other hosts are not waited for.
        // A dependency that ran and exited 0 (a one-shot setup step) counts as done;
        // one that failed for good fails this service too, rather than leaving it waiting.
        bool ready = true;
        std::string failed_dependency;
        for (const auto& dep : c.entry->start_after) {
            for (const Child& d : children_) {
                if (d.entry->name != dep) continue;
                if (d.status.state == ProcessState::kExited) continue;
                if (d.status.state == ProcessState::kFailed || d.status.state == ProcessState::kStopped) {
                    failed_dependency = dep;
                } else if (d.status.state != ProcessState::kRunning ||
                           seconds_since(d.started_mono_ns) < c.entry->start_delay_s) {
                    ready = false;
                }
            }
        }
        if (!failed_dependency.empty()) {
            c.status.state = ProcessState::kFailed;
            c.status.last_exit = "not started: " + failed_dependency + " failed";
            events_(c.entry->name + ": not started: it starts after " + failed_dependency + ", which failed");
            continue;
        }
        if (ready && !start(c)) {
            c.status.state = ProcessState::kBackoff;
            c.restart_at_mono_ns =
                now + static_cast<int64_t>(backoff_delay_s(c.entry->restart, c.consecutive_failures++) * 1e9);
        }
    }
}

void Supervisor::stop() {
    if (stopping_) return;
    stopping_ = true;
    for (Child& c : children_) {
        if (c.status.state == ProcessState::kWaiting || c.status.state == ProcessState::kBackoff) {
            c.status.state = ProcessState::kStopped;
        }
    }
    // One at a time, in reverse file order: consumers before producers (the
    // recorder closes its file while the tracker still runs, a capture stops
    // while its camera is still there). Each gets stop_timeout_s, then SIGKILL.
    for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
        Child& c = *it;
        if (c.status.state != ProcessState::kRunning) continue;
        ::kill(-c.status.pid, SIGINT);
        const int64_t deadline = monotonic_ns() + static_cast<int64_t>(deployment_.stop_timeout_s * 1e9);
        while (c.status.state == ProcessState::kRunning && monotonic_ns() < deadline) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            step();  // reaps this one and any other that exits meanwhile
        }
        if (c.status.state != ProcessState::kRunning) continue;
        char t[32];
        std::snprintf(t, sizeof t, "%.1f", deployment_.stop_timeout_s);
        events_(c.entry->name + ": did not stop within " + t + " s of SIGINT; SIGKILL");
        ::kill(-c.status.pid, SIGKILL);
        int ws = 0;
        ::waitpid(c.status.pid, &ws, 0);
        on_exit(c, ws);
    }
}

std::vector<ProcessStatus> Supervisor::status() const {
    std::vector<ProcessStatus> out;
    for (const Child& c : children_) out.push_back(c.status);
    return out;
}

bool Supervisor::finished() const {
    return std::all_of(children_.begin(), children_.end(), [](const Child& c) {
        return c.status.state == ProcessState::kExited || c.status.state == ProcessState::kFailed ||
               c.status.state == ProcessState::kStopped;
    });
}

std::string Supervisor::table() const {
    std::string out;
    char line[512];
    std::snprintf(line, sizeof line, "%-20s %-10s %8s %6s %10s  %s\n", "SERVICE", "STATE", "PID", "STARTS",
                  "UPTIME_S", "LAST EXIT");
    out += line;
    for (const Child& c : children_) {
        std::string state = process_state_name(c.status.state);
        if (c.status.state == ProcessState::kBackoff) {
            char in[32];
            std::snprintf(in, sizeof in, " %.1fs", c.status.restart_in_s);
            state += in;
        }
        std::snprintf(line, sizeof line, "%-20s %-10s %8d %6d %10.1f  %s\n", c.status.name.c_str(),
                      state.c_str(), c.status.pid, c.status.starts, c.status.uptime_s,
                      c.status.last_exit.empty() ? "-" : c.status.last_exit.c_str());
        out += line;
    }
    return out;
}

std::string Supervisor::json() const {
    nlohmann::json services = nlohmann::json::array();
    for (const Child& c : children_) {
        services.push_back({{"name", c.status.name},
                            {"state", process_state_name(c.status.state)},
                            {"pid", c.status.pid},
                            {"starts", c.status.starts},
                            {"started_ns", c.status.started_ns},
                            {"uptime_s", c.status.uptime_s},
                            {"last_exit", c.status.last_exit},
                            {"restart_in_s", c.status.restart_in_s},
                            {"log", c.status.log_file}});
    }
    return nlohmann::json{{"deployment", deployment_.name},
                          {"file", deployment_.file},
                          {"launcher_pid", ::getpid()},
                          {"updated_ns", realtime_ns()},
                          {"services", services}}
               .dump(1, ' ', false, nlohmann::json::error_handler_t::replace) +
           "\n";
}

}  // namespace nirtrack::launch
