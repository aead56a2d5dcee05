#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "nirtrack/common/cli.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/percentile.h"
#include "nirtrack/dds/service.h"

namespace nirtrack::dds {

namespace {
constexpr size_t kLatencyWindow = 1024;

std::string host_name() {
    char buffer[256] = {};
    if (gethostname(buffer, sizeof buffer - 1) != 0) return "unknown";
    return buffer;
}

template <class S>
void set_bounded(S& target, const std::string& value, size_t max) {
    target = value.size() > max ? value.substr(0, max) : value;
}
}  // namespace

StatusReporter::StatusReporter(Participant& participant, std::string service, const ServiceOptions& options)
    : participant_(participant), service_(std::move(service)), options_(options) {
    started_ns_ = realtime_ns();
    latencies_ns_.reserve(kLatencyWindow);
}

StatusReporter::~StatusReporter() {
    stop();
}

Status StatusReporter::start() {
    auto writer = Writer<msg::ServiceStatus>::create(participant_, "system/status", QosClass::kStatus);
    if (!writer) return writer.status();
    writer_ = std::move(writer.value());
    running_ = true;
    thread_ = std::thread([this] { run(); });
    return Status::ok();
}

void StatusReporter::stop() {
    if (!running_.exchange(false)) return;
    { std::lock_guard<std::mutex> lock(wake_mutex_); }
    wake_.notify_all();
    thread_.join();
    set_state(msg::SERVICE_STOPPING);
    msg::ServiceStatus final_status = snapshot();
    writer_->write(final_status);
    // Let reliable readers (nirtrack status, supervisors) get the goodbye.
    writer_->wait_for_acknowledgments(std::chrono::milliseconds(500));
}

void StatusReporter::run() {
    const auto period = std::chrono::milliseconds(options_.status_period_ms);
    while (running_) {
        msg::ServiceStatus s = snapshot();
        writer_->write(s);
        std::unique_lock<std::mutex> lock(wake_mutex_);
        wake_.wait_for(lock, period, [this] { return !running_.load(); });
    }
}

void StatusReporter::set_state(msg::ServiceState state) {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = state;
}

void StatusReporter::report_error(const std::string& message, msg::ServiceState state) {
    std::lock_guard<std::mutex> lock(mutex_);
    last_error_ = message;
    last_error_ns_ = realtime_ns();
    if (state > state_) state_ = state;
}

void StatusReporter::add_count(const std::string& name, uint64_t delta) {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_[name] += delta;
}

void StatusReporter::clear_error(const std::string& message) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (last_error_ == message) {
        last_error_.clear();
        last_error_ns_ = 0;
    }
}

void StatusReporter::set_count(const std::string& name, uint64_t value) {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_[name] = value;
}

void StatusReporter::record_latency_ns(int64_t latency_ns) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (latencies_ns_.size() < kLatencyWindow) {
        latencies_ns_.push_back(latency_ns);
    } else {
        latencies_ns_[latency_next_] = latency_ns;
        latency_next_ = (latency_next_ + 1) % kLatencyWindow;
    }
}

msg::ServiceStatus StatusReporter::snapshot() {
    msg::ServiceStatus s;
    const int64_t now = realtime_ns();
    s.header().stamp_ns(now);
    s.header().frame_id("");
    s.instance(options_.instance.substr(0, 64));
    s.service(service_.substr(0, 32));
    s.host(host_name().substr(0, 64));
    s.pid(static_cast<uint32_t>(getpid()));
    s.version(version_number());
    s.started_ns(started_ns_);

    uint64_t incompatible = 0, deadline = 0, liveliness = 0, rejected = 0, write_failures = 0;
    for (Endpoint* e : participant_.endpoints()) {
        if (e == writer_.get()) continue;  // our own status writer is not news
        const EndpointStats& st = e->stats();
        const uint64_t count = st.samples.load();
        msg::StreamStat stream;
        std::string topic = e->topic();
        if (topic.rfind(kTopicPrefix, 0) == 0) topic = topic.substr(kTopicPrefix.size());
        set_bounded(stream.topic(), topic, 64);
        stream.count(count);
        stream.lost(st.lost.load());
        {
            std::lock_guard<std::mutex> lock(mutex_);
            RateMemory& r = rates_[e];
            if (r.at_ns != 0 && now > r.at_ns) {
                r.rate_hz = static_cast<double>(count - r.count) * 1e9 / static_cast<double>(now - r.at_ns);
            }
            r.count = count;
            r.at_ns = now;
            stream.rate_hz(r.rate_hz);
        }
        auto& list = e->is_writer() ? s.outputs() : s.inputs();
        if (list.size() < 32) list.push_back(stream);
        incompatible += st.incompatible_qos.load();
        deadline += st.deadline_missed.load();
        liveliness += st.liveliness_lost.load();
        rejected += st.rejected.load();
        write_failures += st.write_failures.load();
    }

    std::lock_guard<std::mutex> lock(mutex_);
    s.state(state_);
    auto add_counter = [&](const std::string& name, uint64_t value) {
        if (s.counters().size() >= 48) return;
        msg::Counter c;
        set_bounded(c.name(), name, 48);
        c.value(value);
        s.counters().push_back(c);
    };
    add_counter("dds.incompatible_qos", incompatible);
    add_counter("dds.deadline_missed", deadline);
    add_counter("dds.liveliness_lost", liveliness);
    add_counter("dds.samples_rejected", rejected);
    add_counter("dds.write_failures", write_failures);
    for (const auto& [name, value] : counters_) add_counter(name, value);

    if (latencies_ns_.empty()) {
        s.latency_p50_ms(std::nan(""));
        s.latency_p99_ms(std::nan(""));
    } else {
        std::vector<int64_t> sorted = latencies_ns_;
        s.latency_p50_ms(static_cast<double>(percentile_in_place(sorted, 0.50)) / 1e6);
        s.latency_p99_ms(static_cast<double>(percentile_in_place(sorted, 0.99)) / 1e6);
    }
    set_bounded(s.last_error(), last_error_, 256);
    s.last_error_ns(last_error_ns_);
    return s;
}

}  // namespace nirtrack::dds
