// nirtrack DDS samples <-> their protobuf twins (nirtrack.pb.*, generated from
// the same IDL by tools/idl_reflect.py), generic over the IDL reflection.
//
// Fields are matched by name through protobuf reflection, never by number, so
// a recording decodes with the descriptors stored in it even after fields were
// added, removed or reordered in the IDL: a field the schema lacks keeps its
// default and is counted in DecodeIssues::missing_fields; a field of another
// kind is counted in type_mismatches and left alone.
#pragma once

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/reflection.h>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "nirtrack/msg/all.h"

namespace nirtrack::record {

struct DecodeIssues {
    uint64_t missing_fields = 0;   // in the DDS type but not in the recorded schema
    uint64_t type_mismatches = 0;  // same name, different kind
    uint64_t truncated = 0;        // strings or arrays longer than the DDS bound
    uint64_t bad_enums = 0;        // enum numbers the DDS type does not know
    bool clean() const { return missing_fields + type_mismatches + truncated + bad_enums == 0; }
};

namespace codec_detail {

namespace gp = google::protobuf;
using CppType = gp::FieldDescriptor::CppType;

template <class T>
struct IsVector : std::false_type {};
template <class T, class A>
struct IsVector<std::vector<T, A>> : std::true_type {};
template <class T>
struct IsArray : std::false_type {};
template <class T, size_t N>
struct IsArray<std::array<T, N>> : std::true_type {};
template <class T, class = void>
struct IsFixedString : std::false_type {};
template <class T>
struct IsFixedString<T, std::void_t<decltype(std::declval<const T&>().to_string()),
                                    decltype(std::declval<const T&>().c_str()), decltype(T::max_size)>>
    : std::true_type {};

template <class T>
constexpr bool kIsScalar = std::is_arithmetic_v<T> || std::is_enum_v<T>;

// ---------------------------------------------------------------- encode

template <class T>
void encode_message(const T& value, gp::Message& out);

template <class T>
bool set_scalar(gp::Message& m, const gp::Reflection* r, const gp::FieldDescriptor* f, const T& v) {
    switch (f->cpp_type()) {
        case CppType::CPPTYPE_BOOL:
            r->SetBool(&m, f, static_cast<bool>(v));
            return true;
        case CppType::CPPTYPE_INT32:
            r->SetInt32(&m, f, static_cast<int32_t>(v));
            return true;
        case CppType::CPPTYPE_INT64:
            r->SetInt64(&m, f, static_cast<int64_t>(v));
            return true;
        case CppType::CPPTYPE_UINT32:
            r->SetUInt32(&m, f, static_cast<uint32_t>(v));
            return true;
        case CppType::CPPTYPE_UINT64:
            r->SetUInt64(&m, f, static_cast<uint64_t>(v));
            return true;
        case CppType::CPPTYPE_FLOAT:
            r->SetFloat(&m, f, static_cast<float>(v));
            return true;
        case CppType::CPPTYPE_DOUBLE:
            r->SetDouble(&m, f, static_cast<double>(v));
            return true;
        case CppType::CPPTYPE_ENUM:
            r->SetEnumValue(&m, f, static_cast<int>(v));
            return true;
        default:
            return false;
    }
}

template <class T>
bool add_scalar(gp::Message& m, const gp::Reflection* r, const gp::FieldDescriptor* f, const T& v) {
    switch (f->cpp_type()) {
        case CppType::CPPTYPE_BOOL:
            r->AddBool(&m, f, static_cast<bool>(v));
            return true;
        case CppType::CPPTYPE_INT32:
            r->AddInt32(&m, f, static_cast<int32_t>(v));
            return true;
        case CppType::CPPTYPE_INT64:
            r->AddInt64(&m, f, static_cast<int64_t>(v));
            return true;
        case CppType::CPPTYPE_UINT32:
            r->AddUInt32(&m, f, static_cast<uint32_t>(v));
            return true;
        case CppType::CPPTYPE_UINT64:
            r->AddUInt64(&m, f, static_cast<uint64_t>(v));
            return true;
        case CppType::CPPTYPE_FLOAT:
            r->AddFloat(&m, f, static_cast<float>(v));
            return true;
        case CppType::CPPTYPE_DOUBLE:
            r->AddDouble(&m, f, static_cast<double>(v));
            return true;
        case CppType::CPPTYPE_ENUM:
            r->AddEnumValue(&m, f, static_cast<int>(v));
            return true;
        default:
            return false;
    }
}

template <class T>
void put(gp::Message& m, const gp::Reflection* r, const gp::FieldDescriptor* f, const T& v) {
    if constexpr (IsVector<T>::value || IsArray<T>::value) {
        using E = typename T::value_type;
        if constexpr (std::is_same_v<E, uint8_t> && IsVector<T>::value) {
            if (!f->is_repeated() && f->cpp_type() == CppType::CPPTYPE_STRING) {
                r->SetString(&m, f, std::string(reinterpret_cast<const char*>(v.data()), v.size()));
                return;
            }
        }
        if (!f->is_repeated()) return;
        if constexpr (std::is_same_v<E, float>) {
            if (f->cpp_type() == CppType::CPPTYPE_FLOAT) {
                auto rf = r->GetMutableRepeatedFieldRef<float>(&m, f);
                for (float x : v) rf.Add(x);
                return;
            }
        } else if constexpr (std::is_same_v<E, double>) {
            if (f->cpp_type() == CppType::CPPTYPE_DOUBLE) {
                auto rf = r->GetMutableRepeatedFieldRef<double>(&m, f);
                for (double x : v) rf.Add(x);
                return;
            }
        }
        for (const auto& e : v) {
            if constexpr (kIsScalar<E>) {
                if (!add_scalar(m, r, f, e)) return;
            } else if constexpr (std::is_same_v<E, std::string>) {
                if (f->cpp_type() != CppType::CPPTYPE_STRING) return;
                r->AddString(&m, f, e);
            } else if constexpr (IsFixedString<E>::value) {
                if (f->cpp_type() != CppType::CPPTYPE_STRING) return;
                r->AddString(&m, f, e.to_string());
            } else {
                if (f->cpp_type() != CppType::CPPTYPE_MESSAGE) return;
                encode_message(e, *r->AddMessage(&m, f));
            }
        }
    } else if (f->is_repeated()) {
        return;  // a single value where the schema has a list: leave it out
    } else if constexpr (kIsScalar<T>) {
        set_scalar(m, r, f, v);
    } else if constexpr (std::is_same_v<T, std::string>) {
        if (f->cpp_type() == CppType::CPPTYPE_STRING) r->SetString(&m, f, v);
    } else if constexpr (IsFixedString<T>::value) {
        if (f->cpp_type() == CppType::CPPTYPE_STRING) r->SetString(&m, f, v.to_string());
    } else {
        if (f->cpp_type() == CppType::CPPTYPE_MESSAGE) encode_message(v, *r->MutableMessage(&m, f));
    }
}

struct EncodeVisitor {
    gp::Message* m;
    const gp::Descriptor* d;
    const gp::Reflection* r;
    const char* skip = nullptr;  // a top-level field to leave out
    template <class F>
    void field(const char* name, const F& value) {
        if (skip && std::string_view(name) == skip) return;
        const gp::FieldDescriptor* f = d->FindFieldByName(name);
        if (f) put(*m, r, f, value);
    }
};

template <class T>
void encode_message(const T& value, gp::Message& out, const char* skip) {
    EncodeVisitor v{&out, out.GetDescriptor(), out.GetReflection(), skip};
    reflect(value, v);
}

template <class T>
void encode_message(const T& value, gp::Message& out) {
    encode_message(value, out, nullptr);
}

// ---------------------------------------------------------------- decode

template <class T>
void decode_message(const gp::Message& in, T& value, DecodeIssues& issues);

inline bool is_number(CppType t) {
    return t == CppType::CPPTYPE_BOOL || t == CppType::CPPTYPE_INT32 || t == CppType::CPPTYPE_INT64 ||
           t == CppType::CPPTYPE_UINT32 || t == CppType::CPPTYPE_UINT64 || t == CppType::CPPTYPE_FLOAT ||
           t == CppType::CPPTYPE_DOUBLE || t == CppType::CPPTYPE_ENUM;
}

template <class T>
T scalar_at(const gp::Message& m, const gp::Reflection* r, const gp::FieldDescriptor* f, int index) {
    const bool rep = index >= 0;
    switch (f->cpp_type()) {
        case CppType::CPPTYPE_BOOL:
            return static_cast<T>(rep ? r->GetRepeatedBool(m, f, index) : r->GetBool(m, f));
        case CppType::CPPTYPE_INT32:
            return static_cast<T>(rep ? r->GetRepeatedInt32(m, f, index) : r->GetInt32(m, f));
        case CppType::CPPTYPE_INT64:
            return static_cast<T>(rep ? r->GetRepeatedInt64(m, f, index) : r->GetInt64(m, f));
        case CppType::CPPTYPE_UINT32:
            return static_cast<T>(rep ? r->GetRepeatedUInt32(m, f, index) : r->GetUInt32(m, f));
        case CppType::CPPTYPE_UINT64:
            return static_cast<T>(rep ? r->GetRepeatedUInt64(m, f, index) : r->GetUInt64(m, f));
        case CppType::CPPTYPE_FLOAT:
            return static_cast<T>(rep ? r->GetRepeatedFloat(m, f, index) : r->GetFloat(m, f));
        case CppType::CPPTYPE_DOUBLE:
            return static_cast<T>(rep ? r->GetRepeatedDouble(m, f, index) : r->GetDouble(m, f));
        case CppType::CPPTYPE_ENUM:
            return static_cast<T>(rep ? r->GetRepeatedEnumValue(m, f, index) : r->GetEnumValue(m, f));
        default:
            return T{};
    }
}

template <class E>
void take_enum(int raw, E& out, DecodeIssues& issues) {
    const E e = static_cast<E>(raw);
    if (std::string_view(to_string(e)) == "?") {
        ++issues.bad_enums;
        out = E{};
    } else {
        out = e;
    }
}

template <class T>
void take_scalar(const gp::Message& m, const gp::Reflection* r, const gp::FieldDescriptor* f, int index,
                 T& out, DecodeIssues& issues) {
    if constexpr (std::is_enum_v<T>) {
        take_enum(scalar_at<int>(m, r, f, index), out, issues);
    } else {
        out = scalar_at<T>(m, r, f, index);
    }
}

template <class S>
void take_string(const std::string& text, S& out, DecodeIssues& issues) {
    if constexpr (std::is_same_v<S, std::string>) {
        out = text;
    } else {
        if (text.size() > S::max_size) ++issues.truncated;
        out = text.substr(0, S::max_size);
    }
}

template <class T>
void get(const gp::Message& m, const gp::Reflection* r, const gp::FieldDescriptor* f, T& out,
         DecodeIssues& issues) {
    const CppType t = f->cpp_type();
    if constexpr (IsVector<T>::value || IsArray<T>::value) {
        using E = typename T::value_type;
        if constexpr (std::is_same_v<E, uint8_t> && IsVector<T>::value) {
            if (!f->is_repeated() && t == CppType::CPPTYPE_STRING) {
                std::string scratch;
                const std::string& bytes = r->GetStringReference(m, f, &scratch);
                out.assign(bytes.begin(), bytes.end());
                return;
            }
        }
        if (!f->is_repeated()) {
            ++issues.type_mismatches;
            return;
        }
        const int n = r->FieldSize(m, f);
        size_t count = static_cast<size_t>(n);
        if constexpr (IsVector<T>::value) {
            out.resize(count);
        } else {
            if (count > out.size()) {
                ++issues.truncated;
                count = out.size();
            }
        }
        if constexpr (kIsScalar<E>) {
            if (!is_number(t)) {
                ++issues.type_mismatches;
                return;
            }
            for (size_t i = 0; i < count; ++i) take_scalar(m, r, f, static_cast<int>(i), out[i], issues);
        } else if constexpr (std::is_same_v<E, std::string> || IsFixedString<E>::value) {
            if (t != CppType::CPPTYPE_STRING) {
                ++issues.type_mismatches;
                return;
            }
            for (size_t i = 0; i < count; ++i)
                take_string(r->GetRepeatedString(m, f, static_cast<int>(i)), out[i], issues);
        } else {
            if (t != CppType::CPPTYPE_MESSAGE) {
                ++issues.type_mismatches;
                return;
            }
            for (size_t i = 0; i < count; ++i)
                decode_message(r->GetRepeatedMessage(m, f, static_cast<int>(i)), out[i], issues);
        }
    } else if (f->is_repeated()) {
        ++issues.type_mismatches;
    } else if constexpr (kIsScalar<T>) {
        if (!is_number(t)) {
            ++issues.type_mismatches;
            return;
        }
        take_scalar(m, r, f, -1, out, issues);
    } else if constexpr (std::is_same_v<T, std::string> || IsFixedString<T>::value) {
        if (t != CppType::CPPTYPE_STRING) {
            ++issues.type_mismatches;
            return;
        }
        take_string(r->GetString(m, f), out, issues);
    } else {
        if (t != CppType::CPPTYPE_MESSAGE) {
            ++issues.type_mismatches;
            return;
        }
        decode_message(r->GetMessage(m, f), out, issues);
    }
}

struct DecodeVisitor {
    const gp::Message* m;
    const gp::Descriptor* d;
    const gp::Reflection* r;
    DecodeIssues* issues;
    template <class F>
    void field(const char* name, F& value) {
        const gp::FieldDescriptor* f = d->FindFieldByName(name);
        if (!f) {
            ++issues->missing_fields;
            return;
        }
        get(*m, r, f, value, *issues);
    }
};

template <class T>
void decode_message(const gp::Message& in, T& value, DecodeIssues& issues) {
    DecodeVisitor v{&in, in.GetDescriptor(), in.GetReflection(), &issues};
    reflect_mutable(value, v);
}

}  // namespace codec_detail

// Fills `out` (a message of the twin type, or of any schema with the same
// field names) from `sample`, leaving out the top-level field `skip` if given.
template <class T>
void to_proto(const T& sample, google::protobuf::Message& out, const char* skip = nullptr) {
    codec_detail::encode_message(sample, out, skip);
}

// Fills `sample` from `in`; what did not fit is counted in `issues`.
template <class T>
void from_proto(const google::protobuf::Message& in, T& sample, DecodeIssues& issues) {
    codec_detail::decode_message(in, sample, issues);
}

}  // namespace nirtrack::record
