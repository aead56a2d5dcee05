// The cameras' mono pixel formats: codes, sizes, and the packed layouts against bytes written out by
// hand from the GigE Vision (Mono12Packed) and PFNC (Mono12p) definitions.
#include "nirtrack/common/camera_pixel_formats.h"

#include <gtest/gtest.h>

#include <vector>

namespace nirtrack {
namespace {

TEST(CameraPixelFormats, NamesCodesAndSizes) {
    for (MonoFormat f : {MonoFormat::kMono8, MonoFormat::kMono12, MonoFormat::kMono12Packed,
                         MonoFormat::kMono12p, MonoFormat::kMono16}) {
        EXPECT_EQ(mono_format_from_name(mono_format_name(f)), f);
        EXPECT_EQ(mono_format_from_pfnc(mono_format_pfnc(f)), f);
        // PFNC: bits 23..16 of the code are the bits per pixel on the wire.
        EXPECT_EQ(mono_payload_bytes(f, 2048 * 1088) * 8,
                  size_t{2048} * 1088 * ((mono_format_pfnc(f) >> 16) & 0xff));
    }
    EXPECT_FALSE(mono_format_from_name("BayerRG8"));
    EXPECT_FALSE(mono_format_from_pfnc(0x01080008));                  // BayerRG8
    EXPECT_EQ(mono_payload_bytes(MonoFormat::kMono12Packed, 3), 4u);  // 3 x 12 / 8, as GenICam's PayloadSize
}

TEST(CameraPixelFormats, PackedLayoutsByTheirDefinitions) {
    const std::vector<uint16_t> v = {0xABC, 0x123, 0xFFF, 0x000};
    std::vector<uint8_t> gige(6), pfnc(6);
    pack_mono12(MonoFormat::kMono12Packed, v.data(), v.size(), gige.data());
    pack_mono12(MonoFormat::kMono12p, v.data(), v.size(), pfnc.data());
    // Mono12Packed: B0 = p0[11:4], B1 = p0[3:0] | p1[3:0] << 4, B2 = p1[11:4].
    EXPECT_EQ(gige, (std::vector<uint8_t>{0xAB, 0x3C, 0x12, 0xFF, 0x0F, 0x00}));
    // Mono12p: B0 = p0[7:0], B1 = p0[11:8] | p1[3:0] << 4, B2 = p1[11:4].
    EXPECT_EQ(pfnc, (std::vector<uint8_t>{0xBC, 0x3A, 0x12, 0xFF, 0x0F, 0x00}));
    std::vector<uint16_t> back(4);
    for (const auto& [f, bytes] :
         {std::pair{MonoFormat::kMono12Packed, gige}, std::pair{MonoFormat::kMono12p, pfnc}}) {
        mono_to_mono16(f, bytes.data(), 4, back.data());
        for (size_t i = 0; i < v.size(); ++i)
            EXPECT_EQ(back[i], v[i] << 4) << mono_format_name(f) << " " << i;
    }
    // An odd pixel count: the payload is 3 n / 2 bytes rounded down, so the last pixel keeps its
    // first byte only, and nothing is written past it.
    std::vector<uint8_t> odd(5, 0xEE);
    pack_mono12(MonoFormat::kMono12Packed, v.data(), 3, odd.data());
    EXPECT_EQ(odd, (std::vector<uint8_t>{0xAB, 0x3C, 0x12, 0xFF, 0xEE}));
    mono_to_mono16(MonoFormat::kMono12Packed, odd.data(), 3, back.data());
    EXPECT_EQ(back[0], 0xABC0);
    EXPECT_EQ(back[1], 0x1230);
    EXPECT_EQ(back[2], 0xFF00);  // its high 8 bits
}

TEST(CameraPixelFormats, TheOthersToMono16KeepTheReadingInTheHighByte) {
    const std::vector<uint8_t> mono8 = {0, 1, 200, 255};
    const std::vector<uint8_t> mono12 = {0xBC, 0x0A, 0xFF, 0x0F};  // 0xABC, 0xFFF, little endian
    std::vector<uint16_t> out(4);
    mono_to_mono16(MonoFormat::kMono8, mono8.data(), 4, out.data());
    EXPECT_EQ(out, (std::vector<uint16_t>{0, 0x100, 0xC800, 0xFF00}));
    mono_to_mono16(MonoFormat::kMono12, mono12.data(), 2, out.data());
    EXPECT_EQ(out[0], 0xABC0);
    EXPECT_EQ(out[1], 0xFFF0);
}

}  // namespace
}  // namespace nirtrack
