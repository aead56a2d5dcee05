// Maps each generated message type to its fastddsgen PubSubType, and tells
// whether it carries a `header` (so writers can set seq and readers count gaps).
#pragma once

#include <type_traits>

#include "nirtrack/msg/all.h"

namespace nirtrack::dds {

template <class T>
struct PubSubTypeOf;

#define NIRTRACK_PUBSUB_TRAIT(ns, Name)    \
    template <>                            \
    struct PubSubTypeOf<ns::Name> {        \
        using type = ns::Name##PubSubType; \
    };
NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_PUBSUB_TRAIT)
#undef NIRTRACK_PUBSUB_TRAIT

template <class T, class = void>
struct HasHeader : std::false_type {};
template <class T>
struct HasHeader<T, std::void_t<decltype(std::declval<T&>().header().seq(uint64_t{}))>> : std::true_type {};
template <class T>
inline constexpr bool kHasHeader = HasHeader<T>::value;

}  // namespace nirtrack::dds
