#include "nirtrack/igtl_bridge/igtl_server.h"

#include <arpa/inet.h>
#include <igtlMessageHeader.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <optional>

#include "nirtrack/common/log.h"
#include "nirtrack/common/tcp.h"

namespace nirtrack::igtl_bridge {

struct Server::Client {
    int fd = -1;
    std::atomic<bool> alive{true};
    std::thread receiver;
    std::string peer;
};

struct Server::Impl {
    int listen_fd = -1;
    std::thread acceptor;
    std::atomic<bool> running{false};
    ServerOptions options;
    mutable std::mutex mutex;
    // Held while sending and while closing client sockets: broadcasts come
    // from two DDS listener threads (markers, tools), and their messages must
    // not interleave on a connection, nor go to a descriptor being closed.
    std::mutex send_mutex;
    std::vector<std::shared_ptr<Client>> clients;
    ServerStats stats;
};

Server::Server() : impl_(std::make_unique<Impl>()) {}
Server::~Server() {
    stop();
}

Status Server::start(const ServerOptions& options) {
    // Plain POSIX sockets (OpenIGTLink's ServerSocket does not set SO_REUSEADDR,
    // so a restarted bridge could not listen again while old connections sit in
    // TIME_WAIT); the messages themselves are OpenIGTLink's.
    Result<int> fd = listen_tcp(options.bind, options.port, "igtl", 8);
    if (!fd) return fd.status();
    impl_->listen_fd = *fd;
    impl_->options = options;
    impl_->running = true;
    impl_->acceptor = std::thread([this] { accept_loop(); });
    return Status::ok();
}

void Server::stop() {
    if (!impl_ || !impl_->running.exchange(false)) return;
    if (impl_->acceptor.joinable()) impl_->acceptor.join();
    std::vector<std::shared_ptr<Client>> clients;
    {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        clients.swap(impl_->clients);
    }
    std::lock_guard<std::mutex> send_lock(impl_->send_mutex);
    for (auto& c : clients) {
        c->alive = false;
        ::shutdown(c->fd, SHUT_RDWR);
        if (c->receiver.joinable()) c->receiver.join();
        ::close(c->fd);
        c->fd = -1;
    }
    ::close(impl_->listen_fd);
    impl_->listen_fd = -1;
}

void Server::accept_loop() {
    while (impl_->running) {
        pollfd p{impl_->listen_fd, POLLIN, 0};
        const int ready = ::poll(&p, 1, 200);
        // Reap clients whose receiver ended (disconnected or misbehaving).
        std::vector<std::shared_ptr<Client>> dead;
        {
            std::lock_guard<std::mutex> lock(impl_->mutex);
            for (auto it = impl_->clients.begin(); it != impl_->clients.end();) {
                if (!(*it)->alive) {
                    dead.push_back(*it);
                    it = impl_->clients.erase(it);
                    ++impl_->stats.dropped;
                } else {
                    ++it;
                }
            }
        }
        for (auto& c : dead) {
            ::shutdown(c->fd, SHUT_RDWR);
            if (c->receiver.joinable()) c->receiver.join();
            {
                std::lock_guard<std::mutex> send_lock(impl_->send_mutex);
                ::close(c->fd);
                c->fd = -1;
            }
            log_info("OpenIGTLink client " + c->peer + " disconnected");
        }
        if (ready <= 0 || !(p.revents & POLLIN)) continue;
        const int fd = ::accept4(impl_->listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd < 0) {  // e.g. out of file descriptors: do not spin on the pending connection
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
            continue;
        }
        {
            std::lock_guard<std::mutex> lock(impl_->mutex);
            if (impl_->clients.size() >= kMaxClients) {
                ++impl_->stats.dropped;
                ::close(fd);
                log_warn("OpenIGTLink: " + std::to_string(kMaxClients) +
                         " receivers connected already; refused one");
                continue;
            }
        }
        // Small messages at 20 Hz: no batching delay (TCP_NODELAY); reads wake every 200 ms.
        set_socket_timeouts(fd, impl_->options.send_timeout_ms, 200);
        auto c = std::make_shared<Client>();
        c->fd = fd;
        c->peer = peer_name(fd);
        c->receiver = std::thread([this, c] { receive_loop(c); });
        {
            std::lock_guard<std::mutex> lock(impl_->mutex);
            impl_->clients.push_back(c);
            ++impl_->stats.accepted;
        }
        log_info("OpenIGTLink client " + c->peer + " connected");
    }
}

namespace {

using SteadyTime = std::chrono::steady_clock::time_point;

// Reads exactly `length` bytes (the socket has a receive timeout, so reads may
// come back short or empty): 1 done, 0 nothing arrived yet (timeout before the
// first byte of a message), -1 closed or failed, -2 stalled: the message had
// begun (`begun` set: here or by an earlier part) and `stall_timeout` passed
// since without the rest.
int read_fully(int fd, char* data, int length, const std::atomic<bool>& go_on,
               std::optional<SteadyTime>& begun, std::chrono::milliseconds stall_timeout) {
    int done = 0;
    while (done < length) {
        const ssize_t r = ::recv(fd, data + done, static_cast<size_t>(length - done), 0);
        if (r > 0) {
            if (!begun) begun = std::chrono::steady_clock::now();
            done += static_cast<int>(r);
        } else if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
            if (!begun) return 0;
            if (!go_on) return -1;
            if (std::chrono::steady_clock::now() - *begun > stall_timeout) return -2;
        } else {
            return -1;  // closed (0) or an error
        }
    }
    return 1;
}

}  // namespace

void Server::receive_loop(std::shared_ptr<Client> c) {
    igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
    const std::chrono::milliseconds stall_timeout(impl_->options.stall_timeout_ms);
    const auto stalled = [&] {
        {
            std::lock_guard<std::mutex> lock(impl_->mutex);
            ++impl_->stats.stalled_clients;
        }
        log_warn("OpenIGTLink client " + c->peer + ": a message it began did not finish within " +
                 std::to_string(impl_->options.stall_timeout_ms) + " ms; closing the connection");
    };
    while (c->alive && impl_->running) {
        header->InitPack();
        std::optional<SteadyTime> begun;  // when this message's first byte came
        const int r = read_fully(c->fd, static_cast<char*>(header->GetPackPointer()), header->GetPackSize(),
                                 c->alive, begun, stall_timeout);
        if (r == 0) continue;  // nothing sent
        if (r == -2) {
            stalled();
            break;
        }
        if (r < 0) break;  // closed
        // The body size as the header says it (8 bytes, big-endian, at offset 42):
        // the library keeps it in an int, which a hostile 64-bit value would wrap.
        const auto* raw = static_cast<const unsigned char*>(header->GetPackPointer());
        uint64_t announced = 0;
        for (int k = 42; k < 50; ++k) announced = (announced << 8) | raw[k];
        const bool unpacked = (header->Unpack() & igtl::MessageHeader::UNPACK_HEADER) != 0;
        const bool good = unpacked && announced <= (1u << 20);
        const int body_size = good ? static_cast<int>(announced) : 0;
        {
            std::lock_guard<std::mutex> lock(impl_->mutex);
            ++(good ? impl_->stats.client_messages : impl_->stats.bad_client_messages);
        }
        if (!good) {
            log_warn("OpenIGTLink client " + c->peer + ": malformed message header (" +
                     std::to_string(announced) + "-byte body); closing the connection");
            break;
        }
        // Requests (GET_, STT_, ...) are not served: the markers are streamed to every client.
        // The body is part of the message the header began: the same stall deadline.
        std::string body(static_cast<size_t>(body_size), '\0');
        int rb = body.empty() ? 1 : 0;
        while (rb == 0 && c->alive) {
            rb =
                read_fully(c->fd, body.data(), static_cast<int>(body.size()), c->alive, begun, stall_timeout);
        }
        if (rb == -2) {
            stalled();
            break;
        }
        if (rb < 0) break;
    }
    c->alive = false;
}

void Server::broadcast(const std::vector<std::string>& messages) {
    std::vector<std::shared_ptr<Client>> clients;
    {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        clients = impl_->clients;
    }
    std::lock_guard<std::mutex> send_lock(impl_->send_mutex);
    for (auto& c : clients) {
        if (!c->alive || c->fd < 0) continue;
        // One deadline for all of this broadcast to this receiver.
        const auto deadline =
            std::chrono::steady_clock::now() + std::chrono::milliseconds(impl_->options.send_timeout_ms);
        for (const std::string& m : messages) {
            if (!send_all(c->fd, m, deadline)) {
                c->alive = false;  // reaped by the accept loop
                std::lock_guard<std::mutex> lock(impl_->mutex);
                ++impl_->stats.send_failures;
                break;
            }
            std::lock_guard<std::mutex> lock(impl_->mutex);
            ++impl_->stats.messages_sent;
        }
    }
}

int Server::port() const {
    sockaddr_in address{};
    socklen_t length = sizeof(address);
    if (impl_->listen_fd < 0 ||
        ::getsockname(impl_->listen_fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
        return -1;
    }
    return ntohs(address.sin_port);
}

ServerStats Server::stats() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    ServerStats s = impl_->stats;
    s.clients = impl_->clients.size();
    return s;
}

}  // namespace nirtrack::igtl_bridge
