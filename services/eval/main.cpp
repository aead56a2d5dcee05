// nirtrack-eval: the seed paper's accuracy protocol on a recording
// (docs/evaluation.md). Reads what the services published -- markers, the
// robot reference, the optical tracker -- never the bench's ground truth.
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/common/cli.h"
#include "nirtrack/common/text_file.h"
#include "nirtrack/eval/metrics.h"
#include "nirtrack/eval/recording_input.h"
#include "nirtrack/eval/registered.h"
#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/tool/tool_definition.h"

using namespace nirtrack;
using namespace nirtrack::eval;

namespace {

struct Row {
    std::string system;
    std::string note;
    Result<TrajectoryErrors> errors = Result<TrajectoryErrors>::error("not evaluated");
};

nlohmann::ordered_json stats_json(const ErrorStats& s) {
    return {
        {"rmse_mm", s.rmse}, {"ci95_mm", s.ci95}, {"mean_mm", s.mean}, {"std_mm", s.std}, {"max_mm", s.max}};
}

nlohmann::ordered_json vector_stats_json(const VectorErrorStats& s) {
    auto v = [](const Eigen::Vector3d& x) { return nlohmann::ordered_json::array({x.x(), x.y(), x.z()}); };
    return {{"samples", s.n},           {"rmse_mm", s.rmse},
            {"bias_mm", v(s.bias)},     {"bias_norm_mm", s.bias.norm()},
            {"spread_mm", v(s.spread)}, {"spread_norm_mm", s.spread_mm},
            {"p95_mm", s.p95},          {"max_mm", s.max},
            {"gross", s.gross},         {"gross_fraction", s.n ? static_cast<double>(s.gross) / s.n : 0.0}};
}

// A registered row's two time bases, by name ("exposure", "arrival").
std::array<std::pair<const char*, const RegisteredErrors*>, 2> time_bases(const RegisteredRow& r) {
    return {{{"exposure", &r.at_exposure}, {"arrival", &r.at_arrival}}};
}

std::string cell(const ErrorStats& s) {
    char b[48];
    std::snprintf(b, sizeof b, "%.2f (%.2f)", s.rmse, s.ci95);
    return b;
}

}  // namespace

int main(int argc, char** argv) {
    std::string path, json_path, md_path, label, frame = "auto", flange_offset, tools_path, series_path;
    double skip_s = 1.0, icp_max = 5.0, robot_clock_offset_ms = 0.0, gross_mm = 1.0;
    bool include_predicted = false, no_icp = false, tool_offset_unknown = false;
    ArgParser args(
        "nirtrack-eval",
        "The seed paper's accuracy protocol on a recording made by nirtrack-record: the tool trajectory\n"
        "(the average of its markers) and each marker's are aligned to the robot's path (Umeyama on time\n"
        "correspondences, then ICP), then: RMSE to the robot point closest in time -- at arrival (when\n"
        "the sample reached the recorder, as the paper time-stamped: exposes lag) and at the exposure\n"
        "stamp -- its X/Y/Z components in the NIR camera frame, the error to the closest point of the\n"
        "path in space, and 95 % one-sided confidence bounds; the same for the optical tracker. Only\n"
        "what the services published is read.\n"
        "With --tools, also the registered error: the published positions in the robot's base\n"
        "frame (through the calibration in force) against where the robot says each marker is (its\n"
        "reported pose, the calibrated fixture offset and the fixture's layout), with no fit on the\n"
        "run, at each sample's own time (the exposure, or the time the tracker predicted it to) and\n"
        "at arrival (what a subscriber such as the robot's controller holds then): bias, spread,\n"
        "RMSE, 95th percentile and gross errors, per marker and for the tool. See docs/evaluation.md.");
    args.positional("RECORDING", &path, "an MCAP recording with tracking/markers and sim/robot");
    args.option("--label", &label, "NAME", "condition name for the tables (default: the file name)");
    args.option("--skip", &skip_s, "SECONDS", "leave out the first SECONDS (default 1)");
    args.option("--icp-max-distance", &icp_max, "MM", "ICP correspondence distance (default 5)");
    args.flag("--no-icp", &no_icp, "rough alignment only");
    args.flag("--include-predicted", &include_predicted, "also use positions the tracker only predicted");
    args.flag(
        "--tool-offset-unknown", &tool_offset_unknown,
        "the average of the tool's markers is not the robot's reference point (markers on tissue: Table II): "
        "on a path along one line, shift the tool along it too, as a single marker (a lag along it is then "
        "not seen)");
    args.option(
        "--frame", &frame, "base|nir|auto",
        "measured positions in the robot's base frame (the tracker's position_base_mm), the NIR frame, or "
        "base when available (default)");
    args.option("--flange-offset", &flange_offset, "FILE",
                "the fixture on the robot's flange (a flange_T_fixture registration file), for a recording "
                "that does not carry one on calibration/registration (a run on calibration files)");
    args.option("--tools", &tools_path, "FILE",
                "the fixture file the tracker used (its first tool's layout): adds the registered error");
    args.option("--robot-clock-offset-ms", &robot_clock_offset_ms, "MS",
                "the robot's clock runs this far ahead of the hosts' (default 0: synchronised)");
    args.option("--gross-mm", &gross_mm, "MM", "a registered error above this is a gross error (default 1)");
    args.option("--json", &json_path, "FILE", "write the full report as JSON");
    args.option("--md", &md_path, "FILE", "write the tables as Markdown");
    args.option(
        "--series", &series_path, "FILE.csv",
        "write every sample of the registered error as CSV (with --tools; tools/plot_run.py plots it)");
    if (auto code = args.parse_or_exit(argc, argv)) return *code;
    if (label.empty()) label = path.substr(path.find_last_of('/') + 1);

    InputOptions io;
    io.skip_s = skip_s;
    io.include_predicted = include_predicted;
    io.robot_clock_offset_ms = robot_clock_offset_ms;
    std::optional<tool::ToolDefinition> fixture;
    if (!tools_path.empty()) {
        auto tools = tool::load_tool_definitions(tools_path);
        if (!tools) {
            std::cerr << "nirtrack-eval: --tools: " << tools.message() << "\n";
            return 2;
        }
        if (tools->empty() || tools->front().layout_mm.empty()) {
            std::cerr << "nirtrack-eval: --tools: " << tools_path << " defines no tool with markers\n";
            return 2;
        }
        if (tools->size() > 1)
            std::cerr << "nirtrack-eval: --tools: " << tools_path << " defines " << tools->size()
                      << " tools; the registered error is of the first, " << tools->front().name << "\n";
        fixture = tools->front();
    }
    if (frame != "auto" && frame != "base" && frame != "nir") {
        std::cerr << "nirtrack-eval: --frame must be base, nir or auto\n";
        return 2;
    }
    io.frame = frame;
    if (!flange_offset.empty()) {
        auto f = calibration::read_calibration_file(flange_offset);
        if (!f) {
            std::cerr << "nirtrack-eval: --flange-offset: " << f.message() << "\n";
            return 2;
        }
        if (f->is_camera || f->registration.name().to_string() != "flange_T_fixture") {
            std::cerr << "nirtrack-eval: --flange-offset: " << flange_offset
                      << " is not a flange_T_fixture registration\n";
            return 2;
        }
        io.flange_T_fixture = geometry::from_msg(f->registration.transform());
    }
    auto data = read_recording(path, io);
    if (!data) {
        std::cerr << "nirtrack-eval: " << data.message() << "\n";
        return 1;
    }
    const RecordingData& d = data.value();
    if (d.robot.size() < 2) {
        std::cerr << "nirtrack-eval: " << path << ": no robot reference (sim/robot) to compare with\n";
        return 1;
    }
    if (d.robot_reference == "flange, no flange_T_fixture")
        std::cerr
            << "nirtrack-eval: " << path
            << ": the robot reports its flange, and the recording has no flange_T_fixture registration "
               "(nirtrack-calibrate robot with robot.hand_eye): the robot's positions are the flange's, not "
               "the fixture's\n";
    AlignOptions ao;
    ao.icp = !no_icp;
    ao.icp_max_distance_mm = icp_max;

    ao.same_frame = d.frame == "base";
    AlignOptions other = ao;  // the optical tracker measures in its own frame
    other.same_frame = false;
    AlignOptions single = ao;  // a marker's along-line offset from the robot's point is unknown
    single.keep_along_line = false;
    std::vector<Row> rows;
    const AlignOptions& tool_align = tool_offset_unknown ? single : ao;
    rows.push_back({"NIR-3D tool, at arrival", "",
                    evaluate(d.tool.arrival, d.robot, tool_align, 50'000'000, d.nir_R_measured)});
    rows.push_back({"NIR-3D tool, at exposure", "",
                    evaluate(d.tool.exposure, d.robot, tool_align, 50'000'000, d.nir_R_measured)});
    if (d.optical.size() >= 3) {
        rows.push_back({"optical tracker", "", evaluate(d.optical, d.robot, other)});
    } else {
        Row r{"optical tracker", "", Result<TrajectoryErrors>::error("")};
        r.note = d.optical_frames ? "could not track (markers hidden in " +
                                        std::to_string(d.optical_frames - d.optical_visible) + " of " +
                                        std::to_string(d.optical_frames) + " frames)"
                                  : "not recorded";
        rows.push_back(std::move(r));
    }
    std::vector<Row> marker_rows;
    double single_sum = 0.0, single_spatial = 0.0;
    int single_n = 0;
    for (uint32_t id : d.tool_ids) {
        Row r{"marker " + std::to_string(id), "",
              evaluate(d.markers.at(id).arrival, d.robot, single, 50'000'000, d.nir_R_measured)};
        if (r.errors) {
            single_sum += r.errors->norm.rmse;
            single_spatial += r.errors->spatial.rmse;
            ++single_n;
        }
        marker_rows.push_back(std::move(r));
    }

    const double lat_mean = d.latency_ms.empty()
                                ? NAN
                                : std::accumulate(d.latency_ms.begin(), d.latency_ms.end(), 0.0) /
                                      static_cast<double>(d.latency_ms.size());
    const double lat_p95 = percentile(d.latency_ms, 0.95);

    // The registered error: no fit on this run.
    std::optional<RegisteredReport> registered;
    std::string registered_why;
    if (!fixture) {
        registered_why = "no fixture layout (--tools)";
    } else if (d.frame != "base") {
        registered_why = "the positions are not in the robot's base frame (no world_T_nir calibration)";
    } else {
        std::map<uint32_t, size_t> ids_given;
        for (size_t k = 0; !fixture->auto_match && k < fixture->marker_ids.size(); ++k)
            ids_given[static_cast<uint32_t>(fixture->marker_ids[k])] = k;
        registered = registered_report(d.markers, d.robot_poses, fixture->layout_mm, ids_given,
                                       d.nir_R_measured, gross_mm);
        if (registered->rows.empty()) {
            char b[120];
            std::snprintf(
                b, sizeof b,
                "no measured marker lies within %g mm of the fixture's layout where the robot puts it",
                kMaxMedianToLayoutMm);
            registered_why = b;
            registered.reset();
        }
    }

    // Text
    std::printf("%s: %.1f s, %llu marker frames, tool = markers", label.c_str(), d.duration_s,
                static_cast<unsigned long long>(d.marker_frames));
    for (uint32_t id : d.tool_ids) std::printf(" %u", id);
    std::printf(
        " (all measured in %llu frames, %s frame); latency exposure -> arrival mean %.1f ms, p95 %.1f ms\n",
        static_cast<unsigned long long>(d.tool_frames), d.frame.c_str(), lat_mean, lat_p95);
    std::printf(
        "the paper's protocol: each trajectory aligned to the robot's path on this run (Umeyama, then "
        "ICP)\n");
    std::printf("%-26s %7s  %-14s %-14s %-14s %-14s %-14s  %s\n", "RMSE (95% CI) [mm]", "samples", "norm",
                "X (NIR)", "Y (NIR)", "Z (NIR)", "spatial", "alignment");
    auto print_row = [](const Row& r) {
        if (!r.errors) {
            std::printf("%-26s %s\n", r.system.c_str(),
                        r.note.empty() ? r.errors.message().c_str() : r.note.c_str());
            return;
        }
        const TrajectoryErrors& e = r.errors.value();
        std::printf("%-26s %7zu  %-14s %-14s %-14s %-14s %-14s  %s\n", r.system.c_str(), e.samples,
                    cell(e.norm).c_str(), cell(e.x).c_str(), cell(e.y).c_str(), cell(e.z).c_str(),
                    cell(e.spatial).c_str(), e.alignment.method.c_str());
    };
    for (const Row& r : rows) print_row(r);
    for (const Row& r : marker_rows) print_row(r);
    // What the robot reference alone gives a measurement without any error.
    for (size_t i = 0; i < rows.size() && i < 2; ++i) {
        if (!rows[i].errors) continue;
        const ReferenceFloor& f = rows[i].errors->floor;
        std::printf(
            "%s %s: a perfect measurement would score %.3f mm here (the robot's own noise %.3f mm, its "
            "sampling %.3f mm)\n",
            i == 0 ? "reference floor," : "                ", i == 0 ? "at arrival" : "at exposure",
            f.floor_mm, f.noise_mm, f.sampling_mm);
    }
    if (single_n)
        std::printf("%-26s %7s  %.2f (norm), %.2f (spatial)\n", "single-marker mean", "",
                    single_sum / single_n, single_spatial / single_n);
    if (registered) {
        std::printf(
            "registered error, no fit on this run (the robot's pose, %s, the layout of %s; X/Y/Z in the NIR "
            "frame) [mm]\n",
            d.robot_reference.c_str(), tools_path.c_str());
        std::printf("%-34s %7s %7s  %-22s %7s %7s %7s\n", "", "samples", "RMSE", "bias X, Y, Z", "spread",
                    "p95", ">1 mm");
        for (const RegisteredRow& r : registered->rows)
            for (const auto& [when, e] : time_bases(r)) {
                const VectorErrorStats& v = e->stats;
                char bias[64];
                std::snprintf(bias, sizeof bias, "%+.2f %+.2f %+.2f", v.bias.x(), v.bias.y(), v.bias.z());
                std::printf("%-34s %7zu %7.3f  %-22s %7.3f %7.3f %6.1f%%\n",
                            (r.system + ", at " + when).c_str(), v.n, v.rmse, bias, v.spread_mm, v.p95,
                            v.n ? 100.0 * v.gross / v.n : 0.0);
            }
        if (!registered->unmatched.empty()) {
            std::printf("registered error: markers on no point of the layout:");
            for (uint32_t id : registered->unmatched) std::printf(" %u", id);
            std::printf("\n");
        }
    } else {
        std::printf("registered error: not evaluated: %s\n", registered_why.c_str());
    }
    // Mean frame interval over the evaluated span: the marker publication rate.
    const double rate_span =
        d.evaluated_s > 0 && d.marker_frames > 1 ? d.evaluated_s / (d.marker_frames - 1) : 0.0;
    {
        double peak = 0, tracking = 0;
        uint64_t n = 0;
        for (const auto& [id, m] : d.marker_summary) {
            if (!m.frames) continue;
            peak += m.tracking ? m.peak_sum / m.tracking : 0.0;
            tracking += static_cast<double>(m.tracking) / m.frames;
            ++n;
        }
        std::printf(
            "rates: marker frames %.2f Hz, frames with 3D for every tracked marker %.2f Hz; %llu markers, "
            "tracked %.1f %% of frames, mean peak intensity %.1f\n",
            rate_span > 0 ? 1.0 / rate_span : 0.0,
            rate_span > 0 ? d.frames_all_3d / (rate_span * d.marker_frames) : 0.0,
            static_cast<unsigned long long>(n), n ? 100.0 * tracking / n : 0.0, n ? peak / n : 0.0);
    }

    // JSON
    nlohmann::ordered_json j;
    j["label"] = label;
    j["recording"] = path;
    j["duration_s"] = d.duration_s;
    j["marker_frames"] = d.marker_frames;
    j["tool_frames"] = d.tool_frames;
    j["tool_ids"] = d.tool_ids;
    j["frame"] = d.frame;
    j["latency_ms"] = {
        {"mean", lat_mean},
        {"p50", percentile(d.latency_ms, 0.50)},
        {"p95", lat_p95},
        {"p99", percentile(d.latency_ms, 0.99)},
        {"max", d.latency_ms.empty() ? NAN : *std::max_element(d.latency_ms.begin(), d.latency_ms.end())}};
    j["depth_sources"] = d.depth_sources;
    j["optical"] = {{"frames", d.optical_frames}, {"visible", d.optical_visible}};
    // Rates and intensities (paper Figs. 6 and 7).
    j["marker_rate_hz"] = rate_span > 0 ? 1.0 / rate_span : 0.0;
    j["all_3d_rate_hz"] = rate_span > 0 ? d.frames_all_3d / (rate_span * d.marker_frames) : 0.0;
    for (const auto& [id, m] : d.marker_summary) {
        nlohmann::ordered_json o;
        o["id"] = id;
        o["frames"] = m.frames;
        o["tracking_fraction"] = m.frames ? static_cast<double>(m.tracking) / m.frames : 0.0;
        o["with_3d_fraction"] = m.frames ? static_cast<double>(m.with_3d) / m.frames : 0.0;
        // Availability: the share of every marker frame of the evaluated span with its measured 3D.
        o["available_fraction"] = d.marker_frames ? static_cast<double>(m.with_3d) / d.marker_frames : 0.0;
        o["peak_intensity_mean"] = m.tracking ? m.peak_sum / m.tracking : 0.0;
        o["mean_intensity_mean"] = m.tracking ? m.mean_sum / m.tracking : 0.0;
        j["marker_summary"].push_back(o);
    }
    j["service_latency_p50_ms"] = d.service_latency_p50_ms;
    auto row_json = [](const Row& r) {
        nlohmann::ordered_json o;
        o["system"] = r.system;
        if (!r.errors) {
            o["error"] = r.note.empty() ? r.errors.message() : r.note;
            return o;
        }
        const TrajectoryErrors& e = r.errors.value();
        o["samples"] = e.samples;
        o["reference_floor"] = {{"floor_mm", e.floor.floor_mm},
                                {"noise_mm", e.floor.noise_mm},
                                {"sampling_mm", e.floor.sampling_mm}};
        o["norm"] = stats_json(e.norm);
        o["x"] = stats_json(e.x);
        o["y"] = stats_json(e.y);
        o["z"] = stats_json(e.z);
        o["spatial"] = stats_json(e.spatial);
        o["alignment"] = {{"method", e.alignment.method},
                          {"rough_rms_mm", e.alignment.rough_rms_mm},
                          {"icp_rms_mm", e.alignment.icp_rms_mm},
                          {"icp_converged", e.alignment.icp_converged}};
        return o;
    };
    for (const Row& r : rows) j["systems"].push_back(row_json(r));
    for (const Row& r : marker_rows) j["markers"].push_back(row_json(r));
    j["single_marker_mean_mm"] =
        single_n ? nlohmann::ordered_json(single_sum / single_n) : nlohmann::ordered_json();
    if (registered) {
        nlohmann::ordered_json r;
        r["layout"] = tools_path;
        r["robot_reference"] = d.robot_reference;
        r["robot_clock_offset_ms"] = robot_clock_offset_ms;
        r["gross_mm"] = gross_mm;
        r["components"] = "nir";
        for (const RegisteredRow& row : registered->rows) {
            nlohmann::ordered_json o;
            o["system"] = row.system;
            if (row.id) {
                o["id"] = *row.id;
                o["median_to_layout_mm"] = row.median_mm;
            }
            o["layout_points"] = row.points;
            o["at_exposure"] = vector_stats_json(row.at_exposure.stats);
            o["at_arrival"] = vector_stats_json(row.at_arrival.stats);
            if (row.id)
                r["markers"].push_back(o);
            else
                r["tool"] = o;
        }
        r["unmatched_ids"] = registered->unmatched;
        j["registered"] = r;
    } else {
        j["registered"] = {{"error", registered_why}};
    }
    if (!json_path.empty()) {
        if (Status s = write_text_file(json_path, j.dump(2) + "\n"); !s)
            return std::cerr << "nirtrack-eval: " << s.message() << "\n", 1;
    }
    if (!series_path.empty()) {
        if (!registered) {
            std::cerr << "nirtrack-eval: --series: no registered error to write (" << registered_why << ")\n";
            return 1;
        }
        const int64_t t0 = d.robot_poses.front().t_ns;
        std::ostringstream csv;
        csv << std::setprecision(9)
            << "system,time_base,t_s,error_mm,error_x_mm,error_y_mm,error_z_mm,measured_x_mm,measured_y_mm,"
               "measured_z_mm,reference_x_mm,reference_y_mm,reference_z_mm\n";
        for (const RegisteredRow& r : registered->rows)
            for (const auto& [when, e] : time_bases(r))
                for (const RegisteredSample& q : e->samples)
                    csv << r.system << "," << when << "," << (q.t_ns - t0) * 1e-9 << "," << q.error.norm()
                        << "," << q.error.x() << "," << q.error.y() << "," << q.error.z() << ","
                        << q.measured.x() << "," << q.measured.y() << "," << q.measured.z() << ","
                        << q.reference.x() << "," << q.reference.y() << "," << q.reference.z() << "\n";
        if (Status st = write_text_file(series_path, csv.str()); !st)
            return std::cerr << "nirtrack-eval: " << st.message() << "\n", 1;
    }
    if (!md_path.empty()) {
        std::ostringstream md;
        md << "| " << label
           << ", the paper's protocol (aligned on the run) | samples | norm RMSE (CI) | X RMSE (CI) | "
              "Y RMSE (CI) | Z RMSE (CI) | spatial RMSE (CI) |\n"
           << "|---|---|---|---|---|---|---|\n";
        for (const auto* list : {&rows, &marker_rows})
            for (const Row& r : *list) {
                if (!r.errors) {
                    md << "| " << r.system << " | — | " << (r.note.empty() ? r.errors.message() : r.note)
                       << " | | | | |\n";
                    continue;
                }
                const TrajectoryErrors& e = r.errors.value();
                md << "| " << r.system << " | " << e.samples << " | " << cell(e.norm) << " | " << cell(e.x)
                   << " | " << cell(e.y) << " | " << cell(e.z) << " | " << cell(e.spatial) << " |\n";
            }
        if (registered) {
            md << "\n| registered error, no fit (mm; X/Y/Z in the NIR frame) | samples | RMSE | "
                  "bias X, Y, Z | spread | p95 | > "
               << gross_mm << " mm |\n|---|---|---|---|---|---|---|\n";
            for (const RegisteredRow& r : registered->rows)
                for (const auto& [when, e] : time_bases(r)) {
                    const VectorErrorStats& v = e->stats;
                    char b[200];
                    std::snprintf(
                        b, sizeof b,
                        "| %s, at %s | %zu | %.3f | %+.3f, %+.3f, %+.3f | %.3f | %.3f | %.1f %% |\n",
                        r.system.c_str(), when, v.n, v.rmse, v.bias.x(), v.bias.y(), v.bias.z(), v.spread_mm,
                        v.p95, v.n ? 100.0 * v.gross / v.n : 0.0);
                    md << b;
                }
        }
        if (Status s = write_text_file(md_path, md.str()); !s)
            return std::cerr << "nirtrack-eval: " << s.message() << "\n", 1;
    }
    return rows[0].errors ? 0 : 1;
}
