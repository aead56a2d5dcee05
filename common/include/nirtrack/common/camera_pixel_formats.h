// The monochrome pixel formats of GigE Vision / GenICam cameras that the
// system takes, with their PFNC codes, their size on the wire, and their
// conversion to the 16-bit pixels the services take as mono16 (the value in
// the top bits, so that the high byte is the 8-bit reading). The bench packs
// with the same layouts.
//
//   Mono8         0x01080001  one byte
//   Mono12        0x01100005  12 bits in the low bits of a little-endian 16-bit word
//   Mono12Packed  0x010C0006  GigE Vision: two pixels in 3 bytes, B0 = p0[11:4],
//                             B1 = p0[3:0] | p1[3:0] << 4, B2 = p1[11:4]
//   Mono12p       0x010C0047  PFNC, least significant bit first: B0 = p0[7:0],
//                             B1 = p0[11:8] | p1[3:0] << 4, B2 = p1[11:4]
//   Mono16        0x01100007  little-endian 16-bit word
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>

namespace nirtrack {

enum class MonoFormat { kMono8, kMono12, kMono12Packed, kMono12p, kMono16 };

struct MonoFormatInfo {
    MonoFormat format;
    const char* name;  // GenICam PixelFormat entry
    uint32_t pfnc;
};
inline constexpr MonoFormatInfo kMonoFormats[] = {{MonoFormat::kMono8, "Mono8", 0x01080001u},
                                                  {MonoFormat::kMono12, "Mono12", 0x01100005u},
                                                  {MonoFormat::kMono12Packed, "Mono12Packed", 0x010C0006u},
                                                  {MonoFormat::kMono12p, "Mono12p", 0x010C0047u},
                                                  {MonoFormat::kMono16, "Mono16", 0x01100007u}};

inline const char* mono_format_name(MonoFormat f) {
    for (const MonoFormatInfo& i : kMonoFormats)
        if (i.format == f) return i.name;
    return "?";
}

inline uint32_t mono_format_pfnc(MonoFormat f) {
    for (const MonoFormatInfo& i : kMonoFormats)
        if (i.format == f) return i.pfnc;
    return 0;
}

inline std::optional<MonoFormat> mono_format_from_name(const std::string& name) {
    for (const MonoFormatInfo& i : kMonoFormats)
        if (name == i.name) return i.format;
    return std::nullopt;
}

inline std::optional<MonoFormat> mono_format_from_pfnc(uint32_t pfnc) {
    for (const MonoFormatInfo& i : kMonoFormats)
        if (pfnc == i.pfnc) return i.format;
    return std::nullopt;
}

// Bytes of `pixels` pixels on the wire: pixels x bits / 8, rounded down, as GenICam's PayloadSize
// and Aravis size a frame (a packed frame of an odd pixel count keeps only its last pixel's first byte).
inline size_t mono_payload_bytes(MonoFormat f, size_t pixels) {
    switch (f) {
        case MonoFormat::kMono8:
            return pixels;
        case MonoFormat::kMono12Packed:
        case MonoFormat::kMono12p:
            return pixels * 3 / 2;
        default:
            return pixels * 2;
    }
}

// 12-bit values (0..4095, higher bits ignored) into Mono12Packed or Mono12p bytes, exactly
// mono_payload_bytes(f, n) of them.
inline void pack_mono12(MonoFormat f, const uint16_t* v, size_t n, uint8_t* out) {
    const bool gige = f == MonoFormat::kMono12Packed;
    for (size_t i = 0; i < n; i += 2, out += 3) {
        const unsigned a = v[i] & 0xfffu;
        out[0] = static_cast<uint8_t>(gige ? a >> 4 : a & 0xffu);
        if (i + 1 >= n) break;  // an odd last pixel: its first byte only
        const unsigned b = v[i + 1] & 0xfffu;
        out[1] = static_cast<uint8_t>((gige ? a & 0xfu : a >> 8) | (b & 0xfu) << 4);
        out[2] = static_cast<uint8_t>(b >> 4);
    }
}

// A frame of `pixels` pixels in format `f` (mono_payload_bytes(f, pixels) bytes) into 16-bit
// pixels with the value in the top bits: v << 8 for Mono8, v << 4 for the 12-bit formats, v for
// Mono16 (what the services take as mono16: the high byte is the 8-bit reading).
inline void mono_to_mono16(MonoFormat f, const uint8_t* data, size_t pixels, uint16_t* out) {
    switch (f) {
        case MonoFormat::kMono8:
            for (size_t i = 0; i < pixels; ++i) out[i] = static_cast<uint16_t>(data[i] << 8);
            return;
        case MonoFormat::kMono12:
            for (size_t i = 0; i < pixels; ++i)
                out[i] = static_cast<uint16_t>((data[2 * i] | (data[2 * i + 1] & 0x0f) << 8) << 4);
            return;
        case MonoFormat::kMono12Packed:
        case MonoFormat::kMono12p: {
            const bool gige = f == MonoFormat::kMono12Packed;
            for (size_t i = 0; i < pixels; i += 2, data += 3) {
                if (i + 1 >= pixels) {  // an odd last pixel: its first byte only
                    out[i] = static_cast<uint16_t>(gige ? data[0] << 8 : data[0] << 4);
                    break;
                }
                const unsigned a =
                    gige ? (data[0] << 4 | (data[1] & 0x0fu)) : (data[0] | (data[1] & 0x0fu) << 8);
                out[i] = static_cast<uint16_t>(a << 4);
                out[i + 1] = static_cast<uint16_t>((data[2] << 4 | data[1] >> 4) << 4);
            }
            return;
        }
        case MonoFormat::kMono16:
            std::memcpy(out, data, pixels * 2);
            return;
    }
}

}  // namespace nirtrack
