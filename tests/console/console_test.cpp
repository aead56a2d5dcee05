// The console's HTTP server (cpp-httplib) on real sockets, its request and
// response types, and its API (tokens, command validation, command results
// from the tracker's status, the live image, the host and origin guards) --
// without DDS.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "nirtrack/console/console_api.h"
#include "nirtrack/console/http.h"
#include "nirtrack/console/http_server.h"

using namespace nirtrack;
using namespace nirtrack::console;

TEST(Http, PercentDecoding) {
    std::string out;
    EXPECT_TRUE(percent_decode("a%2Fb%20c", out));
    EXPECT_EQ(out, "a/b c");
    EXPECT_TRUE(percent_decode("a+b", out));
    EXPECT_EQ(out, "a+b");
    EXPECT_TRUE(percent_decode("a+b", out, true));
    EXPECT_EQ(out, "a b");
    EXPECT_FALSE(percent_decode("%", out));
    EXPECT_FALSE(percent_decode("%4", out));
    EXPECT_FALSE(percent_decode("%g0", out));
    EXPECT_FALSE(percent_decode("%00", out));
}

TEST(Http, ResponseHeadersCarryNoCachingAndTheSecurityHeaders) {
    HttpResponse r = HttpResponse::error(404, "nothing");
    r.headers.emplace_back("X-Extra", "1");
    const auto h = response_headers(r);
    const auto has = [&](const std::string& k, const std::string& v) {
        return std::find(h.begin(), h.end(), std::make_pair(k, v)) != h.end();
    };
    EXPECT_TRUE(has("Content-Type", "application/json"));
    EXPECT_TRUE(has("Connection", "close"));
    EXPECT_TRUE(has("Cache-Control", "no-store"));
    EXPECT_TRUE(has("X-Content-Type-Options", "nosniff"));
    EXPECT_TRUE(has("X-Frame-Options", "DENY"));
    EXPECT_TRUE(has("X-Extra", "1"));
    EXPECT_EQ(nlohmann::json::parse(r.body)["error"], "nothing");
}

TEST(Http, ErrorsQuotingBytesThatAreNotUtf8AreStillJson) {
    // Messages may quote request bytes; an invalid UTF-8 byte must not make
    // the JSON error body throw (that ended a connection thread once).
    const HttpResponse e = HttpResponse::error(400, "bad byte \xff in 'GET / HTTP/1.1\xff'");
    EXPECT_NO_THROW({
        const auto j = nlohmann::json::parse(e.body);
        (void)j;
    });
}

// ---- the console's API ----------------------------------------------------

namespace {

constexpr char kToken[] = "0123456789abcdef0123456789abcdef";

struct Fixture {
    std::vector<msg::TrackerCommand> sent;
    std::vector<msg::CameraControl> controls;
    bool sink_fails = false;
    Console console;
    explicit Fixture(ConsoleOptions o = options()) : console(std::move(o), sinks()) {}
    CommandSink sinks() {
        CommandSink s;
        s.tracker = [this](msg::TrackerCommand& c) {
            if (sink_fails) return Status::error("no writer");
            sent.push_back(c);
            return Status::ok();
        };
        s.camera = [this](msg::CameraControl& c) {
            controls.push_back(c);
            return Status::ok();
        };
        return s;
    }
    static ConsoleOptions options() {
        ConsoleOptions o;
        o.token = kToken;
        o.allowed_hosts = {"127.0.0.1", "localhost"};
        o.image_max_hz = 1e9;  // keep every frame
        return o;
    }
    HttpResponse request(const std::string& method, const std::string& path, const std::string& body = "",
                         std::vector<std::pair<std::string, std::string>> headers = {}) {
        HttpRequest r;
        r.method = method;
        r.path = path;
        r.version = "HTTP/1.1";
        r.headers = {{"host", "127.0.0.1:8080"}};
        for (auto& h : headers) r.headers.push_back(h);
        r.body = body;
        return console.handle(r);
    }
    HttpResponse command(const std::string& body, const std::string& token = kToken,
                         const std::string& path = "/api/command") {
        return request("POST", path, body,
                       {{"authorization", "Bearer " + token}, {"content-type", "application/json"}});
    }
    nlohmann::json state() { return nlohmann::json::parse(request("GET", "/api/state").body); }
};

msg::Image frame(uint32_t w, uint32_t h, uint64_t seq) {
    msg::Image im;
    im.header().seq(seq);
    im.header().stamp_ns(1000 + static_cast<int64_t>(seq));
    im.width_px(w);
    im.height_px(h);
    im.encoding("mono8");
    im.step_bytes(w);
    im.data().assign(static_cast<size_t>(w) * h, 20);
    for (uint32_t y = h / 2 - 5; y < h / 2 + 5; ++y) {
        for (uint32_t x = w / 2 - 5; x < w / 2 + 5; ++x) im.data()[y * w + x] = 250;
    }
    return im;
}

}  // namespace

TEST(Console, ServesThePageAndRefusesUnknownPathsAndMethods) {
    Fixture f;
    const HttpResponse page = f.request("GET", "/");
    EXPECT_EQ(page.status, 200);
    EXPECT_EQ(page.content_type.rfind("text/html", 0), 0u);
    EXPECT_NE(page.body.find("console.js"), std::string::npos);
    EXPECT_EQ(f.request("GET", "/console.js").status, 200);
    EXPECT_EQ(f.request("GET", "/console.css").status, 200);
    EXPECT_EQ(f.request("GET", "/etc/passwd").status, 404);
    EXPECT_EQ(f.request("GET", "/../index.html").status, 404);
    const HttpResponse put = f.request("PUT", "/api/state");
    EXPECT_EQ(put.status, 405);
    EXPECT_EQ(put.headers.at(0).first, "Allow");
    EXPECT_EQ(f.request("GET", "/api/command").status, 405);
    EXPECT_EQ(f.request("POST", "/").status, 405);
}

TEST(Console, CommandsNeedTheTokenAndAreValidatedBeforeTheyAreSent) {
    Fixture f;
    HttpResponse r =
        f.request("POST", "/api/command", R"({"kind":"reset"})", {{"content-type", "application/json"}});
    EXPECT_EQ(r.status, 401);
    const HttpResponse wrong = f.command(R"({"kind":"reset"})", "wrong");
    EXPECT_EQ(wrong.status, 401);
    ASSERT_FALSE(wrong.headers.empty());
    EXPECT_NE(wrong.headers[0].second.find("error=\"invalid_token\""), std::string::npos);
    EXPECT_EQ(f.command(R"({"kind":"reset"})", std::string(kToken).substr(1) + "0").status, 401);
    EXPECT_EQ(f.request("POST", "/api/command", R"({"kind":"reset"})",
                        {{"authorization", kToken}, {"content-type", "application/json"}})
                  .status,
              401);  // no "Bearer "
    EXPECT_EQ(f.request("POST", "/api/command", R"({"kind":"reset"})",
                        {{"authorization", std::string("Bearer ") + kToken}, {"content-type", "text/plain"}})
                  .status,
              415);
    for (const char* bad :
         {"", "{", "[]", "3", R"({"kind":3})", R"({"kind":"fly"})", R"({"kind":"add","u_px":1})",
          R"({"kind":"add","u_px":"1","v_px":2})", R"({"kind":"add","u_px":1,"v_px":2,"z":0})",
          R"({"kind":"remove"})", R"({"kind":"remove","marker_id":-1})",
          R"({"kind":"remove","marker_id":4294967296})", R"({"kind":"remove","marker_id":1.5})",
          R"({"kind":"reset","all":true})"}) {
        const HttpResponse b = f.command(bad);
        EXPECT_EQ(b.status, 400) << bad;
        EXPECT_FALSE(nlohmann::json::parse(b.body)["error"].get<std::string>().empty()) << bad;
    }
    EXPECT_TRUE(f.sent.empty());
    const ConsoleCounters c = f.console.counters();
    EXPECT_EQ(c.commands_unauthorized, 4u);
    EXPECT_EQ(c.commands_invalid, 15u);  // 14 bodies and the text/plain one

    EXPECT_EQ(f.command(R"({"kind":"add","u_px":100.5,"v_px":200})").status, 409);  // no frame to check it on
    f.console.on_image(frame(640, 480, 1));
    r = f.command(R"({"kind":"add","u_px":100.5,"v_px":200})");
    ASSERT_EQ(r.status, 202) << r.body;
    ASSERT_EQ(f.sent.size(), 1u);
    EXPECT_EQ(f.sent[0].kind(), msg::TRACKER_ADD_AT_PIXEL);
    EXPECT_DOUBLE_EQ(f.sent[0].u_px(), 100.5);
    EXPECT_DOUBLE_EQ(f.sent[0].v_px(), 200);
    EXPECT_EQ(f.sent[0].issuer().to_string(), "console");
    EXPECT_EQ(nlohmann::json::parse(r.body)["command_id"].get<uint64_t>(), f.sent[0].command_id());
    ASSERT_EQ(f.command(R"({"kind":"remove","marker_id":7})").status, 202);
    EXPECT_EQ(f.sent[1].kind(), msg::TRACKER_REMOVE);
    EXPECT_EQ(f.sent[1].marker_id(), 7u);
    ASSERT_EQ(f.command(R"({"kind":"auto_detect"})").status, 202);
    ASSERT_EQ(f.command(R"({"kind":"reset"})").status, 202);
    EXPECT_EQ(f.sent[3].kind(), msg::TRACKER_RESET);
    EXPECT_LT(f.sent[0].command_id(), f.sent[1].command_id());  // ids grow
    f.sink_fails = true;
    EXPECT_EQ(f.command(R"({"kind":"reset"})").status, 503);
    EXPECT_EQ(f.console.counters().commands_failed, 1u);
}

TEST(Console, CameraSettingsBecomeCameraControlsWithinTheirRanges) {
    Fixture f;
    EXPECT_EQ(f.command(R"({"camera":"nir","gain":3})", "wrong", "/api/camera").status, 401);
    for (const char* bad :
         {R"({})", R"({"camera":"nir"})", R"({"camera":"","gain":1})", R"({"camera":"n i r","gain":1})",
          R"({"camera":"nir","exposure_us":0})", R"({"camera":"nir","exposure_us":2e7})",
          R"({"camera":"nir","gain":-1})", R"({"camera":"nir","gain":"4"})",
          R"({"camera":"nir","auto_exposure":1})", R"({"camera":"nir","iso":100})"}) {
        EXPECT_EQ(f.command(bad, kToken, "/api/camera").status, 400) << bad;
    }
    EXPECT_TRUE(f.controls.empty());
    ASSERT_EQ(f.command(R"({"camera":"nir","exposure_us":20000,"gain":12.5,"auto_exposure":false})", kToken,
                        "/api/camera")
                  .status,
              202);
    ASSERT_EQ(f.controls.size(), 1u);
    const msg::CameraControl& c = f.controls[0];
    EXPECT_EQ(c.camera().to_string(), "nir");
    EXPECT_TRUE(c.set_exposure() && c.set_gain() && c.set_auto_exposure());
    EXPECT_DOUBLE_EQ(c.exposure_us(), 20000);
    EXPECT_DOUBLE_EQ(c.gain(), 12.5);
    EXPECT_FALSE(c.auto_exposure());
    ASSERT_EQ(f.command(R"({"camera":"nir","auto_exposure":true})", kToken, "/api/camera").status, 202);
    EXPECT_FALSE(f.controls[1].set_exposure());
    EXPECT_TRUE(f.controls[1].auto_exposure());
    const nlohmann::json s = f.state();
    ASSERT_EQ(s["commands"].size(), 2u);
    EXPECT_NE(s["commands"][0]["kind"].get<std::string>().find("exposure 20000 us"), std::string::npos);
    EXPECT_TRUE(f.sent.empty());
    EXPECT_EQ(f.request("GET", "/api/camera").status, 405);
}

TEST(Console, AddIsCheckedAgainstTheImageSize) {
    Fixture f;
    f.console.on_image(frame(640, 480, 1));
    EXPECT_EQ(f.command(R"({"kind":"add","u_px":639.9,"v_px":479.9})").status, 202);
    EXPECT_EQ(f.command(R"({"kind":"add","u_px":640,"v_px":10})").status, 422);
    EXPECT_EQ(f.command(R"({"kind":"add","u_px":10,"v_px":-0.5})").status, 422);
    EXPECT_EQ(f.sent.size(), 1u);
}

TEST(Console, StateShowsWhatTheTrackerDidWithEachCommand) {
    Fixture f;
    f.console.on_image(frame(640, 480, 1));
    ASSERT_EQ(f.command(R"({"kind":"add","u_px":10,"v_px":20})").status, 202);
    ASSERT_EQ(f.command(R"({"kind":"add","u_px":30,"v_px":40})").status, 202);
    const uint64_t first = f.sent[0].command_id(), second = f.sent[1].command_id();
    nlohmann::json s = f.state();
    ASSERT_EQ(s["commands"].size(), 2u);
    EXPECT_EQ(s["commands"][0]["result"], "sent");
    // The tracker's status: it applied up to `second`, and rejected `second`.
    msg::ServiceStatus t;
    t.instance("track");
    t.service("nirtrack-track");
    t.state(msg::SERVICE_RUNNING);
    msg::Counter id;
    id.name("commands.last_id");
    id.value(second);
    t.counters().push_back(id);
    t.last_error("command " + std::to_string(second) + " from console: no untracked blob passing the tests");
    f.console.on_status(t);
    s = f.state();
    EXPECT_EQ(s["commands"][0]["command_id"], first);
    EXPECT_EQ(s["commands"][0]["result"], "applied");
    EXPECT_EQ(s["commands"][1]["result"], "rejected");
    EXPECT_NE(s["commands"][1]["message"].get<std::string>().find("no untracked blob"), std::string::npos);
    ASSERT_EQ(s["services"].size(), 1u);
    EXPECT_EQ(s["services"][0]["service"], "nirtrack-track");
    EXPECT_EQ(s["services"][0]["state"], "SERVICE_RUNNING");
    EXPECT_FALSE(s["services"][0]["stale"].get<bool>());
    EXPECT_TRUE(s["markers"].is_null());
    EXPECT_TRUE(s["tools"].is_null());
}

TEST(Console, StateCarriesMarkersToolsAndCalibrationProgress) {
    ConsoleOptions o = Fixture::options();
    o.status_stale_s = 1e-9;  // every status is stale at once
    Fixture f(o);
    msg::MarkerArray a;
    msg::Marker m;
    m.id(3);
    m.state(msg::MARKER_TRACKING);
    m.u_px(512.25);
    m.depth_source(msg::DEPTH_FULL_3D);
    m.position_nir_mm().z(201.5);
    a.markers().push_back(m);
    a.depth_available(true);
    f.console.on_markers(a);
    msg::CalibrationProgress p;
    p.camera("nir");
    p.workflow("intrinsics");
    p.state("collecting");
    p.views(4);
    p.views_wanted(20);
    p.advice("tilt the board about x");
    f.console.on_progress(p);
    msg::ServiceStatus t;
    t.instance("depth");
    t.service("nirtrack-depth");
    f.console.on_status(t);
    const nlohmann::json s = f.state();
    ASSERT_EQ(s["markers"]["markers"].size(), 1u);
    EXPECT_EQ(s["markers"]["markers"][0]["id"], 3);
    EXPECT_EQ(s["markers"]["markers"][0]["state"], "MARKER_TRACKING");
    EXPECT_DOUBLE_EQ(s["markers"]["markers"][0]["u_px"].get<double>(), 512.25);
    EXPECT_DOUBLE_EQ(s["markers"]["markers"][0]["position_nir_mm"]["z"].get<double>(), 201.5);
    EXPECT_EQ(s["markers"]["markers"][0]["depth_source"], "DEPTH_FULL_3D");
    EXPECT_TRUE(s["markers"]["depth_available"].get<bool>());
    ASSERT_EQ(s["calibration"].size(), 1u);
    EXPECT_EQ(s["calibration"][0]["advice"], "tilt the board about x");
    EXPECT_EQ(s["calibration"][0]["views_wanted"], 20);
    EXPECT_TRUE(s["services"][0]["stale"].get<bool>());
}

TEST(Console, TheLiveImageIsAScaledJpegAndUnusableFramesAreCountedNotServed) {
    Fixture f;
    EXPECT_EQ(f.request("GET", "/api/image.jpg").status, 503);  // nothing yet
    f.console.on_image(frame(2048, 1088, 5));
    HttpResponse r = f.request("GET", "/api/image.jpg");
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.content_type, "image/jpeg");
    ASSERT_GT(r.body.size(), 100u);
    EXPECT_EQ(static_cast<unsigned char>(r.body[0]), 0xFF);
    EXPECT_EQ(static_cast<unsigned char>(r.body[1]), 0xD8);
    const auto header = [&](const char* name) {
        for (const auto& [k, v] : r.headers) {
            if (k == name) return v;
        }
        return std::string();
    };
    EXPECT_EQ(header("X-Frame-Seq"), "5");
    EXPECT_EQ(header("X-Frame-Width"), "2048");
    EXPECT_EQ(header("X-Frame-Height"), "1088");
    // The same frame is encoded once, whoever asks.
    EXPECT_EQ(f.request("GET", "/api/image.jpg").body, r.body);
    EXPECT_EQ(f.console.counters().images_encoded, 1u);
    nlohmann::json s = f.state();
    EXPECT_EQ(s["image"]["width_px"], 2048);
    EXPECT_EQ(s["image"]["seq"], 5);
    // A frame whose data is short of its size.
    msg::Image bad = frame(640, 480, 6);
    bad.data().resize(1000);
    f.console.on_image(bad);
    r = f.request("GET", "/api/image.jpg");
    EXPECT_EQ(r.status, 503);
    EXPECT_NE(r.body.find("needs"), std::string::npos) << r.body;
    msg::Image odd = frame(640, 480, 7);
    odd.encoding("rgb8");
    f.console.on_image(odd);
    EXPECT_EQ(f.request("GET", "/api/image.jpg").status, 503);
    EXPECT_EQ(f.console.counters().frames_unusable, 2u);
    // A good frame again is served again.
    f.console.on_image(frame(640, 480, 8));
    EXPECT_EQ(f.request("GET", "/api/image.jpg").status, 200);
}

TEST(Console, ForeignHostsAndCrossOriginCommandsAreRefused) {
    Fixture f;
    HttpRequest r;
    r.method = "GET";
    r.path = "/api/state";
    r.headers = {{"host", "evil.example:8080"}};
    EXPECT_EQ(f.console.handle(r).status, 421);
    r.headers = {};
    EXPECT_EQ(f.console.handle(r).status, 400);
    r.headers = {{"host", "localhost:8080"}};
    EXPECT_EQ(f.console.handle(r).status, 200);
    const HttpResponse cross = f.request("POST", "/api/command", R"({"kind":"reset"})",
                                         {{"origin", "http://evil.example"},
                                          {"authorization", std::string("Bearer ") + kToken},
                                          {"content-type", "application/json"}});
    EXPECT_EQ(cross.status, 403);
    const HttpResponse same = f.request("POST", "/api/command", R"({"kind":"reset"})",
                                        {{"origin", "http://127.0.0.1:8080"},
                                         {"authorization", std::string("Bearer ") + kToken},
                                         {"content-type", "application/json"}});
    EXPECT_EQ(same.status, 202);
    EXPECT_EQ(f.console.counters().wrong_host, 3u);
    // Bound to every interface with no list: any host name.
    ConsoleOptions open = Fixture::options();
    open.allowed_hosts.clear();
    Fixture g(open);
    r.headers = {{"host", "or-host.lab:8080"}};
    EXPECT_EQ(g.console.handle(r).status, 200);
}

TEST(Console, BeyondLoopbackStateAndImagesNeedTheTokenToo) {
    ConsoleOptions o = Fixture::options();
    o.reads_need_token = true;
    Fixture f(o);
    f.console.on_image(frame(64, 32, 1));
    for (const char* path : {"/api/state", "/api/image.jpg"}) {
        const HttpResponse none = f.request("GET", path);
        EXPECT_EQ(none.status, 401) << path;
        ASSERT_FALSE(none.headers.empty());
        EXPECT_EQ(none.headers[0].first, "WWW-Authenticate");
        EXPECT_EQ(f.request("GET", path, "", {{"authorization", "Bearer wrong"}}).status, 401) << path;
        EXPECT_EQ(f.request("GET", path, "", {{"authorization", std::string("Bearer ") + kToken}}).status,
                  200)
            << path;
    }
    EXPECT_EQ(f.console.counters().reads_unauthorized, 4u);
    // The page and its script hold nothing: served without the token, so the operator can type it in.
    EXPECT_EQ(f.request("GET", "/").status, 200);
    EXPECT_EQ(f.request("GET", "/console.js").status, 200);
    // On loopback (the default) reads need no token.
    Fixture local;
    EXPECT_EQ(local.request("GET", "/api/state").status, 200);
}

TEST(Console, SecretsCompareInConstantTimeAndTokensAreRandom) {
    EXPECT_TRUE(same_secret("abc", "abc"));
    EXPECT_FALSE(same_secret("abc", "abd"));
    EXPECT_FALSE(same_secret("abc", "abcd"));
    EXPECT_FALSE(same_secret("", "a"));
    const Result<std::string> a = random_token(), b = random_token();
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->size(), 32u);
    EXPECT_NE(*a, *b);
}

// ---- the server on real sockets -------------------------------------------

namespace {

// Sends `request` to 127.0.0.1:port and returns everything the server sent back.
std::string round_trip(int port, const std::string& request, int linger_ms = 0) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return "connect failed";
    }
    ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
    if (linger_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(linger_ms));
    std::string got;
    char buf[4096];
    timeval tv{5, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    ssize_t n;
    while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0) got.append(buf, static_cast<size_t>(n));
    ::close(fd);
    return got;
}

int status_of(const std::string& response) {
    return response.size() > 12 && response.rfind("HTTP/1.1 ", 0) == 0 ? std::stoi(response.substr(9, 3)) : 0;
}

}  // namespace

TEST(HttpServer, ServesRefusesAndSurvivesAThrowingHandler) {
    HttpServer server;
    HttpServerOptions o;
    o.port = 0;
    o.request_timeout_ms = 300;
    ASSERT_TRUE(server.start(o, [](const HttpRequest& r) {
        if (r.path == "/throw") throw std::runtime_error("boom");
        HttpResponse ok;
        ok.content_type = "text/plain";
        ok.body = "hello " + r.path;
        return ok;
    }));
    const int port = server.port();
    ASSERT_GT(port, 0);
    std::string got = round_trip(port, "GET /a HTTP/1.1\r\nHost: x\r\n\r\n");
    EXPECT_EQ(status_of(got), 200);
    EXPECT_NE(got.find("\r\n\r\nhello /a"), std::string::npos);
    got = round_trip(port, "HEAD /a HTTP/1.1\r\nHost: x\r\n\r\n");
    EXPECT_EQ(status_of(got), 200);
    EXPECT_EQ(got.find("hello"), std::string::npos);
    EXPECT_EQ(status_of(round_trip(port, "GET /throw HTTP/1.1\r\n\r\n")), 500);
    EXPECT_EQ(status_of(round_trip(port, "BLAH\r\n\r\n")), 400);
    // Never finished: after the read timeout the connection is answered 400 (or closed).
    const auto t0 = std::chrono::steady_clock::now();
    const int slow = status_of(round_trip(port, "GET /slow HTTP/1.1\r\n"));
    EXPECT_TRUE(slow == 0 || slow == 400 || slow == 408) << slow;
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
    // A body over the limit is refused, and the client still reads the answer.
    EXPECT_EQ(status_of(round_trip(
                  port, "POST / HTTP/1.1\r\nContent-Length: 100000\r\n\r\n" + std::string(100000, 'x'))),
              413);
    // A path that does not decode is refused before the handler sees it.
    EXPECT_EQ(status_of(round_trip(port, "GET /%zz HTTP/1.1\r\n\r\n")), 400);
    EXPECT_EQ(status_of(round_trip(port, "GET /%00 HTTP/1.1\r\n\r\n")), 400);
    EXPECT_EQ(status_of(round_trip(port, "GET /again HTTP/1.1\r\n\r\n")), 200);
    const HttpServerStats s = server.stats();
    EXPECT_EQ(s.handler_exceptions, 1u);
    EXPECT_EQ(s.malformed,
              slow == 0 ? 4u : 5u);  // BLAH, the unfinished one, the body over the limit, the bad paths
    EXPECT_EQ(s.responses_5xx, 1u);
    EXPECT_EQ(s.responses_4xx, slow == 0 ? 4u : 5u);
    EXPECT_EQ(s.requests, 4u);  // /a, HEAD /a, /throw, /again
    server.stop();
}

TEST(HttpServer, ConnectionsOverTheLimitGet503) {
    HttpServer server;
    HttpServerOptions o;
    o.port = 0;
    o.max_connections = 2;
    o.request_timeout_ms = 1500;
    ASSERT_TRUE(server.start(o, [](const HttpRequest&) { return HttpResponse(); }));
    // Two clients that connect and say nothing hold both slots for a while.
    std::vector<std::thread> idle;
    for (int i = 0; i < 2; ++i) idle.emplace_back([&] { round_trip(server.port(), "", 0); });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(status_of(round_trip(server.port(), "GET / HTTP/1.1\r\n\r\n")), 503);
    for (auto& t : idle) t.join();
    EXPECT_EQ(status_of(round_trip(server.port(), "GET / HTTP/1.1\r\n\r\n")), 200);
    EXPECT_GE(server.stats().refused_connections, 1u);
    server.stop();
}

TEST(HttpServer, APortInUseIsAClearError) {
    HttpServer a, b;
    HttpServerOptions o;
    o.port = 0;
    ASSERT_TRUE(a.start(o, [](const HttpRequest&) { return HttpResponse(); }));
    o.port = a.port();
    const Status s = b.start(o, [](const HttpRequest&) { return HttpResponse(); });
    ASSERT_FALSE(s);
    EXPECT_NE(s.message().find("cannot listen on TCP port " + std::to_string(o.port) + " of 127.0.0.1"),
              std::string::npos);
    o.bind = "not-an-address";
    EXPECT_NE(b.start(o, [](const HttpRequest&) { return HttpResponse(); }).message().find("console.bind"),
              std::string::npos);
}

TEST(HttpServer, HandsTheRequestOverDecodedWithLowerCaseHeaders) {
    HttpServer server;
    HttpServerOptions o;
    o.port = 0;
    HttpRequest seen;
    std::mutex m;
    ASSERT_TRUE(server.start(o, [&](const HttpRequest& r) {
        std::lock_guard<std::mutex> lock(m);
        seen = r;
        return HttpResponse();
    }));
    const std::string got =
        round_trip(server.port(),
                   "POST /api/comm%61nd?x=1&name=a%20b+c HTTP/1.1\r\nHost: 127.0.0.1:8080\r\n"
                   "Content-Type:  application/json \r\nContent-Length: 4\r\n\r\nabcd");
    EXPECT_EQ(status_of(got), 200);
    // The console's headers on the wire.
    EXPECT_NE(got.find("Cache-Control: no-store\r\n"), std::string::npos) << got;
    EXPECT_NE(got.find("Content-Security-Policy: default-src 'self'"), std::string::npos) << got;
    EXPECT_NE(got.find("Connection: close\r\n"), std::string::npos) << got;
    std::lock_guard<std::mutex> lock(m);
    EXPECT_EQ(seen.method, "POST");
    EXPECT_EQ(seen.target, "/api/comm%61nd?x=1&name=a%20b+c");
    EXPECT_EQ(seen.path, "/api/command");
    EXPECT_EQ(seen.query_string, "x=1&name=a%20b+c");
    EXPECT_EQ(seen.query("x").value_or("?"), "1");
    EXPECT_EQ(seen.query("name").value_or("?"), "a b c");
    EXPECT_FALSE(seen.query("missing").has_value());
    ASSERT_NE(seen.header("content-type"), nullptr);
    EXPECT_EQ(*seen.header("content-type"), "application/json");
    ASSERT_NE(seen.header("host"), nullptr);
    EXPECT_EQ(seen.body, "abcd");
    server.stop();
}

TEST(HttpServer, RandomAndMutatedRequestsAreAnsweredOrClosedAndTheServerGoesOn) {
    // Deterministic: mutations of valid requests and plain random bytes, sent
    // on real connections. Each gets a status in [200, 600) or is closed; the
    // handler never throws on what reaches it, and the server serves afterwards.
    HttpServer server;
    HttpServerOptions o;
    o.port = 0;
    o.request_timeout_ms = 200;
    std::atomic<int> handled{0};
    ASSERT_TRUE(server.start(o, [&](const HttpRequest& r) {
        EXPECT_FALSE(r.path.empty());
        EXPECT_EQ(r.path.front(), '/');
        ++handled;
        return HttpResponse();
    }));
    const std::vector<std::string> seeds = {"GET /api/state?x=1 HTTP/1.1\r\nHost: 127.0.0.1:8080\r\n\r\n",
                                            "POST /api/command HTTP/1.1\r\nHost: h\r\nContent-Type: "
                                            "application/json\r\nContent-Length: 16\r\n\r\n"
                                            "{\"kind\":\"reset\"}",
                                            "HEAD /%41 HTTP/1.0\r\nA: b\r\n\r\n"};
    uint64_t x = 0x9e3779b97f4a7c15ull;
    const auto next = [&] {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        return x;
    };
    int answered = 0, closed = 0;
    for (int i = 0; i < 300; ++i) {
        std::string s = seeds[next() % seeds.size()];
        if (i % 10 == 0) {
            s.assign(1 + next() % 200, '\0');
            for (char& c : s) c = static_cast<char>(next());
            s += "\r\n\r\n";
        } else {
            for (int k = 0, n = 1 + static_cast<int>(next() % 4); k < n; ++k) {
                const size_t at = next() % s.size();
                switch (next() % 3) {
                    case 0:
                        s[at] = static_cast<char>(next());
                        break;
                    case 1:
                        s.insert(at, 1, "\r\n :%?0-9"[next() % 9]);
                        break;
                    default:
                        s.erase(at, 1 + next() % 3);
                }
                if (s.empty()) s = "x";
            }
        }
        const int status = status_of(round_trip(server.port(), s));
        if (status == 0) {
            ++closed;
        } else {
            ++answered;
            EXPECT_GE(status, 200) << s;
            EXPECT_LT(status, 600) << s;
        }
    }
    EXPECT_GT(answered, 100);
    EXPECT_GT(handled.load(), 30);
    EXPECT_EQ(status_of(round_trip(server.port(), "GET / HTTP/1.1\r\n\r\n")), 200);
    server.stop();
}

TEST(Console, StateSurvivesStatusStringsCutInsideAUtf8Character) {
    Fixture f;
    msg::ServiceStatus t;
    t.instance("track");
    t.service("nirtrack-track");
    t.last_error(std::string("depth stale \xc3", 13));  // a two-byte character cut in half
    f.console.on_status(t);
    const HttpResponse r = f.request("GET", "/api/state");
    EXPECT_EQ(r.status, 200);
    EXPECT_NO_THROW({
        const auto j = nlohmann::json::parse(r.body);
        (void)j;
    });
    HttpRequest bad;
    bad.method = "GET";
    bad.path = "/api/state";
    bad.headers = {{"host", "\xff\xfe:8080"}};
    EXPECT_EQ(f.console.handle(bad).status, 421);
}

TEST(HttpServer, ARequestWithBytesThatAreNotUtf8IsAnsweredAndTheServerGoesOn) {
    HttpServer server;
    HttpServerOptions o;
    o.port = 0;
    ASSERT_TRUE(server.start(o, [](const HttpRequest&) { return HttpResponse(); }));
    const int bad =
        status_of(round_trip(server.port(), "GET / HTTP/1.1\xff\r\n\r\n"));  // a bad version, answered
    EXPECT_GE(bad, 400) << bad;
    EXPECT_EQ(status_of(round_trip(server.port(), "GET / HTTP/1.1\r\n\r\n")), 200);
    server.stop();
}
