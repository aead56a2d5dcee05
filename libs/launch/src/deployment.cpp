#include "nirtrack/launch/deployment.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <set>

namespace nirtrack::launch {

namespace fs = std::filesystem;

namespace {

// "FILE:LINE" of a node, for messages.
std::string where(const std::string& file, const YAML::Node& node) {
    const YAML::Mark m = node.Mark();
    return m.line >= 0 ? file + ":" + std::to_string(m.line + 1) : file;
}

Status check_keys(const std::string& file, const YAML::Node& map, const std::string& what,
                  const std::set<std::string>& known) {
    for (const auto& kv : map) {
        const std::string key = kv.first.as<std::string>();
        if (!known.count(key)) {
            std::string list;
            for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
            return Status::error(where(file, kv.first) + ": unknown key '" + key + "' in " + what +
                                 " (known: " + list + ")");
        }
    }
    return Status::ok();
}

Result<std::string> scalar(const std::string& file, const YAML::Node& n, const std::string& what) {
    if (!n.IsScalar())
        return Result<std::string>::error(where(file, n) + ": " + what + " must be a single value");
    Result<std::string> e = expand_variables(n.as<std::string>());
    if (!e) return Result<std::string>::error(where(file, n) + ": " + what + ": " + e.message());
    return e;
}

Result<double> number(const std::string& file, const YAML::Node& n, const std::string& what, double lo,
                      double hi) {
    Result<std::string> s = scalar(file, n, what);
    if (!s) return s.status();
    char* end = nullptr;
    const double v = std::strtod(s->c_str(), &end);
    if (s->empty() || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
        return Result<double>::error(where(file, n) + ": " + what + " '" + *s + "' is not a number in [" +
                                     std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return v;
}

Result<std::vector<std::string>> string_list(const std::string& file, const YAML::Node& n,
                                             const std::string& what) {
    std::vector<std::string> out;
    if (n.IsScalar()) {
        Result<std::string> s = scalar(file, n, what);
        if (!s) return s.status();
        out.push_back(*s);
        return out;
    }
    if (!n.IsSequence())
        return Result<std::vector<std::string>>::error(where(file, n) + ": " + what + " must be a list");
    for (const auto& item : n) {
        Result<std::string> s = scalar(file, item, what + " item");
        if (!s) return s.status();
        out.push_back(*s);
    }
    return out;
}

Status string_map(const std::string& file, const YAML::Node& n, const std::string& what,
                  std::map<std::string, std::string>& out) {
    if (!n.IsMap()) return Status::error(where(file, n) + ": " + what + " must be a map of NAME: value");
    for (const auto& kv : n) {
        Result<std::string> v = scalar(file, kv.second, what + "." + kv.first.as<std::string>());
        if (!v) return v.status();
        out[kv.first.as<std::string>()] = *v;
    }
    return Status::ok();
}

Status restart_options(const std::string& file, const YAML::Node& n, const std::string& what,
                       RestartOptions& r) {
    if (n.IsScalar()) {  // "restart: always" is short for the policy alone
        Result<std::string> p = scalar(file, n, what);
        if (!p) return p.status();
        if (*p == "always") {
            r.policy = RestartPolicy::kAlways;
        } else if (*p == "on-failure") {
            r.policy = RestartPolicy::kOnFailure;
        } else if (*p == "never") {
            r.policy = RestartPolicy::kNever;
        } else {
            return Status::error(where(file, n) + ": " + what + " '" + *p +
                                 "' is not always, on-failure or never");
        }
        return Status::ok();
    }
    if (!n.IsMap()) return Status::error(where(file, n) + ": " + what + " must be a policy or a map");
    if (Status s =
            check_keys(file, n, what, {"policy", "backoff_initial_s", "backoff_max_s", "stable_after_s"});
        !s) {
        return s;
    }
    if (n["policy"]) {
        if (Status s = restart_options(file, n["policy"], what + ".policy", r); !s) return s;
    }
    for (auto [key, target] :
         {std::pair{"backoff_initial_s", &r.backoff_initial_s}, std::pair{"backoff_max_s", &r.backoff_max_s},
          std::pair{"stable_after_s", &r.stable_after_s}}) {
        if (!n[key]) continue;
        Result<double> v = number(file, n[key], what + "." + key, 0.0, 86400.0);
        if (!v) return v.status();
        *target = *v;
    }
    if (r.backoff_max_s < r.backoff_initial_s) {
        return Status::error(where(file, n) + ": " + what + ": backoff_max_s is less than backoff_initial_s");
    }
    return Status::ok();
}

std::string absolute(const std::string& base, const std::string& path) {
    const fs::path p(path);
    std::string out = (p.is_absolute() ? p : fs::path(base) / p).lexically_normal().string();
    if (out.size() > 1 && out.back() == '/') out.pop_back();  // "dir/." -> "dir"
    return out;
}

bool executable(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

}  // namespace

const char* restart_policy_name(RestartPolicy p) {
    switch (p) {
        case RestartPolicy::kAlways:
            return "always";
        case RestartPolicy::kOnFailure:
            return "on-failure";
        case RestartPolicy::kNever:
            return "never";
    }
    return "?";
}

Result<std::string> expand_variables(const std::string& text) {
    std::string out;
    for (size_t i = 0; i < text.size(); ++i) {
        if (text[i] != '$' || i + 1 >= text.size() || text[i + 1] != '{') {
            out.push_back(text[i]);
            continue;
        }
        const size_t close = text.find('}', i + 2);
        if (close == std::string::npos) return Result<std::string>::error("unclosed '${' in '" + text + "'");
        const std::string inner = text.substr(i + 2, close - i - 2);
        const size_t dflt = inner.find(":-");
        const std::string name = inner.substr(0, dflt);
        if (name.empty() || !std::all_of(name.begin(), name.end(), [](char c) {
                return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
            })) {
            return Result<std::string>::error("'${" + inner + "}' does not name an environment variable");
        }
        const char* value = std::getenv(name.c_str());
        if (value != nullptr && *value != '\0') {
            out += value;
        } else if (dflt != std::string::npos) {
            out += inner.substr(dflt + 2);
        } else {
            return Result<std::string>::error("environment variable " + name + " is not set (write ${" +
                                              name + ":-default} for a default)");
        }
        i = close;
    }
    return out;
}

double backoff_delay_s(const RestartOptions& r, int consecutive) {
    const double d = r.backoff_initial_s * std::pow(2.0, std::min(consecutive, 30));
    return std::min(d, r.backoff_max_s);
}

namespace {
Result<Deployment> load_deployment_unchecked(const std::string& file);
}  // namespace

Result<Deployment> load_deployment(const std::string& file) {
    try {
        return load_deployment_unchecked(file);
    } catch (const YAML::Exception& e) {  // e.g. a map where a name belongs
        return Result<Deployment>::error(file + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
    }
}

namespace {

Result<Deployment> load_deployment_unchecked(const std::string& file) {
    using R = Result<Deployment>;
    YAML::Node root;
    try {
        root = YAML::LoadFile(file);
    } catch (const YAML::BadFile&) {
        return R::error(file + ": cannot read the deployment file");
    } catch (const YAML::Exception& e) {
        return R::error(file + ":" + std::to_string(e.mark.line + 1) + ": not YAML: " + e.msg);
    }
    if (!root.IsMap()) return R::error(file + ": a deployment file is a map (name, services, ...)");
    if (Status s = check_keys(file, root, "the deployment",
                              {"name", "domain", "working_dir", "log_dir", "bin_dirs", "env", "restart",
                               "stop_timeout_s", "requires", "services"});
        !s) {
        return R(s);
    }
    Deployment d;
    d.file = fs::absolute(file).lexically_normal().string();
    const std::string folder = fs::path(d.file).parent_path().string();
    d.name = fs::path(file).stem().string();
    if (root["name"]) {
        Result<std::string> n = scalar(file, root["name"], "name");
        if (!n) return R(n.status());
        d.name = *n;
    }
    if (root["domain"]) {
        Result<double> v = number(file, root["domain"], "domain", 0, 232);
        if (!v) return R(v.status());
        if (*v != std::floor(*v))
            return R::error(where(file, root["domain"]) + ": domain must be an integer");
        d.domain = static_cast<int>(*v);
    }
    d.working_dir = folder;
    if (root["working_dir"]) {
        Result<std::string> w = scalar(file, root["working_dir"], "working_dir");
        if (!w) return R(w.status());
        d.working_dir = absolute(folder, *w);
    }
    d.log_dir = absolute(d.working_dir, "nirtrack-logs/" + d.name);
    if (root["log_dir"]) {
        Result<std::string> l = scalar(file, root["log_dir"], "log_dir");
        if (!l) return R(l.status());
        d.log_dir = absolute(d.working_dir, *l);
    }
    if (root["bin_dirs"]) {
        Result<std::vector<std::string>> b = string_list(file, root["bin_dirs"], "bin_dirs");
        if (!b) return R(b.status());
        for (const auto& dir : *b) d.bin_dirs.push_back(absolute(d.working_dir, dir));
    }
    if (root["env"]) {
        if (Status s = string_map(file, root["env"], "env", d.env); !s) return R(s);
    }
    RestartOptions defaults;
    if (root["restart"]) {
        if (Status s = restart_options(file, root["restart"], "restart", defaults); !s) return R(s);
    }
    if (root["stop_timeout_s"]) {
        Result<double> v = number(file, root["stop_timeout_s"], "stop_timeout_s", 0.1, 600);
        if (!v) return R(v.status());
        d.stop_timeout_s = *v;
    }
    if (root["requires"]) {
        const YAML::Node list = root["requires"];
        if (!list.IsSequence())
            return R::error(where(file, list) + ": 'requires' is a list of {path, what, setup, roles}");
        for (const auto& n : list) {
            if (!n.IsMap())
                return R::error(where(file, n) + ": each requirement is a map (path, what, setup, roles)");
            if (Status s = check_keys(file, n, "a requirement", {"path", "what", "setup", "roles"}); !s)
                return R(s);
            if (!n["path"] || !n["setup"])
                return R::error(where(file, n) + ": a requirement needs 'path' and 'setup'");
            Requirement q;
            Result<std::string> path = scalar(file, n["path"], "requires: path");
            if (!path) return R(path.status());
            q.path = absolute(d.working_dir, *path);
            Result<std::string> setup = scalar(file, n["setup"], "requires: setup");
            if (!setup) return R(setup.status());
            q.setup = *setup;
            q.what = fs::path(q.path).filename().string();
            if (n["what"]) {
                Result<std::string> what = scalar(file, n["what"], "requires: what");
                if (!what) return R(what.status());
                q.what = *what;
            }
            if (n["roles"]) {
                Result<std::vector<std::string>> r = string_list(file, n["roles"], "requires: roles");
                if (!r) return R(r.status());
                q.roles = *r;
            }
            d.requirements.push_back(std::move(q));
        }
    }
    const YAML::Node services = root["services"];
    if (!services || !services.IsSequence() || services.size() == 0) {
        return R::error(file + ": 'services' must be a non-empty list");
    }
    std::set<std::string> names;
    for (const auto& n : services) {
        if (!n.IsMap()) return R::error(where(file, n) + ": each service is a map (name, exec, ...)");
        if (!n["name"]) return R::error(where(file, n) + ": a service without a 'name'");
        ServiceEntry e;
        Result<std::string> name = scalar(file, n["name"], "name");
        if (!name) return R(name.status());
        e.name = *name;
        const std::string what = "service '" + e.name + "'";
        if (e.name.empty() || e.name.size() > 60 || !std::all_of(e.name.begin(), e.name.end(), [](char c) {
                return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
            })) {
            return R::error(where(file, n["name"]) + ": " + what +
                            ": a name is 1-60 letters, digits, '-' or '_'");
        }
        if (!names.insert(e.name).second)
            return R::error(where(file, n["name"]) + ": two services named '" + e.name + "'");
        if (Status s = check_keys(file, n, what,
                                  {"name", "roles", "exec", "args", "nirtrack", "env", "start_after",
                                   "start_delay_s", "restart"});
            !s) {
            return R(s);
        }
        if (!n["exec"]) return R::error(where(file, n) + ": " + what + " has no 'exec'");
        Result<std::string> exec = scalar(file, n["exec"], what + ": exec");
        if (!exec) return R(exec.status());
        e.exec = *exec;
        e.nirtrack = fs::path(e.exec).filename().string().rfind("nirtrack-", 0) == 0;
        if (n["nirtrack"]) {
            Result<std::string> b = scalar(file, n["nirtrack"], what + ": nirtrack");
            if (!b) return R(b.status());
            if (*b != "true" && *b != "false")
                return R::error(where(file, n["nirtrack"]) + ": " + what + ": nirtrack is true or false");
            e.nirtrack = *b == "true";
        }
        if (n["roles"]) {
            Result<std::vector<std::string>> r = string_list(file, n["roles"], what + ": roles");
            if (!r) return R(r.status());
            e.roles = *r;
        }
        if (n["args"]) {
            Result<std::vector<std::string>> a = string_list(file, n["args"], what + ": args");
            if (!a) return R(a.status());
            e.args = *a;
        }
        if (n["env"]) {
            if (Status s = string_map(file, n["env"], what + ": env", e.env); !s) return R(s);
        }
        if (n["start_after"]) {
            Result<std::vector<std::string>> a = string_list(file, n["start_after"], what + ": start_after");
            if (!a) return R(a.status());
            e.start_after = *a;
        }
        if (n["start_delay_s"]) {
            Result<double> v = number(file, n["start_delay_s"], what + ": start_delay_s", 0, 600);
            if (!v) return R(v.status());
            e.start_delay_s = *v;
        }
        e.restart = defaults;
        if (n["restart"]) {
            if (Status s = restart_options(file, n["restart"], what + ": restart", e.restart); !s)
                return R(s);
        }
        d.services.push_back(std::move(e));
    }
    // Dependencies exist and have no cycle.
    std::map<std::string, const ServiceEntry*> by_name;
    for (const auto& e : d.services) by_name[e.name] = &e;
    for (const auto& e : d.services) {
        for (const auto& dep : e.start_after) {
            if (!by_name.count(dep))
                return R::error(file + ": service '" + e.name + "' starts after '" + dep +
                                "', which is not in the file");
        }
    }
    std::map<std::string, int> mark;  // 1 visiting, 2 done
    std::function<bool(const ServiceEntry&)> acyclic = [&](const ServiceEntry& e) {
        if (mark[e.name] == 2) return true;
        if (mark[e.name] == 1) return false;
        mark[e.name] = 1;
        for (const auto& dep : e.start_after) {
            if (!acyclic(*by_name[dep])) return false;
        }
        mark[e.name] = 2;
        return true;
    };
    for (const auto& e : d.services) {
        if (!acyclic(e))
            return R::error(file + ": the start_after of service '" + e.name + "' forms a cycle");
    }
    return d;
}

}  // namespace

namespace {
// Whether something with `roles` (none: every role) belongs to host role `role` ("" or "all": every one).
bool for_role(const std::vector<std::string>& roles, const std::string& role) {
    return role.empty() || role == "all" || roles.empty() ||
           std::find(roles.begin(), roles.end(), role) != roles.end();
}
}  // namespace

std::vector<const ServiceEntry*> services_for_role(const Deployment& d, const std::string& role) {
    std::vector<const ServiceEntry*> out;
    for (const auto& e : d.services) {
        if (for_role(e.roles, role)) out.push_back(&e);
    }
    return out;
}

std::vector<std::string> missing_requirements(const Deployment& d, const std::string& role) {
    std::vector<std::string> out;
    for (const auto& q : d.requirements) {
        std::error_code ec;
        if (for_role(q.roles, role) && !fs::exists(q.path, ec)) {
            out.push_back(q.what + " (" + q.path + ") is missing; make it with: " + q.setup);
        }
    }
    return out;
}

Status resolve_executables(Deployment& d, const std::vector<const ServiceEntry*>& which) {
    for (const ServiceEntry* w : which) {
        ServiceEntry& e = const_cast<ServiceEntry&>(*w);
        std::vector<std::string> looked;
        if (e.exec.find('/') != std::string::npos) {
            const std::string p = absolute(d.working_dir, e.exec);
            if (executable(p)) {
                e.exec_path = p;
                continue;
            }
            return Status::error(d.file + ": service '" + e.name + "': " + p + " is not an executable file");
        }
        for (const auto& dir : d.bin_dirs) {
            if (executable(fs::path(dir) / e.exec)) {
                e.exec_path = (fs::path(dir) / e.exec).string();
                break;
            }
            std::error_code ec;
            for (const auto& sub : fs::directory_iterator(dir, ec)) {
                if (sub.is_directory(ec) && executable(sub.path() / e.exec)) {
                    e.exec_path = (sub.path() / e.exec).string();
                    break;
                }
            }
            if (!e.exec_path.empty()) break;
            looked.push_back(dir);
        }
        if (!e.exec_path.empty()) continue;
        const char* path = std::getenv("PATH");
        std::string rest = path ? path : "";
        while (!rest.empty() && e.exec_path.empty()) {
            const size_t colon = rest.find(':');
            const std::string dir = rest.substr(0, colon);
            rest = colon == std::string::npos ? std::string() : rest.substr(colon + 1);
            // absolute: the child changes to working_dir before it executes this
            if (!dir.empty() && executable(fs::path(dir) / e.exec))
                e.exec_path = fs::absolute(fs::path(dir) / e.exec).string();
        }
        if (e.exec_path.empty()) {
            std::string list;
            for (const auto& l : looked) list += l + ", ";
            return Status::error(d.file + ": service '" + e.name + "': '" + e.exec + "' not found in " +
                                 list + "PATH");
        }
    }
    return Status::ok();
}

}  // namespace nirtrack::launch
