// Internal error plumbing: deep code throws Failure, the public entry points catch it and
// return a Status. Nothing here is installed; no exception leaves the library.
#pragma once

#include <exception>
#include <new>
#include <string>
#include <utility>

#include "distinct/status.h"

namespace distinct::detail {

struct Failure {
  Status status;
};

[[noreturn]] inline void fail(ErrorCode code, std::string message) {
  throw Failure{Status(code, std::move(message))};
}

// Runs f() and converts any escaping exception to a Status. f returns Status or Result<T>.
template <class F>
auto guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Failure& e) {
    return e.status;
  } catch (const std::bad_alloc&) {
    return Status(ErrorCode::resource_limit, "out of memory");
  } catch (const std::exception& e) {
    return Status(ErrorCode::internal, std::string("unexpected exception: ") + e.what());
  }
}

}  // namespace distinct::detail
