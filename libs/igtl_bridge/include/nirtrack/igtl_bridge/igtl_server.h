// A TCP server for OpenIGTLink receivers (3D Slicer, PLUS, ...): accepts up
// to 32 clients, sends each of them every message broadcast() gets, and
// drops a client that fails or is too slow (one deadline per broadcast) -- one stuck
// receiver never holds up the others or the DDS callback for long. What the
// clients send (GET_ / STT_ requests, anything) is read and discarded on a
// thread per client; a header that does not parse, a body larger than
// 1 MiB, or a message that stops half-way for longer than the stall timeout
// (a partial header, then nothing) closes that client, so that it cannot hold
// one of the 32 slots. No DDS here.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack::igtl_bridge {

struct ServerStats {
    uint64_t accepted = 0, dropped = 0, messages_sent = 0, send_failures = 0, client_messages = 0,
             bad_client_messages = 0;
    uint64_t stalled_clients = 0;  // dropped because a message they began did not finish in time
    size_t clients = 0;
};

struct ServerOptions {
    int port = 18944;                // 0..65535; the OpenIGTLink default is 18944
    std::string bind = "127.0.0.1";  // IPv4 address; "0.0.0.0": every interface
    int send_timeout_ms = 200;       // a receiver slower than this for one broadcast is dropped
    int stall_timeout_ms = 2000;     // a message begun but not finished within this: client dropped
};

inline constexpr size_t kMaxClients = 32;

class Server {
public:
    Server();
    ~Server();
    // Listens on options.port of options.bind.
    Status start(const ServerOptions& options);
    void stop();
    // The port listened on (the one the system chose when options.port was 0).
    int port() const;
    // Sends these packed messages to every client (in order).
    void broadcast(const std::vector<std::string>& messages);
    ServerStats stats() const;

private:
    struct Client;
    void accept_loop();
    void receive_loop(std::shared_ptr<Client> c);

    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace nirtrack::igtl_bridge
