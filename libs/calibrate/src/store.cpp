#include "nirtrack/calibrate/store.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/calibration/plenoptic_description_file.h"

namespace nirtrack::calibrate {

namespace fs = std::filesystem;

namespace {
std::string utc_now(const char* format) {
    const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[64];
    std::strftime(buf, sizeof buf, format, &tm);
    return buf;
}

std::string quote(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') o += '\\';
        o += c;
    }
    return o + "\"";
}
}  // namespace

std::string CalibrationStore::current_version() const {
    std::error_code ec;
    const fs::path target = fs::read_symlink(current_path(), ec);
    if (ec) return {};
    return target.filename().string();
}

Result<std::string> CalibrationStore::begin() const {
    std::error_code ec;
    fs::create_directories(dir_ + "/versions", ec);
    if (ec) return Result<std::string>(Status::error("cannot create " + dir_ + "/versions: " + ec.message()));
    const std::string staging = dir_ + "/.staging-" + std::to_string(::getpid()) + "-" + utc_now("%H%M%S");
    fs::remove_all(staging, ec);
    fs::create_directories(staging, ec);
    if (ec) return Result<std::string>(Status::error("cannot create " + staging + ": " + ec.message()));
    const std::string cur = current_path();
    if (fs::is_directory(cur)) {
        for (const auto& e : fs::directory_iterator(cur)) {
            if (!e.is_regular_file() || e.path().filename() == "report.yaml") continue;
            fs::copy_file(e.path(), fs::path(staging) / e.path().filename(),
                          fs::copy_options::overwrite_existing, ec);
            if (ec)
                return Result<std::string>(
                    Status::error("cannot copy " + e.path().string() + ": " + ec.message()));
        }
    }
    return Result<std::string>(staging);
}

Result<std::string> CalibrationStore::commit(const std::string& staging, const std::string& workflow,
                                             const std::map<std::string, std::string>& quality) const {
    using R = Result<std::string>;
    std::string version = utc_now("%Y%m%dT%H%M%SZ");
    std::error_code ec;
    for (int k = 2; fs::exists(dir_ + "/versions/" + version, ec); ++k)
        version = utc_now("%Y%m%dT%H%M%SZ") + "-" + std::to_string(k);
    {
        std::ofstream f(staging + "/report.yaml");
        f << "# nirtrack calibration version\nversion: " << version
          << "\ncreated_utc: " << utc_now("%Y-%m-%dT%H:%M:%SZ") << "\nworkflow: " << quote(workflow)
          << "\nquality:\n";
        for (const auto& [k, v] : quality) f << "  " << k << ": " << quote(v) << "\n";
        if (!f) return R(Status::error("cannot write " + staging + "/report.yaml"));
    }
    const std::string final_dir = dir_ + "/versions/" + version;
    fs::rename(staging, final_dir, ec);
    if (ec) return R(Status::error("cannot move " + staging + " to " + final_dir + ": " + ec.message()));
    if (Status st = use(version); !st) return R(st);
    return R(version);
}

void CalibrationStore::abandon(const std::string& staging) const {
    std::error_code ec;
    fs::remove_all(staging, ec);
}

Status CalibrationStore::use(const std::string& version) const {
    const std::string target = "versions/" + version;
    std::error_code ec;
    if (version.empty() || version.find('/') != std::string::npos || !fs::is_directory(dir_ + "/" + target)) {
        return Status::error("no calibration version '" + version + "' in " + dir_ + "/versions");
    }
    const std::string tmp = dir_ + "/.current.tmp";
    fs::remove(tmp, ec);
    fs::create_directory_symlink(target, tmp, ec);
    if (ec) return Status::error("cannot create " + tmp + ": " + ec.message());
    fs::rename(tmp, current_path(), ec);  // atomic replace of the link
    if (ec) return Status::error("cannot update " + current_path() + ": " + ec.message());
    return Status::ok();
}

std::vector<VersionInfo> CalibrationStore::list() const {
    std::vector<VersionInfo> out;
    std::error_code ec;
    const std::string cur = current_version();
    if (!fs::is_directory(dir_ + "/versions")) return out;
    for (const auto& e : fs::directory_iterator(dir_ + "/versions", ec)) {
        if (!e.is_directory()) continue;
        VersionInfo v;
        v.version = e.path().filename().string();
        v.path = e.path().string();
        v.current = v.version == cur;
        try {
            const YAML::Node n = YAML::LoadFile(v.path + "/report.yaml");
            if (n["created_utc"]) v.created_utc = n["created_utc"].as<std::string>();
            if (n["workflow"]) v.workflow = n["workflow"].as<std::string>();
            if (n["quality"]) {
                for (const auto& q : n["quality"])
                    v.quality[q.first.as<std::string>()] = q.second.as<std::string>();
            }
        } catch (const std::exception&) {
            v.workflow = "(no readable report.yaml)";
        }
        out.push_back(std::move(v));
    }
    std::sort(out.begin(), out.end(),
              [](const VersionInfo& a, const VersionInfo& b) { return a.version < b.version; });
    return out;
}

LoadedCalibration CalibrationStore::load(const std::string& version_dir) {
    LoadedCalibration out;
    std::error_code ec;
    const fs::path canonical = fs::canonical(version_dir, ec);
    out.version = ec ? fs::path(version_dir).filename().string() : canonical.filename().string();
    if (!fs::is_directory(version_dir)) {
        out.errors.push_back(version_dir + ": no such calibration directory");
        return out;
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(version_dir, ec)) {
        if (e.is_regular_file() && e.path().extension() == ".yaml") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& p : files) {
        const std::string name = p.filename().string();
        if (name == "report.yaml" || name.find(".camera_info.") != std::string::npos) continue;
        if (name == "plenoptic_description.yaml") {
            auto d = calibration::read_plenoptic_description(p.string());
            if (!d) {
                out.errors.push_back(d.message());
                continue;
            }
            out.has_plenoptic = true;
            out.plenoptic = *d;
            continue;
        }
        auto f = calibration::read_calibration_file(p.string());
        if (!f) {
            out.errors.push_back(f.message());
            continue;
        }
        if (f->is_camera) {
            out.cameras.push_back(f->camera);
        } else {
            out.registrations.push_back(f->registration);
        }
    }
    return out;
}

std::optional<LoadedCalibration> CurrentVersionFollower::poll() {
    const std::string version = store_.current_version();
    none_yet_ = version.empty();
    if (none_yet_ || version == served_) return std::nullopt;
    served_ = version;
    return CalibrationStore::load(store_.current_path());
}

}  // namespace nirtrack::calibrate
