// The console's per-request costs (google benchmark): the live image (a
// 2048x1088 mono8 NIR frame scaled to 1024 px and JPEG-encoded), /api/state
// with 4 and 256 markers and 8 services, and a command request's round trip
// through the HTTP server on loopback.
// docs/performance.md quotes these.
//
//   build/bench/console_bench
#include <arpa/inet.h>
#include <benchmark/benchmark.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>

#include "nirtrack/console/console_api.h"
#include "nirtrack/console/frame_encoder.h"
#include "nirtrack/console/http.h"
#include "nirtrack/console/http_server.h"

using namespace nirtrack;
using namespace nirtrack::console;

namespace {

msg::Image nir_frame() {
    msg::Image im;
    im.width_px(2048);
    im.height_px(1088);
    im.step_bytes(2048);
    im.encoding("mono8");
    im.data().resize(2048u * 1088u);
    // Tissue-like texture and four bright markers, as the bench renders.
    for (uint32_t y = 0; y < 1088; ++y) {
        for (uint32_t x = 0; x < 2048; ++x) {
            double v = 40 + 12 * std::sin(x * 0.013) * std::cos(y * 0.021) + ((x * 7 + y * 13) % 9);
            for (int k = 0; k < 4; ++k) {
                const double dx = x - (1000.0 + 90 * (k % 2)), dy = y - (540.0 + 90 * (k / 2));
                v += 210 * std::exp(-(dx * dx + dy * dy) / 60.0);
            }
            im.data()[y * 2048 + x] = static_cast<uint8_t>(std::min(255.0, v));
        }
    }
    return im;
}

void BM_LiveImageJpeg(benchmark::State& state) {
    const msg::Image im = nir_frame();
    size_t bytes = 0;
    for (auto _ : state) {
        Result<std::string> j = encode_jpeg(im, static_cast<int>(state.range(0)), 80);
        bytes = j->size();
        benchmark::DoNotOptimize(bytes);
    }
    state.counters["jpeg_kB"] = static_cast<double>(bytes) / 1000.0;
}
BENCHMARK(BM_LiveImageJpeg)->Arg(1024)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_StateJson(benchmark::State& state) {
    ConsoleOptions o;
    o.token = "t";
    Console console(o, CommandSink{});
    msg::MarkerArray a;
    for (int i = 0; i < state.range(0); ++i) {
        msg::Marker m;
        m.id(static_cast<uint32_t>(i));
        m.u_px(100.0 + i);
        a.markers().push_back(m);
    }
    console.on_markers(a);
    for (int i = 0; i < 8; ++i) {
        msg::ServiceStatus s;
        s.instance("service-" + std::to_string(i));
        s.service("nirtrack-x");
        for (int k = 0; k < 20; ++k) {
            msg::Counter c;
            c.name("counter." + std::to_string(k));
            s.counters().push_back(c);
        }
        console.on_status(s);
    }
    HttpRequest r;
    r.method = "GET";
    r.path = "/api/state";
    size_t bytes = 0;
    for (auto _ : state) {
        const HttpResponse out = console.handle(r);
        bytes = out.body.size();
        benchmark::DoNotOptimize(bytes);
    }
    state.counters["json_kB"] = static_cast<double>(bytes) / 1000.0;
}
BENCHMARK(BM_StateJson)->Arg(4)->Arg(256)->Unit(benchmark::kMicrosecond);

// A command request through the HTTP server (cpp-httplib) on loopback, to a
// handler that does nothing: connect, send, parse, answer, close.
void BM_CommandRoundTrip(benchmark::State& state) {
    HttpServer server;
    HttpServerOptions o;
    o.port = 0;
    if (!server.start(o, [](const HttpRequest&) { return HttpResponse(); })) {
        state.SkipWithError("cannot start the server");
        return;
    }
    const std::string text =
        "POST /api/command HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nUser-Agent: Mozilla/5.0 (X11; Linux "
        "x86_64)\r\n"
        "Accept: */*\r\nOrigin: http://127.0.0.1:8080\r\nAuthorization: Bearer "
        "0123456789abcdef0123456789abcdef\r\n"
        "Content-Type: application/json\r\nContent-Length: "
        "40\r\n\r\n{\"kind\":\"add\",\"u_px\":1024.5,\"v_px\":512}  ";
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(server.port()));
    ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    char buf[4096];
    for (auto _ : state) {
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
            ::close(fd);
            state.SkipWithError("connect failed");
            break;
        }
        ::send(fd, text.data(), text.size(), MSG_NOSIGNAL);
        while (::recv(fd, buf, sizeof buf, 0) > 0) {
        }
        ::close(fd);
    }
    server.stop();
}
BENCHMARK(BM_CommandRoundTrip)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
