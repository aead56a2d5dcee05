// MCAP files (https://mcap.dev/spec): a writer, an indexed reader, a linear
// (streaming) scanner, and the record codecs they share. No DDS, no protobuf:
// payloads are opaque bytes here.
//
// What the writer produces (docs/recording.md, "File layout"):
//
//   magic, Header, {Schema, Channel (outside chunks, written when added)},
//   {Chunk (lz4 / zstd / none), MessageIndex per channel of the chunk}...,
//   DataEnd (data section CRC), summary: Schemas, Channels, Statistics,
//   ChunkIndexes, SummaryOffsets, Footer (summary CRC), magic.
//
// Chunks are written with one write() each and never rewritten, so a file cut
// off anywhere (SIGKILL, power loss after the page cache reached the disk)
// still holds every completed chunk; `recover_mcap` turns such a file into a
// valid indexed one.
//
// Everything that reads is written for hostile input: every length is checked
// against what is left, decompression is bounded by the declared size, and
// every failure is a Status naming the offset and what was wrong.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack::record {

constexpr uint8_t kMcapMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Opcode : uint8_t {
    kHeader = 0x01,
    kFooter = 0x02,
    kSchema = 0x03,
    kChannel = 0x04,
    kMessage = 0x05,
    kChunk = 0x06,
    kMessageIndex = 0x07,
    kChunkIndex = 0x08,
    kAttachment = 0x09,
    kAttachmentIndex = 0x0A,
    kStatistics = 0x0B,
    kMetadata = 0x0C,
    kMetadataIndex = 0x0D,
    kSummaryOffset = 0x0E,
    kDataEnd = 0x0F,
};

enum class Compression { kNone, kLz4, kZstd };
const char* compression_name(Compression c);                    // "", "lz4", "zstd"
bool parse_compression(std::string_view text, Compression& c);  // also accepts "none"

struct Schema {
    uint16_t id = 0;
    std::string name;      // "foxglove.RawImage"
    std::string encoding;  // "protobuf"
    std::string data;      // binary FileDescriptorSet for protobuf
};

struct Channel {
    uint16_t id = 0;
    uint16_t schema_id = 0;
    std::string topic;
    std::string message_encoding;  // "protobuf"
    std::map<std::string, std::string> metadata;
};

// A message as read: data points into a buffer owned by the reader and is
// valid only during the callback.
struct MessageView {
    uint16_t channel_id = 0;
    uint32_t sequence = 0;
    uint64_t log_time = 0;
    uint64_t publish_time = 0;
    const uint8_t* data = nullptr;
    size_t size = 0;
};

struct ChunkIndex {
    uint64_t message_start_time = 0;
    uint64_t message_end_time = 0;
    uint64_t chunk_start_offset = 0;
    uint64_t chunk_length = 0;
    std::map<uint16_t, uint64_t> message_index_offsets;
    uint64_t message_index_length = 0;
    std::string compression;
    uint64_t compressed_size = 0;
    uint64_t uncompressed_size = 0;
};

struct Statistics {
    uint64_t message_count = 0;
    uint16_t schema_count = 0;
    uint32_t channel_count = 0;
    uint32_t attachment_count = 0;
    uint32_t metadata_count = 0;
    uint32_t chunk_count = 0;
    uint64_t message_start_time = 0;
    uint64_t message_end_time = 0;
    std::map<uint16_t, uint64_t> channel_message_counts;
};

struct Summary {
    std::string profile;
    std::string library;
    std::map<uint16_t, Schema> schemas;
    std::map<uint16_t, Channel> channels;
    std::vector<ChunkIndex> chunks;
    std::optional<Statistics> statistics;
    uint64_t file_size = 0;
};

// ---------------------------------------------------------------- writing

struct McapWriterOptions {
    Compression compression = Compression::kZstd;
    uint64_t chunk_size = 4 << 20;  // a chunk is closed once its records reach this many bytes
    uint64_t chunk_max_ns = 0;      // ... or span this much log time (0: no limit): what a crash can lose
    int zstd_level = 1;
    bool sync_chunks = false;  // fdatasync after each chunk (survives power loss, costs latency)
    std::string profile;       // MCAP profile ("" = none)
    std::string library = "nirtrack-record";
};

class McapWriter {
public:
    McapWriter();
    ~McapWriter();  // closes (writes the summary) if still open
    McapWriter(const McapWriter&) = delete;
    McapWriter& operator=(const McapWriter&) = delete;

    // Creates `path` (an existing file is an error: recordings are never
    // overwritten) and writes the magic and header.
    Status open(const std::string& path, const McapWriterOptions& options);
    bool is_open() const;

    // Ids start at 1 (0 is "no schema" for channels). Written at once, outside chunks.
    Result<uint16_t> add_schema(const std::string& name, const std::string& encoding,
                                const std::string& data);
    Result<uint16_t> add_channel(uint16_t schema_id, const std::string& topic,
                                 const std::string& message_encoding,
                                 const std::map<std::string, std::string>& metadata);

    Status write(uint16_t channel_id, uint32_t sequence, uint64_t log_time, uint64_t publish_time,
                 const void* data, size_t size);

    // Writes the open chunk now (also done when it reaches chunk_size or chunk_max_ns).
    Status flush_chunk();
    // Writes the last chunk, DataEnd, the summary and the footer; closes the file.
    Status close();

    uint64_t bytes_written() const;  // file size so far
    uint64_t message_count() const;
    const std::string& path() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------- reading

// Random access to the bytes of a file or of a buffer (the fuzzer reads from memory).
class ByteSource {
public:
    virtual ~ByteSource() = default;
    virtual uint64_t size() const = 0;
    // Exactly `n` bytes at `offset` into `out`, or false.
    virtual bool read(uint64_t offset, size_t n, uint8_t* out) const = 0;
};
Result<std::unique_ptr<ByteSource>> open_file_source(const std::string& path);
std::unique_ptr<ByteSource> memory_source(const uint8_t* data, size_t size);  // not copied

// Limits that keep a hostile file from taking all memory.
struct ReadLimits {
    uint64_t max_record_bytes = 1ull << 30;        // one record (chunk, message, schema)
    uint64_t max_uncompressed_chunk = 1ull << 30;  // one decompressed chunk
};

// Reads the footer and summary of an indexed file. Fails (saying so) when the
// file has no summary -- cut off, or written by a writer that never closed --
// so the caller can fall back to scan_mcap or recover_mcap.
Result<Summary> read_summary(const ByteSource& source, const ReadLimits& limits = {});

struct ReadOptions {
    bool validate_crcs = true;
    uint64_t start_time = 0;  // log_time range, inclusive
    uint64_t end_time = UINT64_MAX;
    std::vector<uint16_t> channels;  // empty: all
};
using MessageCallback = std::function<bool(const MessageView&)>;  // false: stop

// Messages of an indexed file, chunk by chunk in the order of the chunk index
// (by start time), within a chunk in the order they were written.
Status read_messages(const ByteSource& source, const Summary& summary, const ReadOptions& options,
                     const MessageCallback& callback, const ReadLimits& limits = {});

// What a linear scan found; it stops at the first record it cannot use.
struct ScanResult {
    std::string profile;
    std::string library;
    std::map<uint16_t, Schema> schemas;
    std::map<uint16_t, Channel> channels;
    uint64_t messages = 0;
    uint64_t chunks = 0;          // complete, valid chunks
    uint64_t good_end = 0;        // offset just past the last complete, valid record
    bool complete = false;        // the file ended with a valid footer and magic
    std::string stopped_because;  // why the scan ended early (empty if complete)
};
struct ScanCallbacks {
    std::function<void(const Schema&)> schema;
    std::function<void(const Channel&)> channel;
    MessageCallback message;
};
// Reads the data section from the start: what a streaming reader sees.
// Corruption or truncation ends the scan (reported in the result), not the
// program; only a file that is not MCAP at all is an error.
Result<ScanResult> scan_mcap(const ByteSource& source, const ScanCallbacks& callbacks,
                             bool validate_crcs = true, const ReadLimits& limits = {});

struct RecoverReport {
    uint64_t messages = 0;
    uint64_t chunks = 0;
    uint64_t bytes_lost = 0;  // input bytes after the last usable record
    std::string stopped_because;
};
// Writes every message that a linear scan of `input` can read into a new,
// indexed file `output` (same schemas, channels and order).
Result<RecoverReport> recover_mcap(const std::string& input, const std::string& output,
                                   const McapWriterOptions& options);

// CRC-32 as zlib computes it (the MCAP checksum).
uint32_t crc32_update(uint32_t crc, const void* data, size_t size);

}  // namespace nirtrack::record
