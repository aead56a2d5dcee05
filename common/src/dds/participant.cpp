#include "nirtrack/dds/participant.h"

#include <arpa/inet.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastrtps/rtps/reader/ReaderDiscoveryInfo.h>
#include <fastrtps/rtps/writer/WriterDiscoveryInfo.h>
#include <fastrtps/utils/IPLocator.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <random>
#include <sstream>

#include "nirtrack/common/log.h"
#include "nirtrack/common/tcp.h"

namespace nirtrack::dds {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using RetCode = eprosima::fastrtps::types::ReturnCode_t;

namespace {

std::string guid_text(const rtps::GUID_t& guid) {
    std::ostringstream os;
    os << guid;
    return os.str();
}

std::string prefix_text(const rtps::GuidPrefix_t& prefix) {
    std::ostringstream os;
    os << prefix;
    return os.str();
}

std::mutex g_profiles_mutex;
std::string g_loaded_profiles;

}  // namespace

Result<std::string> find_profiles_file(const std::string& explicit_path) {
    namespace fs = std::filesystem;
    if (!explicit_path.empty()) {
        if (!fs::exists(explicit_path)) {
            return Result<std::string>::error("DDS profiles file '" + explicit_path + "' does not exist");
        }
        return explicit_path;
    }
    if (const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE"); env && *env) {
        if (!fs::exists(env)) {
            return Result<std::string>::error("FASTRTPS_DEFAULT_PROFILES_FILE='" + std::string(env) +
                                              "' does not exist");
        }
        return std::string(env);
    }
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    std::vector<fs::path> candidates;
    if (!ec) {
        candidates.push_back(exe.parent_path() / "../share/nirtrack/dds/profiles.xml");
    }
    candidates.push_back(fs::path(NIRTRACK_SOURCE_DIR) / "deploy/dds/profiles.xml");
    for (const auto& c : candidates) {
        if (fs::exists(c)) return fs::weakly_canonical(c).string();
    }
    return Result<std::string>::error(
        "no DDS profiles file found (looked for ../share/nirtrack/dds/profiles.xml next to the "
        "binary and " NIRTRACK_SOURCE_DIR "/deploy/dds/profiles.xml); set dds.profiles_file");
}

class Participant::Listener : public fdds::DomainParticipantListener {
public:
    explicit Listener(Participant& owner) : owner_(owner) {}

    void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
        const std::string prefix = prefix_text(info.info.m_guid.guidPrefix);
        std::lock_guard<std::mutex> lock(owner_.mutex_);
        using S = rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
        if (info.status == S::DISCOVERED_PARTICIPANT || info.status == S::CHANGED_QOS_PARTICIPANT) {
            owner_.participant_names_[prefix] = info.info.m_participantName.to_string();
        } else {
            owner_.participant_names_.erase(prefix);
            // Endpoints of a participant that left go with it.
            for (auto it = owner_.discovered_.begin(); it != owner_.discovered_.end();) {
                it = it->first.rfind(prefix, 0) == 0 ? owner_.discovered_.erase(it) : std::next(it);
            }
        }
    }

    void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
        using S = rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
        const auto& d = info.info;
        update(guid_text(d.guid()), d.guid().guidPrefix, info.status == S::REMOVED_WRITER,
               [&](DiscoveredEndpoint& e) {
                   e.topic = d.topicName().to_string();
                   e.type_name = d.typeName().to_string();
                   e.is_writer = true;
                   e.reliable = d.m_qos.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS;
                   e.transient_local = d.m_qos.m_durability.kind != fdds::VOLATILE_DURABILITY_QOS;
                   e.keyed = d.topicKind() == rtps::WITH_KEY;
               });
    }

    void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
        using S = rtps::ReaderDiscoveryInfo::DISCOVERY_STATUS;
        const auto& d = info.info;
        update(guid_text(d.guid()), d.guid().guidPrefix, info.status == S::REMOVED_READER,
               [&](DiscoveredEndpoint& e) {
                   e.topic = d.topicName().to_string();
                   e.type_name = d.typeName().to_string();
                   e.is_writer = false;
                   e.reliable = d.m_qos.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS;
                   e.transient_local = d.m_qos.m_durability.kind != fdds::VOLATILE_DURABILITY_QOS;
                   e.keyed = d.topicKind() == rtps::WITH_KEY;
               });
    }

private:
    template <class Fill>
    void update(const std::string& guid, const rtps::GuidPrefix_t& prefix, bool removed, Fill fill) {
        if (!owner_.options_.track_discovery) return;
        std::lock_guard<std::mutex> lock(owner_.mutex_);
        if (removed) {
            owner_.discovered_.erase(guid);
            return;
        }
        DiscoveredEndpoint& e = owner_.discovered_[guid];
        e.guid = guid;
        fill(e);
        const auto name = owner_.participant_names_.find(prefix_text(prefix));
        if (name != owner_.participant_names_.end()) e.participant = name->second;
    }

    Participant& owner_;
};

Participant::Participant(const ParticipantOptions& options) : options_(options) {}

Status apply_peers(const std::vector<std::string>& peers, fdds::DomainParticipantQos& qos);
Status apply_security(const ParticipantOptions& options, fdds::DomainParticipantQos& qos,
                      std::string& identity_used);  // below

Result<std::unique_ptr<Participant>> Participant::create(const ParticipantOptions& options) {
    using R = Result<std::unique_ptr<Participant>>;
    if (options.domain_id < 0 || options.domain_id > 232) {
        return R::error("DDS domain id " + std::to_string(options.domain_id) + " is outside [0, 232]");
    }
    Result<std::string> profiles = find_profiles_file(options.profiles_file);
    if (!profiles) return R(profiles.status());

    auto* factory = fdds::DomainParticipantFactory::get_instance();
    {
        std::lock_guard<std::mutex> lock(g_profiles_mutex);
        if (g_loaded_profiles != *profiles) {
            if (factory->load_XML_profiles_file(*profiles) != RetCode::RETCODE_OK) {
                return R::error("DDS profiles file '" + *profiles +
                                "' could not be parsed (see the "
                                "Fast DDS messages above)");
            }
            g_loaded_profiles = *profiles;
        }
    }
    std::unique_ptr<Participant> p(new Participant(options));
    p->profiles_file_ = *profiles;
    const char* sharing_env = std::getenv("NIRTRACK_DATA_SHARING");
    p->data_sharing_ = options.data_sharing || (sharing_env != nullptr && std::string(sharing_env) == "1");
    fdds::DomainParticipantQos qos;
    if (factory->get_participant_qos_from_profile(options.participant_profile, qos) != RetCode::RETCODE_OK) {
        return R::error("participant profile '" + options.participant_profile + "' not found in " +
                        *profiles);
    }
    qos.name(options.name);
    Result<std::vector<std::string>> peers = peer_list(options.peers);
    if (!peers) return R(peers.status());
    if (qos.wire_protocol().participant_id < 0) {
        qos.wire_protocol().participant_id =
            fresh_participant_id(options.domain_id, peers->empty() ? 120 : kPeerParticipantIds);
    }
    if (options.shm_segment_bytes > 0) {
        // A copy of the profile's descriptor: the factory's profile keeps its own.
        for (auto& transport : qos.transport().user_transports) {
            const auto shm =
                std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(transport);
            if (!shm) continue;
            auto mine = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(*shm);
            const auto bytes = static_cast<uint32_t>(std::min<size_t>(options.shm_segment_bytes, UINT32_MAX));
            mine->segment_size(bytes);
            mine->max_message_size(std::min(mine->max_message_size(), bytes));
            transport = mine;
        }
    }
    if (Status sec = apply_security(options, qos, p->security_identity_); !sec) return R(sec);
    Result<std::vector<std::string>> servers = discovery_server_list(options.discovery_servers);
    if (!servers) return R(servers.status());
    if (!servers->empty()) {
        auto& discovery = qos.wire_protocol().builtin.discovery_config;
        discovery.discoveryProtocol = options.track_discovery ? rtps::DiscoveryProtocol_t::SUPER_CLIENT
                                                              : rtps::DiscoveryProtocol_t::CLIENT;
        discovery.m_DiscoveryServers.clear();
        for (size_t k = 0; k < servers->size(); ++k) {
            const std::string& entry = (*servers)[k];
            const size_t colon = entry.rfind(':');
            rtps::RemoteServerAttributes server;
            // fast-discovery-server -i k: prefix 44.53.<k>.5f.45.50.52.4f.53.49.4d.41
            char prefix[64];
            std::snprintf(prefix, sizeof prefix, "44.53.%02x.5f.45.50.52.4f.53.49.4d.41",
                          static_cast<unsigned>(k));
            server.ReadguidPrefix(prefix);
            rtps::Locator_t locator;
            rtps::IPLocator::setIPv4(locator, entry.substr(0, colon));
            locator.port = static_cast<uint32_t>(std::stoul(entry.substr(colon + 1)));
            server.metatrafficUnicastLocatorList.push_back(locator);
            discovery.m_DiscoveryServers.push_back(server);
        }
    }
    if (!peers->empty()) {
        if (!servers->empty()) {
            return R::error(
                "dds.peers ($NIRTRACK_DDS_PEERS) and discovery servers ($NIRTRACK_DISCOVERY_SERVERS) are "
                "two ways to discover: set one of them");
        }
        if (Status s = apply_peers(*peers, qos); !s) return R(s);
    }
    p->listener_ = std::make_unique<Listener>(*p);
    p->participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(options.domain_id), qos,
                                                  p->listener_.get(), fdds::StatusMask::none());
    if (p->participant_ == nullptr) {
        return R::error("could not create the DDS participant on domain " +
                        std::to_string(options.domain_id) + " with profile '" + options.participant_profile +
                        "'");
    }
    p->publisher_ = p->participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    p->subscriber_ = p->participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (p->publisher_ == nullptr || p->subscriber_ == nullptr) {
        return R::error("could not create the DDS publisher/subscriber");
    }
    return R(std::move(p));
}

namespace {

// True when UDP port `port` can be bound on every interface (nobody has it).
bool udp_port_free(int port) {
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return false;
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_ANY);
    a.sin_port = htons(static_cast<uint16_t>(port));
    const bool free = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return free;
}

}  // namespace

// Unicast discovery to `peers` (participant.h): each peer address without a
// port stands for the metatraffic ports of participant ids
// 0..maxInitialPeersRange-1 on that host, so every UDPv4 transport of the
// profile gets that range (a copy: the factory's profile keeps its own).
Status apply_peers(const std::vector<std::string>& peers, fdds::DomainParticipantQos& qos) {
    bool udp = false;
    for (auto& transport : qos.transport().user_transports) {
        const auto u =
            std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(transport);
        if (!u) continue;
        auto mine = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(*u);
        mine->maxInitialPeersRange = kPeerParticipantIds;
        transport = mine;
        udp = true;
    }
    if (!udp) {
        return Status::error(
            "dds.peers needs a participant profile with a UDPv4 transport (nirtrack.participant has one)");
    }
    // No multicast at all: metatraffic on a unicast locator of every interface
    // (port 0: this participant id's well-known port), none on the multicast
    // group, so discovery is the peers' list or nothing.
    auto& builtin = qos.wire_protocol().builtin;
    builtin.metatrafficMulticastLocatorList.clear();
    if (builtin.metatrafficUnicastLocatorList.empty()) {
        rtps::Locator_t any;
        any.kind = LOCATOR_KIND_UDPv4;
        rtps::IPLocator::setIPv4(any, "0.0.0.0");
        any.port = 0;
        builtin.metatrafficUnicastLocatorList.push_back(any);
    }
    auto& list = builtin.initialPeersList;
    list.clear();
    for (const std::string& peer : peers) {
        rtps::Locator_t locator;
        locator.kind = LOCATOR_KIND_UDPv4;
        rtps::IPLocator::setIPv4(locator, peer);
        locator.port = 0;  // every participant id's port (above)
        list.push_back(locator);
    }
    return Status::ok();
}

// DDS Security properties of the participant (participant.h).
Status apply_security(const ParticipantOptions& options, fdds::DomainParticipantQos& qos,
                      std::string& identity_used) {
    std::string dir = options.security_dir;
    if (dir.empty() && std::getenv("NIRTRACK_SECURITY_DIR")) dir = std::getenv("NIRTRACK_SECURITY_DIR");
    if (dir.empty()) return Status::ok();
    std::string identity = options.security_identity;
    if (identity.empty() && std::getenv("NIRTRACK_SECURITY_IDENTITY"))
        identity = std::getenv("NIRTRACK_SECURITY_IDENTITY");
    if (identity.empty()) {
        identity =
            options.name;  // the instance name; "nirtrack-track" (a default instance) is identity "track"
        if (identity.rfind("nirtrack-", 0) == 0) identity = identity.substr(9);
    }
    const std::filesystem::path d = std::filesystem::absolute(dir);
    const std::filesystem::path cert = d / "identities" / (identity + ".pem"),
                                key = d / "identities" / (identity + ".key");
    for (const auto& f : {d / "ca.pem", d / "governance.p7s", d / "permissions.p7s", cert, key}) {
        std::error_code ec;
        if (!std::filesystem::is_regular_file(f, ec)) {
            return Status::error("DDS security: " + f.string() +
                                 " is missing (make it with deploy/security/make-security.sh " + d.string() +
                                 " " + identity + ")");
        }
    }
    auto& p = qos.properties().properties();
    const auto file = [](const std::filesystem::path& f) { return "file://" + f.string(); };
    p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
    p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file(d / "ca.pem"));
    p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file(cert));
    p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file(key));
    p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
    p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", file(d / "ca.pem"));
    p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", file(d / "governance.p7s"));
    p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", file(d / "permissions.p7s"));
    p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
    log_info("DDS security: identity '" + identity + "' (" + cert.string() + ")");
    identity_used = identity;
    return Status::ok();
}

// Fast DDS gives a new participant the lowest free participant id, so a
// service restarted after a crash gets the id -- and the ports -- of its dead
// predecessor, which the other participants still hold until its lease runs
// out (3 s); with shared memory that delayed the restarted service's first
// samples by 1.5-2.5 s (docs/decisions/0019-restarted-service-matched-fast.md). So the search for
// a free id starts at a random place: a restart lands on another id, and
// matching takes ~0.1 s. The RTPS port mapping: metatraffic unicast
// 7400 + 250 * domain + 10 + 2 * id, user unicast one above.
int fresh_participant_id(int domain_id, int ids) {
    const int kIds = std::max(1, ids);
    std::random_device rd;
    const int start = static_cast<int>(rd() % kIds);
    for (int k = 0; k < kIds; ++k) {
        const int id = (start + k) % kIds;
        const int port = 7400 + 250 * domain_id + 10 + 2 * id;
        if (port + 1 > 65535) continue;
        if (udp_port_free(port) && udp_port_free(port + 1)) return id;
    }
    return -1;  // every id in use: let Fast DDS choose
}

namespace {

// `configured` if non-empty, else the comma-separated items of $VARIABLE (and
// `source` becomes its name, for messages).
std::vector<std::string> configured_or_env(const std::vector<std::string>& configured, const char* variable,
                                           std::string& source) {
    if (!configured.empty()) return configured;
    std::vector<std::string> list;
    const char* env = std::getenv(variable);
    if (env == nullptr) return list;
    source = std::string("$") + variable;
    std::string rest = env;
    while (!rest.empty()) {
        const size_t comma = rest.find(',');
        const std::string item = rest.substr(0, comma);
        if (!item.empty()) list.push_back(item);
        rest = comma == std::string::npos ? std::string() : rest.substr(comma + 1);
    }
    return list;
}

}  // namespace

Result<std::vector<std::string>> discovery_server_list(const std::vector<std::string>& configured) {
    using R = Result<std::vector<std::string>>;
    std::string source = "dds.discovery_servers";
    const std::vector<std::string> list = configured_or_env(configured, "NIRTRACK_DISCOVERY_SERVERS", source);
    for (const std::string& entry : list) {
        const size_t colon = entry.rfind(':');
        in_addr address{};
        const std::string port = colon == std::string::npos ? std::string() : entry.substr(colon + 1);
        const bool port_ok = !port.empty() && port.size() <= 5 &&
                             port.find_first_not_of("0123456789") == std::string::npos &&
                             std::stoul(port) > 0 && std::stoul(port) <= 65535;
        if (colon == std::string::npos ||
            ::inet_pton(AF_INET, entry.substr(0, colon).c_str(), &address) != 1 || !port_ok) {
            return R::error(source + ": '" + entry + "' is not IPv4:PORT (e.g. 192.168.10.1:11811)");
        }
    }
    return list;
}

Result<std::vector<std::string>> peer_list(const std::vector<std::string>& configured) {
    using R = Result<std::vector<std::string>>;
    std::string source = "dds.peers";
    const std::vector<std::string> list = configured_or_env(configured, "NIRTRACK_DDS_PEERS", source);
    for (const std::string& entry : list) {
        if (!is_ipv4_address(entry)) {
            return R::error(source + ": '" + entry +
                            "' is not an IPv4 address (e.g. 192.168.10.2; no port: every "
                            "participant's port of that host is used)");
        }
    }
    return list;
}

Participant::~Participant() {
    if (participant_ != nullptr) {
        participant_->set_listener(nullptr);
        participant_->delete_contained_entities();
        fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    }
}

Result<fdds::Topic*> Participant::topic(const std::string& dds_name, fdds::TopicDataType* type) {
    using R = Result<fdds::Topic*>;
    fdds::TypeSupport support(type);  // owns `type` from here on
    std::lock_guard<std::mutex> lock(mutex_);
    const std::string type_name = support.get_type_name();
    auto it = topics_.find(dds_name);
    if (it != topics_.end()) {
        if (it->second->get_type_name() != type_name) {
            return R::error("topic '" + dds_name + "' exists with type " + it->second->get_type_name() +
                            ", not " + type_name);
        }
        return it->second;
    }
    if (!participant_->find_type(type_name).empty()) {
        // already registered (maybe by another topic); keep that one
    } else if (support.register_type(participant_) != RetCode::RETCODE_OK) {
        return R::error("could not register type " + type_name);
    }
    fdds::Topic* topic = participant_->create_topic(dds_name, type_name, fdds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) return R::error("could not create topic '" + dds_name + "'");
    topics_[dds_name] = topic;
    return topic;
}

void Participant::register_endpoint(Endpoint* endpoint) {
    std::lock_guard<std::mutex> lock(mutex_);
    endpoints_.push_back(endpoint);
}

void Participant::unregister_endpoint(Endpoint* endpoint) {
    std::lock_guard<std::mutex> lock(mutex_);
    endpoints_.erase(std::remove(endpoints_.begin(), endpoints_.end(), endpoint), endpoints_.end());
}

std::vector<Endpoint*> Participant::endpoints() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return endpoints_;
}

std::vector<DiscoveredEndpoint> Participant::discovered() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<DiscoveredEndpoint> out;
    for (const auto& [guid, e] : discovered_) {
        DiscoveredEndpoint copy = e;
        if (copy.participant.empty()) {
            const auto name = participant_names_.find(guid.substr(0, guid.rfind('|')));
            if (name != participant_names_.end()) copy.participant = name->second;
        }
        out.push_back(std::move(copy));
    }
    return out;
}

std::vector<std::string> Participant::discovered_participants() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out;
    for (const auto& [prefix, name] : participant_names_) out.push_back(name);
    return out;
}

}  // namespace nirtrack::dds
