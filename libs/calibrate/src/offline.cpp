#include "nirtrack/calibrate/offline.h"

#include <filesystem>

#include "nirtrack/calibrate/store.h"
#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/calibration/plenoptic_description_file.h"

namespace nirtrack::calibrate {

int offline_command(const std::string& command, const std::vector<std::string>& args, std::ostream& out,
                    std::ostream& err) {
    std::string dir = "calibration";
    std::vector<std::string> rest;
    const size_t argc = args.size();
    for (size_t i = 0; i < argc; ++i) {
        const std::string& a = args[i];
        if ((a == "--dir" || a == "-d") && i + 1 < argc) {
            dir = args[++i];
        } else if (a == "--help" || a == "-h") {
            out << "nirtrack-calibrate " << command << ":\n"
                << "  list [--dir DIR]           versions with time, workflow and quality; * = current\n"
                << "  use VERSION [--dir DIR]    make an existing version current (roll back)\n"
                << "  check FILE...              validate calibration files (camera, registration, "
                   "camera_info, description)\n";
            return 0;
        } else {
            rest.push_back(a);
        }
    }
    CalibrationStore store(dir);
    if (command == "list") {
        const auto versions = store.list();
        if (versions.empty()) out << "no calibration versions in " << dir << "/versions\n";
        for (const auto& v : versions) {
            out << (v.current ? "* " : "  ") << v.version << "  " << v.created_utc << "  " << v.workflow
                << "\n";
            for (const auto& [k, q] : v.quality) out << "      " << k << ": " << q << "\n";
        }
        return 0;
    }
    if (command == "use") {
        if (rest.size() != 1) return err << "usage: nirtrack-calibrate use VERSION [--dir DIR]\n", 2;
        LoadedCalibration cal = CalibrationStore::load(dir + "/versions/" + rest[0]);
        for (const auto& e : cal.errors) err << "error: " << e << "\n";
        if (!cal.errors.empty())
            return err << "not switched: version " << rest[0] << " has invalid files\n", 1;
        if (Status st = store.use(rest[0]); !st) return err << "error: " << st.message() << "\n", 1;
        out << dir << "/current -> versions/" << rest[0]
            << " (a running `nirtrack-calibrate serve` publishes it)\n";
        return 0;
    }
    // check
    if (rest.empty()) return err << "usage: nirtrack-calibrate check FILE...\n", 2;
    int bad = 0;
    for (const auto& f : rest) {
        if (std::filesystem::path(f).filename() == "plenoptic_description.yaml") {
            auto d = calibration::read_plenoptic_description(f);
            out << f << ": "
                << (d ? "ok, plenoptic description, metric " + d->metric().kind().to_string()
                      : "ERROR " + d.message())
                << "\n";
            bad += !d;
            continue;
        }
        auto c = calibration::read_calibration_file(f);
        if (!c) {
            out << f << ": ERROR " << c.message() << "\n";
            ++bad;
        } else if (c->is_camera) {
            out << f << ": ok, camera '" << c->camera.camera().to_string() << "' " << c->camera.width_px()
                << "x" << c->camera.height_px() << " fx " << c->camera.fx_px() << " fy " << c->camera.fy_px()
                << " RMS " << c->camera.reprojection_rms_px() << " px\n";
        } else {
            const auto& t = c->registration.transform().translation_mm();
            out << f << ": ok, registration '" << c->registration.name().to_string() << "' t = (" << t.x()
                << ", " << t.y() << ", " << t.z() << ") mm, residual " << c->registration.residual_rms_mm()
                << " mm\n";
        }
    }
    return bad ? 1 : 0;
}

}  // namespace nirtrack::calibrate
