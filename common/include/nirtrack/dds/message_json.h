// JSON and readable text of any nirtrack message, through the reflection
// generated from the IDL (tools/idl_reflect.py). Used by `nirtrack echo`.
//
// Field order follows the IDL. Enums print as their names, NaN/inf as null,
// bounded strings as strings. Long arrays of numbers (image bytes, depth
// values) are summarised as {"length": N, "head": [first items]} unless
// JsonOptions::max_array_items is 0 (everything); arrays of structures (the
// markers of a MarkerArray, the tools of a ToolPoseArray) are always whole.
#pragma once

#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <vector>

#include "nirtrack/msg/all.h"

namespace nirtrack::dds {

struct JsonOptions {
    size_t max_array_items = 16;  // 0: print whole arrays
};

using Json = nlohmann::ordered_json;

namespace detail {

template <class T>
struct IsVector : std::false_type {};
template <class T, class A>
struct IsVector<std::vector<T, A>> : std::true_type {};
template <class T>
struct IsStdArray : std::false_type {};
template <class T, size_t N>
struct IsStdArray<std::array<T, N>> : std::true_type {};
template <class T, class = void>
struct IsFixedString : std::false_type {};
template <class T>
struct IsFixedString<T, std::void_t<decltype(std::declval<const T&>().to_string()),
                                    decltype(std::declval<const T&>().c_str())>> : std::true_type {};

template <class T>
Json encode(const T& value, const JsonOptions& options);

struct JsonVisitor {
    Json* object;
    const JsonOptions* options;
    template <class F>
    void field(const char* name, const F& value) {
        (*object)[name] = encode(value, *options);
    }
};

template <class T>
Json encode(const T& value, const JsonOptions& options) {
    if constexpr (std::is_same_v<T, bool>) {
        return value;
    } else if constexpr (std::is_enum_v<T>) {
        return to_string(value);
    } else if constexpr (std::is_floating_point_v<T>) {
        return std::isfinite(value) ? Json(value) : Json(nullptr);
    } else if constexpr (std::is_arithmetic_v<T>) {
        return value;
    } else if constexpr (std::is_same_v<T, std::string>) {
        return value;
    } else if constexpr (IsFixedString<T>::value) {
        return value.to_string();
    } else if constexpr (IsVector<T>::value || IsStdArray<T>::value) {
        Json items = Json::array();
        const size_t n = value.size();
        constexpr bool numbers = std::is_arithmetic_v<typename T::value_type>;
        const size_t shown =
            !numbers || options.max_array_items == 0 ? n : std::min(n, options.max_array_items);
        for (size_t i = 0; i < shown; ++i) items.push_back(encode(value[i], options));
        if (shown == n) return items;
        Json summary = Json::object();
        summary["length"] = n;
        summary["head"] = std::move(items);
        return summary;
    } else {
        Json object = Json::object();
        JsonVisitor visitor{&object, &options};
        reflect(value, visitor);  // generated, found by ADL
        return object;
    }
}

}  // namespace detail

template <class T>
Json to_json(const T& message, const JsonOptions& options = {}) {
    return detail::encode(message, options);
}

// Indented "key: value" text of a JSON value (YAML-like), for people.
std::string json_to_text(const Json& value);

}  // namespace nirtrack::dds
