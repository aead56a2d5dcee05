// `nirtrack launch DEPLOYMENT.yaml`: runs the services of this host's role,
// restarts crashed ones with back-off, shows their state, stops them cleanly
// (nirtrack/launch/supervisor.h). For labs without systemd; docs/deployment.md.
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "nirtrack/common/cli.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/common/text_file.h"
#include "nirtrack/launch/deployment.h"
#include "nirtrack/launch/supervisor.h"

namespace nirtrack {

namespace {

// The table of a running launcher, from its state file.
int show_state(const std::string& path) {
    std::ifstream in(path);
    if (!in)
        return std::cerr << "nirtrack launch: no state file " << path << " (is the launcher running?)\n", 1;
    const nlohmann::json s = nlohmann::json::parse(in, nullptr, false);
    if (s.is_discarded() || !s.contains("services")) {
        return std::cerr << "nirtrack launch: " << path << " is not a launcher state file\n", 1;
    }
    const int pid = s.value("launcher_pid", 0);
    const bool alive = pid > 0 && ::kill(pid, 0) == 0;
    const double age = static_cast<double>(realtime_ns() - s.value("updated_ns", int64_t{0})) * 1e-9;
    std::printf("deployment %s (%s): launcher pid %d %s, state %.1f s old\n",
                s.value("deployment", "?").c_str(), s.value("file", "?").c_str(), pid,
                alive ? "running" : "NOT RUNNING", age);
    std::printf("%-20s %-10s %8s %6s %10s  %s\n", "SERVICE", "STATE", "PID", "STARTS", "UPTIME_S",
                "LAST EXIT");
    for (const auto& e : s["services"]) {
        const std::string last = e.value("last_exit", "");
        std::printf("%-20s %-10s %8d %6d %10.1f  %s\n", e.value("name", "?").c_str(),
                    e.value("state", "?").c_str(), e.value("pid", 0), e.value("starts", 0),
                    e.value("uptime_s", 0.0), last.empty() ? "-" : last.c_str());
    }
    return alive ? 0 : 3;
}

}  // namespace

int cmd_launch(int argc, char** argv) {
    std::string file, role, state_file;
    double status_every = 30.0;
    bool dry_run = false, show = false;
    ArgParser args(
        "nirtrack launch",
        "Runs the services of a deployment file that belong to this host's role: starts them in\n"
        "order (start_after, start_delay_s), restarts one that exits by its restart policy with a\n"
        "back-off that doubles per quick failure, prints a line per start and exit and the state table\n"
        "every --status-every seconds, and on Ctrl-C / SIGTERM stops them in reverse order (SIGINT,\n"
        "then SIGKILL after stop_timeout_s). Output of each service: LOG_DIR/<name>.log.\n"
        "Format and examples: docs/deployment.md, deploy/deployments/.");
    args.positional("DEPLOYMENT", &file, "the deployment file (YAML)");
    args.option("--role", &role, "ROLE",
                "host role whose services run here (default $NIRTRACK_ROLE, else all services)");
    args.option("--status-every", &status_every, "SECONDS",
                "print the state table this often (default 30; 0: never)");
    args.option("--state-file", &state_file, "FILE",
                "where the state is kept (default LOG_DIR/launch-state.json)");
    args.flag("--dry-run", &dry_run, "print what would run, and exit");
    args.flag("--show", &show, "print the state of the launcher running this deployment, and exit");
    if (auto code = args.parse_or_exit(argc, argv, 2)) return *code;
    if (role.empty() && std::getenv("NIRTRACK_ROLE")) role = std::getenv("NIRTRACK_ROLE");
    if (!role.empty())
        ::setenv("NIRTRACK_ROLE", role.c_str(), 1);  // ${NIRTRACK_ROLE} in the file, and the children

    Result<launch::Deployment> loaded = launch::load_deployment(file);
    if (!loaded) return std::cerr << "nirtrack launch: " << loaded.message() << "\n", 2;
    launch::Deployment& d = *loaded;
    if (state_file.empty()) state_file = d.log_dir + "/launch-state.json";
    if (show) return show_state(state_file);
    const std::vector<const launch::ServiceEntry*> here = launch::services_for_role(d, role);
    if (here.empty())
        return std::cerr << "nirtrack launch: no service of " << file << " has role '" << role << "'\n", 2;
    if (Status s = launch::resolve_executables(d, here); !s)
        return std::cerr << "nirtrack launch: " << s.message() << "\n", 2;
    const std::vector<std::string> missing = launch::missing_requirements(d, role);
    if (!missing.empty() && !dry_run) {
        for (const auto& m : missing) std::cerr << "nirtrack launch: " << file << ": " << m << "\n";
        std::cerr << "nirtrack launch: nothing started (the setup steps: docs/deployment.md)\n";
        return 2;
    }

    const auto say = [](const std::string& line) {
        std::cout << format_utc(realtime_ns()) << " " << line << "\n" << std::flush;
    };
    say("deployment '" + d.name + "' (" + d.file + "), role " + (role.empty() ? "all" : role) + ", domain " +
        std::to_string(d.domain) + ", " + std::to_string(here.size()) + " service(s), logs in " + d.log_dir);
    if (dry_run) {
        for (const auto& m : missing) std::cout << "  requires: " << m << "\n";
        for (const auto* e : here) {
            std::string line = "  " + e->name + ": " + e->exec_path;
            for (const auto& a : e->args) line += " " + a;
            if (e->nirtrack) line += " --domain " + std::to_string(d.domain) + " --instance " + e->name;
            line += std::string("  [restart ") + launch::restart_policy_name(e->restart.policy) + "]";
            if (!e->start_after.empty()) {
                line += " after";
                for (const auto& a : e->start_after) line += " " + a;
            }
            std::cout << line << "\n";
        }
        return 0;
    }
    launch::Supervisor supervisor(d, here, say);
    if (Status s = supervisor.prepare(); !s)
        return std::cerr << "nirtrack launch: " << s.message() << "\n", 1;
    ::signal(SIGPIPE, SIG_IGN);
    std::string last_state;
    const auto save_state = [&] {
        const std::string now = supervisor.json();
        if (Status s = write_text_file(state_file, now); !s)
            say("cannot write the state file: " + s.message());
    };
    int64_t next_table = monotonic_ns();
    while (!stop_requested()) {
        supervisor.step();
        // The state file changes with every state, not with uptimes: compare without them.
        std::ostringstream key;
        for (const auto& p : supervisor.status())
            key << p.name << int(p.state) << p.pid << p.starts << p.last_exit << ";";
        if (key.str() != last_state || monotonic_ns() >= next_table) {
            last_state = key.str();
            save_state();
        }
        if (status_every > 0 && monotonic_ns() >= next_table) {
            std::cout << supervisor.table() << std::flush;
            next_table = monotonic_ns() + static_cast<int64_t>(status_every * 1e9);
        }
        if (supervisor.finished()) {
            say("every service has ended and none restarts");
            break;
        }
        wait_for_stop(std::chrono::milliseconds(100));
    }
    if (stop_requested()) say("stopping " + std::to_string(here.size()) + " service(s)");
    supervisor.stop();
    save_state();
    std::cout << supervisor.table() << std::flush;
    for (const auto& p : supervisor.status()) {
        if (p.state == launch::ProcessState::kFailed) return 1;
    }
    return 0;
}

}  // namespace nirtrack
