#include "nirtrack/console/http_server.h"

// cpp-httplib (Debian's libcpp-httplib-dev, built as a library there): kept
// out of http_server.h, so that nothing else includes it.
#include <httplib.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

#include "nirtrack/common/log.h"
#include "nirtrack/common/tcp.h"

namespace nirtrack::console {

namespace {

// Whether the connection this thread serves is over the limit (answered 503),
// and whether the console answered its request (so that httplib's error
// handler leaves a 4xx of ours alone). One request per connection and one
// thread per connection: these are per request.
thread_local bool t_over_limit = false;
thread_local bool t_answered = false;

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// httplib's request as the console's HttpRequest: the raw target, the path
// percent-decoded by our own rules (a bad escape or a NUL is refused), header
// names lower-case.
std::optional<HttpRequest> to_request(const httplib::Request& in, std::string& why) {
    HttpRequest r;
    r.method = in.method;
    r.target = in.target;
    r.version = in.version;
    const size_t q = r.target.find('?');
    const std::string raw_path = r.target.substr(0, q);
    if (q != std::string::npos) r.query_string = r.target.substr(q + 1);
    if (raw_path.empty() || raw_path.front() != '/') {
        why = "the request target must be a path ('/...')";
        return std::nullopt;
    }
    if (!percent_decode(raw_path, r.path)) {
        why = "bad percent-encoding in the path";
        return std::nullopt;
    }
    for (const auto& [k, v] : in.headers) r.headers.emplace_back(lower(k), v);
    r.body = in.body;
    return r;
}

void to_response(const HttpResponse& in, httplib::Response& out) {
    out.status = in.status;
    out.headers.clear();
    for (const auto& [k, v] : response_headers(in)) out.set_header(k, v);
    out.body = in.body;  // the Content-Type comes from response_headers
}

// Every connection on a thread of its own, at most `limit` at once; one over
// the limit is still read (within the read timeout) but answered 503 by the
// routing handler, so that a client always gets a status it can act on.
class ConnectionThreads : public httplib::TaskQueue {
public:
    ConnectionThreads(int limit, std::mutex& stats_mutex, HttpServerStats& stats)
        : limit_(limit), stats_mutex_(stats_mutex), stats_(stats) {}

    void enqueue(std::function<void()> fn) override {
        bool over = false;
        {
            std::lock_guard<std::mutex> lock(stats_mutex_);
            ++stats_.connections;
            over = stats_.open >= limit_;
            if (over) {
                ++stats_.refused_connections;
            } else {
                ++stats_.open;
            }
        }
        {
            std::lock_guard<std::mutex> lock(mutex_);
            ++threads_;
        }
        std::thread([this, fn = std::move(fn), over] {
            t_over_limit = over;
            try {
                fn();                            // reads, answers and closes the connection
            } catch (const std::exception& e) {  // never out of a detached thread (std::terminate)
                log_error(std::string("console: connection failed: ") + e.what());
            } catch (...) {
                log_error("console: connection failed");
            }
            if (!over) {
                std::lock_guard<std::mutex> lock(stats_mutex_);
                --stats_.open;
            }
            std::lock_guard<std::mutex> lock(mutex_);
            --threads_;
            idle_.notify_all();
        }).detach();
    }

    // Waits for the connections being served (each ends within its timeouts).
    void shutdown() override {
        std::unique_lock<std::mutex> lock(mutex_);
        idle_.wait(lock, [this] { return threads_ == 0; });
    }

private:
    const int limit_;
    std::mutex& stats_mutex_;
    HttpServerStats& stats_;
    std::mutex mutex_;
    std::condition_variable idle_;
    int threads_ = 0;
};

}  // namespace

struct HttpServer::Impl {
    HttpServerOptions options;
    HttpHandler handler;
    httplib::Server server;
    std::thread listener;
    int port = 0;
    bool running = false;
    mutable std::mutex mutex;
    HttpServerStats stats;

    void count_response(int status) {
        std::lock_guard<std::mutex> lock(mutex);
        if (status >= 500) {
            ++stats.responses_5xx;
        } else if (status >= 400) {
            ++stats.responses_4xx;
        }
    }
    void route(const httplib::Request& in, httplib::Response& out);
};

HttpServer::HttpServer() : impl_(std::make_unique<Impl>()) {}
HttpServer::~HttpServer() {
    stop();
}

void HttpServer::Impl::route(const httplib::Request& in, httplib::Response& out) {
    t_answered = true;
    HttpResponse response;
    if (std::string why; auto request = to_request(in, why)) {
        {
            std::lock_guard<std::mutex> lock(mutex);
            ++stats.requests;
        }
        try {
            response = handler(*request);
        } catch (const std::exception& e) {
            std::string path = request->path;  // decoded: no control characters into the log
            for (char& ch : path) {
                if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f) ch = '?';
            }
            log_error("console: handler failed on " + request->method + " " + path + ": " + e.what());
            response = HttpResponse::error(500, "internal error");
            std::lock_guard<std::mutex> lock(mutex);
            ++stats.handler_exceptions;
        }
    } else {
        response = HttpResponse::error(400, why);
        std::lock_guard<std::mutex> lock(mutex);
        ++stats.malformed;
    }
    to_response(response, out);
    count_response(response.status);
}

Status HttpServer::start(const HttpServerOptions& options, HttpHandler handler) {
    Impl& d = *impl_;
    d.options = options;
    d.handler = std::move(handler);
    d.server.new_task_queue = [&d] {
        return new ConnectionThreads(d.options.max_connections, d.mutex, d.stats);
    };
    // A connection over the limit is answered 503 before anything is routed.
    d.server.set_pre_routing_handler([&d](const httplib::Request&, httplib::Response& out) {
        if (!t_over_limit) return httplib::Server::HandlerResponse::Unhandled;
        t_answered = true;
        HttpResponse busy = HttpResponse::error(503, "too many connections; try again");
        busy.headers.emplace_back("Retry-After", "1");
        to_response(busy, out);
        d.count_response(503);
        return httplib::Server::HandlerResponse::Handled;
    });
    // Every request, whatever its method and path, goes to the handler once its
    // body is read (HEAD goes to the GET route; httplib sends no body for it).
    const auto route = [&d](const httplib::Request& in, httplib::Response& out) { d.route(in, out); };
    d.server.Get(".*", route);
    d.server.Post(".*", route);
    d.server.Put(".*", route);
    d.server.Patch(".*", route);
    d.server.Delete(".*", route);
    d.server.Options(".*", route);
    // What httplib refuses itself (a request line or header that does not
    // parse, a body over the limit, a timeout while reading): a JSON error
    // with the console's headers, counted as malformed.
    d.server.set_error_handler(
        httplib::Server::HandlerWithResponse([&d](const httplib::Request&, httplib::Response& out) {
            if (t_answered) return httplib::Server::HandlerResponse::Unhandled;  // the console's own answer
            const int status = out.status;
            HttpResponse response =
                HttpResponse::error(status, status == 413   ? "the request body is too large"
                                            : status == 414 ? "the request target is too long"
                                                            : "the request could not be read");
            to_response(response, out);
            {
                std::lock_guard<std::mutex> lock(d.mutex);
                ++d.stats.malformed;
            }
            d.count_response(status);
            return httplib::Server::HandlerResponse::Handled;
        }));
    d.server.set_exception_handler([&d](const httplib::Request&, httplib::Response& out, std::exception_ptr) {
        to_response(HttpResponse::error(500, "internal error"), out);
        d.count_response(500);
        std::lock_guard<std::mutex> lock(d.mutex);
        ++d.stats.handler_exceptions;
    });
    d.server.set_keep_alive_max_count(1);  // one request per connection, then close
    // SO_REUSEADDR (a restarted console listens again while old connections are
    // in TIME_WAIT), not httplib's default SO_REUSEPORT, with which a second
    // console would share the port instead of being told it is in use.
    d.server.set_socket_options([](int sock) {
        const int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    });
    d.server.set_payload_max_length(options.max_body_bytes);
    d.server.set_read_timeout(std::chrono::milliseconds(options.request_timeout_ms));
    // A client that connects and sends nothing is dropped after this (whole seconds in httplib 0.11).
    d.server.set_keep_alive_timeout(std::max<time_t>(1, (options.request_timeout_ms + 999) / 1000));
    d.server.set_write_timeout(std::chrono::milliseconds(options.send_timeout_ms));
    d.server.set_idle_interval(std::chrono::milliseconds(200));
    if (options.port < 0 || options.port > 65535) {
        return Status::error("console.port " + std::to_string(options.port) + " is not a TCP port");
    }
    if (!is_ipv4_address(options.bind)) {
        return Status::error("console.bind '" + options.bind + "' is not an IPv4 address");
    }
    errno = 0;
    const int bound = options.port == 0
                          ? d.server.bind_to_any_port(options.bind)
                          : (d.server.bind_to_port(options.bind, options.port) ? options.port : -1);
    if (bound < 0) {
        const int e = errno;
        return Status::error("cannot listen on TCP port " + std::to_string(options.port) + " of " +
                             options.bind + ": " +
                             (e != 0 ? std::strerror(e) : "in use, or not an address of this host"));
    }
    d.port = bound;
    d.running = true;
    d.listener = std::thread([&d] { d.server.listen_after_bind(); });
    // httplib's stop() only stops a server that is already listening: wait for that.
    for (int i = 0; i < 1000 && !d.server.is_running(); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return Status::ok();
}

void HttpServer::stop() {
    if (!impl_ || !impl_->running) return;
    impl_->running = false;
    impl_->server.stop();  // closes the listening socket; the task queue waits out the connections
    if (impl_->listener.joinable()) impl_->listener.join();
}

int HttpServer::port() const {
    return impl_->port;
}

HttpServerStats HttpServer::stats() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->stats;
}

}  // namespace nirtrack::console
