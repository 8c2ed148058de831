// The engine's one way of running work on several threads: a fixed number of workers, the
// calling thread among them, joined before returning. An exception thrown by any worker
// (a detail::Failure, std::bad_alloc, ...) stops the others from taking new work and is
// rethrown in the caller once all have joined, so detail::guarded turns it into a Status
// exactly as on one thread (a bare std::thread would call std::terminate instead).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace distinct::detail {

// Runs worker(w) for w in [0, threads) concurrently (w = 0 on the calling thread) and waits
// for all. threads == 0 counts as 1. The first exception thrown is rethrown; `stop` (if
// given) is set when one is thrown so that long-running workers can give up early.
template <class Worker>
void run_workers(unsigned threads, Worker&& worker, std::atomic<bool>* stop = nullptr) {
  threads = std::max(1u, threads);
  std::exception_ptr error;
  std::mutex mu;
  auto guarded_worker = [&](unsigned w) {
    try {
      worker(w);
    } catch (...) {
      std::lock_guard lock(mu);
      if (!error) error = std::current_exception();
      if (stop) stop->store(true);
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  try {
    for (unsigned w = 1; w < threads; ++w) pool.emplace_back(guarded_worker, w);
  } catch (...) {  // could not start a thread: run with those that did start
  }
  guarded_worker(0);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// Calls body(begin, end, worker) over consecutive ranges of [0, n) of at most `grain` items,
// handed out dynamically to `threads` workers. Each range is processed by exactly one worker;
// `worker` (in [0, threads)) lets a body keep per-thread scratch. Exceptions as run_workers.
template <class Body>
void parallel_for(std::size_t n, unsigned threads, std::size_t grain, Body&& body) {
  if (n == 0) return;
  grain = std::max<std::size_t>(1, grain);
  const std::size_t ranges = (n + grain - 1) / grain;
  threads = unsigned(std::min<std::size_t>(std::max(1u, threads), ranges));
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  run_workers(
      threads,
      [&](unsigned w) {
        for (std::size_t r; !stop.load(std::memory_order_relaxed) && (r = next.fetch_add(1)) < ranges;)
          body(r * grain, std::min(n, (r + 1) * grain), w);
      },
      &stop);
}

}  // namespace distinct::detail
