// One DDS participant per process, and what every endpoint shares.
//
// Participant wraps a Fast DDS DomainParticipant with one Publisher and one
// Subscriber, created from the XML profiles in deploy/dds/profiles.xml. It
// registers types and creates topics once, keeps a live view of the discovered
// graph (for `nirtrack topics`), and a registry of this process's endpoints so
// ServiceStatus can report their counters.
//
// Lifetime: a Participant must outlive every Reader and Writer made from it.
// Thread-safety: all methods may be called from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/dds/topics.h"

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace nirtrack::dds {

// Counters of one endpoint; every DDS event that indicates a problem is
// counted here and logged (rate-limited), never silently dropped.
struct EndpointStats {
    std::atomic<uint64_t> samples{0};    // written / received and accepted
    std::atomic<uint64_t> bytes{0};      // payload bytes (readers: serialized size if known)
    std::atomic<uint64_t> lost{0};       // seq gaps + on_sample_lost
    std::atomic<uint64_t> rejected{0};   // on_sample_rejected (resource limits)
    std::atomic<uint64_t> malformed{0};  // samples that failed validation by the service
    std::atomic<uint64_t> deadline_missed{0};
    std::atomic<uint64_t> incompatible_qos{0};
    std::atomic<uint64_t> liveliness_lost{0};  // writers: lost; readers: a writer became not alive
    std::atomic<uint64_t> write_failures{0};
    std::atomic<int32_t> matched{0};  // currently matched remote endpoints
};

// Common part of Reader<T>/Writer<T>, for status reporting.
class Endpoint {
public:
    virtual ~Endpoint() = default;
    const std::string& topic() const { return topic_; }
    bool is_writer() const { return is_writer_; }
    EndpointStats& stats() { return stats_; }
    const EndpointStats& stats() const { return stats_; }

protected:
    Endpoint(std::string topic, bool is_writer) : topic_(std::move(topic)), is_writer_(is_writer) {}
    std::string topic_;
    bool is_writer_;
    EndpointStats stats_;
};

struct ParticipantOptions {
    int domain_id = 0;          // DDS domain, 0..232
    std::string profiles_file;  // empty: $FASTRTPS_DEFAULT_PROFILES_FILE, then the installed file
    std::string participant_profile = "nirtrack.participant";
    std::string name = "nirtrack";  // participant name, seen by other tools
    // Keep a map of discovered endpoints (the CLI needs it; services do not).
    bool track_discovery = false;
    // Fast DDS discovery servers, "IP:PORT" each (server k has the default
    // GUID prefix of `fast-discovery-server -i k`). Non-empty: this
    // participant discovers through them (a CLIENT; a SUPER_CLIENT, which
    // sees the whole graph, when track_discovery is on) instead of by
    // multicast. Empty: $NIRTRACK_DISCOVERY_SERVERS ("IP:PORT,IP:PORT"), if
    // set, else the profile's discovery.
    std::vector<std::string> discovery_servers;
    // Unicast discovery: the IPv4 addresses of every host of the system (this
    // one included). Non-empty: participants announce themselves to these
    // hosts only (the RTPS well-known ports of participant ids
    // 0..kPeerParticipantIds-1 there), not by multicast, and take an id in
    // that range. Works with DDS Security, which Fast DDS 2.9's discovery
    // server does not (docs/deployment.md). Empty: $NIRTRACK_DDS_PEERS
    // ("IP,IP"), if set, else the profile's discovery. Not with discovery servers.
    std::vector<std::string> peers;
    // DDS Security (deploy/security/make-security.sh DIR): authentication with
    // DIR/identities/<identity>.pem|.key against DIR/ca.pem, access control by
    // DIR/governance.p7s and DIR/permissions.p7s, AES-GCM-GMAC crypto. Empty dir:
    // $NIRTRACK_SECURITY_DIR if set, else no security. Empty identity:
    // $NIRTRACK_SECURITY_IDENTITY, else `name` without a "nirtrack-" prefix.
    std::string security_dir;
    std::string security_identity;
    // Fast DDS data-sharing for the stream class (frames) between processes on
    // this host: fewer copies, but a reliable writer then reuses its sample
    // pool only when every data-sharing reader has acknowledged, and one
    // reader that joins badly stalls every write (docs/architecture.md,
    // decision 9). Off unless this is true or $NIRTRACK_DATA_SHARING is 1.
    bool data_sharing = false;
    // Size of this participant's shared-memory segment, which holds the
    // samples it sends (receivers map the sender's). 0: the profile's
    // (128 MB, for 12.5 MB raw frames in flight). Creating 128 MB takes
    // ~0.45 s at every start here, so services that send only small samples
    // (tracker, calibration) ask for less and are matched sooner.
    size_t shm_segment_bytes = 0;
};

// The "IP:PORT" list that discovery would use: `configured` if non-empty,
// else $NIRTRACK_DISCOVERY_SERVERS split on commas. An entry that is not
// IPv4:port is an error that names it.
Result<std::vector<std::string>> discovery_server_list(const std::vector<std::string>& configured);

// The IPv4 addresses of unicast discovery: `configured` if non-empty, else
// $NIRTRACK_DDS_PEERS split on commas. An entry that is not an IPv4 address is
// an error that names it.
Result<std::vector<std::string>> peer_list(const std::vector<std::string>& configured);

// With peers, participant ids are in 0..kPeerParticipantIds-1, the ports every
// participant announces itself to on each peer host.
constexpr int kPeerParticipantIds = 32;

// A participant id in 0..ids-1 whose RTPS unicast ports are free on this host,
// searched from a random start (not the lowest free one: see participant.cpp);
// -1 if none is free.
int fresh_participant_id(int domain_id, int ids = 120);

// An endpoint somebody in the domain has announced.
struct DiscoveredEndpoint {
    std::string guid;
    std::string participant;  // participant name, if discovered
    std::string topic;
    std::string type_name;
    bool is_writer = false;
    bool reliable = false;
    bool transient_local = false;
    bool keyed = false;
};

// Locates the profiles XML: explicit path, the environment variable, the file
// installed next to the binaries (../share/nirtrack/dds/profiles.xml), then
// the source tree's deploy/dds/profiles.xml.
Result<std::string> find_profiles_file(const std::string& explicit_path);

class Participant {
public:
    static Result<std::unique_ptr<Participant>> create(const ParticipantOptions& options);
    ~Participant();
    Participant(const Participant&) = delete;
    Participant& operator=(const Participant&) = delete;

    eprosima::fastdds::dds::DomainParticipant* native() { return participant_; }
    eprosima::fastdds::dds::Publisher* publisher() { return publisher_; }
    eprosima::fastdds::dds::Subscriber* subscriber() { return subscriber_; }
    const std::string& profiles_file() const { return profiles_file_; }
    // The DDS Security identity, empty without security.
    const std::string& security_identity() const { return security_identity_; }
    const ParticipantOptions& options() const { return options_; }
    // Whether stream endpoints use data-sharing (ParticipantOptions::data_sharing).
    bool data_sharing() const { return data_sharing_; }

    // Registers `type` (takes ownership; ignored if its name is registered
    // already) and returns the topic `dds_name`, creating it once.
    Result<eprosima::fastdds::dds::Topic*> topic(const std::string& dds_name,
                                                 eprosima::fastdds::dds::TopicDataType* type);

    // Endpoints of this process (for ServiceStatus).
    void register_endpoint(Endpoint* endpoint);
    void unregister_endpoint(Endpoint* endpoint);
    std::vector<Endpoint*> endpoints() const;

    // Snapshot of the remote (and local) endpoints discovered so far.
    std::vector<DiscoveredEndpoint> discovered() const;
    // Names of the participants discovered so far.
    std::vector<std::string> discovered_participants() const;

private:
    class Listener;
    explicit Participant(const ParticipantOptions& options);

    ParticipantOptions options_;
    std::string profiles_file_;
    std::string security_identity_;
    bool data_sharing_ = false;
    std::unique_ptr<Listener> listener_;
    eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
    eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
    eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;

    mutable std::mutex mutex_;
    std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
    std::vector<Endpoint*> endpoints_;
    std::map<std::string, DiscoveredEndpoint> discovered_;  // by guid
    std::map<std::string, std::string> participant_names_;  // guid prefix -> name
};

}  // namespace nirtrack::dds
