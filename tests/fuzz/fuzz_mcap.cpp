// libFuzzer target for everything that reads recordings: the footer and
// summary of an indexed file, indexed message reading, the linear scan (what
// `recover`, `info` on a cut file and `replay` on an unindexed one use), and
// decoding every message with the schemas found in the file (protobuf
// descriptors from the file itself, the image meta/payload join).
//
// Built with clang by tools/fuzz_mcap.sh; the same function runs over the
// committed corpus in the normal test suite (fuzz_corpus_test).
#include "fuzz_mcap.h"

#include <cstddef>
#include <cstdint>

#include "nirtrack/record/mcap.h"
#include "nirtrack/record/message_codec.h"

namespace nirtrack::record {

void fuzz_one_input(const uint8_t* data, size_t size) {
    auto src = memory_source(data, size);
    ReadLimits limits;
    limits.max_record_bytes = 64u << 20;
    limits.max_uncompressed_chunk = 64u << 20;

    auto decode_all = [&](const std::map<uint16_t, Schema>& schemas,
                          const std::map<uint16_t, Channel>& channels, auto&& for_each_message) {
        SampleDecoder decoder;
        decoder.init(schemas, channels);
        for_each_message([&](const MessageView& m) {
            if (decoder.wants(m.channel_id)) (void)decoder.decode(m);
            return true;
        });
    };

    auto summary = read_summary(*src, limits);
    if (summary) {
        decode_all(summary->schemas, summary->channels, [&](const MessageCallback& cb) {
            (void)read_messages(*src, *summary, ReadOptions{}, cb, limits);
        });
    }
    ScanCallbacks none;
    auto scan = scan_mcap(*src, none, true, limits);
    if (scan) {
        decode_all(scan->schemas, scan->channels, [&](const MessageCallback& cb) {
            ScanCallbacks with;
            with.message = cb;
            (void)scan_mcap(*src, with, true, limits);
        });
    }
}

}  // namespace nirtrack::record

#ifdef NIRTRACK_LIBFUZZER
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    nirtrack::record::fuzz_one_input(data, size);
    return 0;
}
#endif
