// The recorder's core: a bounded queue of encoded samples and one writer
// thread that puts them into MCAP files, rotating by size or duration and
// stopping cleanly before the disk is full. No DDS here (the service main
// subscribes and submits).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/record/mcap.h"
#include "nirtrack/record/message_codec.h"

namespace nirtrack::record {

struct RecorderOptions {
    std::string directory = "recordings";  // where automatically named files go
    std::string file;                      // exact path of the first file (later ones get -001, -002 ...)
    std::string prefix = "nirtrack";       // automatic names: PREFIX-YYYYmmdd-HHMMSS-NNN.mcap
    McapWriterOptions mcap;
    uint64_t split_bytes = 0;              // start a new file at this size (0: never)
    int64_t split_ns = 0;                  // ... or after this much log time (0: never)
    uint64_t queue_bytes = 512ull << 20;   // samples waiting to be written, at most
    uint64_t min_free_bytes = 1ull << 30;  // stop (closing the file) when the disk has less free
};

struct RecorderStats {
    uint64_t messages_written = 0;
    uint64_t bytes_written = 0;       // all files
    uint64_t dropped_queue_full = 0;  // samples refused because the queue was full
    uint64_t dropped_stopped = 0;     // samples refused after a failure or stop
    uint64_t queue_bytes = 0;
    uint64_t queue_peak_bytes = 0;
    std::map<std::string, uint64_t> dropped_by_topic;
    std::string current_file;
    std::vector<std::string> files;  // every file started, in order
    bool failed = false;
    std::string error;
};

class Recorder {
public:
    explicit Recorder(RecorderOptions options);
    ~Recorder();
    Recorder(const Recorder&) = delete;
    Recorder& operator=(const Recorder&) = delete;

    // Creates the directory, opens the first file, starts the writer thread.
    Status start();
    // Queues the items of one sample (all or none, so an image's meta and
    // payload stay together). False if dropped: the queue is full, or the
    // recorder failed or stopped. Thread-safe.
    bool submit(std::vector<RecordItem>& items);
    // Writes what is queued and closes the file (indexed and valid).
    Status stop();
    RecorderStats stats() const;

    // Called on the writer thread when recording stops on an error (disk full, write error).
    std::function<void(const std::string&)> on_error;

private:
    void run();
    Status open_next_file(uint64_t log_time);
    Status write_item(const RecordItem& item);
    Status check_disk();
    std::string next_path();
    void fail(const std::string& message);

    RecorderOptions options_;
    mutable std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<std::vector<RecordItem>> queue_;
    bool stopping_ = false;
    bool accepting_ = false;
    std::thread thread_;
    RecorderStats stats_;

    std::string dir_;  // where the files go (record.directory, or the folder of record.file)

    // writer-thread state
    McapWriter writer_;
    std::map<std::string, uint16_t> schema_ids_;   // per file, by schema name
    std::map<std::string, uint16_t> channel_ids_;  // per file, by channel topic
    std::map<std::string, RecordItem> latched_;    // last sample of each state channel
    uint64_t file_start_log_time_ = 0;
    uint64_t file_index_ = 0;
    uint64_t bytes_at_last_disk_check_ = 0;
    uint64_t bytes_closed_files_ = 0;
};

}  // namespace nirtrack::record
