// Errors across the library API: every fallible call returns a Status or a Result<T>.
// No exception ever leaves the library; the message names the file and what is wrong.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace distinct {

// What kind of failure a Status reports. Parse errors (bad bytes in an input file) are kept
// apart from I/O errors (the file could not be read at all).
enum class ErrorCode {
  ok = 0,
  invalid_argument,  // a parameter or option is out of range
  not_found,         // a named file or object does not exist
  parse_error,       // an input file is malformed; the message says where
  corruption,        // stored data is damaged, or the file is not a distinct database
  io_error,          // reading or writing failed at the operating-system level
  not_supported,     // a valid but unsupported variant (e.g. binary OFF)
  resource_limit,    // the input would need more memory or time than allowed
  internal,          // a bug: please report it
  stale,             // a stored result exists but is out of date (run recompute), see store.h
};

// Returns a stable lower-case name for `code` ("parse_error", ...).
const char* error_code_name(ErrorCode code);

// The outcome of an operation: ok, or an error code with a human-readable message.
class Status {
 public:
  Status() = default;  // ok
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok_status() { return {}; }
  bool ok() const { return code_ == ErrorCode::ok; }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "parse_error: mesh.off:12: expected 3 coordinates" (or "ok").
  std::string to_string() const;

 private:
  ErrorCode code_ = ErrorCode::ok;  // ok unless an error was reported
  std::string message_;             // empty when ok
};

// Thrown by Result<T>::value() (and * and ->) when the Result holds an error: a bug in the
// caller, which should have checked ok(). The only exception the API throws, and only from
// this inline accessor; what() is the Status's to_string().
class BadResultAccess : public std::logic_error {
 public:
  explicit BadResultAccess(const Status& status)
      : std::logic_error("distinct: value() of a failed Result (" + status.to_string() + ")"), status_(status) {}
  const Status& status() const { return status_; }

 private:
  Status status_;
};

// A value of type T, or the Status saying why there is none.
template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}                       // NOLINT: implicit by design
  Result(Status status) : v_(std::move(status)) {                  // NOLINT: implicit by design
    if (std::get<Status>(v_).ok()) v_ = Status(ErrorCode::internal, "Result built from ok Status");
  }

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  // The value. Throws BadResultAccess when !ok().
  T& value() & {
    check();
    return std::get<T>(v_);
  }
  const T& value() const& {
    check();
    return std::get<T>(v_);
  }
  T&& value() && {
    check();
    return std::get<T>(std::move(v_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  // The error, or an ok Status when a value is held.
  Status status() const { return ok() ? Status() : std::get<Status>(v_); }

 private:
  void check() const {
    if (!ok()) throw BadResultAccess(std::get<Status>(v_));
  }
  std::variant<T, Status> v_;
};

}  // namespace distinct
