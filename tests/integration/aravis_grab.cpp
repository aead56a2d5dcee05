// Test helper: an ordinary Aravis (GenICam) client. Opens a camera by id or
// address, applies feature settings, grabs frames and prints one JSON line
// per frame (size, format, mean and max intensity, timestamp).
//   aravis_grab DEVICE COUNT [Feature=value ...] [--software-trigger]
//   aravis_grab --list
#include <arv.h>

#include <cstdio>
#include <cstdlib>
#include <string>

int main(int argc, char** argv) {
    if (argc >= 2 && std::string(argv[1]) == "--list") {
        arv_update_device_list();
        for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
            std::printf("{\"id\":\"%s\",\"address\":\"%s\",\"model\":\"%s\",\"serial\":\"%s\"}\n",
                        arv_get_device_id(i), arv_get_device_address(i), arv_get_device_model(i),
                        arv_get_device_serial_nbr(i));
        }
        return 0;
    }
    if (argc < 3) {
        std::fprintf(stderr, "usage: aravis_grab DEVICE COUNT [Feature=value ...] | --list\n");
        return 2;
    }
    GError* error = nullptr;
    ArvCamera* camera = arv_camera_new(argv[1], &error);
    if (camera == nullptr) {
        std::fprintf(stderr, "cannot open %s: %s\n", argv[1], error ? error->message : "?");
        return 1;
    }
    ArvDevice* device = arv_camera_get_device(camera);
    bool software_trigger = false;
    for (int i = 3; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--software-trigger") software_trigger = true;
        const size_t eq = a.find('=');
        if (eq == std::string::npos) continue;
        arv_device_set_features_from_string(device, a.c_str(), &error);
        if (error) {
            std::fprintf(stderr, "cannot set %s: %s\n", a.c_str(), error->message);
            return 1;
        }
    }
    std::printf("{\"model\":\"%s\",\"vendor\":\"%s\",\"exposure_us\":%.1f,\"gain\":%.1f}\n",
                arv_camera_get_model_name(camera, nullptr), arv_camera_get_vendor_name(camera, nullptr),
                arv_camera_get_exposure_time(camera, nullptr), arv_camera_get_gain(camera, nullptr));
    ArvStream* stream = arv_camera_create_stream(camera, nullptr, nullptr, &error);
    if (stream == nullptr) {
        std::fprintf(stderr, "cannot create stream: %s\n", error ? error->message : "?");
        return 1;
    }
    const size_t payload = arv_camera_get_payload(camera, nullptr);
    for (int i = 0; i < 4; ++i) arv_stream_push_buffer(stream, arv_buffer_new(payload, nullptr));
    arv_camera_start_acquisition(camera, &error);
    const int count = std::atoi(argv[2]);
    int got = 0;
    for (int tries = 0; got < count && tries < count * 4 + 8; ++tries) {
        if (software_trigger) arv_camera_software_trigger(camera, nullptr);
        ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream, software_trigger ? 1000000 : 3000000);
        if (buffer == nullptr) continue;
        if (arv_buffer_get_status(buffer) == ARV_BUFFER_STATUS_SUCCESS) {
            size_t size = 0;
            const auto* data = static_cast<const unsigned char*>(arv_buffer_get_data(buffer, &size));
            const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
            // Mean and max on the 8-bit scale: Mono8 as it is, Mono16 its high byte, Mono12 (12 bits
            // in the low bits of a little-endian word) / 16 with its distinct low 4-bit codes; the
            // packed formats only their size.
            const bool mono12 = format == ARV_PIXEL_FORMAT_MONO_12;
            const int bpp = format == ARV_PIXEL_FORMAT_MONO_16 || mono12 ? 2 : 1;
            const bool packed =
                format == ARV_PIXEL_FORMAT_MONO_12_PACKED || format == 0x010c0047u;  // Mono12p
            double sum = 0;
            unsigned max = 0, low_codes = 0;
            bool seen[16] = {};
            for (size_t k = 0; !packed && k + bpp <= size; k += bpp) {
                unsigned v = data[k + bpp - 1];
                if (mono12) {
                    const unsigned code = data[k] | (data[k + 1] & 0x0f) << 8;
                    v = code >> 4;
                    if (!seen[code & 15]) ++low_codes;
                    seen[code & 15] = true;
                }
                sum += v;
                if (v > max) max = v;
            }
            std::printf(
                "{\"width\":%d,\"height\":%d,\"bytes\":%zu,\"format\":\"%s\",\"mean\":%.3f,\"max\":%u,"
                "\"low_codes\":%u,\"timestamp_ns\":%llu,\"frame_id\":%llu}\n",
                arv_buffer_get_image_width(buffer), arv_buffer_get_image_height(buffer), size,
                arv_camera_get_pixel_format_as_string(camera, nullptr), packed ? -1.0 : sum / (size / bpp),
                max, low_codes, static_cast<unsigned long long>(arv_buffer_get_timestamp(buffer)),
                static_cast<unsigned long long>(arv_buffer_get_frame_id(buffer)));
            ++got;
        }
        arv_stream_push_buffer(stream, buffer);
    }
    arv_camera_stop_acquisition(camera, nullptr);
    g_object_unref(stream);
    g_object_unref(camera);
    return got == count ? 0 : 1;
}
