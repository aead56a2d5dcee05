// A TCP server for OpenIGTLink receivers (3D Slicer, PLUS, ...): accepts up
// to 32 clients, sends each of them every message broadcast() gets, and
// drops a client that fails or is too slow (one deadline per broadcast) -- one stuck
// receiver never holds up the others or the DDS callback for long. What the
// clients send (GET_ / STT_ requests, anything) is read and discarded on a
// thread per client; a header that does not parse, or a body larger than
// 1 MiB, closes that client. No DDS here.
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
    uint64_t accepted = 0, dropped = 0, messages_sent = 0, send_failures = 0, client_messages = 0, bad_client_messages = 0;
    size_t clients = 0;
};

class Server {
public:
    Server();
    ~Server();
    // Listens on `port` (0..65535; the OpenIGTLink default is 18944) of the
    // IPv4 address `bind_address` ("0.0.0.0": every interface).
    Status start(int port, int send_timeout_ms = 200, const std::string& bind_address = "127.0.0.1");
    void stop();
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
