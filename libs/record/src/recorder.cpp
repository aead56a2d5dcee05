#include "nirtrack/record/recorder.h"

#include <sys/statvfs.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>

namespace nirtrack::record {

namespace {

uint64_t items_bytes(const std::vector<RecordItem>& items) {
    uint64_t n = 0;
    for (const auto& i : items) n += i.payload.size() + 64;
    return n;
}

std::string mb(uint64_t bytes) {
    return std::to_string(bytes >> 20) + " MB";
}

}  // namespace

Recorder::Recorder(RecorderOptions options) : options_(std::move(options)) {}

Recorder::~Recorder() {
    (void)stop();
}

Status Recorder::start() {
    std::error_code ec;
    dir_ = options_.file.empty() ? options_.directory
                                 : std::filesystem::absolute(options_.file).parent_path().string();
    std::filesystem::create_directories(dir_, ec);
    if (ec) return Status::error(dir_ + ": cannot create the recording directory: " + ec.message());
    Status s = check_disk();
    if (!s) return s;
    s = open_next_file(0);
    if (!s) return s;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        accepting_ = true;
        stopping_ = false;
    }
    thread_ = std::thread([this] { run(); });
    return Status::ok();
}

bool Recorder::submit(std::vector<RecordItem>& items) {
    if (items.empty()) return true;
    const uint64_t bytes = items_bytes(items);
    {
        std::lock_guard<std::mutex> lock(mutex_);
        const std::string& topic = items.front().channel->dds_topic;
        if (!accepting_) {
            ++stats_.dropped_stopped;
            ++stats_.dropped_by_topic[topic];
            return false;
        }
        if (stats_.queue_bytes + bytes > options_.queue_bytes && !queue_.empty()) {
            ++stats_.dropped_queue_full;
            ++stats_.dropped_by_topic[topic];
            return false;
        }
        stats_.queue_bytes += bytes;
        stats_.queue_peak_bytes = std::max(stats_.queue_peak_bytes, stats_.queue_bytes);
        queue_.push_back(std::move(items));
    }
    items.clear();
    wake_.notify_one();
    return true;
}

Status Recorder::stop() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        accepting_ = false;
        stopping_ = true;
    }
    wake_.notify_one();
    if (thread_.joinable()) thread_.join();
    Status s = writer_.is_open() ? writer_.close() : Status::ok();
    std::lock_guard<std::mutex> lock(mutex_);
    if (!s) {
        stats_.failed = true;
        stats_.error = s.message();
    }
    return s;
}

RecorderStats Recorder::stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    RecorderStats out = stats_;
    return out;
}

void Recorder::fail(const std::string& message) {
    if (writer_.is_open()) {
        Status s = writer_.close();  // the summary makes what was written a valid, indexed file
        (void)s;
    }
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.failed = true;
        stats_.error = message;
        accepting_ = false;
        for (const auto& batch : queue_) {
            ++stats_.dropped_stopped;
            if (!batch.empty()) ++stats_.dropped_by_topic[batch.front().channel->dds_topic];
        }
        queue_.clear();
        stats_.queue_bytes = 0;
    }
    if (on_error) on_error(message);
}

void Recorder::run() {
    while (true) {
        std::vector<RecordItem> batch;
        {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
            if (queue_.empty()) return;  // stopping and drained
            batch = std::move(queue_.front());
            queue_.pop_front();
            stats_.queue_bytes -= std::min(stats_.queue_bytes, items_bytes(batch));
        }
        if (!writer_.is_open()) continue;  // failed earlier: already counted
        for (const RecordItem& item : batch) {
            Status s = write_item(item);
            if (!s) {
                fail(s.message());
                break;
            }
        }
    }
}

std::string Recorder::next_path() {
    const uint64_t index = file_index_++;
    char suffix[16];
    std::snprintf(suffix, sizeof suffix, "-%03llu", static_cast<unsigned long long>(index));
    if (!options_.file.empty()) {
        if (index == 0) return options_.file;
        std::filesystem::path p(options_.file);
        const std::string ext = p.has_extension() ? p.extension().string() : ".mcap";
        return (p.parent_path() / (p.stem().string() + suffix + ext)).string();
    }
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    localtime_r(&now, &tm);
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
    return (std::filesystem::path(dir_) / (options_.prefix + "-" + stamp + suffix + ".mcap")).string();
}

Status Recorder::open_next_file(uint64_t log_time) {
    if (writer_.is_open()) {
        bytes_closed_files_ += writer_.bytes_written();
        Status s = writer_.close();
        if (!s) return s;
    }
    std::string path = next_path();
    for (int tries = 0; std::filesystem::exists(path) && tries < 1000; ++tries) path = next_path();
    Status s = writer_.open(path, options_.mcap);
    if (!s) return s;
    schema_ids_.clear();
    channel_ids_.clear();
    file_start_log_time_ = log_time;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.current_file = path;
        stats_.files.push_back(path);
    }
    // State topics first, so that every file can be replayed on its own.
    for (const auto& [topic, item] : latched_) {
        s = write_item(item);
        if (!s) return s;
    }
    return Status::ok();
}

Status Recorder::check_disk() {
    struct statvfs st {};
    if (::statvfs(dir_.c_str(), &st) != 0)
        return Status::error(dir_ + ": cannot query free space: " + std::strerror(errno));
    const uint64_t free_bytes = static_cast<uint64_t>(st.f_bavail) * st.f_frsize;
    if (free_bytes < options_.min_free_bytes)
        return Status::error("disk nearly full: " + mb(free_bytes) + " free in " + dir_ +
                             ", below record.min_free_mb (" + mb(options_.min_free_bytes) +
                             "); recording stopped");
    return Status::ok();
}

Status Recorder::write_item(const RecordItem& item) {
    const ChannelInfo& ch = *item.channel;
    if (writer_.is_open()) {
        const bool split_size = options_.split_bytes && writer_.bytes_written() >= options_.split_bytes;
        const bool split_time =
            options_.split_ns && writer_.message_count() > 0 &&
            item.log_time >= file_start_log_time_ + static_cast<uint64_t>(options_.split_ns);
        if (split_size || split_time) {
            Status s = open_next_file(item.log_time);
            if (!s) return s;
        }
    }
    if (writer_.message_count() == 0 && file_start_log_time_ == 0) file_start_log_time_ = item.log_time;
    const uint64_t total = bytes_closed_files_ + writer_.bytes_written();
    if (total - bytes_at_last_disk_check_ >= (16u << 20)) {
        bytes_at_last_disk_check_ = total;
        Status s = check_disk();
        if (!s) return s;
    }
    auto cit = channel_ids_.find(ch.topic);
    if (cit == channel_ids_.end()) {
        auto sit = schema_ids_.find(ch.schema_name);
        if (sit == schema_ids_.end()) {
            const std::string& data = file_descriptor_set(ch.schema_name);
            if (data.empty()) return Status::error("no compiled-in schema " + ch.schema_name);
            auto id = writer_.add_schema(ch.schema_name, "protobuf", data);
            if (!id) return id.status();
            sit = schema_ids_.emplace(ch.schema_name, id.value()).first;
        }
        auto id = writer_.add_channel(sit->second, ch.topic, "protobuf", ch.metadata);
        if (!id) return id.status();
        cit = channel_ids_.emplace(ch.topic, id.value()).first;
    }
    Status s = writer_.write(cit->second, item.sequence, item.log_time, item.publish_time,
                             item.payload.data(), item.payload.size());
    if (!s) return s;
    if (ch.latched) latched_[ch.topic] = item;
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.messages_written;
    stats_.bytes_written = bytes_closed_files_ + writer_.bytes_written();
    return Status::ok();
}

}  // namespace nirtrack::record
