// Wall time of the engine's reports (seconds spent per stage): one monotonic clock.
#pragma once

#include <chrono>

namespace distinct::detail {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace distinct::detail
