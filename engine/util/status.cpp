// Status and error-code names (see distinct/status.h).
#include "distinct/status.h"

namespace distinct {

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::ok: return "ok";
    case ErrorCode::invalid_argument: return "invalid_argument";
    case ErrorCode::not_found: return "not_found";
    case ErrorCode::parse_error: return "parse_error";
    case ErrorCode::corruption: return "corruption";
    case ErrorCode::io_error: return "io_error";
    case ErrorCode::not_supported: return "not_supported";
    case ErrorCode::resource_limit: return "resource_limit";
    case ErrorCode::internal: return "internal";
    case ErrorCode::stale: return "stale";
  }
  return "unknown";
}

std::string Status::to_string() const {
  if (ok()) return "ok";
  return std::string(error_code_name(code_)) + ": " + message_;
}

}  // namespace distinct
