// The OpenIGTLink server over real loopback TCP: a client that begins a
// message and stalls is dropped after the stall timeout, and so frees its
// slot; an idle receiver (sends nothing) is kept; a whole request is served on.
#include "nirtrack/igtl_bridge/igtl_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <igtlStringMessage.h>
#include <igtlTransformMessage.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "nirtrack/common/tcp.h"

namespace nirtrack::igtl_bridge {
namespace {

using namespace std::chrono_literals;

int connect_to(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

// Waits until `pred(stats)` holds or `timeout` passes.
template <class Pred>
bool wait_for(const Server& server, Pred pred, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
        if (pred(server.stats())) return true;
        std::this_thread::sleep_for(10ms);
    }
    return pred(server.stats());
}

// A packed GET_TRANSFORM request (a 58-byte header, no body), as a receiver sends it.
std::string request_header() {
    igtl::GetTransformMessage::Pointer m = igtl::GetTransformMessage::New();
    m->SetDeviceName("Probe");
    m->Pack();
    return std::string(static_cast<const char*>(m->GetPackPointer()), static_cast<size_t>(m->GetPackSize()));
}

ServerOptions options(int stall_timeout_ms) {
    ServerOptions o;
    o.port = 0;
    o.stall_timeout_ms = stall_timeout_ms;
    return o;
}

TEST(IgtlServer, AClientThatStallsInAHeaderIsDroppedAfterTheTimeout) {
    Server server;
    ASSERT_TRUE(server.start(options(400)));
    const int fd = connect_to(server.port());
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(wait_for(
        server, [](const ServerStats& s) { return s.clients == 1; }, 2s));
    const std::string header = request_header();
    ASSERT_EQ(::send(fd, header.data(), 20, MSG_NOSIGNAL), 20);  // 20 of the 58 header bytes, then nothing
    const auto sent = std::chrono::steady_clock::now();
    ASSERT_TRUE(wait_for(
        server, [](const ServerStats& s) { return s.stalled_clients == 1 && s.clients == 0; }, 3s));
    const auto took = std::chrono::steady_clock::now() - sent;
    EXPECT_GE(took, 350ms);   // not before the timeout...
    EXPECT_LE(took, 1500ms);  // ...and soon after it (reads wake every 200 ms, reaping every 200 ms)
    // The server closed its end: the client reads end-of-stream.
    char byte;
    EXPECT_EQ(::recv(fd, &byte, 1, 0), 0);
    ::close(fd);
    server.stop();
}

TEST(IgtlServer, AStalledBodyCountsAsAStalledMessage) {
    Server server;
    ASSERT_TRUE(server.start(options(300)));
    const int fd = connect_to(server.port());
    ASSERT_GE(fd, 0);
    igtl::StringMessage::Pointer m = igtl::StringMessage::New();
    m->SetDeviceName("Probe");
    std::string text(100, 'x');
    m->SetString(text);
    m->Pack();
    ASSERT_GT(m->GetPackSize(), 58 + 20);
    // The whole header and 10 bytes of the body, then nothing.
    ASSERT_EQ(::send(fd, m->GetPackPointer(), 58 + 10, MSG_NOSIGNAL), 58 + 10);
    EXPECT_TRUE(wait_for(
        server, [](const ServerStats& s) { return s.stalled_clients == 1 && s.clients == 0; }, 3s));
    EXPECT_EQ(server.stats().client_messages, 1u);
    ::close(fd);
    server.stop();
}

TEST(IgtlServer, StalledClientsFreeTheirSlotsForNewReceivers) {
    Server server;
    ASSERT_TRUE(server.start(options(300)));
    const std::string header = request_header();
    std::vector<int> stuck;
    for (size_t i = 0; i < kMaxClients; ++i) {
        const int fd = connect_to(server.port());
        ASSERT_GE(fd, 0);
        ASSERT_EQ(::send(fd, header.data(), 5, MSG_NOSIGNAL), 5);
        stuck.push_back(fd);
    }
    ASSERT_TRUE(wait_for(
        server, [](const ServerStats& s) { return s.accepted == kMaxClients; }, 3s));
    ASSERT_TRUE(wait_for(
        server, [](const ServerStats& s) { return s.clients == 0; }, 4s))
        << server.stats().clients << " stalled clients still hold a slot";
    EXPECT_EQ(server.stats().stalled_clients, kMaxClients);
    const int fresh = connect_to(server.port());
    ASSERT_GE(fresh, 0);
    set_socket_timeouts(fresh, 0, 2000);
    EXPECT_TRUE(wait_for(
        server, [](const ServerStats& s) { return s.clients == 1; }, 2s));
    server.broadcast({request_header()});
    char buffer[58];
    EXPECT_EQ(::recv(fresh, buffer, sizeof(buffer), MSG_WAITALL), 58);  // the new receiver is served
    for (int fd : stuck) ::close(fd);
    ::close(fresh);
    server.stop();
}

TEST(IgtlServer, AnIdleReceiverAndAWholeRequestAreKept) {
    Server server;
    ASSERT_TRUE(server.start(options(200)));
    const int idle = connect_to(server.port());
    const int asking = connect_to(server.port());
    ASSERT_GE(idle, 0);
    ASSERT_GE(asking, 0);
    const std::string header = request_header();
    ASSERT_EQ(::send(asking, header.data(), header.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(header.size()));
    std::this_thread::sleep_for(800ms);  // four stall timeouts
    const ServerStats s = server.stats();
    EXPECT_EQ(s.clients, 2u);
    EXPECT_EQ(s.stalled_clients, 0u);
    EXPECT_EQ(s.client_messages, 1u);
    ::close(idle);
    ::close(asking);
    server.stop();
}

}  // namespace
}  // namespace nirtrack::igtl_bridge
