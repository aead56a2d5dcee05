#include "nirtrack/common/tcp.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace nirtrack {

bool is_ipv4_address(const std::string& text) {
    in_addr address{};
    return ::inet_pton(AF_INET, text.c_str(), &address) == 1;
}

Result<int> listen_tcp(const std::string& bind_address, int port, const std::string& what, int backlog) {
    if (port < 0 || port > 65535) {
        return Result<int>::error(what + ".port " + std::to_string(port) + " is not a TCP port");
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    if (::inet_pton(AF_INET, bind_address.c_str(), &a.sin_addr) != 1) {
        return Result<int>::error(what + ".bind '" + bind_address + "' is not an IPv4 address");
    }
    a.sin_port = htons(static_cast<uint16_t>(port));
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return Result<int>::error(std::string("socket: ") + std::strerror(errno));
    // A restarted service must be able to listen again while its old
    // connections sit in TIME_WAIT.
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd, backlog) != 0) {
        const std::string why = std::strerror(errno);
        ::close(fd);
        return Result<int>::error("cannot listen on TCP port " + std::to_string(port) + " of " +
                                  bind_address + ": " + why);
    }
    return fd;
}

bool send_all(int fd, std::string_view data, std::chrono::steady_clock::time_point deadline) {
    size_t done = 0;
    while (done < data.size()) {
        if (std::chrono::steady_clock::now() > deadline) return false;
        const ssize_t r = ::send(fd, data.data() + done, data.size() - done, MSG_NOSIGNAL);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) return false;
        done += static_cast<size_t>(r);
    }
    return true;
}

void set_socket_timeouts(int fd, int send_timeout_ms, int receive_timeout_ms) {
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    const timeval tv{send_timeout_ms / 1000, (send_timeout_ms % 1000) * 1000};
    ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    const timeval rv{receive_timeout_ms / 1000, (receive_timeout_ms % 1000) * 1000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &rv, sizeof rv);
}

std::string peer_name(int fd) {
    sockaddr_in peer{};
    socklen_t len = sizeof peer;
    if (::getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &len) != 0) return "?";
    char text[INET_ADDRSTRLEN] = "?";
    ::inet_ntop(AF_INET, &peer.sin_addr, text, sizeof text);
    return std::string(text) + ":" + std::to_string(ntohs(peer.sin_port));
}

}  // namespace nirtrack
