// Stops OpenBLAS's own thread pool in a process that never gives it work.
//
// The pthreads build of OpenBLAS (Debian's default libopenblas0) starts nproc - 1 threads
// when the library loads, and each spins (sched_yield) for ~2^28 cycles waiting for work
// before it sleeps. The engine never gives them any: its workers each run a single-threaded
// sgemm (engine/util/blas.h). On a 2-core machine the spin takes a core from the first
// ~0.1 s of every command, beside the damage check and the reads of an incremental
// recompute (perf: 0.125 s of CPU in the pool thread; the add-one-mesh recompute of
// docs/measurements.md 1.36 -> 1.29 s, medians of 5 alternating runs each).
//
// blas_thread_shutdown_ is what OpenBLAS calls itself before a fork (it joins the threads,
// and a later multi-threaded call would start them again); with the thread count set to 1
// first, nothing in this process asks for them again. Both are weak: a BLAS without them
// (an OpenMP or serial OpenBLAS, another BLAS) leaves this a no-op.
#pragma once

extern "C" {
int blas_thread_shutdown_(void) __attribute__((weak));
void openblas_set_num_threads(int) __attribute__((weak));
}

namespace distinct::cli {

inline void stop_blas_pool() {
  if (openblas_set_num_threads == nullptr || blas_thread_shutdown_ == nullptr) return;
  openblas_set_num_threads(1);
  blas_thread_shutdown_();
}

}  // namespace distinct::cli
