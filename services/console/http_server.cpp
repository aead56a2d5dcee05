#include "http_server.h"

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

#include "nirtrack/common/log.h"
#include "nirtrack/common/tcp.h"

namespace nirtrack::console {

struct HttpServer::Impl {
    HttpServerOptions options;
    HttpHandler handler;
    int listen_fd = -1;
    int port = 0;
    std::atomic<bool> running{false};
    std::thread acceptor;
    mutable std::mutex mutex;
    std::condition_variable idle;
    HttpServerStats stats;

    void accept_loop();
    void serve(int fd);
    void count_response(int status) {
        if (status >= 500) {
            ++stats.responses_5xx;
        } else if (status >= 400) {
            ++stats.responses_4xx;
        }
    }
};

HttpServer::HttpServer() : impl_(std::make_unique<Impl>()) {}
HttpServer::~HttpServer() { stop(); }

Status HttpServer::start(const HttpServerOptions& options, HttpHandler handler) {
    Result<int> fd = listen_tcp(options.bind, options.port, "console", 64);
    if (!fd) return fd.status();
    sockaddr_in a{};
    socklen_t len = sizeof a;
    ::getsockname(*fd, reinterpret_cast<sockaddr*>(&a), &len);
    impl_->port = ntohs(a.sin_port);
    impl_->listen_fd = *fd;
    impl_->options = options;
    impl_->handler = std::move(handler);
    impl_->running = true;
    impl_->acceptor = std::thread([this] { impl_->accept_loop(); });
    return Status::ok();
}

void HttpServer::stop() {
    if (!impl_ || !impl_->running.exchange(false)) return;
    if (impl_->acceptor.joinable()) impl_->acceptor.join();
    ::close(impl_->listen_fd);
    impl_->listen_fd = -1;
    // Connection threads end within their request timeout (reads wake every 200 ms).
    std::unique_lock<std::mutex> lock(impl_->mutex);
    impl_->idle.wait(lock, [this] { return impl_->stats.open == 0; });
}

int HttpServer::port() const { return impl_->port; }

HttpServerStats HttpServer::stats() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->stats;
}

void HttpServer::Impl::accept_loop() {
    while (running) {
        pollfd p{listen_fd, POLLIN, 0};
        if (::poll(&p, 1, 200) <= 0 || !(p.revents & POLLIN)) continue;
        const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd < 0) {  // e.g. out of file descriptors: do not spin on the pending connection
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
            continue;
        }
        set_socket_timeouts(fd, options.send_timeout_ms, 200);
        bool refuse = false;
        {
            std::lock_guard<std::mutex> lock(mutex);
            ++stats.connections;
            if (stats.open >= options.max_connections) {
                refuse = true;
                ++stats.refused_connections;
                ++stats.responses_5xx;
            } else {
                ++stats.open;
            }
        }
        if (refuse) {
            HttpResponse busy = HttpResponse::error(503, "too many connections; try again");
            busy.headers.emplace_back("Retry-After", "1");
            send_all(fd, serialize_response(busy), std::chrono::steady_clock::now() + std::chrono::milliseconds(200));
            ::close(fd);
            continue;
        }
        std::thread([this, fd] {
            try {
                serve(fd);
            } catch (const std::exception& e) {  // never out of a detached thread (std::terminate)
                log_error(std::string("console: connection failed: ") + e.what());
            } catch (...) {
                log_error("console: connection failed");
            }
            ::close(fd);
            std::lock_guard<std::mutex> lock(mutex);
            --stats.open;
            idle.notify_all();
        }).detach();
    }
}

void HttpServer::Impl::serve(int fd) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(options.request_timeout_ms);
    std::string data;
    HttpRequest request;
    ParseResult parsed;
    char buffer[8192];
    while (true) {
        parsed = parse_request(data, options.limits, request);
        if (parsed.state != ParseState::kIncomplete) break;
        if (!running || std::chrono::steady_clock::now() > deadline) {
            if (!data.empty()) {  // a client that connected and sent nothing is not worth a response
                parsed = ParseResult{ParseState::kError, 0, 408, "the request did not arrive within " +
                                                                  std::to_string(options.request_timeout_ms) + " ms"};
            }
            break;
        }
        const ssize_t r = ::recv(fd, buffer, sizeof buffer, 0);
        if (r > 0) {
            data.append(buffer, static_cast<size_t>(r));
        } else if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
            continue;
        } else {
            break;  // closed or failed before a whole request
        }
    }
    if (parsed.state == ParseState::kIncomplete) {
        if (!data.empty()) {
            std::lock_guard<std::mutex> lock(mutex);
            ++stats.malformed;  // cut off mid-request
        }
        return;
    }
    HttpResponse response;
    bool head_only = false;
    if (parsed.state == ParseState::kError) {
        response = HttpResponse::error(parsed.error_status, parsed.error);
        std::lock_guard<std::mutex> lock(mutex);
        ++stats.malformed;
    } else {
        {
            std::lock_guard<std::mutex> lock(mutex);
            ++stats.requests;
        }
        head_only = request.method == "HEAD";
        try {
            response = handler(request);
        } catch (const std::exception& e) {
            std::string path = request.path;  // decoded: no control characters into the log
            for (char& ch : path) {
                if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f) ch = '?';
            }
            log_error("console: handler failed on " + request.method + " " + path + ": " + e.what());
            response = HttpResponse::error(500, "internal error");
            std::lock_guard<std::mutex> lock(mutex);
            ++stats.handler_exceptions;
        }
    }
    {
        std::lock_guard<std::mutex> lock(mutex);
        count_response(response.status);
    }
    send_all(fd, serialize_response(response, head_only),
             std::chrono::steady_clock::now() + std::chrono::milliseconds(options.send_timeout_ms));
    // Close gracefully: a client whose request was refused may still be sending
    // (a body over the limit); closing with unread bytes would reset the
    // connection and the client could lose the response. Read what is left, briefly.
    ::shutdown(fd, SHUT_WR);
    const auto drain_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
    size_t drained = 0;
    while (std::chrono::steady_clock::now() < drain_until && drained < (4u << 20)) {
        const ssize_t r = ::recv(fd, buffer, sizeof buffer, 0);
        if (r > 0) {
            drained += static_cast<size_t>(r);
        } else if (!(r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR))) {
            break;
        }
    }
}

}  // namespace nirtrack::console
