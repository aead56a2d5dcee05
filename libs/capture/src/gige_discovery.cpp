#include "nirtrack/capture/gige_discovery.h"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

namespace nirtrack::capture {

namespace {

constexpr uint16_t kGvcpPort = 3956;
constexpr uint16_t kDiscoveryCmd = 0x0002, kDiscoveryAck = 0x0003;
constexpr uint16_t kRequestId = 0xffff;
constexpr size_t kHeader = 8, kBootstrap = 0xf8;
// Offsets in the bootstrap data (GigE Vision 2.x, table 28-1).
constexpr size_t kMacHigh = 0x08, kMacLow = 0x0c, kCurrentIp = 0x24, kManufacturer = 0x48, kModel = 0x68,
                 kSerial = 0xd8, kUserName = 0xe8;

uint16_t be16(const uint8_t* p) {
    return static_cast<uint16_t>(p[0] << 8 | p[1]);
}

std::string text(const uint8_t* p, size_t n) {  // a NUL-padded string field
    size_t len = 0;
    while (len < n && p[len] != 0) ++len;
    return std::string(reinterpret_cast<const char*>(p), len);
}

struct Socket {
    int fd = -1;
    sockaddr_in broadcast{};  // the interface's directed broadcast, when it has one
    Socket() = default;
    Socket(const Socket&) = delete;
    Socket& operator=(const Socket&) = delete;
    Socket(Socket&& o) noexcept : fd(o.fd), broadcast(o.broadcast) { o.fd = -1; }
    Socket& operator=(Socket&&) = delete;
    ~Socket() {
        if (fd >= 0) ::close(fd);
    }
};

int64_t now_ms() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

}  // namespace

std::string GigeDevice::aravis_id() const {
    return manufacturer + "-" + model + "-" + serial;
}

bool GigeDevice::matches(const std::string& name) const {
    if (name.empty()) return false;
    return name == serial || name == user_name || name == mac || name == aravis_id() ||
           name == manufacturer + "-" + serial;
}

std::optional<GigeDevice> parse_discovery_ack(const uint8_t* packet, size_t size) {
    if (packet == nullptr || size < kHeader + kBootstrap) return std::nullopt;
    if (be16(packet + 2) != kDiscoveryAck || be16(packet) != 0)
        return std::nullopt;  // answer type, status success
    if (be16(packet + 4) < kBootstrap) return std::nullopt;
    const uint8_t* d = packet + kHeader;
    GigeDevice dev;
    char ip[INET_ADDRSTRLEN] = {};
    in_addr a{};
    std::memcpy(&a.s_addr, d + kCurrentIp, 4);  // network order, as on the wire
    if (::inet_ntop(AF_INET, &a, ip, sizeof ip) == nullptr) return std::nullopt;
    dev.address = ip;
    char mac[18];
    std::snprintf(mac, sizeof mac, "%02x:%02x:%02x:%02x:%02x:%02x", d[kMacHigh + 2], d[kMacHigh + 3],
                  d[kMacLow], d[kMacLow + 1], d[kMacLow + 2], d[kMacLow + 3]);
    dev.mac = mac;
    dev.manufacturer = text(d + kManufacturer, 32);
    dev.model = text(d + kModel, 32);
    dev.serial = text(d + kSerial, 16);
    dev.user_name = text(d + kUserName, 16);
    return dev;
}

std::optional<GigeDevice> find_gige_device(const std::string& name, int timeout_ms, int resend_ms) {
    // One socket per IPv4 interface address, as Aravis does: a broadcast leaves
    // by the interface its socket is bound to (the bench's cameras live on
    // loopback addresses).
    std::vector<Socket> sockets;
    ifaddrs* list = nullptr;
    if (::getifaddrs(&list) != 0) return std::nullopt;
    for (ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
        if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET || (i->ifa_flags & IFF_UP) == 0 ||
            (i->ifa_flags & IFF_POINTOPOINT) != 0) {
            continue;
        }
        Socket s;
        s.fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
        if (s.fd < 0) continue;
        sockaddr_in local = *reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
        local.sin_port = 0;
        const int on = 1;
        ::setsockopt(s.fd, SOL_SOCKET, SO_BROADCAST, &on, sizeof on);
        if (::bind(s.fd, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0) continue;
        if ((i->ifa_flags & IFF_BROADCAST) != 0 && i->ifa_broadaddr != nullptr) {
            s.broadcast = *reinterpret_cast<const sockaddr_in*>(i->ifa_broadaddr);
            s.broadcast.sin_port = htons(kGvcpPort);
        }
        sockets.push_back(std::move(s));
    }
    ::freeifaddrs(list);
    if (sockets.empty()) return std::nullopt;

    const uint8_t cmd[kHeader] = {0x42, 0x11, 0x00, 0x02,
                                  0x00, 0x00, 0xff, 0xff};  // ack required, broadcast ack allowed
    static_assert(kDiscoveryCmd == 0x0002 && kRequestId == 0xffff, "the command bytes above");
    sockaddr_in all{};
    all.sin_family = AF_INET;
    all.sin_port = htons(kGvcpPort);
    all.sin_addr.s_addr = htonl(INADDR_BROADCAST);
    const auto send_all = [&] {
        for (const Socket& s : sockets) {
            if (::sendto(s.fd, cmd, sizeof cmd, 0, reinterpret_cast<const sockaddr*>(&all), sizeof all) < 0 &&
                s.broadcast.sin_family == AF_INET) {
                ::sendto(s.fd, cmd, sizeof cmd, 0, reinterpret_cast<const sockaddr*>(&s.broadcast),
                         sizeof s.broadcast);
            }
        }
    };
    std::vector<pollfd> fds;
    for (const Socket& s : sockets) fds.push_back({s.fd, POLLIN, 0});
    const int64_t end = now_ms() + timeout_ms;
    int64_t next_send = 0;
    uint8_t buffer[1024];
    for (int64_t t = now_ms(); t < end; t = now_ms()) {
        if (t >= next_send) {
            send_all();
            next_send = t + std::max(10, resend_ms);
        }
        const int wait = static_cast<int>(std::max<int64_t>(1, std::min(next_send, end) - t));
        if (::poll(fds.data(), fds.size(), wait) <= 0) continue;
        for (const pollfd& p : fds) {
            if ((p.revents & POLLIN) == 0) continue;
            ssize_t n;
            while ((n = ::recv(p.fd, buffer, sizeof buffer, 0)) > 0) {
                if (static_cast<size_t>(n) < kHeader || be16(buffer + 6) != kRequestId) continue;
                if (auto dev = parse_discovery_ack(buffer, static_cast<size_t>(n)); dev && dev->matches(name))
                    return dev;
            }
        }
    }
    return std::nullopt;
}

}  // namespace nirtrack::capture
