// Finding one GigE Vision camera by name, fast: GVCP discovery (GigE Vision
// 2.x, section 16.3: DISCOVERY_CMD on UDP port 3956, broadcast from every IPv4
// interface) resent every `resend_ms`, returning at the first answer whose
// serial number, user-defined name or Aravis-style id matches. Aravis resolves
// a serial number only through its full device list, which waits out a fixed
// second of silence and asks once, so a camera that starts answering in that
// second is found a second later. Plain sockets: no Aravis, no DDS.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace nirtrack::capture {

// What a camera's discovery answer says about it (its bootstrap registers).
struct GigeDevice {
    std::string address;  // current IPv4 address
    std::string mac;      // "00:11:22:33:44:55"
    std::string manufacturer, model, serial, user_name;
    // The ids Aravis knows the camera by: "manufacturer-model-serial" and
    // "manufacturer-serial".
    std::string aravis_id() const;
    bool matches(const std::string& name) const;  // serial, user name, MAC or an Aravis id
};

// A DISCOVERY_ACK packet (8-byte GVCP header + 248 bytes of bootstrap data),
// or nothing if it is not one (wrong size, type or command).
std::optional<GigeDevice> parse_discovery_ack(const uint8_t* packet, size_t size);

// The first camera that answers as `name` within timeout_ms, or nothing.
std::optional<GigeDevice> find_gige_device(const std::string& name, int timeout_ms, int resend_ms = 200);

}  // namespace nirtrack::capture
