// The options of nirtrack-record, each declared beside its field.
// `nirtrack-record --print-config` prints them with their documentation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/common/text_file.h"
#include "nirtrack/common/version.h"
#include "nirtrack/record/message_codec.h"
#include "nirtrack/record/record_tools.h"
#include "nirtrack/record/recorder.h"

namespace nirtrack::record {

struct RecordConfig {
    std::vector<std::string> topics;  // empty: every catalogue topic
    std::vector<std::string> exclude_topics;
    std::string directory = "recordings";
    std::string file;
    std::string prefix = "nirtrack";
    std::string compression = "zstd";
    int zstd_level = 1;
    int chunk_kb = 4096;
    int chunk_max_ms = 1000;
    int split_mb = 0;
    int split_s = 0;
    int queue_mb = 512;
    int min_free_mb = 1024;
    bool sync_chunks = false;
    bool foxglove_views = true;
    std::string stats_file;

    void declare(ConfigSchema& s) {
        s.add("record.topics", &topics,
              "topics to record (logical names, e.g. nir/image); empty: every nirtrack topic");
        s.add("record.exclude_topics", &exclude_topics,
              "topics left out of record.topics (e.g. plenoptic/raw)");
        s.add("record.directory", &directory, "directory of automatically named files (created if missing)");
        s.add("record.file", &file,
              "exact path of the first file instead of an automatic name; later files of a split get -001, "
              "-002, ...");
        s.add("record.prefix", &prefix, "automatic names: PREFIX-YYYYmmdd-HHMMSS-NNN.mcap");
        s.add("record.compression", &compression,
              "chunk compression: zstd (level 1: a third smaller than lz4 on camera frames, same CPU), lz4, "
              "none",
              {"lz4", "zstd", "none"});
        s.add("record.zstd_level", &zstd_level, "zstd level (1 fastest)", 1, 19);
        s.add("record.chunk_kb", &chunk_kb, "a chunk is written once its messages reach this size", 64,
              65536);
        s.add("record.chunk_max_ms", &chunk_max_ms,
              "... or once they span this long (0: no limit): at most this much "
              "is lost in a crash",
              0, 3600000);
        s.add("record.split_mb", &split_mb, "start a new file at this size (0: never)", 0, 1 << 30);
        s.add("record.split_s", &split_s, "start a new file after this many seconds of recording (0: never)",
              0, 7 * 24 * 3600);
        s.add("record.queue_mb", &queue_mb,
              "samples waiting to be written, at most; more are dropped and counted", 16, 16384);
        s.add("record.min_free_mb", &min_free_mb,
              "stop recording (closing the file cleanly, state ERROR) when the disk has less free", 0,
              1 << 30);
        s.add("record.sync_chunks", &sync_chunks,
              "fdatasync after every chunk (survives power loss; costs I/O latency)");
        s.add("record.foxglove_views", &foxglove_views,
              "also write Foxglove views of markers, tools, registrations and point clouds "
              "(<topic>/foxglove, metres)");
        s.add("record.stats_file", &stats_file,
              "at exit, write a JSON summary here (counts, drops, per-topic receive/loss, CPU time); empty: "
              "none");
    }
};

}  // namespace nirtrack::record
