// Status and Result<T>: how sigparam reports failures on untrusted data.
// Caller bugs are asserts; bad input is a Status that cannot be dropped silently ([[nodiscard]]).
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace sigparam {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // bad input: malformed file, bad option (message names field and reason)
  kNotFound,            // unknown job, blob, attribute
  kResourceExhausted,   // over a configured limit (mesh size, texture size, queue)
  kFailedPrecondition,  // operation not valid in the current state
  kCancelled,           // the progress callback asked to stop
  kDeadlineExceeded,    // job time limit
  kUnavailable,         // draining / temporarily unavailable
  kInternal,            // a bug or an invariant the code could not keep
  kUnauthenticated,     // no credentials, or credentials that are not well formed
  kPermissionDenied,    // credentials that are well formed but not accepted
};

char const* statusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }
  bool isOk() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return isOk(); }
  StatusCode code() const { return code_; }
  std::string const& message() const { return message_; }
  // "INVALID_ARGUMENT: message"
  std::string toString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status invalidArgument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
inline Status notFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status resourceExhausted(std::string m) {
  return {StatusCode::kResourceExhausted, std::move(m)};
}
inline Status cancelled(std::string m) { return {StatusCode::kCancelled, std::move(m)}; }
inline Status internalError(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

// A value or an error Status. Access to value() of an error is a caller bug (asserted).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}          // NOLINT(implicit)
  Result(Status status) : status_(std::move(status)) {   // NOLINT(implicit)
    assert(!status_.isOk() && "Result constructed from an OK status without a value");
  }
  bool isOk() const { return value_.has_value(); }
  explicit operator bool() const { return isOk(); }
  Status const& status() const { return status_; }
  T& value() & { assert(isOk()); return *value_; }
  T const& value() const& { assert(isOk()); return *value_; }
  T&& value() && { assert(isOk()); return std::move(*value_); }
  T* operator->() { return &value(); }
  T const* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  T const& operator*() const& { return value(); }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace sigparam
