#include "nirtrack/dds/service.h"

#include <iostream>

#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"

namespace nirtrack::dds {

void ServiceOptions::declare(ConfigSchema& schema) {
    schema.add("service.instance", &instance,
               "unique instance name in system/status (default: the executable name)");
    schema.add("service.status_period_ms", &status_period_ms, "period of the system/status sample, ms", 100,
               60000);
    schema.add("log.level", &log_level, "least severe log level printed",
               {"debug", "info", "warn", "error", "off"});
    schema.add("dds.domain_id", &domain_id, "DDS domain of the whole system", 0, 232);
    schema.add("dds.profiles_file", &profiles_file,
               "Fast DDS XML profiles (empty: $FASTRTPS_DEFAULT_PROFILES_FILE, then the installed "
               "deploy/dds/profiles.xml)");
    schema.add("dds.participant_profile", &participant_profile,
               "participant profile in the profiles file (transports, discovery)");
    schema.add("dds.discovery_servers", &discovery_servers,
               "Fast DDS discovery servers, 'IP:PORT' each (fast-discovery-server -i K for the K-th); empty: "
               "$NIRTRACK_DISCOVERY_SERVERS if set (comma-separated), else multicast discovery");
    schema.add(
        "dds.peers", &peers,
        "unicast discovery: the IPv4 address of every host of the system, this one included (the same list "
        "on "
        "every host); participants announce themselves to these only, not by multicast, and work with DDS "
        "Security; empty: $NIRTRACK_DDS_PEERS if set (comma-separated), else the profile's discovery");
    schema.add("dds.security_dir", &security_dir,
               "DDS Security: the folder made by deploy/security/make-security.sh (CA, identities, signed "
               "governance "
               "and permissions); empty: $NIRTRACK_SECURITY_DIR if set, else no security");
    schema.add("dds.security_identity", &security_identity,
               "DDS Security identity (its certificate: DIR/identities/NAME.pem); empty: "
               "$NIRTRACK_SECURITY_IDENTITY, "
               "else the instance name (without a 'nirtrack-' prefix: nirtrack-track is 'track')");
    schema.add(
        "dds.data_sharing", &data_sharing,
        "Fast DDS data-sharing for frames (the stream class) between processes on one host: about half the "
        "latency of a 2 MB frame, but one reader that joins a running stream badly can make every write of "
        "a reliable writer fail (docs/decisions/0009-fast-dds-after-sigkill.md); writer and reader must both "
        "have it. "
        "Also on with $NIRTRACK_DATA_SHARING=1");
    schema.add(
        "dds.shm_segment_mb", &shm_segment_mb,
        "this process's Fast DDS shared-memory segment, MB (it holds the samples the process sends); 0: the "
        "service's default (16 for the tracker and the calibration service), else the profile's 128 MB",
        0, 4096);
}

int run_service(int argc, char** argv, const ServiceDefinition& def) {
    install_stop_signals();

    ServiceOptions options;
    ConfigSchema schema;
    options.declare(schema);
    if (def.declare) def.declare(schema);

    std::string config_path;
    std::vector<std::string> assignments;
    bool print_config = false;
    ArgParser args(def.name, def.summary);
    args.option("--config", &config_path, "FILE", "YAML config file of this instance");
    args.repeated("--set", &assignments, "KEY=VALUE",
                  "override one config key (repeatable; applied after --config)");
    args.flag("--print-config", &print_config,
              "print every config key with its documentation and the effective value, then exit");
    args.alias_for_key("--instance", "service.instance", &assignments, "NAME", "instance name");
    args.alias_for_key("--domain", "dds.domain_id", &assignments, "N", "DDS domain id");
    args.alias_for_key("--log-level", "log.level", &assignments, "LEVEL", "log level");
    if (def.add_arguments) def.add_arguments(args, assignments);
    args.epilog("Config keys are listed by --print-config and in docs/configuration.md.");
    if (auto code = args.parse_or_exit(argc, argv)) return *code;

    if (Status s = load_config(schema, config_path, assignments); !s) {
        std::cerr << def.name << ": " << s.message() << "\n";
        return 2;
    }
    if (options.instance.empty()) options.instance = def.name;
    if (print_config) {
        std::cout << "# " << def.name << " configuration (effective values)\n" << schema.describe();
        return 0;
    }
    if (def.validate) {
        if (Status s = def.validate(); !s) {
            std::cerr << def.name << ": " << (config_path.empty() ? "config" : config_path) << ": "
                      << s.message() << "\n";
            return 2;
        }
    }
    LogLevel level = LogLevel::kInfo;
    parse_log_level(options.log_level, level);
    set_log_level(level);
    set_log_tag(options.instance);

    ParticipantOptions popts;
    popts.domain_id = options.domain_id;
    popts.profiles_file = options.profiles_file;
    popts.participant_profile = options.participant_profile;
    popts.discovery_servers = options.discovery_servers;
    popts.peers = options.peers;
    popts.security_dir = options.security_dir;
    popts.security_identity = options.security_identity;
    popts.data_sharing = options.data_sharing;
    const int shm_mb = options.shm_segment_mb > 0 ? options.shm_segment_mb : def.shm_segment_mb;
    popts.shm_segment_bytes = shm_mb > 0 ? static_cast<size_t>(shm_mb) * 1024 * 1024 : 0;
    popts.name = options.instance;
    auto participant = Participant::create(popts);
    if (!participant) {
        log_error(participant.message());
        return 1;
    }
    StatusReporter status(**participant, def.name, options);
    if (Status s = status.start(); !s) {
        log_error("cannot publish system/status: " + s.message());
        return 1;
    }
    log_info(version_string(def.name) + " started on domain " + std::to_string(options.domain_id) +
             " (profiles " + (*participant)->profiles_file() + ")");

    ServiceContext context{**participant, status, options};
    int code = def.run ? def.run(context) : 0;
    status.stop();
    log_info(std::string("stopped") + (stop_signal() ? " on signal " + std::to_string(stop_signal()) : ""));
    return code;
}

}  // namespace nirtrack::dds
