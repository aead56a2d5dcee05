// nirtrack: the command line tool for a running system.
//   nirtrack topics            discovered topics, types, writers and readers
//   nirtrack echo TOPIC        samples as readable text, or JSON lines (--json)
//   nirtrack hz TOPIC          rate, jitter and bandwidth
//   nirtrack status            one row per service from system/status; dead ones flagged
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <mutex>
#include <set>

#include "nirtrack/common/cli.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/generic_reader.h"
#include "nirtrack/dds/message_json.h"
#include "nirtrack/dds/participant.h"
#include "nirtrack/dds/type_registry.h"
#include "nirtrack/msg/tracking.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::dds;

struct Common {
    int domain = 0;
    std::string profiles;
    std::string participant_profile = "nirtrack.participant";
    std::vector<std::string> discovery_servers, peers;
    std::string security_dir, identity;
    double wait_s = 2.0;
    bool json = false;
    std::string log_level = "warn";
};

void add_common(ArgParser& args, Common& c) {
    args.option("--domain", &c.domain, "N", "DDS domain id (default 0)");
    args.option("--profiles", &c.profiles, "FILE", "Fast DDS profiles XML (default: the installed one)");
    args.option("--participant-profile", &c.participant_profile, "NAME",
                "participant profile (default nirtrack.participant)");
    args.repeated(
        "--discovery-server", &c.discovery_servers, "IP:PORT",
        "discover through this Fast DDS discovery server (repeatable; default: $NIRTRACK_DISCOVERY_SERVERS, "
        "else multicast)");
    args.repeated("--peer", &c.peers, "IP",
                  "unicast discovery: a host of the system, this one included (repeatable; default: "
                  "$NIRTRACK_DDS_PEERS, else multicast)");
    args.option(
        "--security-dir", &c.security_dir, "DIR",
        "DDS Security folder (deploy/security/make-security.sh; default: $NIRTRACK_SECURITY_DIR, else none)");
    args.option("--identity", &c.identity, "NAME",
                "DDS Security identity (default: $NIRTRACK_SECURITY_IDENTITY, else 'monitor')");
    args.flag("--json", &c.json, "print JSON (one object per line)");
    args.option("--log-level", &c.log_level, "LEVEL", "debug, info, warn (default), error, off");
}

Result<std::unique_ptr<Participant>> make_participant(const Common& c, const std::string& what) {
    LogLevel level = LogLevel::kWarn;
    if (!parse_log_level(c.log_level, level)) {
        return Result<std::unique_ptr<Participant>>::error("--log-level: '" + c.log_level +
                                                           "' is not a level");
    }
    set_log_level(level);
    ParticipantOptions o;
    o.domain_id = c.domain;
    o.profiles_file = c.profiles;
    o.participant_profile = c.participant_profile;
    o.discovery_servers = c.discovery_servers;
    o.peers = c.peers;
    o.security_dir = c.security_dir;
    o.security_identity = c.identity;
    if (o.security_identity.empty() && !std::getenv("NIRTRACK_SECURITY_IDENTITY"))
        o.security_identity = "monitor";
    o.name = "nirtrack-cli-" + what;
    o.track_discovery = true;
    return Participant::create(o);
}

// Waits until a writer of `topic` is discovered; returns it.
std::optional<DiscoveredEndpoint> find_writer(Participant& p, const std::string& topic, double wait_s) {
    const int64_t deadline = monotonic_ns() + static_cast<int64_t>(wait_s * 1e9);
    do {
        for (const auto& e : p.discovered()) {
            if (e.is_writer && e.topic == topic) return e;
        }
    } while (!wait_for_stop(std::chrono::milliseconds(50)) && monotonic_ns() < deadline);
    return std::nullopt;
}

int cmd_topics(int argc, char** argv) {
    Common c;
    ArgParser args("nirtrack topics",
                   "Lists the topics discovered in the domain: type, writers and readers.");
    add_common(args, c);
    args.option("--wait", &c.wait_s, "SECONDS", "how long to listen for discovery (default 2)");
    if (auto code = args.parse_or_exit(argc, argv, 2)) return *code;
    auto p = make_participant(c, "topics");
    if (!p) return std::cerr << "nirtrack topics: " << p.message() << "\n", 1;
    wait_for_stop(std::chrono::milliseconds(static_cast<int64_t>(c.wait_s * 1000)));
    struct Row {
        std::string type;
        int writers = 0, readers = 0;
        std::set<std::string> participants;
    };
    std::map<std::string, Row> rows;
    for (const auto& e : (*p)->discovered()) {
        Row& r = rows[e.topic];
        r.type = e.type_name;
        (e.is_writer ? r.writers : r.readers)++;
        if (!e.participant.empty()) r.participants.insert(e.participant);
    }
    if (c.json) {
        for (const auto& [topic, r] : rows) {
            Json j;
            j["topic"] = topic;
            j["type"] = r.type;
            j["writers"] = r.writers;
            j["readers"] = r.readers;
            j["participants"] = r.participants;
            const TopicInfo* info = find_topic(topic);
            j["qos_class"] = info ? qos_class_name(info->qos) : nullptr;
            std::cout << j.dump() << "\n";
        }
        return 0;
    }
    std::printf("%-34s %-38s %7s %7s  %s\n", "TOPIC", "TYPE", "WRITERS", "READERS", "PARTICIPANTS");
    for (const auto& [topic, r] : rows) {
        std::string who;
        for (const auto& n : r.participants) who += (who.empty() ? "" : ", ") + n;
        std::printf("%-34s %-38s %7d %7d  %s\n", topic.c_str(), r.type.c_str(), r.writers, r.readers,
                    who.c_str());
    }
    if (rows.empty()) std::printf("(no topics discovered in %.1f s on domain %d)\n", c.wait_s, c.domain);
    return 0;
}

int cmd_echo(int argc, char** argv) {
    Common c;
    std::string topic_arg;
    int count = 0;
    bool full = false;
    ArgParser args("nirtrack echo",
                   "Prints the samples of a topic as readable text, or JSON lines with --json.\n"
                   "Long arrays (pixels) are summarised unless --full.");
    args.positional("TOPIC", &topic_arg, "topic name, e.g. tracking/markers (prefix nirtrack/ optional)");
    add_common(args, c);
    double timeout_s = 0.0;
    args.option("--count", &count, "N", "exit after N samples (default: until Ctrl-C)");
    args.option("--wait", &c.wait_s, "SECONDS", "how long to wait for a writer (default 5)");
    args.option("--timeout", &timeout_s, "SECONDS",
                "give up (exit 1) if --count samples have not arrived after this long (default: never)");
    args.flag("--full", &full, "print arrays in full");
    c.wait_s = 5.0;
    if (auto code = args.parse_or_exit(argc, argv, 2)) return *code;
    const std::string topic = dds_topic_name(topic_arg);
    auto p = make_participant(c, "echo");
    if (!p) return std::cerr << "nirtrack echo: " << p.message() << "\n", 1;
    auto writer = find_writer(**p, topic, c.wait_s);
    if (!writer) {
        std::cerr << "nirtrack echo: no writer of '" << topic << "' found in " << c.wait_s << " s\n";
        return 1;
    }
    const MessageType* type = find_message_type(writer->type_name);
    if (type == nullptr) {
        std::cerr << "nirtrack echo: type '" << writer->type_name << "' of '" << topic
                  << "' is not a nirtrack type (try nirtrack hz)\n";
        return 1;
    }
    JsonOptions jo;
    if (full) jo.max_array_items = 0;
    std::mutex mutex;
    int printed = 0;
    ExplicitReaderQos qos{writer->reliable, writer->transient_local, 16};
    auto reader = GenericReader::create(
        **p, topic, type->make_type_support, qos, [&](const void* sample, const SampleMeta&) {
            std::lock_guard<std::mutex> lock(mutex);
            if (count > 0 && printed >= count) return;
            const Json j = type->to_json(sample, jo);
            if (c.json) {
                std::cout << j.dump() << std::endl;
            } else {
                std::cout << "--- " << topic << " (" << type->name << ")\n" << json_to_text(j) << std::flush;
            }
            if (++printed == count) request_stop();
        });
    if (!reader) return std::cerr << "nirtrack echo: " << reader.message() << "\n", 1;
    const int64_t give_up =
        timeout_s > 0 ? monotonic_ns() + static_cast<int64_t>(timeout_s * 1e9) : INT64_MAX;
    while (!wait_for_stop(std::chrono::milliseconds(100))) {
        if (monotonic_ns() > give_up) {
            reader->reset();
            std::lock_guard<std::mutex> lock(mutex);
            std::cerr << "nirtrack echo: " << printed << " of " << count << " samples of '" << topic
                      << "' in " << timeout_s << " s (" << writer->guid << ", "
                      << (writer->reliable ? "reliable" : "best effort")
                      << (writer->transient_local ? ", transient local" : ", volatile") << ")\n";
            return 1;
        }
    }
    reader->reset();
    return 0;
}

int cmd_hz(int argc, char** argv) {
    Common c;
    std::string topic_arg;
    double window_s = 1.0;
    double duration_s = 0.0;
    ArgParser args("nirtrack hz",
                   "Measures the rate, inter-arrival jitter and bandwidth of a topic, once\n"
                   "per window. Works for any type (it reads the serialized bytes).");
    args.positional("TOPIC", &topic_arg, "topic name");
    add_common(args, c);
    args.option("--window", &window_s, "SECONDS", "report period (default 1)");
    args.option("--duration", &duration_s, "SECONDS", "exit after this long (default: until Ctrl-C)");
    args.option("--wait", &c.wait_s, "SECONDS", "how long to wait for a writer (default 5)");
    c.wait_s = 5.0;
    if (auto code = args.parse_or_exit(argc, argv, 2)) return *code;
    const std::string topic = dds_topic_name(topic_arg);
    auto p = make_participant(c, "hz");
    if (!p) return std::cerr << "nirtrack hz: " << p.message() << "\n", 1;
    auto writer = find_writer(**p, topic, c.wait_s);
    if (!writer) {
        std::cerr << "nirtrack hz: no writer of '" << topic << "' found in " << c.wait_s << " s\n";
        return 1;
    }
    std::mutex mutex;
    std::vector<int64_t> arrivals;
    uint64_t bytes = 0;
    std::string type_name = writer->type_name;
    bool keyed = writer->keyed;
    ExplicitReaderQos qos{writer->reliable, writer->transient_local, 16};
    auto reader = GenericReader::create(
        **p, topic, [type_name, keyed] { return make_raw_type(type_name, keyed); }, qos,
        [&](const void* sample, const SampleMeta&) {
            std::lock_guard<std::mutex> lock(mutex);
            arrivals.push_back(monotonic_ns());
            bytes += static_cast<const RawSample*>(sample)->bytes.size();
        });
    if (!reader) return std::cerr << "nirtrack hz: " << reader.message() << "\n", 1;
    const int64_t start = monotonic_ns();
    int64_t window_start = start;
    while (!wait_for_stop(std::chrono::milliseconds(static_cast<int64_t>(window_s * 1000)))) {
        std::vector<int64_t> a;
        uint64_t b = 0;
        {
            std::lock_guard<std::mutex> lock(mutex);
            a.swap(arrivals);
            b = bytes;
            bytes = 0;
            if (!a.empty()) arrivals.push_back(a.back());  // interval continuity
        }
        const int64_t now = monotonic_ns();
        const double span_s = static_cast<double>(now - window_start) * 1e-9;
        window_start = now;
        std::vector<double> intervals;
        for (size_t i = 1; i < a.size(); ++i)
            intervals.push_back(static_cast<double>(a[i] - a[i - 1]) * 1e-6);
        double mean = 0, sd = 0, mn = 0, mx = 0;
        if (!intervals.empty()) {
            for (double v : intervals) mean += v;
            mean /= static_cast<double>(intervals.size());
            for (double v : intervals) sd += (v - mean) * (v - mean);
            sd = std::sqrt(sd / static_cast<double>(intervals.size()));
            mn = *std::min_element(intervals.begin(), intervals.end());
            mx = *std::max_element(intervals.begin(), intervals.end());
        }
        const double rate = mean > 0 ? 1000.0 / mean : 0.0;
        const double mbps = static_cast<double>(b) / span_s / 1e6;
        if (c.json) {
            Json j;
            j["topic"] = topic;
            j["rate_hz"] = rate;
            j["samples"] = intervals.size();
            j["interval_mean_ms"] = mean;
            j["jitter_sd_ms"] = sd;
            j["interval_min_ms"] = mn;
            j["interval_max_ms"] = mx;
            j["bandwidth_mb_s"] = mbps;
            std::cout << j.dump() << std::endl;
        } else {
            std::printf(
                "%s: rate %.2f Hz  interval mean %.3f ms  jitter (sd) %.3f ms  min %.3f  max %.3f  %.2f "
                "MB/s\n",
                topic.c_str(), rate, mean, sd, mn, mx, mbps);
            std::fflush(stdout);
        }
        if (duration_s > 0 && static_cast<double>(now - start) * 1e-9 >= duration_s) break;
    }
    reader->reset();
    return 0;
}

int cmd_status(int argc, char** argv) {
    Common c;
    bool watch = false;
    double stale_s = 3.0;
    ArgParser args("nirtrack status",
                   "One row per service instance from system/status. A service is DEAD when its\n"
                   "status writer lost liveliness, left, or its last status is older than --stale.");
    add_common(args, c);
    args.option("--wait", &c.wait_s, "SECONDS", "how long to collect statuses (default 2.5)");
    args.option("--stale", &stale_s, "SECONDS", "status age that counts as dead (default 3)");
    args.flag("--watch", &watch, "keep printing the table every second until Ctrl-C");
    c.wait_s = 2.5;
    if (auto code = args.parse_or_exit(argc, argv, 2)) return *code;
    auto p = make_participant(c, "status");
    if (!p) return std::cerr << "nirtrack status: " << p.message() << "\n", 1;
    struct Entry {
        msg::ServiceStatus status;
        int64_t received_mono_ns = 0;
        std::string writer;
    };
    std::mutex mutex;
    std::map<std::string, Entry> entries;
    auto reader = Reader<msg::ServiceStatus>::create(
        **p, "system/status", QosClass::kStatus, [&](const msg::ServiceStatus& s, const SampleMeta& meta) {
            std::lock_guard<std::mutex> lock(mutex);
            Entry& e = entries[s.instance().to_string()];
            e.status = s;
            e.received_mono_ns = monotonic_ns();
            e.writer = meta.writer_guid;
        });
    if (!reader) return std::cerr << "nirtrack status: " << reader.message() << "\n", 1;

    auto print = [&] {
        std::set<std::string> alive_writers;
        for (const auto& d : (*p)->discovered()) {
            if (d.is_writer && d.topic == dds_topic_name("system/status")) alive_writers.insert(d.guid);
        }
        std::lock_guard<std::mutex> lock(mutex);
        const int64_t now = monotonic_ns();
        if (!c.json) {
            std::printf("%-22s %-20s %-16s %7s %-9s %-8s %8s %8s  %s\n", "INSTANCE", "SERVICE", "HOST", "PID",
                        "STATE", "ALIVE", "AGE_S", "P99_MS", "LAST ERROR");
        }
        for (const auto& [name, e] : entries) {
            const double age = static_cast<double>(now - e.received_mono_ns) * 1e-9;
            std::string alive = "yes";
            if (e.status.state() == msg::SERVICE_STOPPING) {
                alive = "stopped";
            } else if (!alive_writers.count(e.writer)) {
                alive = "DEAD";
            } else if (age > stale_s) {
                alive = "DEAD";
            }
            std::string state = to_string(e.status.state());
            state = state.substr(std::string("SERVICE_").size());
            if (c.json) {
                Json j = to_json(e.status, JsonOptions{0});  // every counter: a status has no bulk arrays
                j["alive"] = alive;
                j["age_s"] = age;
                std::cout << j.dump() << "\n";
            } else {
                std::printf("%-22s %-20s %-16s %7u %-9s %-8s %8.1f %8.2f  %s\n", name.c_str(),
                            e.status.service().c_str(), e.status.host().c_str(), e.status.pid(),
                            state.c_str(), alive.c_str(), age, e.status.latency_p99_ms(),
                            e.status.last_error().c_str());
            }
        }
        if (entries.empty() && !c.json) std::printf("(no service status received on domain %d)\n", c.domain);
        std::fflush(stdout);
    };
    if (!watch) {
        wait_for_stop(std::chrono::milliseconds(static_cast<int64_t>(c.wait_s * 1000)));
        print();
    } else {
        while (!wait_for_stop(std::chrono::seconds(1))) {
            if (!c.json) std::printf("--- %s\n", format_utc(realtime_ns()).c_str());
            print();
        }
    }
    reader->reset();
    return 0;
}

int cmd_control(int argc, char** argv) {
    Common c;
    std::string camera;
    double exposure = -1, gain = -1;
    std::string auto_mode, band;
    ArgParser args("nirtrack control",
                   "Sends a CameraControl command to a capture service (topic camera/control).");
    args.positional("CAMERA", &camera, "camera name, as in the capture's camera.name (e.g. nir)");
    add_common(args, c);
    args.option("--exposure", &exposure, "US", "new exposure time, us");
    args.option("--gain", &gain, "GAIN", "new gain");
    args.option("--auto-exposure", &auto_mode, "on|off", "switch the automatic exposure loop");
    args.option("--band", &band, "MIN,MAX", "auto exposure: target band of the marker peak, DN");
    args.option("--wait", &c.wait_s, "SECONDS", "how long to wait for the capture service (default 5)");
    c.wait_s = 5.0;
    if (auto code = args.parse_or_exit(argc, argv, 2)) return *code;
    msg::CameraControl cmd;
    cmd.camera(camera);
    cmd.command_id(static_cast<uint64_t>(realtime_ns()));
    cmd.issuer("nirtrack control");
    if (exposure >= 0) {
        cmd.set_exposure(true);
        cmd.exposure_us(exposure);
    }
    if (gain >= 0) {
        cmd.set_gain(true);
        cmd.gain(gain);
    }
    if (!auto_mode.empty()) {
        if (auto_mode != "on" && auto_mode != "off")
            return std::cerr << "nirtrack control: --auto-exposure on|off\n", 2;
        cmd.set_auto_exposure(true);
        cmd.auto_exposure(auto_mode == "on");
    }
    if (!band.empty()) {
        float lo = 0, hi = 0;
        if (std::sscanf(band.c_str(), "%f,%f", &lo, &hi) != 2 || !(lo > 0 && lo < hi && hi <= 255)) {
            return std::cerr << "nirtrack control: --band '" << band << "' is not MIN,MAX in 0..255\n", 2;
        }
        cmd.target_peak_min(lo);
        cmd.target_peak_max(hi);
    }
    if (!cmd.set_exposure() && !cmd.set_gain() && !cmd.set_auto_exposure()) {
        return std::cerr << "nirtrack control: nothing to send (--exposure, --gain or --auto-exposure)\n", 2;
    }
    auto p = make_participant(c, "control");
    if (!p) return std::cerr << "nirtrack control: " << p.message() << "\n", 1;
    auto writer = Writer<msg::CameraControl>::create(**p, "camera/control", QosClass::kCommand);
    if (!writer) return std::cerr << "nirtrack control: " << writer.message() << "\n", 1;
    if (!(*writer)->wait_for_readers(1, std::chrono::milliseconds(static_cast<int64_t>(c.wait_s * 1000)))) {
        std::cerr << "nirtrack control: no capture service listens on camera/control\n";
        return 1;
    }
    if (!(*writer)->write(cmd)) return std::cerr << "nirtrack control: write failed\n", 1;
    (*writer)->wait_for_acknowledgments(std::chrono::milliseconds(500));
    std::cout << "sent command " << cmd.command_id() << " to camera '" << camera << "'\n";
    return 0;
}

int cmd_track(int argc, char** argv) {
    Common c;
    std::string action, at;
    int id = -1;
    ArgParser args(
        "nirtrack track",
        "Sends a TrackerCommand to the tracker (topic tracking/commands). The tracker acknowledges it in\n"
        "system/status (counters commands.accepted / commands.rejected / commands.last_id, last_error) and\n"
        "in its log.");
    args.positional(
        "ACTION", &action,
        "add (--at U,V: start a marker on the blob there), remove (--id N), reset, auto, confirm (--id N: "
        "the candidate N is that marker)");
    add_common(args, c);
    args.option("--at", &at, "U,V", "add: pixel of the marker in the NIR image");
    args.option("--id", &id, "N", "remove, confirm: marker id");
    args.option("--wait", &c.wait_s, "SECONDS", "how long to wait for the tracker (default 5)");
    c.wait_s = 5.0;
    if (auto code = args.parse_or_exit(argc, argv, 2)) return *code;
    msg::TrackerCommand cmd;
    cmd.command_id(static_cast<uint64_t>(realtime_ns()));
    cmd.issuer("nirtrack track");
    if (action == "add") {
        double u = 0, v = 0;
        if (std::sscanf(at.c_str(), "%lf,%lf", &u, &v) != 2)
            return std::cerr << "nirtrack track: add needs --at U,V\n", 2;
        cmd.kind(msg::TRACKER_ADD_AT_PIXEL);
        cmd.u_px(u);
        cmd.v_px(v);
    } else if (action == "remove") {
        if (id < 0) return std::cerr << "nirtrack track: remove needs --id N\n", 2;
        cmd.kind(msg::TRACKER_REMOVE);
        cmd.marker_id(static_cast<uint32_t>(id));
    } else if (action == "reset") {
        cmd.kind(msg::TRACKER_RESET);
    } else if (action == "auto") {
        cmd.kind(msg::TRACKER_AUTO_DETECT);
    } else if (action == "confirm") {
        if (id < 0) return std::cerr << "nirtrack track: confirm needs --id N\n", 2;
        cmd.kind(msg::TRACKER_CONFIRM);
        cmd.marker_id(static_cast<uint32_t>(id));
    } else {
        return std::cerr << "nirtrack track: unknown action '" << action
                         << "' (add, remove, reset, auto, confirm)\n",
               2;
    }
    auto p = make_participant(c, "track-command");
    if (!p) return std::cerr << "nirtrack track: " << p.message() << "\n", 1;
    auto writer = Writer<msg::TrackerCommand>::create(**p, "tracking/commands", QosClass::kCommand);
    if (!writer) return std::cerr << "nirtrack track: " << writer.message() << "\n", 1;
    if (!(*writer)->wait_for_readers(1, std::chrono::milliseconds(static_cast<int64_t>(c.wait_s * 1000)))) {
        std::cerr << "nirtrack track: no tracker listens on tracking/commands\n";
        return 1;
    }
    if (!(*writer)->write(cmd)) return std::cerr << "nirtrack track: write failed\n", 1;
    (*writer)->wait_for_acknowledgments(std::chrono::milliseconds(500));
    std::cout << "sent command " << cmd.command_id() << " (" << action << ")\n";
    return 0;
}

void usage(std::ostream& out) {
    out << "usage: nirtrack COMMAND [options]\n\n"
           "The command line tool of a running nirtrack system.\n\n"
           "commands:\n"
           "  topics        topics discovered in the domain: type, writers, readers\n"
           "  echo TOPIC    print samples as text, or JSON lines (--json)\n"
           "  hz TOPIC      rate, jitter and bandwidth of a topic\n"
           "  status        one row per service from system/status; dead ones flagged\n"
           "  control CAM   change exposure / gain / auto exposure of a capture service\n"
           "  track ACTION  tracker commands: add --at U,V | remove --id N | reset | auto | confirm --id N\n"
           "  launch FILE   run this host's services of a deployment file, restart crashed ones, stop them "
           "cleanly\n\n"
           "'nirtrack COMMAND --help' shows the options of a command.\n";
}

}  // namespace

namespace nirtrack {
int cmd_launch(int argc, char** argv);  // launch_command.cpp
}

int main(int argc, char** argv) {
    nirtrack::install_stop_signals();
    nirtrack::set_log_tag("nirtrack");
    nirtrack::set_log_level(nirtrack::LogLevel::kWarn);
    if (argc < 2) {
        usage(std::cerr);
        return 2;
    }
    const std::string cmd = argv[1];
    if (cmd == "--help" || cmd == "-h" || cmd == "help") return usage(std::cout), 0;
    if (cmd == "--version") return std::cout << nirtrack::version_string("nirtrack") << "\n", 0;
    if (cmd == "topics") return cmd_topics(argc, argv);
    if (cmd == "echo") return cmd_echo(argc, argv);
    if (cmd == "hz") return cmd_hz(argc, argv);
    if (cmd == "status") return cmd_status(argc, argv);
    if (cmd == "control") return cmd_control(argc, argv);
    if (cmd == "track") return cmd_track(argc, argv);
    if (cmd == "launch") return nirtrack::cmd_launch(argc, argv);
    std::cerr << "nirtrack: unknown command '" << cmd << "' (see nirtrack --help)\n";
    return 2;
}
