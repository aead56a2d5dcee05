// Deployment files (strict parsing, variables, roles, executables) and the
// supervisor on real child processes (restart policies, back-off, stop).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "nirtrack/launch/deployment.h"
#include "nirtrack/launch/supervisor.h"

using namespace nirtrack;
using namespace nirtrack::launch;
namespace fs = std::filesystem;

namespace {

struct TempDir {
    fs::path path;
    TempDir() {
        char tmpl[] = "/tmp/launch_test.XXXXXX";
        path = ::mkdtemp(tmpl);
    }
    ~TempDir() { fs::remove_all(path); }
    std::string write(const std::string& name, const std::string& text) const {
        std::ofstream(path / name) << text;
        return (path / name).string();
    }
};

Result<Deployment> parse(const TempDir& t, const std::string& text) {
    return load_deployment(t.write("d.yaml", text));
}

std::string error_of(const TempDir& t, const std::string& text) {
    Result<Deployment> d = parse(t, text);
    EXPECT_FALSE(d) << text;
    return d ? std::string() : d.message();
}

}  // namespace

TEST(Deployment, ParsesServicesWithDefaultsAndOverrides) {
    TempDir t;
    ::setenv("LAUNCH_TEST_HOST", "10.0.0.7", 1);
    ::unsetenv("LAUNCH_TEST_UNSET");
    Result<Deployment> d = parse(t, R"(
name: lab
domain: 5
working_dir: .
log_dir: logs
bin_dirs: [bin]
env: {A: "1", SERVER: "${LAUNCH_TEST_HOST}:11811"}
restart: {policy: always, backoff_initial_s: 0.2, backoff_max_s: 4, stable_after_s: 10}
stop_timeout_s: 2
services:
  - name: sim
    roles: or
    exec: nirtrack-sim
    args: [--config, "${LAUNCH_TEST_UNSET:-scenario.yaml}"]
  - name: ds
    exec: /usr/bin/env
    restart: never
  - name: track
    roles: [or, gpu]
    exec: nirtrack-track
    nirtrack: false
    start_after: [sim, ds]
    start_delay_s: 1.5
    env: {B: two}
)");
    ASSERT_TRUE(d) << d.message();
    EXPECT_EQ(d->name, "lab");
    EXPECT_EQ(d->domain, 5);
    EXPECT_EQ(d->working_dir, t.path.string());
    EXPECT_EQ(d->log_dir, (t.path / "logs").string());
    ASSERT_EQ(d->bin_dirs.size(), 1u);
    EXPECT_EQ(d->env.at("SERVER"), "10.0.0.7:11811");
    EXPECT_DOUBLE_EQ(d->stop_timeout_s, 2);
    ASSERT_EQ(d->services.size(), 3u);
    const ServiceEntry& sim = d->services[0];
    EXPECT_EQ(sim.roles, std::vector<std::string>{"or"});
    EXPECT_TRUE(sim.nirtrack);
    EXPECT_EQ(sim.args[1], "scenario.yaml");
    EXPECT_EQ(sim.restart.policy, RestartPolicy::kAlways);
    EXPECT_DOUBLE_EQ(sim.restart.backoff_max_s, 4);
    EXPECT_FALSE(d->services[1].nirtrack);  // not a nirtrack- executable
    EXPECT_EQ(d->services[1].restart.policy, RestartPolicy::kNever);
    EXPECT_DOUBLE_EQ(d->services[1].restart.backoff_initial_s, 0.2);  // the file's defaults stay
    const ServiceEntry& track = d->services[2];
    EXPECT_FALSE(track.nirtrack);
    EXPECT_EQ(track.start_after.size(), 2u);
    EXPECT_DOUBLE_EQ(track.start_delay_s, 1.5);
    EXPECT_EQ(track.env.at("B"), "two");
    EXPECT_EQ(services_for_role(*d, "or").size(), 3u);
    EXPECT_EQ(services_for_role(*d, "gpu").size(), 2u);  // ds has no roles: every host
    EXPECT_EQ(services_for_role(*d, "").size(), 3u);
    EXPECT_EQ(services_for_role(*d, "nobody").size(), 1u);
}

TEST(Deployment, MistakesAreErrorsThatSayWhereAndWhat) {
    TempDir t;
    ::unsetenv("LAUNCH_TEST_UNSET");
    EXPECT_NE(error_of(t, "services: [{name: a, exec: x}]\nsurprise: 1\n").find("unknown key 'surprise'"),
              std::string::npos);
    EXPECT_NE(error_of(t, "services: [{name: a, exec: x, restrat: always}]\n")
                  .find("d.yaml:1: unknown key 'restrat' in service 'a'"),
              std::string::npos);
    EXPECT_NE(error_of(t, "services: [{name: a}]\n").find("service 'a' has no 'exec'"), std::string::npos);
    EXPECT_NE(error_of(t, "services: [{exec: x}]\n").find("without a 'name'"), std::string::npos);
    EXPECT_NE(
        error_of(t, "services: [{name: a, exec: x}, {name: a, exec: y}]\n").find("two services named 'a'"),
        std::string::npos);
    EXPECT_NE(error_of(t, "services: [{name: 'a b', exec: x}]\n").find("a name is"), std::string::npos);
    EXPECT_NE(
        error_of(t, "services: [{name: a, exec: x, restart: sometimes}]\n").find("'sometimes' is not always"),
        std::string::npos);
    EXPECT_NE(error_of(t, "services: [{name: a, exec: x, start_after: [b]}]\n")
                  .find("'b', which is not in the file"),
              std::string::npos);
    EXPECT_NE(
        error_of(t, "services: [{name: a, exec: x, start_after: b}, {name: b, exec: x, start_after: a}]\n")
            .find("forms a cycle"),
        std::string::npos);
    EXPECT_NE(
        error_of(t, "domain: 300\nservices: [{name: a, exec: x}]\n").find("domain '300' is not a number in"),
        std::string::npos);
    EXPECT_NE(error_of(t, "services: [{name: a, exec: '${LAUNCH_TEST_UNSET}'}]\n")
                  .find("LAUNCH_TEST_UNSET is not set"),
              std::string::npos);
    EXPECT_NE(error_of(t, "services: []\n").find("non-empty list"), std::string::npos);
    EXPECT_NE(
        error_of(t, "services: [{name: a, exec: x, restart: {backoff_initial_s: 5, backoff_max_s: 1}}]\n")
            .find("backoff_max_s is less"),
        std::string::npos);
    EXPECT_NE(error_of(t, "[unclosed\n").find("not YAML"), std::string::npos);
    EXPECT_NE(load_deployment((t.path / "missing.yaml").string()).message().find("cannot read"),
              std::string::npos);
}

TEST(Deployment, VariablesAndBackoff) {
    ::setenv("LAUNCH_TEST_X", "abc", 1);
    EXPECT_EQ(expand_variables("a${LAUNCH_TEST_X}b").value(), "aabcb");
    EXPECT_EQ(expand_variables("${LAUNCH_TEST_NOPE:-dflt}").value(), "dflt");
    EXPECT_EQ(expand_variables("cost $5").value(), "cost $5");
    EXPECT_FALSE(expand_variables("${LAUNCH_TEST_X"));
    EXPECT_FALSE(expand_variables("${bad name}"));
    RestartOptions r;
    r.backoff_initial_s = 0.5;
    r.backoff_max_s = 3;
    EXPECT_DOUBLE_EQ(backoff_delay_s(r, 0), 0.5);
    EXPECT_DOUBLE_EQ(backoff_delay_s(r, 1), 1.0);
    EXPECT_DOUBLE_EQ(backoff_delay_s(r, 2), 2.0);
    EXPECT_DOUBLE_EQ(backoff_delay_s(r, 3), 3.0);
    EXPECT_DOUBLE_EQ(backoff_delay_s(r, 100), 3.0);
}

TEST(Deployment, ExecutablesAreFoundInBinDirsOneLevelDownOrPath) {
    TempDir t;
    fs::create_directories(t.path / "bin" / "track");
    const std::string exe = t.write("bin/track/nirtrack-fake", "#!/bin/sh\nexit 0\n");
    fs::permissions(exe, fs::perms::owner_all);
    Result<Deployment> d =
        parse(t, "bin_dirs: [bin]\nservices: [{name: a, exec: nirtrack-fake}, {name: b, exec: sh}]\n");
    ASSERT_TRUE(d) << d.message();
    ASSERT_TRUE(resolve_executables(*d, services_for_role(*d, "")));
    EXPECT_EQ(d->services[0].exec_path, exe);
    EXPECT_EQ(fs::path(d->services[1].exec_path).filename(), "sh");
    Result<Deployment> bad = parse(t, "bin_dirs: [bin]\nservices: [{name: a, exec: nirtrack-none}]\n");
    ASSERT_TRUE(bad);
    const Status s = resolve_executables(*bad, services_for_role(*bad, ""));
    EXPECT_NE(s.message().find("'nirtrack-none' not found in"), std::string::npos) << s.message();
}

// ---- the supervisor on real processes ---------------------------------------

namespace {

Deployment shell_deployment(const TempDir& t, const std::string& services) {
    Result<Deployment> d =
        parse(t,
              "log_dir: logs\nstop_timeout_s: 1\nrestart: {backoff_initial_s: 0.1, backoff_max_s: 0.4}\n"
              "services:\n" +
                  services);
    EXPECT_TRUE(d) << d.message();
    EXPECT_TRUE(resolve_executables(*d, services_for_role(*d, "")));
    return *d;
}

void run_for(Supervisor& s, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
        s.step();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

const ProcessStatus& by_name(const std::vector<ProcessStatus>& v, const std::string& name) {
    for (const auto& p : v) {
        if (p.name == name) return p;
    }
    throw std::runtime_error("no " + name);
}

}  // namespace

TEST(Supervisor, RestartsByPolicyWithBackoffAndStopsEverything) {
    TempDir t;
    Deployment d = shell_deployment(t, R"(
  - {name: crashes, exec: sh, args: [-c, "echo out; exit 3"], restart: on-failure}
  - {name: done, exec: sh, args: [-c, "exit 0"], restart: on-failure}
  - {name: once, exec: sh, args: [-c, "exit 4"], restart: never}
  - {name: runs, exec: sleep, args: ["30"], restart: always}
  - {name: later, exec: sleep, args: ["30"], start_after: [runs], start_delay_s: 0.5}
)");
    std::vector<std::string> events;
    Supervisor s(d, services_for_role(d, ""), [&](const std::string& e) { events.push_back(e); });
    ASSERT_TRUE(s.prepare());
    run_for(s, 0.2);
    EXPECT_EQ(by_name(s.status(), "later").state, ProcessState::kWaiting);  // runs has not run 0.5 s yet
    run_for(s, 1.3);
    const auto st = s.status();
    // Back-off 0.1, 0.2, 0.4, 0.4 ...: 5-7 starts in 1.5 s, not hundreds.
    EXPECT_GE(by_name(st, "crashes").starts, 4);
    EXPECT_LE(by_name(st, "crashes").starts, 8);
    EXPECT_EQ(by_name(st, "crashes").last_exit, "exit 3");
    EXPECT_EQ(by_name(st, "done").state, ProcessState::kExited);
    EXPECT_EQ(by_name(st, "done").starts, 1);
    EXPECT_EQ(by_name(st, "once").state, ProcessState::kFailed);
    EXPECT_EQ(by_name(st, "runs").state, ProcessState::kRunning);
    EXPECT_EQ(by_name(st, "later").state, ProcessState::kRunning);
    // A SIGKILLed service is restarted (policy always), the others are left alone.
    const pid_t runs = by_name(st, "runs").pid, later = by_name(st, "later").pid;
    ASSERT_GT(runs, 0);
    ::kill(runs, SIGKILL);
    run_for(s, 0.5);
    const auto after = s.status();
    EXPECT_EQ(by_name(after, "runs").state, ProcessState::kRunning);
    EXPECT_NE(by_name(after, "runs").pid, runs);
    EXPECT_EQ(by_name(after, "runs").starts, 2);
    EXPECT_NE(by_name(after, "runs").last_exit.find("signal 9"), std::string::npos);
    EXPECT_EQ(by_name(after, "later").pid, later);
    // Output went to the log, after the launcher's banner.
    std::ifstream log(t.path / "logs" / "crashes.log");
    std::string first, second;
    std::getline(log, first);
    std::getline(log, second);
    EXPECT_EQ(first.rfind("=== nirtrack launch ", 0), 0u) << first;
    EXPECT_EQ(second, "out");
    EXPECT_NE(s.table().find("crashes"), std::string::npos);
    EXPECT_NE(s.json().find("\"launcher_pid\""), std::string::npos);
    s.stop();
    for (const auto& p : s.status()) {
        EXPECT_NE(p.state, ProcessState::kRunning) << p.name;
        EXPECT_NE(p.state, ProcessState::kBackoff) << p.name;
    }
    EXPECT_NE(::kill(by_name(after, "runs").pid, 0), 0);  // gone
    EXPECT_TRUE(s.finished());
}

TEST(Supervisor, AServiceThatIgnoresSigintIsKilledAfterTheStopTimeout) {
    TempDir t;
    Deployment d = shell_deployment(t, R"(
  - {name: stubborn, exec: sh, args: [-c, "trap '' INT; while true; do sleep 0.1; done"]}
)");
    std::vector<std::string> events;
    Supervisor s(d, services_for_role(d, ""), [&](const std::string& e) { events.push_back(e); });
    ASSERT_TRUE(s.prepare());
    run_for(s, 0.3);
    const auto t0 = std::chrono::steady_clock::now();
    s.stop();
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GE(took, 0.9);
    EXPECT_LT(took, 3.0);
    EXPECT_EQ(s.status()[0].state, ProcessState::kStopped);
    bool killed = false;
    for (const auto& e : events) killed |= e.find("SIGKILL") != std::string::npos;
    EXPECT_TRUE(killed);
}

TEST(Supervisor, ChildrenGetTheEnvironmentTheWorkingDirAndTheirArguments) {
    TempDir t;
    ::setenv("LAUNCH_TEST_INHERITED", "from-launcher", 1);
    Result<Deployment> d = parse(
        t,
        "log_dir: logs\nenv: {NT_A: file, NT_B: file}\nservices:\n"
        "  - {name: env, exec: sh, args: [-c, 'echo \"$NT_A $NT_B $LAUNCH_TEST_INHERITED $(pwd) $0\"', arg0],"
        " env: {NT_B: service}, restart: never}\n");
    ASSERT_TRUE(d) << d.message();
    ASSERT_TRUE(resolve_executables(*d, services_for_role(*d, "")));
    Supervisor s(*d, services_for_role(*d, ""), [](const std::string&) {});
    ASSERT_TRUE(s.prepare());
    for (int i = 0; i < 100 && !s.finished(); ++i) {
        s.step();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(s.finished());
    EXPECT_EQ(s.status()[0].state, ProcessState::kExited);
    std::ifstream log(t.path / "logs" / "env.log");
    std::string banner, line;
    std::getline(log, banner);
    std::getline(log, line);
    EXPECT_EQ(line, "file service from-launcher " + t.path.string() + " arg0");
}

TEST(Deployment, AMapWhereAValueBelongsIsAnErrorNotACrash) {
    TempDir t;
    Result<Deployment> d = parse(t, "services: [{name: a, exec: x}]\n? [a, b]\n: 1\n");
    ASSERT_FALSE(d);
    EXPECT_NE(d.message().find("d.yaml"), std::string::npos) << d.message();
    Result<Deployment> e = parse(t, "services: [{name: {x: 1}, exec: x}]\n");
    ASSERT_FALSE(e);
}

TEST(Supervisor, AServiceAfterAFailedOneIsNotStartedAndAfterAOneShotItIs) {
    TempDir t;
    Deployment d = shell_deployment(t, R"(
  - {name: setup, exec: sh, args: [-c, "exit 0"], restart: never}
  - {name: broken, exec: sh, args: [-c, "exit 2"], restart: never}
  - {name: after-setup, exec: sh, args: [-c, "exit 0"], start_after: [setup], restart: never}
  - {name: after-broken, exec: sh, args: [-c, "exit 0"], start_after: [broken], start_delay_s: 0.5, restart: never}
)");
    std::vector<std::string> events;
    Supervisor s(d, services_for_role(d, ""), [&](const std::string& e) { events.push_back(e); });
    ASSERT_TRUE(s.prepare());
    for (int i = 0; i < 100 && !s.finished(); ++i) {
        s.step();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(s.finished());  // the launcher ends rather than waiting forever
    const auto st = s.status();
    EXPECT_EQ(by_name(st, "after-setup").state, ProcessState::kExited);
    EXPECT_EQ(by_name(st, "after-broken").state, ProcessState::kFailed);
    EXPECT_EQ(by_name(st, "after-broken").starts, 0);
    EXPECT_NE(by_name(st, "after-broken").last_exit.find("broken failed"), std::string::npos);
}

TEST(Deployment, RequirementsOfTheRoleThatAreMissingSayHowToMakeThem) {
    TempDir t;
    fs::create_directories(t.path / "sec");
    Result<Deployment> d = parse(t, R"(
working_dir: .
requires:
  - {path: sec, what: the DDS Security folder, setup: make-security.sh sec}
  - {path: cal/current, what: the calibration, setup: calibrate-bench.sh cal, roles: [or]}
services: [{name: a, exec: x}]
)");
    ASSERT_TRUE(d) << d.message();
    ASSERT_EQ(d->requirements.size(), 2u);
    EXPECT_EQ(d->requirements[1].path, (t.path / "cal/current").string());
    EXPECT_TRUE(missing_requirements(*d, "gpu").empty());  // the calibration is the OR host's
    const std::vector<std::string> missing = missing_requirements(*d, "or");
    ASSERT_EQ(missing.size(), 1u);
    EXPECT_NE(missing[0].find("the calibration (" + (t.path / "cal/current").string() +
                              ") is missing; make it with: calibrate-bench.sh cal"),
              std::string::npos)
        << missing[0];
    EXPECT_EQ(missing_requirements(*d, "").size(), 1u);
    fs::create_directories(t.path / "cal/current");
    EXPECT_TRUE(missing_requirements(*d, "or").empty());
    EXPECT_NE(error_of(t, "requires: [{path: x}]\nservices: [{name: a, exec: x}]\n")
                  .find("needs 'path' and 'setup'"),
              std::string::npos);
    EXPECT_NE(error_of(t, "requires: [{path: x, setup: y, when: z}]\nservices: [{name: a, exec: x}]\n")
                  .find("unknown key 'when' in a requirement"),
              std::string::npos);
    EXPECT_NE(error_of(t, "requires: x\nservices: [{name: a, exec: x}]\n").find("'requires' is a list"),
              std::string::npos);
}
