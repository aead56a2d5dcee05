#include "nirtrack/common/pgm.h"

#include <cctype>
#include <cstring>
#include <fstream>

namespace nirtrack {

namespace {
// Next header token, skipping white space and # comments.
bool token(std::istream& in, std::string& out) {
    out.clear();
    int c;
    while ((c = in.get()) != EOF) {
        if (c == '#') {
            while ((c = in.get()) != EOF && c != '\n') {
            }
            continue;
        }
        if (!std::isspace(c)) break;
    }
    if (c == EOF) return false;
    do {
        out.push_back(static_cast<char>(c));
    } while ((c = in.get()) != EOF && !std::isspace(c));
    return true;  // the single white-space byte after the token is consumed
}
}  // namespace

Result<PgmImage> read_pgm(const std::string& path) {
    using R = Result<PgmImage>;
    std::ifstream in(path, std::ios::binary);
    if (!in) return R(Status::error(path + ": cannot open"));
    std::string magic, w, h, maxval;
    if (!token(in, magic) || magic != "P5") return R(Status::error(path + ": not a binary PGM (P5) file"));
    if (!token(in, w) || !token(in, h) || !token(in, maxval))
        return R(Status::error(path + ": truncated PGM header"));
    PgmImage img;
    try {
        img.width = std::stoi(w);
        img.height = std::stoi(h);
        const int mv = std::stoi(maxval);
        if (img.width <= 0 || img.height <= 0 || img.width > 65536 || img.height > 65536)
            throw std::out_of_range("size");
        if (mv <= 0 || mv > 65535) throw std::out_of_range("maxval");
        img.bytes_per_pixel = mv > 255 ? 2 : 1;
    } catch (const std::exception&) {
        return R(Status::error(path + ": bad PGM header (width '" + w + "', height '" + h + "', maxval '" +
                               maxval + "')"));
    }
    const size_t bytes = static_cast<size_t>(img.width) * img.height * img.bytes_per_pixel;
    img.data.resize(bytes);
    in.read(reinterpret_cast<char*>(img.data.data()), static_cast<std::streamsize>(bytes));
    if (static_cast<size_t>(in.gcount()) != bytes) {
        return R(Status::error(path + ": truncated PGM data (" + std::to_string(in.gcount()) + " of " +
                               std::to_string(bytes) + " bytes)"));
    }
    if (img.bytes_per_pixel == 2) {
        for (size_t i = 0; i + 1 < bytes; i += 2) {
            const uint16_t v = static_cast<uint16_t>(img.data[i] << 8 | img.data[i + 1]);
            std::memcpy(&img.data[i], &v, 2);
        }
    }
    return R(std::move(img));
}

Status write_pgm(const std::string& path, const PgmImage& image) {
    const size_t bytes = static_cast<size_t>(image.width) * image.height * image.bytes_per_pixel;
    if (image.width <= 0 || image.height <= 0 || image.data.size() != bytes ||
        (image.bytes_per_pixel != 1 && image.bytes_per_pixel != 2)) {
        return Status::error(path + ": inconsistent image (size or data length)");
    }
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) return Status::error(path + ": cannot write");
    out << "P5\n"
        << image.width << " " << image.height << "\n"
        << (image.bytes_per_pixel == 2 ? 65535 : 255) << "\n";
    if (image.bytes_per_pixel == 1) {
        out.write(reinterpret_cast<const char*>(image.data.data()), static_cast<std::streamsize>(bytes));
    } else {
        std::vector<uint8_t> be(bytes);
        for (size_t i = 0; i + 1 < bytes; i += 2) {
            uint16_t v;
            std::memcpy(&v, &image.data[i], 2);
            be[i] = static_cast<uint8_t>(v >> 8);
            be[i + 1] = static_cast<uint8_t>(v & 0xff);
        }
        out.write(reinterpret_cast<const char*>(be.data()), static_cast<std::streamsize>(bytes));
    }
    out.close();
    if (!out) return Status::error(path + ": write failed");
    return Status::ok();
}

}  // namespace nirtrack
