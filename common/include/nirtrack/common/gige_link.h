// How long a frame's payload takes to cross a GigE Vision link: GVSP data
// packets of `packet_size` bytes (the IP packet, GevSCPSPacketSize) carry
// packet_size - 36 bytes of image each (IPv4 20, UDP 8, GVSP 8), and each
// occupies packet_size + 38 bytes of line time (Ethernet header 14, FCS 4,
// preamble 8, inter-frame gap 12). The camera (the bench) and the capture
// (its offset estimate) both use it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace nirtrack {

inline int64_t gige_transfer_ns(size_t payload_bytes, int packet_size, double link_mbit_s) {
    if (link_mbit_s <= 0 || payload_bytes == 0) return 0;
    if (packet_size < 576) packet_size = 1500;  // unknown or unusable: the Ethernet default
    const size_t per_packet = static_cast<size_t>(packet_size) - 36;
    const size_t packets = (payload_bytes + per_packet - 1) / per_packet;
    const double line_bits = 8.0 * static_cast<double>(packets) * (packet_size + 38);
    return static_cast<int64_t>(line_bits * 1e3 / link_mbit_s);  // bits / (Mbit/s) = us; x 1e3 = ns
}

}  // namespace nirtrack
