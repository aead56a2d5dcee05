// Small POSIX TCP helpers shared by the services that serve TCP clients
// (nirtrack-igtl, nirtrack-console): a listening socket with the errors a
// person can act on, and whole-buffer sends with a deadline.
#pragma once

#include <chrono>
#include <string>
#include <string_view>

#include "nirtrack/common/result.h"

namespace nirtrack {

// Whether `text` is a dotted IPv4 address ("127.0.0.1"), as inet_pton reads it.
bool is_ipv4_address(const std::string& text);

// A listening IPv4 TCP socket (SO_REUSEADDR, close-on-exec) on `port` of
// `bind_address` ("127.0.0.1": this host only; "0.0.0.0": every interface).
// `what` names the config key in error messages, e.g. "igtl".
Result<int> listen_tcp(const std::string& bind_address, int port, const std::string& what, int backlog = 16);

// Sends all of `data` before `deadline`: false when the peer closed, failed, or
// did not take it in time (a trickling reader is given up on too). The socket
// should have SO_SNDTIMEO set, so that one send() cannot block past the deadline
// by much.
bool send_all(int fd, std::string_view data, std::chrono::steady_clock::time_point deadline);

// Sets the socket's send and receive timeouts (0: none) and TCP_NODELAY.
void set_socket_timeouts(int fd, int send_timeout_ms, int receive_timeout_ms);

// "127.0.0.1:54321" of a connected socket's peer.
std::string peer_name(int fd);

}  // namespace nirtrack
