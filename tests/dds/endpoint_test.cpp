// In-process tests of the typed readers/writers over real Fast DDS (one
// participant per test; separate domains so parallel test runs do not mix).
#include "nirtrack/dds/endpoint.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

namespace nirtrack::dds {
namespace {

using namespace std::chrono_literals;

ParticipantOptions test_options(int domain, size_t shm_segment_bytes = 0,
                                const std::string& profile = "nirtrack.participant") {
    ParticipantOptions o;
    o.domain_id = domain;
    o.profiles_file = std::string(NIRTRACK_SOURCE_DIR) + "/deploy/dds/profiles.xml";
    o.participant_profile = profile;
    o.name = "endpoint_test";
    o.shm_segment_bytes = shm_segment_bytes;
    return o;
}

std::unique_ptr<Participant> make(int domain, size_t shm_segment_bytes = 0,
                                  const std::string& profile = "nirtrack.participant") {
    auto p = Participant::create(test_options(domain, shm_segment_bytes, profile));
    EXPECT_TRUE(p) << p.message();
    return p ? std::move(*p) : nullptr;
}

template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout = 5000ms) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
        if (pred()) return true;
        std::this_thread::sleep_for(5ms);
    }
    return pred();
}

TEST(Endpoint, WriterAssignsSeqAndReaderReceivesInOrder) {
    auto p = make(40);
    std::atomic<int> received{0};
    std::atomic<bool> in_order{true};
    auto reader = Reader<msg::MarkerArray>::create(*p, "tracking/markers", QosClass::kTelemetry,
                                                   [&](const msg::MarkerArray& m, const SampleMeta&) {
                                                       if (m.header().seq() != uint64_t(received))
                                                           in_order = false;
                                                       ++received;
                                                   });
    ASSERT_TRUE(reader) << reader.message();
    auto writer = Writer<msg::MarkerArray>::create(*p, "tracking/markers", QosClass::kTelemetry);
    ASSERT_TRUE(writer) << writer.message();
    ASSERT_TRUE((*writer)->wait_for_readers(1, 5000ms));
    msg::MarkerArray m;
    for (int i = 0; i < 20; ++i) {
        ASSERT_TRUE((*writer)->write(m));
        std::this_thread::sleep_for(2ms);
    }
    EXPECT_TRUE(eventually([&] { return received == 20; }));
    EXPECT_TRUE(in_order);
    EXPECT_EQ((*reader)->stats().lost.load(), 0u);
    EXPECT_EQ((*writer)->stats().samples.load(), 20u);
}

TEST(Endpoint, SeqGapsAreCountedAsLost) {
    auto p = make(41);
    EndpointOptions deep;
    deep.history_depth = 16;  // keep all six until we take them
    auto reader = Reader<msg::Image>::create(*p, "nir/image", QosClass::kStream, {}, deep);
    ASSERT_TRUE(reader);
    EndpointOptions manual;
    manual.assign_seq = false;  // we set seq ourselves, skipping some
    auto writer = Writer<msg::Image>::create(*p, "nir/image", QosClass::kStream, manual);
    ASSERT_TRUE(writer);
    ASSERT_TRUE((*writer)->wait_for_readers(1, 5000ms));
    msg::Image image;
    for (uint64_t seq : {0, 1, 2, 5, 6, 10}) {
        image.header().seq(seq);
        ASSERT_TRUE((*writer)->write(image));
    }
    int got = 0;
    ASSERT_TRUE(eventually([&] {
        msg::Image in;
        while ((*reader)->take(in)) ++got;
        return got == 6;
    }));
    EXPECT_EQ((*reader)->stats().lost.load(), 2u + 3u);  // 3,4 and 7,8,9
}

TEST(Endpoint, IncompatibleQosIsCountedOnBothSides) {
    auto p = make(42);
    // A VOLATILE stream writer cannot serve a TRANSIENT_LOCAL state reader.
    EndpointOptions state_reader;
    state_reader.profile_override = "nirtrack.state.reader";
    auto reader = Reader<msg::Image>::create(*p, "nir/image", QosClass::kStream, {}, state_reader);
    ASSERT_TRUE(reader);
    auto writer = Writer<msg::Image>::create(*p, "nir/image", QosClass::kStream);
    ASSERT_TRUE(writer);
    EXPECT_TRUE(eventually([&] { return (*reader)->stats().incompatible_qos.load() > 0; }));
    EXPECT_TRUE(eventually([&] { return (*writer)->stats().incompatible_qos.load() > 0; }));
    EXPECT_EQ((*writer)->matched_readers(), 0);
}

TEST(Endpoint, LateJoinerGetsLastStateSample) {
    auto p = make(43);
    auto writer = Writer<msg::Registration>::create(*p, "calibration/registration", QosClass::kState);
    ASSERT_TRUE(writer);
    msg::Registration r;
    r.name("nir_T_plenoptic");
    r.residual_rms_mm(0.1);
    ASSERT_TRUE((*writer)->write(r));
    r.residual_rms_mm(0.05);  // the newer one must win (KEEP_LAST 1)
    ASSERT_TRUE((*writer)->write(r));
    auto reader = Reader<msg::Registration>::create(*p, "calibration/registration", QosClass::kState);
    ASSERT_TRUE(reader);
    msg::Registration got;
    ASSERT_TRUE(eventually([&] { return (*reader)->take(got); }));
    EXPECT_EQ(got.name().to_string(), "nir_T_plenoptic");
    EXPECT_DOUBLE_EQ(got.residual_rms_mm(), 0.05);
}

TEST(Endpoint, MissingProfileIsAClearError) {
    auto p = make(44);
    EndpointOptions o;
    o.profile_override = "nirtrack.nonexistent.writer";
    auto writer = Writer<msg::Image>::create(*p, "nir/image", QosClass::kStream, o);
    ASSERT_FALSE(writer);
    EXPECT_NE(writer.message().find("'nirtrack.nonexistent.writer' not found"), std::string::npos)
        << writer.message();
}

// Frames go by data-sharing only when asked (dds.data_sharing): with it, one
// reader that joins a running stream badly can make every write of a reliable
// writer fail (docs/decisions/0009-fast-dds-after-sigkill.md). Other classes never use it.
TEST(Endpoint, DataSharingOnlyForStreamsAndOnlyWhenAsked) {
    ParticipantOptions o;
    o.domain_id = 49;
    o.profiles_file = std::string(NIRTRACK_SOURCE_DIR) + "/deploy/dds/profiles.xml";
    for (bool on : {false, true}) {
        o.data_sharing = on;
        auto p = Participant::create(o);
        ASSERT_TRUE(p) << p.message();
        EXPECT_EQ((*p)->data_sharing(), on);
        auto frames = Writer<msg::Image>::create(**p, "nir/image", QosClass::kStream);
        auto frames_in = Reader<msg::Image>::create(**p, "nir/image", QosClass::kStream);
        auto state = Writer<msg::Registration>::create(**p, "calibration/registration", QosClass::kState);
        ASSERT_TRUE(frames && frames_in && state);
        EXPECT_EQ((*frames)->data_sharing(), on);
        EXPECT_EQ((*frames_in)->data_sharing(), on);
        EXPECT_FALSE((*state)->data_sharing());
    }
}

// A markers writer and a reader on `p` that counts what it receives, matched.
struct MarkerLoop {
    std::atomic<int> received{0};
    std::unique_ptr<Reader<msg::MarkerArray>> reader;
    std::unique_ptr<Writer<msg::MarkerArray>> writer;
};
void open_marker_loop(Participant& p, MarkerLoop& loop) {
    auto reader = Reader<msg::MarkerArray>::create(
        p, "tracking/markers", QosClass::kTelemetry,
        [&loop](const msg::MarkerArray&, const SampleMeta&) { ++loop.received; });
    auto writer = Writer<msg::MarkerArray>::create(p, "tracking/markers", QosClass::kTelemetry);
    ASSERT_TRUE(reader && writer);
    loop.reader = std::move(*reader);
    loop.writer = std::move(*writer);
    ASSERT_TRUE(loop.writer->wait_for_readers(1, 5000ms));
}

// close(): no more samples, and the counters stay readable -- a recorder
// reads them after closing, so they equal what it was given.
TEST(Endpoint, ClosedReaderReceivesNoMoreAndKeepsItsCounts) {
    auto p = make(50);
    MarkerLoop loop;
    ASSERT_NO_FATAL_FAILURE(open_marker_loop(*p, loop));
    msg::MarkerArray m;
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(loop.writer->write(m));
    ASSERT_TRUE(eventually([&] { return loop.received == 5; }));
    loop.reader->close();
    EXPECT_FALSE(loop.reader->data_sharing());
    EXPECT_TRUE(eventually([&] { return loop.writer->matched_readers() == 0; }));
    for (int i = 0; i < 5; ++i) loop.writer->write(m);
    std::this_thread::sleep_for(200ms);
    EXPECT_EQ(loop.received, 5);
    EXPECT_EQ(loop.reader->stats().samples.load(), 5u);
    loop.reader->close();  // idempotent; the destructor closes once more
}

TEST(Participant, RejectsBadDomainAndMissingProfiles) {
    ParticipantOptions o;
    o.domain_id = 300;
    auto p = Participant::create(o);
    ASSERT_FALSE(p);
    EXPECT_NE(p.message().find("outside [0, 232]"), std::string::npos);
    o.domain_id = 0;
    o.profiles_file = "/nonexistent/profiles.xml";
    p = Participant::create(o);
    ASSERT_FALSE(p);
    EXPECT_NE(p.message().find("/nonexistent/profiles.xml"), std::string::npos);
}

// The size of the largest Fast DDS shared-memory segment a participant
// creates (its /dev/shm file), with `bytes` asked for (0: the profile's).
uintmax_t segment_size_of_new_participant(int domain, size_t bytes,
                                          const std::string& profile = "nirtrack.participant.shm_udp") {
    namespace fs = std::filesystem;
    const auto listing = [] {
        std::set<std::string> names;
        for (const auto& e : fs::directory_iterator("/dev/shm")) {
            const std::string n = e.path().filename().string();
            if (n.rfind("fastrtps_", 0) == 0 && n.find("port") == std::string::npos) names.insert(n);
        }
        return names;
    };
    const std::set<std::string> before = listing();
    auto p = make(domain, bytes, profile);
    uintmax_t largest = 0;
    for (const std::string& n : listing()) {
        if (!before.count(n)) largest = std::max(largest, fs::file_size(fs::path("/dev/shm") / n));
    }
    return largest;
}

// The default profile has no shared-memory transport: a process that stops or
// dies while it holds a shared-memory port cannot stall anybody's sends
// (docs/architecture.md, "When a reader dies").
TEST(Participant, TheDefaultProfileUsesNoSharedMemory) {
    EXPECT_EQ(segment_size_of_new_participant(52, 0, "nirtrack.participant"), 0u);
    EXPECT_EQ(segment_size_of_new_participant(52, 0, "nirtrack.participant.ds_client"), 0u);
    EXPECT_GE(segment_size_of_new_participant(52, 0, "nirtrack.participant.shm_udp"), 128u * 1024 * 1024);
}

TEST(Participant, SharedMemorySegmentSizeCanBeChosen) {
    const uintmax_t mb = 1024 * 1024;
    const uintmax_t small = segment_size_of_new_participant(51, 16 * mb);
    const uintmax_t profile = segment_size_of_new_participant(51, 0);
    EXPECT_GE(small, 16 * mb);
    EXPECT_LT(small, 32 * mb);
    EXPECT_GE(profile, 128 * mb);
    // And a small segment still carries samples (markers are a few kB).
    auto p = make(51, 16 * mb, "nirtrack.participant.shm_udp");
    ASSERT_TRUE(p);
    MarkerLoop loop;
    ASSERT_NO_FATAL_FAILURE(open_marker_loop(*p, loop));
    msg::MarkerArray m;
    m.markers().resize(20);
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(loop.writer->write(m));
    EXPECT_TRUE(eventually([&] { return loop.received == 3; }));
}

// Unicast discovery: the peers' list, its errors, and two participants that
// find each other through it.
TEST(Participant, PeersAreIpv4AddressesFromTheConfigOrTheEnvironment) {
    ::unsetenv("NIRTRACK_DDS_PEERS");
    EXPECT_TRUE(peer_list({})->empty());
    ::setenv("NIRTRACK_DDS_PEERS", "10.0.0.1,,10.0.0.2", 1);
    EXPECT_EQ(peer_list({}).value(), (std::vector<std::string>{"10.0.0.1", "10.0.0.2"}));
    EXPECT_EQ(peer_list({"192.168.1.9"}).value(), std::vector<std::string>{"192.168.1.9"});
    ::setenv("NIRTRACK_DDS_PEERS", "10.0.0.1:7400", 1);
    EXPECT_NE(peer_list({}).message().find("$NIRTRACK_DDS_PEERS: '10.0.0.1:7400' is not an IPv4 address"),
              std::string::npos);
    ::unsetenv("NIRTRACK_DDS_PEERS");
    EXPECT_NE(peer_list({"or-host"}).message().find("dds.peers: 'or-host' is not an IPv4 address"),
              std::string::npos);
    ParticipantOptions both = test_options(54);
    both.peers = {"127.0.0.1"};
    both.discovery_servers = {"127.0.0.1:11811"};
    auto p = Participant::create(both);
    ASSERT_FALSE(p);
    EXPECT_NE(p.message().find("set one of them"), std::string::npos);
    for (int i = 0; i < 20; ++i)
        EXPECT_LT(fresh_participant_id(54, kPeerParticipantIds), kPeerParticipantIds);
}

TEST(Participant, TwoParticipantsWithPeersExchangeSamples) {
    ParticipantOptions o = test_options(54);
    o.peers = {"127.0.0.1"};
    auto a = Participant::create(o);
    ASSERT_TRUE(a) << a.message();
    o.name = "endpoint_test_b";
    auto b = Participant::create(o);
    ASSERT_TRUE(b) << b.message();
    std::atomic<int> received{0};
    auto reader =
        Reader<msg::MarkerArray>::create(**b, "tracking/markers", QosClass::kTelemetry,
                                         [&](const msg::MarkerArray&, const SampleMeta&) { ++received; });
    ASSERT_TRUE(reader) << reader.message();
    auto writer = Writer<msg::MarkerArray>::create(**a, "tracking/markers", QosClass::kTelemetry);
    ASSERT_TRUE(writer) << writer.message();
    ASSERT_TRUE((*writer)->wait_for_readers(1, 5000ms));
    msg::MarkerArray m;
    for (int i = 0; i < 5; ++i) ASSERT_TRUE((*writer)->write(m));
    EXPECT_TRUE(eventually([&] { return received == 5; }));
}

}  // namespace
}  // namespace nirtrack::dds
