// Status and Result: the error values every nirtrack library returns.
//
// No exception crosses a library boundary. A function that can fail returns
// `Status` (or `Result<T>` when it also produces a value); the message carries
// the context a person needs to fix the problem ("config.yaml:12: key
// 'dds.domain_id': 300 is outside [0, 232]"), and callers add context by early
// return: `if (!s) return s.with_context("loading calibration");`.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace nirtrack {

class [[nodiscard]] Status {
public:
    Status() = default;  // ok
    static Status ok() { return Status(); }
    static Status error(std::string message) { return Status(std::move(message)); }

    bool is_ok() const { return !message_.has_value(); }
    explicit operator bool() const { return is_ok(); }
    // Empty for an ok status.
    const std::string& message() const {
        static const std::string empty;
        return message_ ? *message_ : empty;
    }
    // "context: message"; an ok status stays ok.
    Status with_context(const std::string& context) const {
        return is_ok() ? *this : Status(context + ": " + *message_);
    }

private:
    explicit Status(std::string message) : message_(std::move(message)) {}
    std::optional<std::string> message_;
};

// A value or an error Status.
template <class T>
class [[nodiscard]] Result {
public:
    Result(T value) : value_(std::move(value)) {}          // NOLINT: implicit on purpose
    Result(Status status) : status_(std::move(status)) {}  // NOLINT
    static Result error(std::string message) { return Result(Status::error(std::move(message))); }

    bool is_ok() const { return value_.has_value(); }
    explicit operator bool() const { return is_ok(); }
    const Status& status() const { return status_; }
    const std::string& message() const { return status_.message(); }
    T& value() & { return *value_; }
    const T& value() const& { return *value_; }
    T&& value() && { return std::move(*value_); }
    T* operator->() { return &*value_; }
    const T* operator->() const { return &*value_; }
    T& operator*() { return *value_; }
    const T& operator*() const { return *value_; }

private:
    std::optional<T> value_;
    Status status_;
};

}  // namespace nirtrack
