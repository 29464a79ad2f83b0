// Status and StatusOr: the error model across library and thread boundaries.
//
// Functions that can fail on bad input return a Status (or StatusOr<T>) instead of
// throwing. Codes mirror the reply codes of the wire interface (idl/adpro.idl) so that
// there is exactly one mapping from a core failure to what a robot sees.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

namespace adpro {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,    // the caller's input breaks a documented limit
  kFailedPrecondition, // valid input, but the algorithm cannot produce an answer from it
  kNotFound,           // a file, model or version does not exist
  kOverloaded,
  kDeadlineExceeded,
  kModelUnavailable,
  kInternal,
  kCancelled,         // the requester went away before the answer (nobody to reply to)
};

// Lower-case name of a code, e.g. "invalid_argument".
const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // "invalid_argument: gripper_cloud: ..." (or "ok").
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string message) {
  return Status(StatusCode::kInvalidArgument, std::move(message));
}
inline Status FailedPrecondition(std::string message) {
  return Status(StatusCode::kFailedPrecondition, std::move(message));
}
inline Status NotFound(std::string message) {
  return Status(StatusCode::kNotFound, std::move(message));
}
inline Status Internal(std::string message) {
  return Status(StatusCode::kInternal, std::move(message));
}

// Either a value or a non-OK status.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT: implicit by design
    assert(!status_.ok() && "StatusOr needs a value or a non-OK status");
    if (status_.ok()) status_ = Internal("StatusOr constructed from an OK status without a value");
  }

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }

  const T& value() const& { return *value_; }
  T& value() & { return *value_; }
  T&& value() && { return std::move(*value_); }
  const T& operator*() const& { return *value_; }
  T& operator*() & { return *value_; }
  const T* operator->() const { return &*value_; }
  T* operator->() { return &*value_; }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace adpro
