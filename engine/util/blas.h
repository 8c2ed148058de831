// OpenBLAS thread control shared by the engine's matrix-product users (distance profiles,
// retrieval): our workers each run a single-threaded sgemm.
#pragma once

#include <cblas.h>

#include <mutex>

namespace distinct::detail {

// OpenBLAS's thread count is process-wide. While any engine sgemm user runs, it is 1 (our
// workers each run a single-threaded sgemm); the first computation to start saves the
// caller's setting and the last to finish restores it, on every exit path. Documented in
// distinct/distinction.h. A count already 1 is left alone: setting it starts OpenBLAS's pool
// again after it was stopped (cli/blas_pool.h), and its threads would spin for ~0.1 s.
class SingleThreadedBlas {
 public:
  SingleThreadedBlas() {
    std::lock_guard lock(mu());
    if (users()++ == 0) {
      saved() = openblas_get_num_threads();
      if (saved() != 1) openblas_set_num_threads(1);
    }
  }
  ~SingleThreadedBlas() {
    std::lock_guard lock(mu());
    if (--users() == 0 && saved() != 1) openblas_set_num_threads(saved());
  }
  SingleThreadedBlas(const SingleThreadedBlas&) = delete;
  SingleThreadedBlas& operator=(const SingleThreadedBlas&) = delete;

 private:
  static std::mutex& mu() {
    static std::mutex m;
    return m;
  }
  static int& users() {
    static int n = 0;
    return n;
  }
  static int& saved() {
    static int n = 1;
    return n;
  }
};

}  // namespace distinct::detail
