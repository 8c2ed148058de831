// `distinct-mpi recompute DB ...`: `distinct recompute` with its work spread over MPI ranks:
// the exact profiles, the counts of the mode without profiles, the approximate searches
// (docs/mpi.md "Recompute over MPI"; mpi_runner.h says how the work is split).
//
//   mpirun -np N distinct-mpi recompute DB [the options of distinct recompute]
//
// A separate executable rather than MPI inside `distinct`: every other command (and every app
// linking the library) stays free of MPI's runtime, its start-up and its process model, and
// `distinct` keeps running where no MPI is installed. Rank 0 parses the command line, opens the
// database and prints what `distinct recompute` prints, then one line per rank on stderr;
// the other ranks compute what rank 0 sends them and never open the database. Exit codes as
// `distinct`'s; a failure inside a running phase ends every rank (MPI_Abort) after rank 0 has
// reported it, and the database keeps every chunk committed before it.
#include <mpi.h>
#include <sched.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>
#include <thread>

#include "blas_pool.h"
#include "commands.h"
#include "mpi/mpi_runner.h"

namespace {

// The ranks on this rank's node, for its share of the cores.
int ranks_on_node(MPI_Comm comm) {
  MPI_Comm node;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int n = 1;
  MPI_Comm_size(node, &n);
  MPI_Comm_free(&node);
  return n;
}

int run_rank0(distinct::mpi::MpiRunner& runner, int argc, char** argv) {
  CLI::App app{"distinct-mpi: distinct recompute with its work over MPI ranks (exact profiles or counts, approximate searches)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "distinct-mpi 0.1.0");
  int exit_code = 0;
  distinct::cli::add_recompute(app, exit_code, &runner);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  distinct::cli::stop_blas_pool();
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (provided < MPI_THREAD_SERIALIZED && size > 1) {
    if (rank == 0) std::cerr << "distinct-mpi: this MPI library does not provide MPI_THREAD_SERIALIZED\n";
    MPI_Finalize();
    return 1;
  }
  // Each rank's threads: its share of its node's cores, and no more than the cores it may run
  // on (mpirun binds each of 2 or fewer ranks to one core unless told --bind-to none).
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const unsigned share = std::max(1u, cores / unsigned(ranks_on_node(MPI_COMM_WORLD)));
  cpu_set_t mask;
  const unsigned usable = sched_getaffinity(0, sizeof mask, &mask) == 0 ? unsigned(CPU_COUNT(&mask)) : cores;
  if (rank == 0 && usable < share)
    std::cerr << "distinct-mpi: rank 0 may run on " << usable << " of the " << share
              << " cores that are its share of the node (mpirun binds ranks to cores): each rank uses " << usable
              << " thread(s); `mpirun --bind-to none` lets each use its share\n";
  distinct::mpi::MpiRunner runner(MPI_COMM_WORLD, std::max(1u, std::min(usable, share)));
  int rc = 0;
  try {
    if (rank == 0) {
      rc = run_rank0(runner, argc, argv);
      std::cout.flush();
      if (!runner.finish()) {
        std::cerr << "distinct-mpi: stopping every rank\n";
        MPI_Abort(MPI_COMM_WORLD, rc ? rc : 1);
      }
    } else {
      runner.serve();
    }
  } catch (const std::exception& e) {
    std::cerr << "distinct-mpi: rank " << rank << ": internal error: " << e.what() << "\n";
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  const std::vector<distinct::mpi::RankTimes> times = runner.gather_times();
  double chunks = 0;  // no per-rank report when no profile was computed
  for (const auto& t : times) chunks += t.chunks;
  for (std::size_t r = 0; r < times.size() && size > 1 && chunks > 0; ++r)
    std::fprintf(stderr, "distinct-mpi: rank %zu: %.0f chunks, kernel %.2f s, sending %.2f s, waiting %.2f s, %.1f MB sent\n",
                 r, times[r].chunks, times[r].kernel_seconds, times[r].send_seconds, times[r].wait_seconds,
                 times[r].bytes_sent / 1e6);
  MPI_Finalize();
  return rc;
}
