// How nirtrack topics are laid out in an MCAP file, both ways (docs/recording.md,
// "Channels"). No DDS here: samples are the IDL's generated classes.
//
// Every DDS topic becomes one or more MCAP channels, each tagged in its
// metadata with its role:
//   full     the whole sample as its protobuf twin (nirtrack.pb.<Type>); what
//            the replayer republishes.
//   payload  + meta: images. The pixels go in a foxglove.RawImage on the
//            topic's own channel (so Foxglove and other tools show them), and
//            everything else of the sample -- seq, camera, exposure, gain,
//            device stamp -- in a nirtrack.pb.Image with empty data on
//            "<topic>/meta", written just before it. The replayer joins them.
//   view     a Foxglove rendering for display only (markers and tool poses as
//            foxglove.PosesInFrame, registrations as foxglove.FrameTransform,
//            point clouds as foxglove.PointCloud), in metres as Foxglove
//            expects, on "<topic>/foxglove". Never replayed.
// log_time = when the recorder received the sample; publish_time = its
// exposure stamp (header.stamp_ns).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/msg/all.h"
#include "nirtrack/record/mcap.h"
#include "nirtrack/record/proto_codec.h"

namespace nirtrack::record {

// Metadata keys of a channel.
inline constexpr const char* kMetaDdsTopic = "nirtrack.dds_topic";  // logical topic, "nir/image"
inline constexpr const char* kMetaDdsType = "nirtrack.dds_type";    // "nirtrack::msg::Image"
inline constexpr const char* kMetaRole = "nirtrack.role";           // full, meta, payload, view
inline constexpr const char* kMetaQos = "nirtrack.qos";             // QoS class name of the topic
inline constexpr const char* kMetaUnits = "nirtrack.units";         // "mm", or "m" for views

struct ChannelInfo {
    std::string topic;        // MCAP channel topic
    std::string dds_topic;    // the DDS topic it comes from (drops are counted by it)
    std::string schema_name;  // protobuf full name
    std::map<std::string, std::string> metadata;
    bool latched = false;  // state topics: rewritten at the start of every new file
};

// One MCAP message to write.
struct RecordItem {
    std::shared_ptr<const ChannelInfo> channel;
    uint64_t log_time = 0;
    uint64_t publish_time = 0;
    uint32_t sequence = 0;  // header.seq (low 32 bits), 0 for types without a header
    std::string payload;
};

// The binary FileDescriptorSet of a compiled-in message type and every file it
// imports (dependencies first), as MCAP's protobuf profile wants. Cached.
const std::string& file_descriptor_set(const std::string& full_name);

struct EncoderOptions {
    bool foxglove_views = true;  // also write the "view" channels
};

// Turns DDS samples into RecordItems. Thread-safe (channel infos are built
// once per topic under a lock).
class SampleEncoder {
public:
    explicit SampleEncoder(EncoderOptions options = {});
    ~SampleEncoder();
    // `topic` is the logical topic ("nir/image"), `qos` its class name, `latched`
    // true for state topics.
    template <class T>
    void encode(const std::string& topic, const std::string& qos, bool latched, const T& sample,
                uint64_t log_time, std::vector<RecordItem>& out);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Any nirtrack sample (one alternative per IDL struct).
#define NIRTRACK_RECORD_COMMA_TYPE(scope, Name) , scope::Name
using AnySample = std::variant<std::monostate NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_RECORD_COMMA_TYPE)>;
#undef NIRTRACK_RECORD_COMMA_TYPE

// A default-constructed AnySample holding the type named `dds_type`; false if unknown.
bool make_sample(const std::string& dds_type, AnySample& out);

// A replayable DDS topic found in a file.
struct ReplayTopic {
    std::string dds_topic;  // logical name
    std::string dds_type;
    std::string qos;
    std::vector<uint16_t> channels;  // its full / meta / payload channels
};

struct DecodedSample {
    const ReplayTopic* topic = nullptr;
    AnySample sample;
};

// Decodes the messages of a recording back into DDS samples, with the
// descriptors stored in the file (not the compiled-in ones).
class SampleDecoder {
public:
    SampleDecoder();
    ~SampleDecoder();
    // Learns the schemas and channels. Channels that cannot be replayed (views,
    // other encodings, foreign files, broken schemas) are skipped, and why is in notes().
    void init(const std::map<uint16_t, Schema>& schemas, const std::map<uint16_t, Channel>& channels);
    const std::vector<ReplayTopic>& topics() const;
    const std::vector<std::string>& notes() const;
    // True if the message's channel is one the decoder uses.
    bool wants(uint16_t channel_id) const;
    // Decodes one message. Returns a sample when one is complete (a full
    // message, or an image payload joined with its meta), nothing for a meta
    // message (kept for its payload) or a skipped channel, an error for a
    // message that does not parse.
    Result<std::optional<DecodedSample>> decode(const MessageView& message);
    const DecodeIssues& issues() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace nirtrack::record
