#include "nirtrack/record/message_codec.h"

#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>

#include <cmath>
#include <cstring>
#include <mutex>
#include <set>

#include "foxglove/FrameTransform.pb.h"
#include "foxglove/PointCloud.pb.h"
#include "foxglove/PosesInFrame.pb.h"
#include "foxglove/RawImage.pb.h"
#include "nirtrack/common/log.h"
#include "nirtrack/messages.pb.h"

namespace nirtrack::record {

namespace gp = google::protobuf;

namespace {

template <class T>
struct MsgName;
#define NIRTRACK_RECORD_NAME(scope, Name)                          \
    template <>                                                    \
    struct MsgName<scope::Name> {                                  \
        static constexpr const char* proto = "nirtrack.pb." #Name; \
        static constexpr const char* dds = #scope "::" #Name;      \
    };
NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_RECORD_NAME)
#undef NIRTRACK_RECORD_NAME

void add_file(const gp::FileDescriptor* file, std::set<std::string>& seen, gp::FileDescriptorSet& set) {
    if (!seen.insert(file->name()).second) return;
    for (int i = 0; i < file->dependency_count(); ++i) add_file(file->dependency(i), seen, set);
    file->CopyTo(set.add_file());
}

std::unique_ptr<gp::Message> new_generated(const std::string& full_name) {
    const gp::Descriptor* d = gp::DescriptorPool::generated_pool()->FindMessageTypeByName(full_name);
    if (!d) return nullptr;
    const gp::Message* prototype = gp::MessageFactory::generated_factory()->GetPrototype(d);
    return std::unique_ptr<gp::Message>(prototype ? prototype->New() : nullptr);
}

void set_time(gp::Timestamp* t, int64_t ns) {
    int64_t s = ns / 1000000000;
    int64_t rem = ns % 1000000000;
    if (rem < 0) {
        rem += 1000000000;
        --s;
    }
    t->set_seconds(s);
    t->set_nanos(static_cast<int32_t>(rem));
}

uint64_t publish_time_of(int64_t stamp_ns) {
    return stamp_ns > 0 ? static_cast<uint64_t>(stamp_ns) : 0;
}

template <class T>
uint32_t seq_of(const T& sample) {
    if constexpr (requires { sample.header().seq(); }) {
        return static_cast<uint32_t>(sample.header().seq());
    } else {
        return 0;
    }
}

template <class T>
uint64_t stamp_of(const T& sample) {
    if constexpr (requires { sample.header().stamp_ns(); }) {
        return publish_time_of(sample.header().stamp_ns());
    } else {
        return 0;
    }
}

}  // namespace

const std::string& file_descriptor_set(const std::string& full_name) {
    static std::mutex mutex;
    static std::map<std::string, std::string> cache;
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(full_name);
    if (it != cache.end()) return it->second;
    (void)nirtrack::pb::Header::descriptor();  // links the generated nirtrack.pb descriptors
    std::string out;
    if (const gp::Descriptor* d = gp::DescriptorPool::generated_pool()->FindMessageTypeByName(full_name)) {
        gp::FileDescriptorSet set;
        std::set<std::string> seen;
        add_file(d->file(), seen, set);
        set.SerializeToString(&out);
    }
    return cache.emplace(full_name, std::move(out)).first->second;
}

// ================================================================ encoder

struct SampleEncoder::Impl {
    EncoderOptions options;
    std::mutex mutex;
    std::map<std::string, std::shared_ptr<const ChannelInfo>> channels;  // by MCAP topic

    std::shared_ptr<const ChannelInfo> channel(const std::string& mcap_topic, const std::string& dds_topic,
                                               const char* dds_type, const std::string& schema,
                                               const char* role, const std::string& qos, bool latched) {
        std::lock_guard<std::mutex> lock(mutex);
        auto& slot = channels[mcap_topic];
        if (!slot) {
            auto info = std::make_shared<ChannelInfo>();
            info->topic = mcap_topic;
            info->dds_topic = dds_topic;
            info->schema_name = schema;
            info->latched = latched;
            info->metadata = {{kMetaDdsTopic, dds_topic},
                              {kMetaDdsType, dds_type},
                              {kMetaRole, role},
                              {kMetaQos, qos},
                              {kMetaUnits, std::string(role) == "view" ? "m" : "mm"}};
            slot = std::move(info);
        }
        return slot;
    }
};

SampleEncoder::SampleEncoder(EncoderOptions options) : impl_(std::make_unique<Impl>()) {
    impl_->options = options;
}
SampleEncoder::~SampleEncoder() = default;

namespace {

template <class T>
std::string full_payload(const T& sample, const char* skip = nullptr) {
    auto m = new_generated(MsgName<T>::proto);
    if (!m) return {};
    to_proto(sample, *m, skip);
    return m->SerializeAsString();
}

void set_pose(foxglove::Pose* pose, const msg::Vector3& p_mm, const msg::Quaternion* q) {
    pose->mutable_position()->set_x(p_mm.x() / 1000.0);
    pose->mutable_position()->set_y(p_mm.y() / 1000.0);
    pose->mutable_position()->set_z(p_mm.z() / 1000.0);
    auto* o = pose->mutable_orientation();
    if (q) {
        o->set_x(q->x());
        o->set_y(q->y());
        o->set_z(q->z());
        o->set_w(q->w());
    } else {
        o->set_w(1.0);
    }
}

}  // namespace

template <class T>
void SampleEncoder::encode(const std::string& topic, const std::string& qos, bool latched, const T& sample,
                           uint64_t log_time, std::vector<RecordItem>& out) {
    const char* dds = MsgName<T>::dds;
    const uint64_t publish_time = stamp_of(sample);
    auto push = [&](std::shared_ptr<const ChannelInfo> ch, std::string payload) {
        RecordItem item;
        item.channel = std::move(ch);
        item.log_time = log_time;
        item.publish_time = publish_time;
        item.sequence = seq_of(sample);
        item.payload = std::move(payload);
        out.push_back(std::move(item));
    };
    if constexpr (std::is_same_v<T, msg::Image>) {
        push(impl_->channel(topic + "/meta", topic, dds, MsgName<T>::proto, "meta", qos, latched),
             full_payload(sample, "data"));
        foxglove::RawImage raw;
        set_time(raw.mutable_timestamp(), sample.header().stamp_ns());
        raw.set_frame_id(sample.header().frame_id().to_string());
        raw.set_width(sample.width_px());
        raw.set_height(sample.height_px());
        raw.set_encoding(sample.encoding().to_string());
        raw.set_step(sample.step_bytes());
        raw.set_data(sample.data().data(), sample.data().size());
        push(impl_->channel(topic, topic, dds, "foxglove.RawImage", "payload", qos, latched),
             raw.SerializeAsString());
        return;
    } else {
        push(impl_->channel(topic, topic, dds, MsgName<T>::proto, "full", qos, latched),
             full_payload(sample));
    }
    if (!impl_->options.foxglove_views) return;
    const std::string view = topic + "/foxglove";
    if constexpr (std::is_same_v<T, msg::MarkerArray>) {
        foxglove::PosesInFrame p;
        set_time(p.mutable_timestamp(), sample.header().stamp_ns());
        p.set_frame_id(sample.header().frame_id().to_string());
        for (const auto& m : sample.markers()) {
            if (m.depth_source() == msg::DEPTH_NONE) continue;
            set_pose(p.add_poses(), m.position_nir_mm(), nullptr);
        }
        push(impl_->channel(view, topic, dds, "foxglove.PosesInFrame", "view", qos, false),
             p.SerializeAsString());
    } else if constexpr (std::is_same_v<T, msg::ToolPoseArray>) {
        foxglove::PosesInFrame p;
        set_time(p.mutable_timestamp(), sample.header().stamp_ns());
        std::string frame = "nir";
        for (const auto& t : sample.tools()) {
            if (!t.valid()) continue;
            frame = t.pose().parent_frame().to_string();
            set_pose(p.add_poses(), t.pose().translation_mm(), &t.pose().rotation());
        }
        p.set_frame_id(frame);
        push(impl_->channel(view, topic, dds, "foxglove.PosesInFrame", "view", qos, false),
             p.SerializeAsString());
    } else if constexpr (std::is_same_v<T, msg::Registration>) {
        foxglove::FrameTransform f;
        set_time(f.mutable_timestamp(), sample.header().stamp_ns());
        const auto& tr = sample.transform();
        f.set_parent_frame_id(tr.parent_frame().to_string());
        f.set_child_frame_id(tr.child_frame().to_string());
        f.mutable_translation()->set_x(tr.translation_mm().x() / 1000.0);
        f.mutable_translation()->set_y(tr.translation_mm().y() / 1000.0);
        f.mutable_translation()->set_z(tr.translation_mm().z() / 1000.0);
        f.mutable_rotation()->set_x(tr.rotation().x());
        f.mutable_rotation()->set_y(tr.rotation().y());
        f.mutable_rotation()->set_z(tr.rotation().z());
        f.mutable_rotation()->set_w(tr.rotation().w());
        push(impl_->channel(view, topic, dds, "foxglove.FrameTransform", "view", qos, latched),
             f.SerializeAsString());
    } else if constexpr (std::is_same_v<T, msg::DepthImage>) {
        // The depth map as a float image (mm, NaN invalid) that Foxglove's image panel colour-maps.
        const size_t n = static_cast<size_t>(sample.width_px()) * sample.height_px();
        if (n == 0 || sample.depth_mm().size() != n) return;
        foxglove::RawImage raw;
        set_time(raw.mutable_timestamp(), sample.header().stamp_ns());
        raw.set_frame_id(sample.header().frame_id().to_string());
        raw.set_width(sample.width_px());
        raw.set_height(sample.height_px());
        raw.set_encoding("32FC1");
        raw.set_step(4 * sample.width_px());
        raw.set_data(sample.depth_mm().data(), n * sizeof(float));
        push(impl_->channel(view, topic, dds, "foxglove.RawImage", "view", qos, false),
             raw.SerializeAsString());
    } else if constexpr (std::is_same_v<T, msg::PointCloud>) {
        const uint32_t fpp = sample.floats_per_point();
        if (fpp < 3 || sample.data().size() < static_cast<size_t>(fpp) * sample.point_count()) return;
        foxglove::PointCloud pc;
        set_time(pc.mutable_timestamp(), sample.header().stamp_ns());
        pc.set_frame_id(sample.header().frame_id().to_string());
        pc.mutable_pose()->mutable_orientation()->set_w(1.0);
        pc.set_point_stride(4 * fpp);
        static const char* kNames[] = {"x", "y", "z", "intensity", "confidence"};
        for (uint32_t i = 0; i < std::min<uint32_t>(fpp, 5); ++i) {
            auto* f = pc.add_fields();
            f->set_name(kNames[i]);
            f->set_offset(4 * i);
            f->set_type(foxglove::PackedElementField::FLOAT32);
        }
        std::vector<float> data(sample.data().begin(),
                                sample.data().begin() + static_cast<size_t>(fpp) * sample.point_count());
        for (size_t p = 0; p < sample.point_count(); ++p) {
            for (int k = 0; k < 3; ++k) data[p * fpp + k] /= 1000.0f;
        }
        pc.set_data(data.data(), data.size() * sizeof(float));
        push(impl_->channel(view, topic, dds, "foxglove.PointCloud", "view", qos, false),
             pc.SerializeAsString());
    }
}

#define NIRTRACK_RECORD_INSTANTIATE(scope, Name)                                                   \
    template void SampleEncoder::encode<scope::Name>(const std::string&, const std::string&, bool, \
                                                     const scope::Name&, uint64_t,                 \
                                                     std::vector<RecordItem>&);
NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_RECORD_INSTANTIATE)
#undef NIRTRACK_RECORD_INSTANTIATE

bool make_sample(const std::string& dds_type, AnySample& out) {
#define NIRTRACK_RECORD_MAKE(scope, Name)        \
    if (dds_type == MsgName<scope::Name>::dds) { \
        out.emplace<scope::Name>();              \
        return true;                             \
    }
    NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_RECORD_MAKE)
#undef NIRTRACK_RECORD_MAKE
    return false;
}

// ================================================================ decoder

namespace {

class CollectErrors : public gp::DescriptorPool::ErrorCollector {
public:
    void AddError(const std::string& filename, const std::string& element, const gp::Message*, ErrorLocation,
                  const std::string& message) override {
        if (text.empty()) text = filename + ": " + element + ": " + message;
    }
    std::string text;
};

struct SchemaPool {
    std::unique_ptr<gp::DescriptorPool> pool;
    std::unique_ptr<gp::DynamicMessageFactory> factory;
    const gp::Message* prototype = nullptr;
};

enum class Role { kFull, kMeta, kPayload };

struct ChannelDecoder {
    Role role = Role::kFull;
    const SchemaPool* schema = nullptr;
    size_t topic_index = 0;
};

int64_t get_timestamp_ns(const gp::Message& m, const char* field) {
    const gp::FieldDescriptor* f = m.GetDescriptor()->FindFieldByName(field);
    if (!f || f->cpp_type() != gp::FieldDescriptor::CPPTYPE_MESSAGE || f->is_repeated()) return 0;
    const gp::Message& t = m.GetReflection()->GetMessage(m, f);
    const gp::FieldDescriptor* s = t.GetDescriptor()->FindFieldByName("seconds");
    const gp::FieldDescriptor* n = t.GetDescriptor()->FindFieldByName("nanos");
    if (!s || !n || s->cpp_type() != gp::FieldDescriptor::CPPTYPE_INT64 ||
        n->cpp_type() != gp::FieldDescriptor::CPPTYPE_INT32 || s->is_repeated() || n->is_repeated())
        return 0;
    return t.GetReflection()->GetInt64(t, s) * 1000000000 + t.GetReflection()->GetInt32(t, n);
}

template <class T>
bool get_field(const gp::Message& m, const char* name, T& out) {
    const gp::FieldDescriptor* f = m.GetDescriptor()->FindFieldByName(name);
    if (!f || f->is_repeated()) return false;
    const gp::Reflection* r = m.GetReflection();
    if constexpr (std::is_same_v<T, std::string>) {
        if (f->cpp_type() != gp::FieldDescriptor::CPPTYPE_STRING) return false;
        out = r->GetString(m, f);
    } else {
        if (f->cpp_type() != gp::FieldDescriptor::CPPTYPE_UINT32) return false;
        out = r->GetUInt32(m, f);
    }
    return true;
}

}  // namespace

struct SampleDecoder::Impl {
    std::map<uint16_t, std::unique_ptr<SchemaPool>> schemas;
    std::map<uint16_t, ChannelDecoder> channels;
    std::vector<ReplayTopic> topics;
    std::vector<std::string> notes;
    std::map<size_t, msg::Image> pending_meta;  // by topic index
    DecodeIssues issues;
};

SampleDecoder::SampleDecoder() : impl_(std::make_unique<Impl>()) {
    // libprotobuf prints its own complaints about hostile input (invalid UTF-8,
    // bad descriptors) to stderr; the decoder reports those as errors already,
    // so its messages go to our log at debug level.
    static std::once_flag once;
    std::call_once(once, [] {
        gp::SetLogHandler([](gp::LogLevel level, const char* file, int line, const std::string& message) {
            const std::string text =
                std::string("libprotobuf ") + file + ":" + std::to_string(line) + ": " + message;
            if (level >= gp::LOGLEVEL_FATAL)
                log_error(text);
            else
                log_debug(text);
        });
    });
}
SampleDecoder::~SampleDecoder() = default;
const std::vector<ReplayTopic>& SampleDecoder::topics() const {
    return impl_->topics;
}
const std::vector<std::string>& SampleDecoder::notes() const {
    return impl_->notes;
}
const DecodeIssues& SampleDecoder::issues() const {
    return impl_->issues;
}
bool SampleDecoder::wants(uint16_t id) const {
    return impl_->channels.count(id) > 0;
}

void SampleDecoder::init(const std::map<uint16_t, Schema>& schemas,
                         const std::map<uint16_t, Channel>& channels) {
    Impl& m = *impl_;
    for (const auto& [id, schema] : schemas) {
        if (schema.encoding != "protobuf") continue;
        auto pool = std::make_unique<SchemaPool>();
        pool->pool = std::make_unique<gp::DescriptorPool>();
        gp::FileDescriptorSet set;
        if (!set.ParseFromString(schema.data)) {
            m.notes.push_back("schema " + std::to_string(id) + " (" + schema.name +
                              "): not a FileDescriptorSet");
            continue;
        }
        std::string error;
        for (const auto& file : set.file()) {
            if (pool->pool->FindFileByName(file.name())) continue;
            CollectErrors errors;
            if (!pool->pool->BuildFileCollectingErrors(file, &errors)) {
                error = errors.text.empty() ? "cannot build " + file.name() : errors.text;
                break;
            }
        }
        const gp::Descriptor* d = error.empty() ? pool->pool->FindMessageTypeByName(schema.name) : nullptr;
        if (!d) {
            m.notes.push_back("schema " + std::to_string(id) + " (" + schema.name +
                              "): " + (error.empty() ? "message type not in its descriptors" : error));
            continue;
        }
        pool->factory = std::make_unique<gp::DynamicMessageFactory>(pool->pool.get());
        pool->prototype = pool->factory->GetPrototype(d);
        m.schemas[id] = std::move(pool);
    }
    for (const auto& entry : channels) {
        const uint16_t id = entry.first;
        const Channel& ch = entry.second;
        auto meta = [&](const char* key) {
            auto it = ch.metadata.find(key);
            return it == ch.metadata.end() ? std::string() : it->second;
        };
        const std::string role = meta(kMetaRole), topic = meta(kMetaDdsTopic), type = meta(kMetaDdsType);
        if (role == "view") continue;
        const std::string name = "channel " + std::to_string(id) + " (" + ch.topic + ")";
        if (topic.empty() || type.empty() || role.empty()) {
            m.notes.push_back(name + ": no nirtrack metadata, not replayed");
            continue;
        }
        if (ch.message_encoding != "protobuf") {
            m.notes.push_back(name + ": message encoding '" + ch.message_encoding + "', not replayed");
            continue;
        }
        AnySample probe;
        if (!make_sample(type, probe)) {
            m.notes.push_back(name + ": unknown DDS type '" + type + "', not replayed");
            continue;
        }
        auto sp = m.schemas.find(ch.schema_id);
        if (sp == m.schemas.end()) {
            m.notes.push_back(name + ": its schema is missing or unusable, not replayed");
            continue;
        }
        ChannelDecoder dec;
        dec.schema = sp->second.get();
        if (role == "full")
            dec.role = Role::kFull;
        else if (role == "meta")
            dec.role = Role::kMeta;
        else if (role == "payload")
            dec.role = Role::kPayload;
        else {
            m.notes.push_back(name + ": unknown role '" + role + "', not replayed");
            continue;
        }
        if ((dec.role != Role::kFull) && type != MsgName<msg::Image>::dds) {
            m.notes.push_back(name + ": role '" + role + "' is only for images, not replayed");
            continue;
        }
        size_t index = m.topics.size();
        for (size_t i = 0; i < m.topics.size(); ++i) {
            if (m.topics[i].dds_topic == topic) index = i;
        }
        if (index == m.topics.size()) m.topics.push_back({topic, type, meta(kMetaQos), {}});
        if (m.topics[index].dds_type != type) {
            m.notes.push_back(name + ": topic '" + topic + "' recorded with two types, not replayed");
            continue;
        }
        m.topics[index].channels.push_back(id);
        dec.topic_index = index;
        m.channels[id] = dec;
    }
}

Result<std::optional<DecodedSample>> SampleDecoder::decode(const MessageView& message) {
    using Out = Result<std::optional<DecodedSample>>;
    Impl& m = *impl_;
    auto it = m.channels.find(message.channel_id);
    if (it == m.channels.end()) return std::optional<DecodedSample>();
    const ChannelDecoder& ch = it->second;
    std::unique_ptr<gp::Message> pb(ch.schema->prototype->New());
    if (message.size > static_cast<size_t>(INT32_MAX) ||
        !pb->ParseFromArray(message.data, static_cast<int>(message.size)))
        return Out::error("message on channel " + std::to_string(message.channel_id) + " does not parse as " +
                          pb->GetDescriptor()->full_name());
    const ReplayTopic& topic = m.topics[ch.topic_index];
    if (ch.role == Role::kMeta) {
        msg::Image image;
        from_proto(*pb, image, m.issues);
        m.pending_meta[ch.topic_index] = std::move(image);
        return std::optional<DecodedSample>();
    }
    DecodedSample out;
    out.topic = &topic;
    if (ch.role == Role::kFull) {
        make_sample(topic.dds_type, out.sample);
        std::visit(
            [&](auto& sample) {
                if constexpr (!std::is_same_v<std::decay_t<decltype(sample)>, std::monostate>)
                    from_proto(*pb, sample, m.issues);
            },
            out.sample);
        return std::optional<DecodedSample>(std::move(out));
    }
    // An image payload (foxglove.RawImage), joined with the meta written just before it.
    msg::Image image;
    const int64_t stamp = get_timestamp_ns(*pb, "timestamp");
    auto meta = m.pending_meta.find(ch.topic_index);
    if (meta != m.pending_meta.end() && meta->second.header().stamp_ns() == stamp) {
        image = std::move(meta->second);
        m.pending_meta.erase(meta);
    } else {
        image.header().stamp_ns(stamp);
        std::string frame;
        if (get_field(*pb, "frame_id", frame)) image.header().frame_id(frame.substr(0, 64));
    }
    uint32_t width = 0, height = 0, step = 0;
    std::string encoding;
    if (!get_field(*pb, "width", width) || !get_field(*pb, "height", height) ||
        !get_field(*pb, "step", step) || !get_field(*pb, "encoding", encoding))
        return Out::error("image payload on channel " + std::to_string(message.channel_id) +
                          " lacks width/height/step/encoding");
    image.width_px(width);
    image.height_px(height);
    image.step_bytes(step);
    image.encoding(encoding.substr(0, 16));
    const gp::FieldDescriptor* df = pb->GetDescriptor()->FindFieldByName("data");
    if (!df || df->cpp_type() != gp::FieldDescriptor::CPPTYPE_STRING || df->is_repeated())
        return Out::error("image payload on channel " + std::to_string(message.channel_id) +
                          " has no data field");
    std::string scratch;
    const std::string& bytes = pb->GetReflection()->GetStringReference(*pb, df, &scratch);
    if (static_cast<uint64_t>(step) * height != bytes.size())
        return Out::error("image payload on channel " + std::to_string(message.channel_id) + ": " +
                          std::to_string(bytes.size()) + " bytes for " + std::to_string(height) +
                          " rows of " + std::to_string(step));
    image.data().assign(bytes.begin(), bytes.end());
    out.sample = std::move(image);
    return std::optional<DecodedSample>(std::move(out));
}

}  // namespace nirtrack::record
