#include "nirtrack/record/mcap.h"

#include <fcntl.h>
#include <lz4frame.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace nirtrack::record {

namespace {

std::string errno_text() {
    return std::strerror(errno);
}

std::string hex_offset(uint64_t offset) {
    return "offset " + std::to_string(offset);
}

// ------------------------------------------------------------ encoding

class Out {
public:
    explicit Out(std::string& s) : s_(s) {}
    void u8(uint8_t v) { s_.push_back(static_cast<char>(v)); }
    void u16(uint16_t v) { le(v, 2); }
    void u32(uint32_t v) { le(v, 4); }
    void u64(uint64_t v) { le(v, 8); }
    void str(std::string_view v) {
        u32(static_cast<uint32_t>(v.size()));
        s_.append(v.data(), v.size());
    }
    void raw(const void* p, size_t n) { s_.append(static_cast<const char*>(p), n); }
    void string_map(const std::map<std::string, std::string>& m) {
        std::string body;
        Out o(body);
        for (const auto& [k, v] : m) {
            o.str(k);
            o.str(v);
        }
        str(body);
    }
    size_t size() const { return s_.size(); }
    // Patches a u64 at `at` (record lengths known only at the end).
    void put_u64(size_t at, uint64_t v) {
        for (int i = 0; i < 8; ++i) s_[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
    }

private:
    void le(uint64_t v, int n) {
        for (int i = 0; i < n; ++i) s_.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
    }
    std::string& s_;
};

// Starts a record; returns the position of its length field for end_record.
size_t begin_record(Out& o, Opcode op) {
    o.u8(static_cast<uint8_t>(op));
    const size_t at = o.size();
    o.u64(0);
    return at;
}
void end_record(Out& o, size_t length_at) {
    o.put_u64(length_at, o.size() - length_at - 8);
}

std::string schema_record(const Schema& s) {
    std::string r;
    Out o(r);
    const size_t at = begin_record(o, Opcode::kSchema);
    o.u16(s.id);
    o.str(s.name);
    o.str(s.encoding);
    o.str(s.data);
    end_record(o, at);
    return r;
}

std::string channel_record(const Channel& c) {
    std::string r;
    Out o(r);
    const size_t at = begin_record(o, Opcode::kChannel);
    o.u16(c.id);
    o.u16(c.schema_id);
    o.str(c.topic);
    o.str(c.message_encoding);
    o.string_map(c.metadata);
    end_record(o, at);
    return r;
}

// ------------------------------------------------------------ decoding

// Bounds-checked little-endian reader over one record body.
class In {
public:
    In(const uint8_t* p, size_t n) : p_(p), n_(n) {}
    bool ok() const { return ok_; }
    size_t pos() const { return pos_; }
    size_t left() const { return ok_ ? n_ - pos_ : 0; }
    uint8_t u8() { return static_cast<uint8_t>(le(1)); }
    uint16_t u16() { return static_cast<uint16_t>(le(2)); }
    uint32_t u32() { return static_cast<uint32_t>(le(4)); }
    uint64_t u64() { return le(8); }
    std::string str() {
        const uint32_t n = u32();
        if (!take(n)) return {};
        return std::string(reinterpret_cast<const char*>(p_ + pos_ - n), n);
    }
    // A u32-length-prefixed sub-range.
    In sub32() {
        const uint32_t n = u32();
        if (!take(n)) return In(nullptr, 0);
        return In(p_ + pos_ - n, n);
    }
    // A u64-length-prefixed range: pointer and size.
    bool range64(const uint8_t*& out, uint64_t& size) {
        size = u64();
        if (!take(size)) return false;
        out = p_ + pos_ - size;
        return true;
    }
    std::map<std::string, std::string> string_map() {
        std::map<std::string, std::string> m;
        In body = sub32();
        while (ok_ && body.ok() && body.left() > 0) {
            std::string k = body.str();
            std::string v = body.str();
            if (!body.ok()) break;
            m[std::move(k)] = std::move(v);
        }
        if (!body.ok()) ok_ = false;
        return m;
    }
    std::map<uint16_t, uint64_t> u16_u64_map() {
        std::map<uint16_t, uint64_t> m;
        In body = sub32();
        while (ok_ && body.ok() && body.left() > 0) {
            const uint16_t k = body.u16();
            const uint64_t v = body.u64();
            if (!body.ok()) break;
            m[k] = v;
        }
        if (!body.ok()) ok_ = false;
        return m;
    }

private:
    bool take(uint64_t n) {
        if (!ok_ || n > n_ - pos_) {
            ok_ = false;
            return false;
        }
        pos_ += n;
        return true;
    }
    uint64_t le(int n) {
        if (!take(static_cast<uint64_t>(n))) return 0;
        uint64_t v = 0;
        for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(p_[pos_ - n + i]) << (8 * i);
        return v;
    }
    const uint8_t* p_;
    size_t n_;
    size_t pos_ = 0;
    bool ok_ = true;
};

Result<Schema> parse_schema(In in) {
    Schema s;
    s.id = in.u16();
    s.name = in.str();
    s.encoding = in.str();
    s.data = in.str();
    if (!in.ok()) return Result<Schema>::error("malformed Schema record");
    if (s.id == 0) return Result<Schema>::error("Schema record with id 0 (reserved)");
    return s;
}

Result<Channel> parse_channel(In in) {
    Channel c;
    c.id = in.u16();
    c.schema_id = in.u16();
    c.topic = in.str();
    c.message_encoding = in.str();
    c.metadata = in.string_map();
    if (!in.ok()) return Result<Channel>::error("malformed Channel record");
    return c;
}

bool parse_message(const uint8_t* body, size_t n, MessageView& m) {
    In in(body, n);
    m.channel_id = in.u16();
    m.sequence = in.u32();
    m.log_time = in.u64();
    m.publish_time = in.u64();
    if (!in.ok()) return false;
    m.data = body + in.pos();
    m.size = n - in.pos();
    return true;
}

// The decompressed records of a chunk record body.
struct ChunkBody {
    uint64_t start = 0;
    uint64_t end = 0;
    std::string compression;
    std::vector<uint8_t> records;
};

Result<ChunkBody> decode_chunk(const uint8_t* body, size_t n, bool validate_crc, const ReadLimits& limits) {
    In in(body, n);
    ChunkBody c;
    c.start = in.u64();
    c.end = in.u64();
    const uint64_t uncompressed_size = in.u64();
    const uint32_t crc = in.u32();
    c.compression = in.str();
    const uint8_t* data = nullptr;
    uint64_t size = 0;
    if (!in.range64(data, size))
        return Result<ChunkBody>::error("malformed Chunk record (fields run past its end)");
    if (uncompressed_size > limits.max_uncompressed_chunk)
        return Result<ChunkBody>::error("chunk declares " + std::to_string(uncompressed_size) +
                                        " uncompressed bytes, over the limit of " +
                                        std::to_string(limits.max_uncompressed_chunk));
    c.records.resize(uncompressed_size);
    if (c.compression.empty()) {
        if (size != uncompressed_size)
            return Result<ChunkBody>::error("uncompressed chunk of " + std::to_string(size) +
                                            " bytes declares " + std::to_string(uncompressed_size));
        if (size) std::memcpy(c.records.data(), data, size);
    } else if (c.compression == "lz4") {
        LZ4F_dctx* dctx = nullptr;
        if (LZ4F_isError(LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION)))
            return Result<ChunkBody>::error("lz4: cannot create a decompression context");
        size_t out_pos = 0, in_pos = 0;
        size_t r = 1;
        while (in_pos < size && r != 0) {
            size_t out_n = c.records.size() - out_pos;
            size_t in_n = size - in_pos;
            r = LZ4F_decompress(dctx, c.records.data() + out_pos, &out_n, data + in_pos, &in_n, nullptr);
            if (LZ4F_isError(r)) {
                const std::string why = LZ4F_getErrorName(r);
                LZ4F_freeDecompressionContext(dctx);
                return Result<ChunkBody>::error("lz4 chunk does not decompress: " + why);
            }
            out_pos += out_n;
            in_pos += in_n;
            if (out_n == 0 && in_n == 0) break;  // no progress: output full or input exhausted
        }
        LZ4F_freeDecompressionContext(dctx);
        if (r != 0 || out_pos != uncompressed_size)
            return Result<ChunkBody>::error("lz4 chunk decompresses to " + std::to_string(out_pos) +
                                            " bytes (or is cut off), declared " +
                                            std::to_string(uncompressed_size));
    } else if (c.compression == "zstd") {
        const size_t r = ZSTD_decompress(c.records.data(), c.records.size(), data, size);
        if (ZSTD_isError(r))
            return Result<ChunkBody>::error(std::string("zstd chunk does not decompress: ") +
                                            ZSTD_getErrorName(r));
        if (r != uncompressed_size)
            return Result<ChunkBody>::error("zstd chunk decompresses to " + std::to_string(r) +
                                            " bytes, declared " + std::to_string(uncompressed_size));
    } else {
        return Result<ChunkBody>::error("chunk compression '" + c.compression +
                                        "' is not supported (lz4, zstd or none)");
    }
    if (validate_crc && crc != 0) {
        const uint32_t actual = crc32_update(0, c.records.data(), c.records.size());
        if (actual != crc)
            return Result<ChunkBody>::error("chunk CRC mismatch (stored " + std::to_string(crc) +
                                            ", computed " + std::to_string(actual) + ")");
    }
    return c;
}

// Walks the records inside a decompressed chunk.
template <class F>
Status for_each_record(const uint8_t* p, size_t n, F&& f) {
    size_t pos = 0;
    while (pos < n) {
        if (n - pos < 9) return Status::error("record header cut off inside a chunk");
        const uint8_t op = p[pos];
        uint64_t len = 0;
        for (int i = 0; i < 8; ++i) len |= static_cast<uint64_t>(p[pos + 1 + i]) << (8 * i);
        pos += 9;
        if (len > n - pos) return Status::error("record inside a chunk runs past the chunk's end");
        Status s = f(op, p + pos, static_cast<size_t>(len));
        if (!s) return s;
        pos += len;
    }
    return Status::ok();
}

// ------------------------------------------------------------ byte sources

class FileSource : public ByteSource {
public:
    FileSource(int fd, uint64_t size) : fd_(fd), size_(size) {}
    ~FileSource() override { ::close(fd_); }
    uint64_t size() const override { return size_; }
    bool read(uint64_t offset, size_t n, uint8_t* out) const override {
        if (offset > size_ || n > size_ - offset) return false;
        size_t done = 0;
        while (done < n) {
            const ssize_t r = ::pread(fd_, out + done, n - done, static_cast<off_t>(offset + done));
            if (r < 0 && errno == EINTR) continue;
            if (r <= 0) return false;
            done += static_cast<size_t>(r);
        }
        return true;
    }

private:
    int fd_;
    uint64_t size_;
};

class MemorySource : public ByteSource {
public:
    MemorySource(const uint8_t* data, size_t size) : data_(data), size_(size) {}
    uint64_t size() const override { return size_; }
    bool read(uint64_t offset, size_t n, uint8_t* out) const override {
        if (offset > size_ || n > size_ - offset) return false;
        if (n) std::memcpy(out, data_ + offset, n);
        return true;
    }

private:
    const uint8_t* data_;
    size_t size_;
};

struct RecordHead {
    uint8_t opcode = 0;
    uint64_t length = 0;
};

bool read_head(const ByteSource& src, uint64_t offset, RecordHead& h) {
    uint8_t b[9];
    if (!src.read(offset, 9, b)) return false;
    h.opcode = b[0];
    h.length = 0;
    for (int i = 0; i < 8; ++i) h.length |= static_cast<uint64_t>(b[1 + i]) << (8 * i);
    return true;
}

Status check_magic(const ByteSource& src, uint64_t offset, const char* where) {
    uint8_t m[8];
    if (!src.read(offset, 8, m))
        return Status::error(std::string("file too short for the ") + where + " magic");
    if (std::memcmp(m, kMcapMagic, 8) != 0)
        return Status::error(std::string("no MCAP magic at the ") + where + " of the file (" +
                             hex_offset(offset) + ")");
    return Status::ok();
}

Status read_header(const ByteSource& src, std::string& profile, std::string& library, uint64_t& end) {
    RecordHead h;
    if (!read_head(src, 8, h)) return Status::error("file ends before the Header record");
    if (h.opcode != static_cast<uint8_t>(Opcode::kHeader))
        return Status::error("the first record is opcode " + std::to_string(h.opcode) + ", not a Header");
    if (h.length > (1u << 20) || h.length > src.size() - 17)
        return Status::error("Header record length is invalid");
    std::vector<uint8_t> body(h.length);
    if (!src.read(17, body.size(), body.data())) return Status::error("Header record cut off");
    In in(body.data(), body.size());
    profile = in.str();
    library = in.str();
    if (!in.ok()) return Status::error("malformed Header record");
    end = 17 + h.length;
    return Status::ok();
}

}  // namespace

uint32_t crc32_update(uint32_t crc, const void* data, size_t size) {
    return static_cast<uint32_t>(::crc32_z(crc, static_cast<const Bytef*>(data), size));
}

const char* compression_name(Compression c) {
    switch (c) {
        case Compression::kNone:
            return "";
        case Compression::kLz4:
            return "lz4";
        case Compression::kZstd:
            return "zstd";
    }
    return "";
}

bool parse_compression(std::string_view text, Compression& c) {
    if (text == "lz4")
        c = Compression::kLz4;
    else if (text == "zstd")
        c = Compression::kZstd;
    else if (text == "none" || text.empty())
        c = Compression::kNone;
    else
        return false;
    return true;
}

Result<std::unique_ptr<ByteSource>> open_file_source(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Result<std::unique_ptr<ByteSource>>::error(path + ": cannot open: " + errno_text());
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return Result<std::unique_ptr<ByteSource>>::error(path + ": not a regular file");
    }
    return std::unique_ptr<ByteSource>(new FileSource(fd, static_cast<uint64_t>(st.st_size)));
}

std::unique_ptr<ByteSource> memory_source(const uint8_t* data, size_t size) {
    return std::make_unique<MemorySource>(data, size);
}

// ================================================================ writer

struct McapWriter::Impl {
    int fd = -1;
    std::string path;
    McapWriterOptions options;
    uint64_t offset = 0;
    uint32_t data_crc = 0;
    std::vector<Schema> schemas;
    std::vector<Channel> channels;
    std::vector<ChunkIndex> chunk_indexes;
    Statistics stats;
    bool have_time = false;
    // the open chunk
    std::string chunk;
    uint64_t chunk_start = 0, chunk_end = 0;
    bool chunk_has_time = false;
    std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index;
    std::vector<uint8_t> compressed;

    Status write_all(const struct iovec* iov, int count, bool data_section) {
        // writev until everything is out (partial writes happen on signals and full pipes).
        std::vector<struct iovec> v(iov, iov + count);
        size_t first = 0;
        for (const auto& e : v) {
            if (data_section) data_crc = crc32_update(data_crc, e.iov_base, e.iov_len);
            offset += e.iov_len;
        }
        while (first < v.size()) {
            const ssize_t r = ::writev(fd, v.data() + first, static_cast<int>(v.size() - first));
            if (r < 0 && errno == EINTR) continue;
            if (r < 0) return Status::error(path + ": write failed: " + errno_text());
            size_t n = static_cast<size_t>(r);
            while (first < v.size() && n >= v[first].iov_len) {
                n -= v[first].iov_len;
                ++first;
            }
            if (first < v.size()) {
                v[first].iov_base = static_cast<char*>(v[first].iov_base) + n;
                v[first].iov_len -= n;
            }
        }
        return Status::ok();
    }
    Status write_string(const std::string& s, bool data_section = true) {
        struct iovec iov {
            const_cast<char*>(s.data()), s.size()
        };
        return write_all(&iov, 1, data_section);
    }
};

McapWriter::McapWriter() : impl_(std::make_unique<Impl>()) {}

McapWriter::~McapWriter() {
    if (is_open()) (void)close();
}

bool McapWriter::is_open() const {
    return impl_->fd >= 0;
}
uint64_t McapWriter::bytes_written() const {
    return impl_->offset + impl_->chunk.size();
}
uint64_t McapWriter::message_count() const {
    return impl_->stats.message_count;
}
const std::string& McapWriter::path() const {
    return impl_->path;
}

Status McapWriter::open(const std::string& path, const McapWriterOptions& options) {
    if (is_open()) return Status::error("writer already has " + impl_->path + " open");
    *impl_ = Impl{};
    impl_->options = options;
    impl_->path = path;
    impl_->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (impl_->fd < 0) return Status::error(path + ": cannot create: " + errno_text());
    std::string head(reinterpret_cast<const char*>(kMcapMagic), 8);
    Out o(head);
    const size_t at = begin_record(o, Opcode::kHeader);
    o.str(options.profile);
    o.str(options.library);
    end_record(o, at);
    return impl_->write_string(head);
}

Result<uint16_t> McapWriter::add_schema(const std::string& name, const std::string& encoding,
                                        const std::string& data) {
    if (!is_open()) return Result<uint16_t>::error("add_schema: no file open");
    if (impl_->schemas.size() >= 65535) return Result<uint16_t>::error("too many schemas in one file");
    Schema s{static_cast<uint16_t>(impl_->schemas.size() + 1), name, encoding, data};
    Status st = impl_->write_string(schema_record(s));
    if (!st) return Result<uint16_t>(st);
    impl_->schemas.push_back(s);
    return s.id;
}

Result<uint16_t> McapWriter::add_channel(uint16_t schema_id, const std::string& topic,
                                         const std::string& message_encoding,
                                         const std::map<std::string, std::string>& metadata) {
    if (!is_open()) return Result<uint16_t>::error("add_channel: no file open");
    if (schema_id > impl_->schemas.size())
        return Result<uint16_t>::error("add_channel: unknown schema id " + std::to_string(schema_id));
    if (impl_->channels.size() >= 65535) return Result<uint16_t>::error("too many channels in one file");
    Channel c{static_cast<uint16_t>(impl_->channels.size() + 1), schema_id, topic, message_encoding,
              metadata};
    Status st = impl_->write_string(channel_record(c));
    if (!st) return Result<uint16_t>(st);
    impl_->channels.push_back(c);
    return c.id;
}

Status McapWriter::write(uint16_t channel_id, uint32_t sequence, uint64_t log_time, uint64_t publish_time,
                         const void* data, size_t size) {
    Impl& m = *impl_;
    if (!is_open()) return Status::error("write: no file open");
    if (channel_id == 0 || channel_id > m.channels.size())
        return Status::error("write: unknown channel id " + std::to_string(channel_id));
    Out o(m.chunk);
    const uint64_t record_offset = m.chunk.size();
    o.u8(static_cast<uint8_t>(Opcode::kMessage));
    o.u64(2 + 4 + 8 + 8 + size);
    o.u16(channel_id);
    o.u32(sequence);
    o.u64(log_time);
    o.u64(publish_time);
    o.raw(data, size);
    m.chunk_index[channel_id].emplace_back(log_time, record_offset);
    if (!m.chunk_has_time) {
        m.chunk_start = m.chunk_end = log_time;
        m.chunk_has_time = true;
    } else {
        m.chunk_start = std::min(m.chunk_start, log_time);
        m.chunk_end = std::max(m.chunk_end, log_time);
    }
    if (!m.have_time) {
        m.stats.message_start_time = m.stats.message_end_time = log_time;
        m.have_time = true;
    } else {
        m.stats.message_start_time = std::min(m.stats.message_start_time, log_time);
        m.stats.message_end_time = std::max(m.stats.message_end_time, log_time);
    }
    ++m.stats.message_count;
    ++m.stats.channel_message_counts[channel_id];
    if (m.chunk.size() >= m.options.chunk_size) return flush_chunk();
    // Slow topics (markers, status) would otherwise sit in an open chunk for
    // minutes, and a crash would lose them all.
    if (m.options.chunk_max_ns > 0 && m.chunk_end - m.chunk_start >= m.options.chunk_max_ns)
        return flush_chunk();
    return Status::ok();
}

Status McapWriter::flush_chunk() {
    Impl& m = *impl_;
    if (!is_open()) return Status::error("flush_chunk: no file open");
    if (m.chunk.empty()) return Status::ok();
    const uint32_t crc = crc32_update(0, m.chunk.data(), m.chunk.size());
    const uint8_t* payload = reinterpret_cast<const uint8_t*>(m.chunk.data());
    size_t payload_size = m.chunk.size();
    if (m.options.compression == Compression::kLz4) {
        LZ4F_preferences_t prefs{};
        prefs.frameInfo.contentSize = m.chunk.size();
        prefs.frameInfo.blockSizeID = LZ4F_max4MB;
        prefs.compressionLevel = 0;
        m.compressed.resize(LZ4F_compressFrameBound(m.chunk.size(), &prefs));
        const size_t r = LZ4F_compressFrame(m.compressed.data(), m.compressed.size(), m.chunk.data(),
                                            m.chunk.size(), &prefs);
        if (LZ4F_isError(r))
            return Status::error(std::string("lz4 compression failed: ") + LZ4F_getErrorName(r));
        payload = m.compressed.data();
        payload_size = r;
    } else if (m.options.compression == Compression::kZstd) {
        m.compressed.resize(ZSTD_compressBound(m.chunk.size()));
        const size_t r = ZSTD_compress(m.compressed.data(), m.compressed.size(), m.chunk.data(),
                                       m.chunk.size(), m.options.zstd_level);
        if (ZSTD_isError(r))
            return Status::error(std::string("zstd compression failed: ") + ZSTD_getErrorName(r));
        payload = m.compressed.data();
        payload_size = r;
    }
    const char* compression = compression_name(m.options.compression);

    std::string head;
    Out o(head);
    o.u8(static_cast<uint8_t>(Opcode::kChunk));
    const uint64_t body_len = 8 + 8 + 8 + 4 + 4 + std::strlen(compression) + 8 + payload_size;
    o.u64(body_len);
    o.u64(m.chunk_start);
    o.u64(m.chunk_end);
    o.u64(m.chunk.size());
    o.u32(crc);
    o.str(compression);
    o.u64(payload_size);

    ChunkIndex ci;
    ci.message_start_time = m.chunk_start;
    ci.message_end_time = m.chunk_end;
    ci.chunk_start_offset = m.offset;
    ci.chunk_length = 9 + body_len;
    ci.compression = compression;
    ci.compressed_size = payload_size;
    ci.uncompressed_size = m.chunk.size();

    std::string indexes;
    Out oi(indexes);
    uint64_t index_offset = ci.chunk_start_offset + ci.chunk_length;
    for (const auto& [channel, entries] : m.chunk_index) {
        ci.message_index_offsets[channel] = index_offset + indexes.size();
        const size_t at = begin_record(oi, Opcode::kMessageIndex);
        oi.u16(channel);
        oi.u32(static_cast<uint32_t>(entries.size() * 16));
        for (const auto& [t, off] : entries) {
            oi.u64(t);
            oi.u64(off);
        }
        end_record(oi, at);
    }
    ci.message_index_length = indexes.size();

    struct iovec iov[3] = {{head.data(), head.size()},
                           {const_cast<uint8_t*>(payload), payload_size},
                           {indexes.data(), indexes.size()}};
    Status s = m.write_all(iov, 3, true);
    if (!s) return s;
    if (m.options.sync_chunks && ::fdatasync(m.fd) != 0)
        return Status::error(m.path + ": fdatasync failed: " + errno_text());
    m.chunk_indexes.push_back(std::move(ci));
    ++m.stats.chunk_count;
    m.chunk.clear();
    m.chunk_index.clear();
    m.chunk_has_time = false;
    if (m.compressed.capacity() > (64u << 20)) std::vector<uint8_t>().swap(m.compressed);
    return Status::ok();
}

Status McapWriter::close() {
    Impl& m = *impl_;
    if (!is_open()) return Status::ok();
    Status s = flush_chunk();
    if (s) {
        std::string data_end;
        Out o(data_end);
        const size_t at = begin_record(o, Opcode::kDataEnd);
        o.u32(m.data_crc);
        end_record(o, at);
        s = m.write_string(data_end, false);
    }
    if (s) {
        const uint64_t summary_start = m.offset;
        std::string summary;
        Out o(summary);
        struct Group {
            Opcode op;
            uint64_t start, length;
        };
        std::vector<Group> groups;
        auto group = [&](Opcode op, auto&& body) {
            const size_t before = summary.size();
            body();
            if (summary.size() > before)
                groups.push_back({op, summary_start + before, summary.size() - before});
        };
        group(Opcode::kSchema, [&] {
            for (const auto& sc : m.schemas) summary += schema_record(sc);
        });
        group(Opcode::kChannel, [&] {
            for (const auto& c : m.channels) summary += channel_record(c);
        });
        group(Opcode::kStatistics, [&] {
            m.stats.schema_count = static_cast<uint16_t>(m.schemas.size());
            m.stats.channel_count = static_cast<uint32_t>(m.channels.size());
            const size_t at = begin_record(o, Opcode::kStatistics);
            o.u64(m.stats.message_count);
            o.u16(m.stats.schema_count);
            o.u32(m.stats.channel_count);
            o.u32(m.stats.attachment_count);
            o.u32(m.stats.metadata_count);
            o.u32(m.stats.chunk_count);
            o.u64(m.stats.message_start_time);
            o.u64(m.stats.message_end_time);
            std::string counts;
            Out oc(counts);
            for (const auto& [c, n] : m.stats.channel_message_counts) {
                oc.u16(c);
                oc.u64(n);
            }
            o.str(counts);
            end_record(o, at);
        });
        group(Opcode::kChunkIndex, [&] {
            for (const auto& ci : m.chunk_indexes) {
                const size_t at = begin_record(o, Opcode::kChunkIndex);
                o.u64(ci.message_start_time);
                o.u64(ci.message_end_time);
                o.u64(ci.chunk_start_offset);
                o.u64(ci.chunk_length);
                std::string offsets;
                Out oo(offsets);
                for (const auto& [c, off] : ci.message_index_offsets) {
                    oo.u16(c);
                    oo.u64(off);
                }
                o.str(offsets);
                o.u64(ci.message_index_length);
                o.str(ci.compression);
                o.u64(ci.compressed_size);
                o.u64(ci.uncompressed_size);
                end_record(o, at);
            }
        });
        const uint64_t summary_offset_start = summary_start + summary.size();
        for (const auto& g : groups) {
            const size_t at = begin_record(o, Opcode::kSummaryOffset);
            o.u8(static_cast<uint8_t>(g.op));
            o.u64(g.start);
            o.u64(g.length);
            end_record(o, at);
        }
        // The summary CRC covers the summary, the summary offsets and the footer up to the CRC itself.
        o.u8(static_cast<uint8_t>(Opcode::kFooter));
        o.u64(20);
        o.u64(summary_start);
        o.u64(summary_offset_start);
        o.u32(crc32_update(0, summary.data(), summary.size()));
        summary.append(reinterpret_cast<const char*>(kMcapMagic), 8);
        s = m.write_string(summary, false);
    }
    if (s && ::fsync(m.fd) != 0) s = Status::error(m.path + ": fsync failed: " + errno_text());
    if (::close(m.fd) != 0 && s) s = Status::error(m.path + ": close failed: " + errno_text());
    m.fd = -1;
    return s;
}

// ================================================================ reader

Result<Summary> read_summary(const ByteSource& src, const ReadLimits& limits) {
    Summary out;
    out.file_size = src.size();
    constexpr uint64_t kFooterRecord = 1 + 8 + 20;
    if (src.size() < 8 + 9 + kFooterRecord + 8)
        return Result<Summary>::error("file too short to be an indexed MCAP file");
    Status s = check_magic(src, 0, "start");
    if (!s) return Result<Summary>(s);
    uint64_t header_end = 0;
    s = read_header(src, out.profile, out.library, header_end);
    if (!s) return Result<Summary>(s);
    s = check_magic(src, src.size() - 8, "end");
    if (!s)
        return Result<Summary>(
            s.with_context("the file is cut off or was never closed (try: nirtrack-record recover)"));
    const uint64_t footer_at = src.size() - 8 - kFooterRecord;
    uint8_t f[kFooterRecord];
    if (!src.read(footer_at, kFooterRecord, f)) return Result<Summary>::error("cannot read the footer");
    In fin(f, kFooterRecord);
    const uint8_t op = fin.u8();
    const uint64_t len = fin.u64();
    const uint64_t summary_start = fin.u64();
    fin.u64();  // summary_offset_start
    const uint32_t summary_crc = fin.u32();
    if (op != static_cast<uint8_t>(Opcode::kFooter) || len != 20)
        return Result<Summary>::error("no Footer record before the closing magic");
    if (summary_start == 0)
        return Result<Summary>::error(
            "the file has no summary section (read it linearly or run: nirtrack-record recover)");
    if (summary_start < header_end || summary_start > footer_at)
        return Result<Summary>::error("footer points to a summary at " + hex_offset(summary_start) +
                                      ", outside the file");
    const uint64_t summary_len = footer_at - summary_start;
    if (summary_len > limits.max_record_bytes) return Result<Summary>::error("summary section too large");
    std::vector<uint8_t> buf(summary_len + 1 + 8 + 16);
    if (!src.read(summary_start, buf.size(), buf.data()))
        return Result<Summary>::error("cannot read the summary section");
    if (summary_crc != 0) {
        const uint32_t actual = crc32_update(0, buf.data(), buf.size());
        if (actual != summary_crc)
            return Result<Summary>::error("summary CRC mismatch (stored " + std::to_string(summary_crc) +
                                          ", computed " + std::to_string(actual) + ")");
    }
    s = for_each_record(buf.data(), summary_len,
                        [&](uint8_t opcode, const uint8_t* body, size_t n) -> Status {
                            In in(body, n);
                            switch (static_cast<Opcode>(opcode)) {
                                case Opcode::kSchema: {
                                    auto sc = parse_schema(in);
                                    if (!sc) return sc.status();
                                    out.schemas[sc->id] = std::move(sc.value());
                                    break;
                                }
                                case Opcode::kChannel: {
                                    auto c = parse_channel(in);
                                    if (!c) return c.status();
                                    out.channels[c->id] = std::move(c.value());
                                    break;
                                }
                                case Opcode::kChunkIndex: {
                                    ChunkIndex ci;
                                    ci.message_start_time = in.u64();
                                    ci.message_end_time = in.u64();
                                    ci.chunk_start_offset = in.u64();
                                    ci.chunk_length = in.u64();
                                    ci.message_index_offsets = in.u16_u64_map();
                                    ci.message_index_length = in.u64();
                                    ci.compression = in.str();
                                    ci.compressed_size = in.u64();
                                    ci.uncompressed_size = in.u64();
                                    if (!in.ok()) return Status::error("malformed ChunkIndex record");
                                    if (ci.chunk_start_offset > src.size() ||
                                        ci.chunk_length > src.size() - ci.chunk_start_offset)
                                        return Status::error("ChunkIndex points outside the file (" +
                                                             hex_offset(ci.chunk_start_offset) + ")");
                                    out.chunks.push_back(std::move(ci));
                                    break;
                                }
                                case Opcode::kStatistics: {
                                    Statistics st;
                                    st.message_count = in.u64();
                                    st.schema_count = in.u16();
                                    st.channel_count = in.u32();
                                    st.attachment_count = in.u32();
                                    st.metadata_count = in.u32();
                                    st.chunk_count = in.u32();
                                    st.message_start_time = in.u64();
                                    st.message_end_time = in.u64();
                                    st.channel_message_counts = in.u16_u64_map();
                                    if (!in.ok()) return Status::error("malformed Statistics record");
                                    out.statistics = std::move(st);
                                    break;
                                }
                                default:
                                    break;  // summary offsets, attachment/metadata indexes: not needed
                            }
                            return Status::ok();
                        });
    if (!s) return Result<Summary>(s.with_context("summary section"));
    std::stable_sort(out.chunks.begin(), out.chunks.end(), [](const ChunkIndex& a, const ChunkIndex& b) {
        return a.message_start_time < b.message_start_time;
    });
    return out;
}

namespace {

// Calls `f(message)` for every message record of a decoded chunk (or a bare
// message record) that passes the filters.
Status deliver_chunk_messages(const ChunkBody& chunk, const ReadOptions& options,
                              const MessageCallback& callback, bool& stop) {
    return for_each_record(
        chunk.records.data(), chunk.records.size(), [&](uint8_t op, const uint8_t* body, size_t n) -> Status {
            if (stop || op != static_cast<uint8_t>(Opcode::kMessage)) return Status::ok();
            MessageView m;
            if (!parse_message(body, n, m)) return Status::error("malformed Message record in a chunk");
            if (m.log_time < options.start_time || m.log_time > options.end_time) return Status::ok();
            if (!options.channels.empty() && std::find(options.channels.begin(), options.channels.end(),
                                                       m.channel_id) == options.channels.end())
                return Status::ok();
            if (!callback(m)) stop = true;
            return Status::ok();
        });
}

}  // namespace

Status read_messages(const ByteSource& src, const Summary& summary, const ReadOptions& options,
                     const MessageCallback& callback, const ReadLimits& limits) {
    bool stop = false;
    std::vector<uint8_t> record;
    for (const ChunkIndex& ci : summary.chunks) {
        if (stop) break;
        if (ci.message_end_time < options.start_time || ci.message_start_time > options.end_time) continue;
        const std::string where = "chunk at " + hex_offset(ci.chunk_start_offset);
        if (ci.chunk_length < 9 || ci.chunk_length > limits.max_record_bytes + 9)
            return Status::error(where + ": invalid length " + std::to_string(ci.chunk_length));
        RecordHead h;
        if (!read_head(src, ci.chunk_start_offset, h) || h.opcode != static_cast<uint8_t>(Opcode::kChunk) ||
            h.length != ci.chunk_length - 9)
            return Status::error(where + ": the chunk index does not point at a Chunk record");
        record.resize(h.length);
        if (!src.read(ci.chunk_start_offset + 9, record.size(), record.data()))
            return Status::error(where + ": cut off");
        auto chunk = decode_chunk(record.data(), record.size(), options.validate_crcs, limits);
        if (!chunk) return chunk.status().with_context(where);
        Status s = deliver_chunk_messages(chunk.value(), options, callback, stop);
        if (!s) return s.with_context(where);
    }
    return Status::ok();
}

Result<ScanResult> scan_mcap(const ByteSource& src, const ScanCallbacks& callbacks, bool validate_crcs,
                             const ReadLimits& limits) {
    ScanResult out;
    Status s = check_magic(src, 0, "start");
    if (!s) return Result<ScanResult>(s);
    uint64_t pos = 0;
    s = read_header(src, out.profile, out.library, pos);
    if (!s) return Result<ScanResult>(s);
    out.good_end = pos;
    // The data section CRC (checked at DataEnd) runs over every byte from the magic on.
    uint32_t data_crc = 0;
    {
        std::vector<uint8_t> start(pos);
        if (!src.read(0, start.size(), start.data()))
            return Result<ScanResult>::error("cannot read the header");
        data_crc = crc32_update(0, start.data(), start.size());
    }
    std::vector<uint8_t> body;
    bool in_summary = false;
    ReadOptions all;
    all.validate_crcs = validate_crcs;
    auto fail = [&](const std::string& why) {
        out.stopped_because = hex_offset(pos) + ": " + why;
        return out;
    };
    while (true) {
        if (pos == src.size()) return fail("file ends without a footer (cut off)");
        RecordHead h;
        if (!read_head(src, pos, h)) return fail("record header cut off");
        const uint64_t left = src.size() - pos - 9;
        if (h.length > left)
            return fail("record (opcode " + std::to_string(h.opcode) + ") of " + std::to_string(h.length) +
                        " bytes, only " + std::to_string(left) + " left (cut off)");
        if (h.length > limits.max_record_bytes)
            return fail("record of " + std::to_string(h.length) + " bytes is over the limit");
        body.resize(h.length);
        if (!src.read(pos + 9, body.size(), body.data())) return fail("cannot read record");
        In in(body.data(), body.size());
        bool stop = false;
        if (!in_summary && h.opcode != static_cast<uint8_t>(Opcode::kDataEnd)) {
            uint8_t head[9];
            head[0] = h.opcode;
            for (int i = 0; i < 8; ++i) head[1 + i] = static_cast<uint8_t>((h.length >> (8 * i)) & 0xff);
            data_crc = crc32_update(data_crc, head, 9);
            data_crc = crc32_update(data_crc, body.data(), body.size());
        }
        switch (static_cast<Opcode>(h.opcode)) {
            case Opcode::kSchema: {
                auto sc = parse_schema(in);
                if (!sc) return fail(sc.message());
                if (!in_summary && !out.schemas.count(sc->id)) {
                    if (callbacks.schema) callbacks.schema(sc.value());
                    out.schemas[sc->id] = std::move(sc.value());
                }
                break;
            }
            case Opcode::kChannel: {
                auto c = parse_channel(in);
                if (!c) return fail(c.message());
                if (!in_summary && !out.channels.count(c->id)) {
                    if (callbacks.channel) callbacks.channel(c.value());
                    out.channels[c->id] = std::move(c.value());
                }
                break;
            }
            case Opcode::kMessage: {
                if (in_summary) return fail("Message record in the summary section");
                MessageView m;
                if (!parse_message(body.data(), body.size(), m)) return fail("malformed Message record");
                ++out.messages;
                if (callbacks.message && !callbacks.message(m)) stop = true;
                break;
            }
            case Opcode::kChunk: {
                if (in_summary) return fail("Chunk record in the summary section");
                auto chunk = decode_chunk(body.data(), body.size(), validate_crcs, limits);
                if (!chunk) return fail(chunk.message());
                // Records inside: schemas and channels first-come, then messages.
                Status cs = for_each_record(chunk->records.data(), chunk->records.size(),
                                            [&](uint8_t op, const uint8_t* b, size_t n) -> Status {
                                                In cin(b, n);
                                                if (op == static_cast<uint8_t>(Opcode::kSchema)) {
                                                    auto sc = parse_schema(cin);
                                                    if (!sc) return sc.status();
                                                    if (!out.schemas.count(sc->id)) {
                                                        if (callbacks.schema) callbacks.schema(sc.value());
                                                        out.schemas[sc->id] = std::move(sc.value());
                                                    }
                                                } else if (op == static_cast<uint8_t>(Opcode::kChannel)) {
                                                    auto c = parse_channel(cin);
                                                    if (!c) return c.status();
                                                    if (!out.channels.count(c->id)) {
                                                        if (callbacks.channel) callbacks.channel(c.value());
                                                        out.channels[c->id] = std::move(c.value());
                                                    }
                                                }
                                                return Status::ok();
                                            });
                if (!cs) return fail(cs.message());
                // Count and deliver its messages (validated before any is delivered).
                uint64_t count = 0;
                Status ms =
                    for_each_record(chunk->records.data(), chunk->records.size(),
                                    [&](uint8_t op, const uint8_t* b, size_t n) -> Status {
                                        if (op != static_cast<uint8_t>(Opcode::kMessage)) return Status::ok();
                                        MessageView m;
                                        if (!parse_message(b, n, m))
                                            return Status::error("malformed Message record in a chunk");
                                        ++count;
                                        return Status::ok();
                                    });
                if (!ms) return fail(ms.message());
                if (callbacks.message) {
                    bool stop_chunk = false;
                    (void)deliver_chunk_messages(chunk.value(), all, callbacks.message, stop_chunk);
                    stop = stop_chunk;
                }
                out.messages += count;
                ++out.chunks;
                break;
            }
            case Opcode::kDataEnd: {
                const uint32_t stored = in.u32();
                if (!in.ok()) return fail("malformed DataEnd record");
                if (validate_crcs && stored != 0 && stored != data_crc)
                    return fail("data section CRC mismatch (stored " + std::to_string(stored) +
                                ", computed " + std::to_string(data_crc) + ")");
                in_summary = true;
                break;
            }
            case Opcode::kFooter: {
                if (h.length != 20) return fail("malformed Footer record");
                pos += 9 + h.length;
                Status ms = check_magic(src, pos, "end");
                if (!ms) return fail(ms.message());
                if (pos + 8 != src.size()) return fail("bytes after the closing magic");
                out.good_end = src.size();
                out.complete = true;
                return out;
            }
            default:
                break;  // message indexes, summary records, attachments, metadata, unknown: skipped
        }
        pos += 9 + h.length;
        if (!in_summary) out.good_end = pos;
        if (stop) {
            out.stopped_because = "stopped by the reader";
            return out;
        }
    }
}

Result<RecoverReport> recover_mcap(const std::string& input, const std::string& output,
                                   const McapWriterOptions& options) {
    auto src = open_file_source(input);
    if (!src) return Result<RecoverReport>(src.status());
    McapWriter writer;
    Status s = writer.open(output, options);
    if (!s) return Result<RecoverReport>(s);
    std::map<uint16_t, uint16_t> schema_ids, channel_ids;
    Status failure;
    RecoverReport report;
    ScanCallbacks cb;
    cb.schema = [&](const Schema& sc) {
        auto id = writer.add_schema(sc.name, sc.encoding, sc.data);
        if (!id)
            failure = id.status();
        else
            schema_ids[sc.id] = id.value();
    };
    cb.channel = [&](const Channel& c) {
        const auto it = schema_ids.find(c.schema_id);
        auto id = writer.add_channel(it == schema_ids.end() ? 0 : it->second, c.topic, c.message_encoding,
                                     c.metadata);
        if (!id)
            failure = id.status();
        else
            channel_ids[c.id] = id.value();
    };
    cb.message = [&](const MessageView& m) {
        const auto it = channel_ids.find(m.channel_id);
        if (it == channel_ids.end()) return true;  // a message of a channel never declared: not recoverable
        Status w = writer.write(it->second, m.sequence, m.log_time, m.publish_time, m.data, m.size);
        if (!w) {
            failure = w;
            return false;
        }
        ++report.messages;
        return true;
    };
    auto scan = scan_mcap(*src.value(), cb, true);
    if (!scan) {
        (void)writer.close();
        ::unlink(output.c_str());
        return Result<RecoverReport>(scan.status().with_context(input));
    }
    if (!failure) {
        (void)writer.close();
        return Result<RecoverReport>(failure.with_context(output));
    }
    s = writer.close();
    if (!s) return Result<RecoverReport>(s);
    report.chunks = scan->chunks;
    report.bytes_lost = src.value()->size() - scan->good_end;
    report.stopped_because = scan->complete ? "" : scan->stopped_because;
    return report;
}

}  // namespace nirtrack::record
