#include "nirtrack/record/record_tools.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "nirtrack/common/cli.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/record/mcap.h"

namespace nirtrack::record {

namespace {

std::string human_bytes(uint64_t n) {
    char buf[32];
    if (n >= (1ull << 30))
        std::snprintf(buf, sizeof buf, "%.2f GiB", n / double(1ull << 30));
    else if (n >= (1ull << 20))
        std::snprintf(buf, sizeof buf, "%.2f MiB", n / double(1ull << 20));
    else if (n >= 1024)
        std::snprintf(buf, sizeof buf, "%.2f KiB", n / 1024.0);
    else
        std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(n));
    return buf;
}

struct ChannelCount {
    uint64_t messages = 0;
};

}  // namespace

int run_info(int argc, char** argv) {
    std::string path;
    bool json = false;
    ArgParser args(
        "nirtrack-record info",
        "Summarises an MCAP file: library, duration, message counts and rates per channel with their\n"
        "schemas, and chunk compression. A file without a summary (cut off) is read linearly instead\n"
        "and reported as such; `nirtrack-record recover` makes it indexed again.");
    args.positional("FILE", &path, "the MCAP file");
    args.flag("--json", &json, "print JSON instead of text");
    if (auto code = args.parse_or_exit(argc, argv)) return *code;

    auto src = open_file_source(path);
    if (!src) {
        std::cerr << "nirtrack-record info: " << src.message() << "\n";
        return 1;
    }
    auto summary = read_summary(*src.value());
    nlohmann::ordered_json out;
    out["file"] = path;
    out["size_bytes"] = src.value()->size();
    if (!summary) {
        // Linear scan: what a streaming reader (and recover) can still read.
        std::map<uint16_t, uint64_t> counts;
        uint64_t start = UINT64_MAX, end = 0;
        ScanCallbacks cb;
        cb.message = [&](const MessageView& m) {
            ++counts[m.channel_id];
            start = std::min(start, m.log_time);
            end = std::max(end, m.log_time);
            return true;
        };
        auto scan = scan_mcap(*src.value(), cb, true);
        if (!scan) {
            std::cerr << "nirtrack-record info: " << path << ": " << scan.message() << "\n";
            return 1;
        }
        out["indexed"] = false;
        out["why_not_indexed"] = summary.message();
        out["readable_messages"] = scan->messages;
        out["readable_chunks"] = scan->chunks;
        out["readable_bytes"] = scan->good_end;
        out["scan_stopped"] = scan->stopped_because;
        if (json) {
            nlohmann::ordered_json ch = nlohmann::ordered_json::array();
            for (const auto& [id, c] : scan->channels)
                ch.push_back({{"id", id}, {"topic", c.topic}, {"messages", counts[id]}});
            out["channels"] = ch;
            std::cout << out.dump(2) << "\n";
        } else {
            std::cout << "file:        " << path << " (" << human_bytes(src.value()->size()) << ")\n"
                      << "NOT INDEXED: " << summary.message() << "\n"
                      << "readable:    " << scan->messages << " messages in " << scan->chunks
                      << " complete chunks (" << human_bytes(scan->good_end) << ")\n"
                      << "scan ended:  " << scan->stopped_because << "\n"
                      << "channels:\n";
            for (const auto& [id, c] : scan->channels)
                std::printf("  (%u) %-34s %8llu msgs\n", id, c.topic.c_str(),
                            static_cast<unsigned long long>(counts[id]));
            std::cout << "run `nirtrack-record recover " << path << "` for an indexed copy\n";
        }
        return 1;
    }
    const Summary& s = summary.value();
    const Statistics st = s.statistics.value_or(Statistics{});
    const double duration_s = st.message_end_time > st.message_start_time
                                  ? (st.message_end_time - st.message_start_time) / 1e9
                                  : 0.0;
    struct Comp {
        uint64_t chunks = 0, compressed = 0, uncompressed = 0;
    };
    std::map<std::string, Comp> comp;
    for (const auto& ci : s.chunks) {
        Comp& c = comp[ci.compression.empty() ? "none" : ci.compression];
        ++c.chunks;
        c.compressed += ci.compressed_size;
        c.uncompressed += ci.uncompressed_size;
    }
    out["indexed"] = true;
    out["library"] = s.library;
    out["profile"] = s.profile;
    out["messages"] = st.message_count;
    out["chunks"] = st.chunk_count;
    out["start_ns"] = st.message_start_time;
    out["end_ns"] = st.message_end_time;
    out["duration_s"] = duration_s;
    nlohmann::ordered_json jc = nlohmann::ordered_json::object();
    for (const auto& [name, c] : comp)
        jc[name] = {
            {"chunks", c.chunks}, {"compressed_bytes", c.compressed}, {"uncompressed_bytes", c.uncompressed}};
    out["compression"] = jc;
    nlohmann::ordered_json ch = nlohmann::ordered_json::array();
    for (const auto& [id, c] : s.channels) {
        const auto it = st.channel_message_counts.find(id);
        const uint64_t n = it == st.channel_message_counts.end() ? 0 : it->second;
        const auto sc = s.schemas.find(c.schema_id);
        nlohmann::ordered_json e = {{"id", id},
                                    {"topic", c.topic},
                                    {"messages", n},
                                    {"rate_hz", duration_s > 0 ? n / duration_s : 0.0},
                                    {"schema", sc == s.schemas.end() ? "" : sc->second.name},
                                    {"encoding", c.message_encoding}};
        e["metadata"] = c.metadata;
        ch.push_back(e);
    }
    out["channels"] = ch;
    if (json) {
        std::cout << out.dump(2) << "\n";
        return 0;
    }
    std::cout << "file:        " << path << " (" << human_bytes(src.value()->size()) << ")\n"
              << "library:     " << s.library << "\n"
              << "profile:     " << (s.profile.empty() ? "(none)" : s.profile) << "\n"
              << "messages:    " << st.message_count << "\n";
    std::printf("duration:    %.3f s\n", duration_s);
    if (st.message_count)
        std::cout << "start:       " << format_utc(static_cast<int64_t>(st.message_start_time)) << "\n"
                  << "end:         " << format_utc(static_cast<int64_t>(st.message_end_time)) << "\n";
    std::cout << "compression:\n";
    for (const auto& [name, c] : comp) {
        std::printf("  %-5s %llu chunks, %s -> %s (%.0f %%)", name.c_str(),
                    static_cast<unsigned long long>(c.chunks), human_bytes(c.uncompressed).c_str(),
                    human_bytes(c.compressed).c_str(),
                    c.uncompressed ? 100.0 * c.compressed / c.uncompressed : 0.0);
        if (duration_s > 0)
            std::printf(", %s/s", human_bytes(static_cast<uint64_t>(c.compressed / duration_s)).c_str());
        std::printf("\n");
    }
    std::cout << "channels:\n";
    for (const auto& e : ch) {
        std::printf("  (%u) %-34s %8llu msgs %8.2f Hz  %s [%s]\n", e["id"].get<unsigned>(),
                    e["topic"].get<std::string>().c_str(),
                    static_cast<unsigned long long>(e["messages"].get<uint64_t>()),
                    e["rate_hz"].get<double>(), e["schema"].get<std::string>().c_str(),
                    e["encoding"].get<std::string>().c_str());
    }
    std::cout << "schemas:     " << s.schemas.size() << "\n";
    return 0;
}

int run_recover(int argc, char** argv) {
    std::string input, output, compression = "zstd";
    ArgParser args(
        "nirtrack-record recover",
        "Reads a cut-off or damaged MCAP file from its start, as far as its records are intact\n"
        "(every complete chunk with a good CRC), and writes what it read into a new, indexed file.\n"
        "The input is never modified.");
    args.positional("FILE", &input, "the damaged MCAP file");
    args.option("--out", &output, "FILE", "where to write (default: FILE with .recovered.mcap)");
    args.option("--compression", &compression, "KIND",
                "chunk compression of the output: zstd (default), lz4, none");
    if (auto code = args.parse_or_exit(argc, argv)) return *code;
    McapWriterOptions options;
    if (!parse_compression(compression, options.compression)) {
        std::cerr << "nirtrack-record recover: --compression: '" << compression
                  << "' is not lz4, zstd or none\n";
        return 2;
    }
    if (output.empty()) {
        std::filesystem::path p(input);
        output = (p.parent_path() / (p.stem().string() + ".recovered.mcap")).string();
    }
    options.library = "nirtrack-record recover";
    auto report = recover_mcap(input, output, options);
    if (!report) {
        std::cerr << "nirtrack-record recover: " << report.message() << "\n";
        return 1;
    }
    std::cout << "recovered " << report->messages << " messages (" << report->chunks << " chunks) from "
              << input << " into " << output << "\n";
    if (!report->stopped_because.empty())
        std::cout << "lost " << human_bytes(report->bytes_lost) << " at the end: " << report->stopped_because
                  << "\n";
    else
        std::cout << "the input was complete; nothing lost\n";
    return 0;
}

}  // namespace nirtrack::record
