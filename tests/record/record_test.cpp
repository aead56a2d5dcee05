// The recorder's plain library: MCAP writing and reading (every compression,
// filters, truncation, corruption, hostile lengths), recovery, the protobuf
// twins of every IDL type (round trip, decoding by name after the schema
// changed), the image meta/payload split, the recorder's rotation, latched
// state, queue bound and disk guard, and the player's selection and pacing.
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "nirtrack/dds/message_json.h"
#include "nirtrack/record/mcap.h"
#include "nirtrack/record/message_codec.h"
#include "nirtrack/record/player.h"
#include "nirtrack/record/proto_codec.h"
#include "nirtrack/record/recorder.h"

namespace fs = std::filesystem;
using namespace nirtrack;
using namespace nirtrack::record;

namespace {

class TempDir {
public:
    TempDir() {
        char tmpl[] = "/tmp/nirtrack-record-test-XXXXXX";
        path_ = mkdtemp(tmpl);
    }
    ~TempDir() { fs::remove_all(path_); }
    std::string file(const std::string& name) const { return (fs::path(path_) / name).string(); }
    const std::string& path() const { return path_; }

private:
    std::string path_;
};

std::vector<uint8_t> read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_all(const std::string& path, const std::vector<uint8_t>& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

struct Written {
    uint16_t channel;
    uint64_t log_time;
    std::string data;
};

// A file of `n` messages on two channels; payloads are distinct and partly random.
std::vector<Written> write_test_file(const std::string& path, Compression c, int n,
                                     uint64_t chunk_size = 4096) {
    McapWriter w;
    McapWriterOptions o;
    o.compression = c;
    o.chunk_size = chunk_size;
    EXPECT_TRUE(w.open(path, o));
    const uint16_t s1 = w.add_schema("test.A", "protobuf", "descA").value();
    const uint16_t c1 = w.add_channel(s1, "a", "protobuf", {{"k", "v"}}).value();
    const uint16_t c2 = w.add_channel(s1, "b", "protobuf", {}).value();
    std::mt19937 rng(7);
    std::vector<Written> out;
    for (int i = 0; i < n; ++i) {
        std::string data = "message " + std::to_string(i) + " ";
        for (int k = 0; k < 100 + i % 50; ++k) data.push_back(static_cast<char>(rng() % 7 + 'a'));
        const uint16_t ch = i % 3 == 0 ? c2 : c1;
        const uint64_t t = 1000 + 10 * static_cast<uint64_t>(i);
        EXPECT_TRUE(w.write(ch, static_cast<uint32_t>(i), t, t - 1, data.data(), data.size()));
        out.push_back({ch, t, data});
    }
    EXPECT_TRUE(w.close());
    return out;
}

}  // namespace

// ---------------------------------------------------------------- MCAP

class McapRoundTrip : public ::testing::TestWithParam<Compression> {};

TEST_P(McapRoundTrip, IndexedAndLinearReadsGiveEveryMessage) {
    TempDir dir;
    const std::string path = dir.file("t.mcap");
    const auto written = write_test_file(path, GetParam(), 200);
    auto src = open_file_source(path);
    ASSERT_TRUE(src) << src.message();
    auto summary = read_summary(*src.value());
    ASSERT_TRUE(summary) << summary.message();
    EXPECT_EQ(summary->library, "nirtrack-record");
    ASSERT_EQ(summary->schemas.size(), 1u);
    EXPECT_EQ(summary->schemas.at(1).data, "descA");
    ASSERT_EQ(summary->channels.size(), 2u);
    EXPECT_EQ(summary->channels.at(1).metadata.at("k"), "v");
    ASSERT_TRUE(summary->statistics);
    EXPECT_EQ(summary->statistics->message_count, 200u);
    EXPECT_EQ(summary->statistics->message_start_time, 1000u);
    EXPECT_EQ(summary->statistics->message_end_time, 1000u + 10 * 199);
    EXPECT_GT(summary->chunks.size(), 3u);  // small chunks: many
    EXPECT_EQ(summary->statistics->chunk_count, summary->chunks.size());
    for (const auto& ci : summary->chunks) EXPECT_EQ(ci.compression, compression_name(GetParam()));

    std::vector<Written> read;
    Status s = read_messages(*src.value(), *summary, {}, [&](const MessageView& m) {
        read.push_back(
            {m.channel_id, m.log_time, std::string(reinterpret_cast<const char*>(m.data), m.size)});
        EXPECT_EQ(m.publish_time, m.log_time - 1);
        return true;
    });
    ASSERT_TRUE(s) << s.message();
    ASSERT_EQ(read.size(), written.size());
    for (size_t i = 0; i < read.size(); ++i) {
        EXPECT_EQ(read[i].data, written[i].data);
        EXPECT_EQ(read[i].channel, written[i].channel);
    }

    uint64_t linear = 0;
    ScanCallbacks cb;
    cb.message = [&](const MessageView& m) {
        EXPECT_EQ(std::string(reinterpret_cast<const char*>(m.data), m.size), written[linear].data);
        ++linear;
        return true;
    };
    auto scan = scan_mcap(*src.value(), cb);
    ASSERT_TRUE(scan) << scan.message();
    EXPECT_TRUE(scan->complete) << scan->stopped_because;
    EXPECT_EQ(linear, 200u);
    EXPECT_EQ(scan->good_end, src.value()->size());
}

INSTANTIATE_TEST_SUITE_P(Compressions, McapRoundTrip,
                         ::testing::Values(Compression::kNone, Compression::kLz4, Compression::kZstd));

TEST(Mcap, FiltersByTimeAndChannel) {
    TempDir dir;
    const std::string path = dir.file("t.mcap");
    write_test_file(path, Compression::kLz4, 100);
    auto src = open_file_source(path);
    auto summary = read_summary(*src.value());
    ASSERT_TRUE(summary);
    ReadOptions o;
    o.start_time = 1200;
    o.end_time = 1500;
    o.channels = {2};  // "b": every third message
    std::vector<uint64_t> times;
    ASSERT_TRUE(read_messages(*src.value(), *summary, o, [&](const MessageView& m) {
        EXPECT_EQ(m.channel_id, 2);
        times.push_back(m.log_time);
        return true;
    }));
    std::vector<uint64_t> want;
    for (int i = 0; i < 100; ++i) {
        const uint64_t t = 1000 + 10 * static_cast<uint64_t>(i);
        if (i % 3 == 0 && t >= 1200 && t <= 1500) want.push_back(t);
    }
    EXPECT_EQ(times, want);
}

TEST(Mcap, RefusesToOverwriteAFile) {
    TempDir dir;
    const std::string path = dir.file("t.mcap");
    write_test_file(path, Compression::kNone, 3);
    McapWriter w;
    Status s = w.open(path, {});
    ASSERT_FALSE(s);
    EXPECT_NE(s.message().find("cannot create"), std::string::npos) << s.message();
}

TEST(Mcap, CutAnywhereStillReadsEveryCompleteChunkAndRecovers) {
    TempDir dir;
    const std::string path = dir.file("t.mcap");
    const auto written = write_test_file(path, Compression::kLz4, 120, 2048);
    const auto bytes = read_all(path);
    uint64_t last_count = 0;
    int cuts = 0;
    for (size_t cut = 8; cut < bytes.size(); cut += 97) {
        std::vector<uint8_t> part(bytes.begin(), bytes.begin() + static_cast<long>(cut));
        auto src = memory_source(part.data(), part.size());
        EXPECT_FALSE(read_summary(*src));  // no footer: never taken for an indexed file
        uint64_t n = 0;
        ScanCallbacks cb;
        cb.message = [&](const MessageView& m) {
            EXPECT_EQ(std::string(reinterpret_cast<const char*>(m.data), m.size),
                      written[n].data);  // a prefix, in order
            ++n;
            return true;
        };
        auto scan = scan_mcap(*src, cb);
        if (cut < 8 + 9) {
            EXPECT_FALSE(scan);
            continue;
        }
        ASSERT_TRUE(scan) << scan.message();
        EXPECT_FALSE(scan->complete);
        EXPECT_FALSE(scan->stopped_because.empty());
        EXPECT_GE(n, last_count);  // more file, never fewer messages
        last_count = n;
        if (++cuts % 10 == 0) {  // recover a few of them to files that read back indexed
            const std::string in = dir.file("cut" + std::to_string(cut) + ".mcap");
            const std::string out = dir.file("cut" + std::to_string(cut) + ".recovered.mcap");
            write_all(in, part);
            auto report = recover_mcap(in, out, {});
            ASSERT_TRUE(report) << report.message();
            EXPECT_EQ(report->messages, n);
            EXPECT_EQ(report->bytes_lost, part.size() - scan->good_end);
            auto rsrc = open_file_source(out);
            auto rsum = read_summary(*rsrc.value());
            ASSERT_TRUE(rsum) << rsum.message();
            EXPECT_EQ(rsum->statistics->message_count, n);
            EXPECT_EQ(rsum->channels.size(), 2u);
        }
    }
    EXPECT_GT(last_count, 100u);
}

TEST(Mcap, CorruptChunkIsDetectedByItsCrc) {
    TempDir dir;
    const std::string path = dir.file("t.mcap");
    write_test_file(path, Compression::kNone, 50, 1 << 20);  // one uncompressed chunk
    auto bytes = read_all(path);
    auto src0 = memory_source(bytes.data(), bytes.size());
    auto summary = read_summary(*src0);
    ASSERT_TRUE(summary);
    ASSERT_EQ(summary->chunks.size(), 1u);
    const uint64_t at = summary->chunks[0].chunk_start_offset + summary->chunks[0].chunk_length / 2;
    bytes[at] ^= 0x5a;  // inside the message data: lengths stay valid
    auto src = memory_source(bytes.data(), bytes.size());
    Status s = read_messages(*src, *summary, {}, [](const MessageView&) { return true; });
    ASSERT_FALSE(s);
    EXPECT_NE(s.message().find("CRC"), std::string::npos) << s.message();
    auto scan = scan_mcap(*src, {});
    ASSERT_TRUE(scan);
    EXPECT_FALSE(scan->complete);
    EXPECT_NE(scan->stopped_because.find("CRC"), std::string::npos) << scan->stopped_because;
    EXPECT_EQ(scan->messages, 0u);
}

TEST(Mcap, DataSectionCrcCoversWhatChunkCrcsDoNot) {
    TempDir dir;
    const std::string path = dir.file("t.mcap");
    write_test_file(path, Compression::kLz4, 30);
    auto bytes = read_all(path);
    {
        auto src = memory_source(bytes.data(), bytes.size());
        auto scan = scan_mcap(*src, {});
        ASSERT_TRUE(scan);
        EXPECT_TRUE(scan->complete) << scan->stopped_because;
    }
    auto src0 = memory_source(bytes.data(), bytes.size());
    auto summary = read_summary(*src0);
    ASSERT_TRUE(summary);
    const uint64_t index_at = summary->chunks[0].message_index_offsets.begin()->second;
    bytes[index_at + 9 + 2 + 4 + 3] ^= 0x40;  // a timestamp inside a MessageIndex: outside every chunk CRC
    auto src = memory_source(bytes.data(), bytes.size());
    auto scan = scan_mcap(*src, {});
    ASSERT_TRUE(scan);
    EXPECT_FALSE(scan->complete);
    EXPECT_NE(scan->stopped_because.find("data section CRC"), std::string::npos) << scan->stopped_because;
}

TEST(Mcap, SummaryCrcIsChecked) {
    TempDir dir;
    const std::string path = dir.file("t.mcap");
    write_test_file(path, Compression::kLz4, 20);
    auto bytes = read_all(path);
    bytes[bytes.size() - 8 - 29 - 10] ^= 1;  // inside the summary offsets
    auto src = memory_source(bytes.data(), bytes.size());
    auto summary = read_summary(*src);
    ASSERT_FALSE(summary);
    EXPECT_NE(summary.message().find("summary CRC"), std::string::npos) << summary.message();
}

TEST(Mcap, HostileInputGivesErrorsNotCrashes) {
    // Not MCAP at all.
    const std::string text = "this is not an MCAP file at all, just some text";
    auto src = memory_source(reinterpret_cast<const uint8_t*>(text.data()), text.size());
    auto scan = scan_mcap(*src, {});
    ASSERT_FALSE(scan);
    EXPECT_NE(scan.message().find("magic"), std::string::npos) << scan.message();
    EXPECT_FALSE(read_summary(*src));

    // A record that claims 2^63 bytes.
    std::vector<uint8_t> f(kMcapMagic, kMcapMagic + 8);
    const uint8_t header[] = {0x01, 8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    f.insert(f.end(), header, header + sizeof header);
    const uint8_t huge[] = {0x06, 0, 0, 0, 0, 0, 0, 0, 0x80};
    f.insert(f.end(), huge, huge + sizeof huge);
    auto src2 = memory_source(f.data(), f.size());
    auto scan2 = scan_mcap(*src2, {});
    ASSERT_TRUE(scan2);
    EXPECT_FALSE(scan2->complete);
    EXPECT_NE(scan2->stopped_because.find("cut off"), std::string::npos) << scan2->stopped_because;

    // A chunk that declares a terabyte uncompressed.
    std::vector<uint8_t> g(f.begin(), f.begin() + 8 + 17);
    std::string body;
    auto put = [&](uint64_t v, int n) {
        for (int i = 0; i < n; ++i) body.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
    };
    put(0, 8);
    put(0, 8);
    put(1ull << 40, 8);
    put(0, 4);
    put(3, 4);
    body += "lz4";
    put(4, 8);
    body += "abcd";
    g.push_back(0x06);
    for (int i = 0; i < 8; ++i) g.push_back(static_cast<uint8_t>((body.size() >> (8 * i)) & 0xff));
    g.insert(g.end(), body.begin(), body.end());
    auto src3 = memory_source(g.data(), g.size());
    auto scan3 = scan_mcap(*src3, {});
    ASSERT_TRUE(scan3);
    EXPECT_NE(scan3->stopped_because.find("over the limit"), std::string::npos) << scan3->stopped_because;
}

// ---------------------------------------------------------------- protobuf twins

namespace {

// Fills every field with a distinct value (numbers count up, two elements per
// sequence, the second enum value), so a round trip that drops or swaps a
// field shows.
struct Filler {
    int next = 1;
    template <class F>
    void field(const char*, F& v) {
        fill(v);
    }
    template <class T>
    void fill(T& v) {
        if constexpr (std::is_same_v<T, bool>) {
            v = (next++ % 2) == 0;
        } else if constexpr (std::is_enum_v<T>) {
            v = static_cast<T>(1);
        } else if constexpr (std::is_floating_point_v<T>) {
            v = static_cast<T>(next++) + static_cast<T>(0.25);
        } else if constexpr (std::is_arithmetic_v<T>) {
            v = static_cast<T>(next++);
        } else if constexpr (std::is_same_v<T, std::string>) {
            v = "s" + std::to_string(next++);
        } else if constexpr (codec_detail::IsFixedString<T>::value) {
            v = "f" + std::to_string(next++);
        } else if constexpr (codec_detail::IsVector<T>::value) {
            v.resize(2);
            for (auto& e : v) fill(e);
        } else if constexpr (codec_detail::IsArray<T>::value) {
            for (auto& e : v) fill(e);
        } else {
            reflect_mutable(v, *this);
        }
    }
};

template <class T>
std::string json_of(const T& sample) {
    return dds::Json(dds::detail::encode(sample, dds::JsonOptions{0})).dump();
}

std::unique_ptr<google::protobuf::Message> generated(const std::string& name) {
    const auto* d = google::protobuf::DescriptorPool::generated_pool()->FindMessageTypeByName(name);
    if (!d) return nullptr;
    return std::unique_ptr<google::protobuf::Message>(
        google::protobuf::MessageFactory::generated_factory()->GetPrototype(d)->New());
}

template <class T>
void expect_round_trip(const char* name) {
    T sample;
    Filler f;
    f.fill(sample);
    (void)file_descriptor_set("nirtrack.pb.Header");  // links the generated descriptors
    auto pb = generated(std::string("nirtrack.pb.") + name);
    ASSERT_TRUE(pb) << name;
    to_proto(sample, *pb);
    const std::string wire = pb->SerializeAsString();
    auto back_pb = generated(std::string("nirtrack.pb.") + name);
    ASSERT_TRUE(back_pb->ParseFromString(wire));
    T back;
    DecodeIssues issues;
    from_proto(*back_pb, back, issues);
    EXPECT_TRUE(issues.clean()) << name << ": missing " << issues.missing_fields << ", mismatched "
                                << issues.type_mismatches << ", truncated " << issues.truncated;
    EXPECT_EQ(json_of(back), json_of(sample)) << name;
}

}  // namespace

TEST(ProtoTwins, EveryIdlTypeRoundTripsExactly) {
#define NIRTRACK_TEST_ROUND_TRIP(scope, Name) expect_round_trip<scope::Name>(#Name);
    NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_TEST_ROUND_TRIP)
#undef NIRTRACK_TEST_ROUND_TRIP
}

TEST(ProtoTwins, DecodingIsByNameSoAChangedSchemaStillReads) {
    // A "newer" Header: fields renumbered and one added; an "older" one lacks frame_id.
    google::protobuf::FileDescriptorProto file;
    file.set_name("evolved.proto");
    file.set_package("evolved");
    file.set_syntax("proto3");
    auto* m = file.add_message_type();
    m->set_name("Header");
    auto add = [&](const char* name, int number, google::protobuf::FieldDescriptorProto::Type type) {
        auto* f = m->add_field();
        f->set_name(name);
        f->set_number(number);
        f->set_type(type);
        f->set_label(google::protobuf::FieldDescriptorProto::LABEL_OPTIONAL);
    };
    add("extra", 1, google::protobuf::FieldDescriptorProto::TYPE_STRING);
    add("seq", 7, google::protobuf::FieldDescriptorProto::TYPE_UINT64);
    add("stamp_ns", 9, google::protobuf::FieldDescriptorProto::TYPE_INT64);
    google::protobuf::DescriptorPool pool;
    const auto* fd = pool.BuildFile(file);
    ASSERT_NE(fd, nullptr);
    google::protobuf::DynamicMessageFactory factory(&pool);
    std::unique_ptr<google::protobuf::Message> newer(factory.GetPrototype(fd->message_type(0))->New());
    const auto* r = newer->GetReflection();
    r->SetString(newer.get(), fd->message_type(0)->FindFieldByName("extra"), "x");
    r->SetUInt64(newer.get(), fd->message_type(0)->FindFieldByName("seq"), 42);
    r->SetInt64(newer.get(), fd->message_type(0)->FindFieldByName("stamp_ns"), -5);
    msg::Header h;
    DecodeIssues issues;
    from_proto(*newer, h, issues);
    EXPECT_EQ(h.seq(), 42u);
    EXPECT_EQ(h.stamp_ns(), -5);
    EXPECT_EQ(h.frame_id().to_string(), "");
    EXPECT_EQ(issues.missing_fields, 1u);  // frame_id
    EXPECT_EQ(issues.type_mismatches, 0u);
}

TEST(ProtoTwins, OverlongStringsAreTruncatedAndCounted) {
    auto pb = generated("nirtrack.pb.Header");
    pb->GetReflection()->SetString(pb.get(), pb->GetDescriptor()->FindFieldByName("frame_id"),
                                   std::string(100, 'x'));
    msg::Header h;
    DecodeIssues issues;
    from_proto(*pb, h, issues);
    EXPECT_EQ(h.frame_id().to_string(), std::string(64, 'x'));
    EXPECT_EQ(issues.truncated, 1u);
}

// ---------------------------------------------------------------- channels

namespace {

msg::Image test_image(int64_t stamp, uint64_t seq) {
    msg::Image im;
    im.header().stamp_ns(stamp);
    im.header().seq(seq);
    im.header().frame_id("nir");
    im.camera("nir");
    im.width_px(4);
    im.height_px(3);
    im.step_bytes(5);
    im.encoding("mono8");
    im.exposure_us(1234.5);
    im.gain(7);
    im.device_stamp_ns(stamp - 10);
    im.data().resize(15);
    for (size_t i = 0; i < 15; ++i) im.data()[i] = static_cast<uint8_t>(i * 11);
    return im;
}

struct FileParts {
    Summary summary;
    std::vector<std::pair<MessageView, std::string>> messages;  // with owned data
};

}  // namespace

TEST(Channels, ImagesAreARawImagePlusMetaAndJoinBackExactly) {
    SampleEncoder enc;
    std::vector<RecordItem> items;
    const msg::Image im = test_image(1'700'000'000'123'456'789, 17);
    enc.encode("nir/image", "stream", false, im, 99, items);
    ASSERT_EQ(items.size(), 2u);
    EXPECT_EQ(items[0].channel->topic, "nir/image/meta");
    EXPECT_EQ(items[0].channel->metadata.at(kMetaRole), "meta");
    EXPECT_EQ(items[1].channel->topic, "nir/image");
    EXPECT_EQ(items[1].channel->schema_name, "foxglove.RawImage");
    EXPECT_EQ(items[1].publish_time, 1'700'000'000'123'456'789u);
    EXPECT_EQ(items[1].log_time, 99u);
    EXPECT_EQ(items[1].sequence, 17u);
    EXPECT_LT(items[0].payload.size(), 100u);  // no pixels in the meta

    // Through a real file and the decoder.
    TempDir dir;
    RecorderOptions ro;
    ro.file = dir.file("img.mcap");
    ro.min_free_bytes = 0;
    {
        Recorder rec(ro);
        ASSERT_TRUE(rec.start());
        ASSERT_TRUE(rec.submit(items));
        ASSERT_TRUE(rec.stop());
    }
    Player player;
    ASSERT_TRUE(player.open(ro.file));
    ASSERT_EQ(player.topics().size(), 1u);
    EXPECT_EQ(player.topics()[0].dds_topic, "nir/image");
    std::vector<msg::Image> got;
    auto stats = player.play(
        {}, [&](const DecodedSample& d, uint64_t) { got.push_back(std::get<msg::Image>(d.sample)); },
        [](const PlayTime&) { return true; });
    ASSERT_TRUE(stats) << stats.message();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(json_of(got[0]), json_of(im));
}

TEST(Channels, ViewsAreInMetresForFoxglove) {
    SampleEncoder enc;
    std::vector<RecordItem> items;
    msg::MarkerArray ma;
    ma.header().stamp_ns(5);
    ma.header().frame_id("nir");
    msg::Marker m;
    m.id(3);
    m.depth_source(msg::DEPTH_FULL_3D);
    m.position_nir_mm(msg::Vector3());
    m.position_nir_mm().x(10);
    m.position_nir_mm().z(200);
    ma.markers().push_back(m);
    msg::Marker hidden = m;
    hidden.depth_source(msg::DEPTH_NONE);  // no 3D: not a pose
    ma.markers().push_back(hidden);
    enc.encode("tracking/markers", "telemetry", false, ma, 1, items);
    ASSERT_EQ(items.size(), 2u);
    EXPECT_EQ(items[1].channel->topic, "tracking/markers/foxglove");
    EXPECT_EQ(items[1].channel->metadata.at(kMetaRole), "view");
    EXPECT_EQ(items[1].channel->metadata.at(kMetaUnits), "m");
    auto pif = generated("foxglove.PosesInFrame");
    ASSERT_TRUE(pif->ParseFromString(items[1].payload));
    EXPECT_NE(pif->DebugString().find("x: 0.01"), std::string::npos) << pif->DebugString();
    EXPECT_NE(pif->DebugString().find("z: 0.2"), std::string::npos) << pif->DebugString();
    EXPECT_EQ(pif->GetReflection()->FieldSize(*pif, pif->GetDescriptor()->FindFieldByName("poses")), 1);

    EncoderOptions no_views;
    no_views.foxglove_views = false;
    SampleEncoder plain(no_views);
    items.clear();
    plain.encode("tracking/markers", "telemetry", false, ma, 1, items);
    EXPECT_EQ(items.size(), 1u);
}

TEST(Channels, SchemasAreFileDescriptorSetsWithTheirImports) {
    google::protobuf::FileDescriptorSet set;
    ASSERT_TRUE(set.ParseFromString(file_descriptor_set("foxglove.PointCloud")));
    std::vector<std::string> names;
    for (const auto& f : set.file()) names.push_back(f.name());
    // dependencies first, the file itself last
    ASSERT_GE(names.size(), 5u);
    EXPECT_EQ(names.back(), "foxglove/PointCloud.proto");
    EXPECT_NE(std::find(names.begin(), names.end(), "google/protobuf/timestamp.proto"), names.end());
    EXPECT_TRUE(file_descriptor_set("no.such.Type").empty());
}

// ---------------------------------------------------------------- recorder

TEST(Recorder, SplitsBySizeAndEveryFileStartsWithTheState) {
    TempDir dir;
    RecorderOptions ro;
    ro.directory = dir.path();
    ro.prefix = "split";
    ro.split_bytes = 200 << 10;
    ro.mcap.chunk_size = 32 << 10;
    ro.min_free_bytes = 0;
    SampleEncoder enc;
    Recorder rec(ro);
    ASSERT_TRUE(rec.start());
    std::vector<RecordItem> items;
    msg::PlenopticDescription desc;
    desc.camera("plen");
    enc.encode("plenoptic/description", "state", true, desc, 1, items);
    ASSERT_TRUE(rec.submit(items));
    for (int i = 0; i < 60; ++i) {
        msg::Image im = test_image(1000 + i, static_cast<uint64_t>(i));
        im.width_px(100);
        im.height_px(100);
        im.step_bytes(100);
        im.data().assign(10000, static_cast<uint8_t>(i));
        std::mt19937 rng(static_cast<unsigned>(i));
        for (auto& b : im.data()) b = static_cast<uint8_t>(rng());  // incompressible
        items.clear();
        enc.encode("nir/image", "stream", false, im, static_cast<uint64_t>(10 + i), items);
        ASSERT_TRUE(rec.submit(items));
    }
    ASSERT_TRUE(rec.stop());
    const RecorderStats st = rec.stats();
    EXPECT_EQ(st.dropped_queue_full + st.dropped_stopped, 0u);
    ASSERT_GE(st.files.size(), 3u);
    uint64_t images = 0;
    for (const std::string& f : st.files) {
        auto src = open_file_source(f);
        auto summary = read_summary(*src.value());
        ASSERT_TRUE(summary) << f << ": " << summary.message();
        bool has_desc = false;
        for (const auto& [id, ch] : summary->channels) {
            if (ch.topic == "plenoptic/description")
                has_desc = summary->statistics->channel_message_counts.count(id) > 0;
            if (ch.topic == "nir/image") images += summary->statistics->channel_message_counts[id];
        }
        EXPECT_TRUE(has_desc) << f;
    }
    EXPECT_EQ(images, 60u);
}

TEST(Recorder, SplitsByDuration) {
    TempDir dir;
    RecorderOptions ro;
    ro.file = dir.file("time.mcap");
    ro.split_ns = 1'000'000'000;  // 1 s of log time per file
    ro.min_free_bytes = 0;
    Recorder rec(ro);
    ASSERT_TRUE(rec.start());
    SampleEncoder enc;
    for (int i = 0; i < 35; ++i) {  // 3.4 s at 10 Hz
        std::vector<RecordItem> items;
        msg::RobotPose p;
        p.header().seq(static_cast<uint64_t>(i));
        enc.encode("sim/robot", "bench", false, p,
                   5'000'000'000ull + static_cast<uint64_t>(i) * 100'000'000ull, items);
        ASSERT_TRUE(rec.submit(items));
    }
    ASSERT_TRUE(rec.stop());
    const auto files = rec.stats().files;
    ASSERT_EQ(files.size(), 4u);
    EXPECT_EQ(files[0], ro.file);
    EXPECT_EQ(files[1], dir.file("time-001.mcap"));
    uint64_t total = 0;
    for (const auto& f : files) {
        auto summary = read_summary(*open_file_source(f).value());
        ASSERT_TRUE(summary) << f;
        EXPECT_LE(summary->statistics->message_end_time - summary->statistics->message_start_time,
                  1'000'000'000u);
        total += summary->statistics->message_count;
    }
    EXPECT_EQ(total, 35u);
}

TEST(Recorder, AFullQueueDropsAndCountsNeverGrows) {
    TempDir dir;
    RecorderOptions ro;
    ro.file = dir.file("q.mcap");
    ro.queue_bytes = 1 << 20;
    ro.min_free_bytes = 0;
    ro.mcap.compression = Compression::kZstd;
    ro.mcap.zstd_level = 19;  // slow on purpose: the writer falls behind
    Recorder rec(ro);
    ASSERT_TRUE(rec.start());
    SampleEncoder enc;
    uint64_t accepted = 0, refused = 0;
    for (int i = 0; i < 200; ++i) {
        msg::Image im = test_image(i, static_cast<uint64_t>(i));
        im.width_px(512);
        im.height_px(512);
        im.step_bytes(512);
        im.data().assign(512 * 512, static_cast<uint8_t>(i));
        std::vector<RecordItem> items;
        enc.encode("nir/image", "stream", false, im, static_cast<uint64_t>(i), items);
        (rec.submit(items) ? accepted : refused)++;
    }
    ASSERT_TRUE(rec.stop());
    const RecorderStats st = rec.stats();
    EXPECT_GT(refused, 0u);
    EXPECT_EQ(st.dropped_queue_full, refused);
    EXPECT_EQ(st.dropped_by_topic.at("nir/image"), refused);
    EXPECT_LE(st.queue_peak_bytes, ro.queue_bytes + (512 * 512 + 1024));
    EXPECT_EQ(st.messages_written, 2 * accepted);
}

TEST(Recorder, RefusesToStartOnAFullDisk) {
    TempDir dir;
    RecorderOptions ro;
    ro.file = dir.file("full.mcap");
    ro.min_free_bytes = UINT64_MAX / 2;
    Recorder rec(ro);
    Status s = rec.start();
    ASSERT_FALSE(s);
    EXPECT_NE(s.message().find("disk nearly full"), std::string::npos) << s.message();
    EXPECT_FALSE(fs::exists(ro.file));
}

// ---------------------------------------------------------------- player

TEST(Player, SelectsTopicsAndTimeRangeAndPacesByLogTime) {
    TempDir dir;
    RecorderOptions ro;
    ro.file = dir.file("p.mcap");
    ro.min_free_bytes = 0;
    {
        Recorder rec(ro);
        ASSERT_TRUE(rec.start());
        SampleEncoder enc;
        for (int i = 0; i < 50; ++i) {
            std::vector<RecordItem> items;
            msg::RobotPose p;
            p.header().stamp_ns(1000 + i);
            p.header().seq(static_cast<uint64_t>(i));
            const uint64_t t = 1'000'000'000ull + static_cast<uint64_t>(i) * 100'000'000ull;  // 10 Hz
            enc.encode("sim/robot", "bench", false, p, t, items);
            msg::TrackerCommand c;
            c.command_id(static_cast<uint64_t>(i));
            enc.encode("tracking/commands", "command", false, c, t, items);
            ASSERT_TRUE(rec.submit(items));
        }
        ASSERT_TRUE(rec.stop());
    }
    Player player;
    ASSERT_TRUE(player.open(ro.file));
    EXPECT_EQ(player.topics().size(), 2u);
    PlayOptions po;
    po.topics = {"sim/robot"};
    po.start_s = 1.0;
    po.end_s = 2.0;
    po.rate = 2.0;
    std::vector<uint64_t> seqs;
    std::vector<int64_t> waits;
    auto st = player.play(
        po,
        [&](const DecodedSample& d, uint64_t) {
            seqs.push_back(std::get<msg::RobotPose>(d.sample).header().seq());
        },
        [&](const PlayTime& t) {
            waits.push_back(t.offset_ns);
            EXPECT_EQ(t.pass, 1u);
            return true;
        });
    ASSERT_TRUE(st) << st.message();
    ASSERT_EQ(seqs.size(), 11u);  // 1.0 .. 2.0 s inclusive
    EXPECT_EQ(seqs.front(), 10u);
    EXPECT_EQ(seqs.back(), 20u);
    EXPECT_EQ(waits[1], 50'000'000);  // 100 ms of log time at rate 2
    po.pace_by_stamp = true;          // stamps are 1 ns apart
    waits.clear();
    ASSERT_TRUE(player.play(
        po, [](const DecodedSample&, uint64_t) {},
        [&](const PlayTime& t) {
            waits.push_back(t.offset_ns);
            return true;
        }));
    ASSERT_EQ(waits.size(), 11u);
    EXPECT_EQ(waits[2], 1);  // 2 ns at rate 2
    po.topics = {"no/such"};
    auto bad = player.play(
        po, [](const DecodedSample&, uint64_t) {}, [](const PlayTime&) { return true; });
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.message().find("not in the recording"), std::string::npos);
}

TEST(Player, AStartAfterTheFilesStartGivesTheStateThatHeldThereFirst) {
    // Two descriptions (state, durable: published once) at 0.5 s and 1.5 s, images at 10 Hz: a
    // replay from 2 s gives the second description, then the images from 2 s on; from 1 s, the
    // first description, and the second when its time comes. No state topic selected: none.
    TempDir dir;
    RecorderOptions ro;
    ro.file = dir.file("s.mcap");
    ro.min_free_bytes = 0;
    const auto at = [](double s) { return 1'000'000'000ull + static_cast<uint64_t>(s * 1e9); };
    {
        Recorder rec(ro);
        ASSERT_TRUE(rec.start());
        SampleEncoder enc;
        for (int i = 0; i < 40; ++i) {
            std::vector<RecordItem> items;
            if (i == 5 || i == 15) {
                msg::PlenopticDescription d;
                d.camera(i == 5 ? "first" : "second");
                enc.encode("plenoptic/description", "state", true, d, at(i * 0.1) - 1, items);
            }
            msg::Image im = test_image(1000 + i, static_cast<uint64_t>(i));
            enc.encode("nir/image", "stream", false, im, at(i * 0.1), items);
            ASSERT_TRUE(rec.submit(items));
        }
        ASSERT_TRUE(rec.stop());
    }
    Player player;
    ASSERT_TRUE(player.open(ro.file));
    const auto replay = [&](double start_s, std::vector<std::string> topics) {
        PlayOptions po;
        po.rate = 0;
        po.start_s = start_s;
        po.topics = std::move(topics);
        std::vector<std::string> got;
        auto st = player.play(
            po,
            [&](const DecodedSample& d, uint64_t) {
                if (const auto* desc = std::get_if<msg::PlenopticDescription>(&d.sample))
                    got.push_back(desc->camera().to_string());
                else
                    got.push_back("image " + std::to_string(std::get<msg::Image>(d.sample).header().seq()));
            },
            [](const PlayTime&) { return true; });
        EXPECT_TRUE(st) << st.message();
        return std::make_pair(got, st ? st->state_at_start : 99u);
    };
    auto [from2, state2] = replay(2.0, {});
    ASSERT_GE(from2.size(), 2u);
    EXPECT_EQ(from2[0], "second");
    EXPECT_EQ(from2[1], "image 20");
    EXPECT_EQ(from2.size(), 21u);  // the description and images 20..39
    EXPECT_EQ(state2, 1u);
    auto [from1, state1] = replay(1.0, {});
    ASSERT_GE(from1.size(), 8u);  // first, images 10..14, second, image 15, ...
    EXPECT_EQ(from1[0], "first");
    EXPECT_EQ(from1[1], "image 10");
    EXPECT_EQ(from1[6], "second");  // at 1.5 s - 1 ns, before image 15
    EXPECT_EQ(from1[7], "image 15");
    EXPECT_EQ(state1, 1u);
    auto [images, none] = replay(2.0, {"nir/image"});
    EXPECT_EQ(images.front(), "image 20");
    EXPECT_EQ(none, 0u);
    auto [whole, zero] = replay(0.0, {});
    EXPECT_EQ(whole.front(), "image 0");
    EXPECT_EQ(zero, 0u);
}

TEST(Player, ACutOffFileIsReplayedAsFarAsItReads) {
    TempDir dir;
    RecorderOptions ro;
    ro.file = dir.file("c.mcap");
    ro.min_free_bytes = 0;
    ro.mcap.chunk_size = 64 << 10;
    {
        Recorder rec(ro);
        ASSERT_TRUE(rec.start());
        SampleEncoder enc;
        for (int i = 0; i < 40; ++i) {
            std::vector<RecordItem> items;
            msg::Image im = test_image(i + 1, static_cast<uint64_t>(i));
            im.width_px(100);
            im.height_px(100);
            im.step_bytes(100);
            im.data().resize(10000);
            std::mt19937 rng(static_cast<unsigned>(i));
            for (auto& b : im.data())
                b = static_cast<uint8_t>(rng());  // incompressible: the chunks fill the file
            enc.encode("nir/image", "stream", false, im, static_cast<uint64_t>(i + 1), items);
            ASSERT_TRUE(rec.submit(items));
        }
        ASSERT_TRUE(rec.stop());
    }
    auto bytes = read_all(ro.file);
    bytes.resize(bytes.size() * 2 / 3);
    write_all(ro.file, bytes);
    Player player;
    ASSERT_TRUE(player.open(ro.file));
    EXPECT_FALSE(player.indexed());
    ASSERT_FALSE(player.notes().empty());
    uint64_t n = 0;
    auto st = player.play(
        {}, [&](const DecodedSample&, uint64_t) { ++n; }, [](const PlayTime&) { return true; });
    ASSERT_TRUE(st) << st.message();
    EXPECT_GT(n, 10u);
    EXPECT_LT(n, 40u);
    EXPECT_EQ(st->decode_errors, 0u);
}
