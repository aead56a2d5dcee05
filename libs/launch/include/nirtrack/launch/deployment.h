// A deployment file (DEPLOYMENT.yaml) for `nirtrack launch`: which services
// run on which host role, with which arguments, environment and restart
// policy. Parsed strictly: an unknown key, a missing exec, a bad policy, a
// duplicate name or a dependency that does not exist is an error naming the
// file, the service and the key. No processes here (supervisor.h) and no DDS.
// docs/deployment.md describes the format; deploy/deployments/ has examples.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack::launch {

enum class RestartPolicy { kAlways, kOnFailure, kNever };

struct RestartOptions {
    RestartPolicy policy = RestartPolicy::kOnFailure;
    double backoff_initial_s = 0.5;  // first restart after this; doubled per quick failure
    double backoff_max_s = 30.0;
    double stable_after_s = 30.0;  // a run this long resets the back-off
};

struct ServiceEntry {
    std::string name;                // instance name: --instance, log file, state table
    std::vector<std::string> roles;  // host roles it runs on; empty: every role
    std::string exec;                // as written in the file
    std::string exec_path;           // resolved (absolute) by resolve_executables()
    std::vector<std::string> args;
    bool nirtrack = true;  // pass --domain D --instance NAME (nirtrack services)
    std::map<std::string, std::string> env;
    std::vector<std::string> start_after;  // names that must be running first
    double start_delay_s = 0.0;            // ... for this long
    RestartOptions restart;
};

// A file or folder that must exist before any service of the role starts:
// what a setup step makes (DDS Security identities, a calibration). Missing,
// `nirtrack launch` starts nothing and prints `setup`.
struct Requirement {
    std::string path;                // absolute (relative in the file: to working_dir)
    std::string what;                // what it is, for the message
    std::string setup;               // the command that makes it
    std::vector<std::string> roles;  // host roles that need it; empty: every role
};

struct Deployment {
    std::string file;  // the deployment file
    std::string name;
    int domain = 0;
    std::string working_dir;            // absolute; processes run here
    std::string log_dir;                // absolute
    std::vector<std::string> bin_dirs;  // absolute
    std::map<std::string, std::string> env;
    double stop_timeout_s = 5.0;            // SIGINT, then SIGKILL after this
    std::vector<Requirement> requirements;  // the file's `requires`
    std::vector<ServiceEntry> services;
};

// Reads and checks FILE. `${VAR}` and `${VAR:-default}` in any string value are
// replaced from the environment (an unset variable without a default is an
// error), so one file serves every host with a per-host environment file.
// Relative working_dir is relative to the file's folder; log_dir and bin_dirs
// to working_dir.
Result<Deployment> load_deployment(const std::string& file);

// The services of `role` ("" or "all": every service), in file order.
std::vector<const ServiceEntry*> services_for_role(const Deployment& d, const std::string& role);

// The requirements of `role` ("" or "all": every one) that do not exist, each
// as "WHAT (PATH) is missing; make it with: SETUP".
std::vector<std::string> missing_requirements(const Deployment& d, const std::string& role);

// Finds each service's executable: a path (with a '/') relative to
// working_dir, else the first bin_dir (or bin_dir/<sub>/, one level down)
// holding it, else PATH. Fills exec_path; an executable not found is an error
// naming the service and where it looked.
Status resolve_executables(Deployment& d, const std::vector<const ServiceEntry*>& which);

// ${VAR} / ${VAR:-default} expansion (exposed for tests).
Result<std::string> expand_variables(const std::string& text);

// The wait before restart number `consecutive` (0: the first restart).
double backoff_delay_s(const RestartOptions& r, int consecutive);

const char* restart_policy_name(RestartPolicy p);

}  // namespace nirtrack::launch
