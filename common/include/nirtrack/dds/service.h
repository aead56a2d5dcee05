// The service runtime: what every nirtrack service main does the same way.
//
//   int main(int argc, char** argv) {
//       MyOptions options;
//       ServiceDefinition def{"nirtrack-foo", "what it does"};
//       def.declare = [&](ConfigSchema& s) { options.declare(s); };
//       def.run = [&](ServiceContext& ctx) { ...; while (!stop_requested()) ...; return 0; };
//       return run_service(argc, argv, def);
//   }
//
// run_service installs the stop signals first, parses the command line
// (--help, --version, --config FILE, --set KEY=VALUE, --print-config, and the
// shortcuts --instance, --domain, --log-level), loads and validates the config
// (exit 2 with the file and key named on any error), creates the one DDS
// participant of the process and the StatusReporter (system/status at 1 Hz),
// then hands over to `run`. Exit codes: 0 clean stop, 1 runtime failure,
// 2 bad command line or config.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "nirtrack/common/cli.h"
#include "nirtrack/common/config.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/participant.h"

namespace nirtrack::dds {

// Keys every service has (docs/configuration.md, "Common keys").
struct ServiceOptions {
    std::string instance;  // default: the service name
    std::string log_level = "info";
    int domain_id = 0;
    std::string profiles_file;  // empty: default lookup (see find_profiles_file)
    std::string participant_profile = "nirtrack.participant";
    std::vector<std::string>
        discovery_servers;           // "IP:PORT"; empty: $NIRTRACK_DISCOVERY_SERVERS, else multicast
    std::vector<std::string> peers;  // unicast discovery to these hosts; empty: $NIRTRACK_DDS_PEERS
    std::string security_dir;        // DDS Security; empty: $NIRTRACK_SECURITY_DIR, else none
    std::string security_identity;   // empty: $NIRTRACK_SECURITY_IDENTITY, else the instance name
    bool data_sharing = false;       // Fast DDS data-sharing for frames; also $NIRTRACK_DATA_SHARING=1
    int shm_segment_mb = 0;          // shared-memory segment; 0: the service's default, else the profile's
    int status_period_ms = 1000;

    void declare(ConfigSchema& schema);
};

// Publishes ServiceStatus on system/status every period: state, rates and
// loss of every endpoint of the process, latency percentiles, counters and the
// last error. Thread-safe.
class StatusReporter {
public:
    StatusReporter(Participant& participant, std::string service, const ServiceOptions& options);
    ~StatusReporter();

    Status start();
    // Publishes a final SERVICE_STOPPING sample and stops the thread.
    void stop();

    void set_state(msg::ServiceState state);
    // Records an error (kept as last_error) and, unless ok, degrades the state.
    void report_error(const std::string& message, msg::ServiceState state = msg::SERVICE_DEGRADED);
    // A named counter of the service (malformed frames, commands, ...).
    void add_count(const std::string& name, uint64_t delta = 1);
    void set_count(const std::string& name,
                   uint64_t value);  // a gauge, e.g. the last acknowledged command id
    // Clears last_error if it is still `message` (a condition that has ended,
    // e.g. "no depth yet"); a later, different error is kept.
    void clear_error(const std::string& message);
    // One latency sample (service-defined, e.g. frame received -> published).
    void record_latency_ns(int64_t latency_ns);

    // The sample that would be published now (also used by tests).
    msg::ServiceStatus snapshot();

private:
    void run();

    Participant& participant_;
    std::string service_;
    ServiceOptions options_;
    std::unique_ptr<Writer<msg::ServiceStatus>> writer_;
    std::thread thread_;
    std::atomic<bool> running_{false};
    std::mutex wake_mutex_;
    std::condition_variable wake_;

    std::mutex mutex_;
    msg::ServiceState state_ = msg::SERVICE_STARTING;
    std::string last_error_;
    int64_t last_error_ns_ = 0;
    int64_t started_ns_ = 0;
    std::map<std::string, uint64_t> counters_;
    std::vector<int64_t> latencies_ns_;  // ring of recent samples
    size_t latency_next_ = 0;
    struct RateMemory {
        uint64_t count = 0;
        int64_t at_ns = 0;
        double rate_hz = 0.0;
    };
    std::map<const Endpoint*, RateMemory> rates_;
};

struct ServiceContext {
    Participant& participant;
    StatusReporter& status;
    const ServiceOptions& options;
};

struct ServiceDefinition {
    std::string name;     // executable name, "nirtrack-capture"
    std::string summary;  // one paragraph for --help
    // Declares the service's own config keys.
    std::function<void(ConfigSchema&)> declare;
    // Adds service-specific command-line shortcuts (ArgParser::alias_for_key
    // into `assignments`) or options.
    std::function<void(ArgParser&, std::vector<std::string>& assignments)> add_arguments;
    // Cross-key checks after loading; an error here exits 2.
    std::function<Status()> validate;
    // The service itself. Returns the exit code.
    std::function<int(ServiceContext&)> run;
    // Shared-memory segment when dds.shm_segment_mb is 0, MB (0: the
    // profile's 128 MB). Services that send only small samples set 16.
    int shm_segment_mb = 0;
};

int run_service(int argc, char** argv, const ServiceDefinition& definition);

}  // namespace nirtrack::dds
