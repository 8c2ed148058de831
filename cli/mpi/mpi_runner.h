// A recompute's work spread over MPI ranks (docs/mpi.md "Recompute over MPI"; the chunks, tiles
// and the kernel are distinct/profile_runner.h's, paper Sec. 3.3): the exact profile chunks
// (this file's .cpp), the counted tiles without profiles (mpi_counted.cpp) and the approximate
// searches (mpi_search.cpp).
//
// Rank 0 runs the recompute and is the only process that opens the database: it reads the
// descriptors and the stored profiles, decides what is stale, broadcasts each scale's
// descriptors and chunk plan, computes its own share of the chunks, receives the others'
// (a receiver thread: the only thread calling MPI meanwhile), and hands every chunk to the
// recompute in chunk order, which commits it. Chunk c is computed by rank c mod N, each with
// the same kernel call as one process makes, so the results are bit-identical to a
// single-process recompute (tested) and do not depend on N.
//
// Waiting ranks poll (MPI_Test and a short sleep) instead of spinning in MPI's blocking calls,
// so that a rank waiting for work leaves its core to the ranks that compute (OpenMPI's blocking
// calls busy-wait).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "distinct/profile_runner.h"

namespace distinct::mpi {

namespace wire {
struct JobHeader;
}

// What one rank did, for the per-rank report.
struct RankTimes {
  double kernel_seconds = 0;   // computing its chunks
  double send_seconds = 0;     // handing results to rank 0 (waiting for it to take them)
  double wait_seconds = 0;     // rank 0: waiting for other ranks' chunks; others: waiting for work
  double chunks = 0;
  double bytes_sent = 0;       // results sent to rank 0
};

class MpiRunner : public ProfileRunner {
 public:
  // `threads_cap`: at most this many kernel threads per rank (its share of its node's cores).
  MpiRunner(MPI_Comm comm, unsigned threads_cap);
  ~MpiRunner() override;

  Status symmetric(const DescriptorSet& set, const std::vector<SymmetricChunk>& chunks, const ProfileOptions& options,
                   std::span<float> prof, const std::function<Status(std::size_t)>& ready) override;
  Status cross(const DescriptorSet& set, const std::vector<std::vector<std::size_t>>& members,
               const ProfileOptions& options,
               const std::function<Status(std::size_t, std::span<const float>, std::span<const float>)>& ready) override;

  // Without profiles: every rank computes the class-mate keys of its share of the classes
  // (mate_keys with share = rank), summed on every rank; tile t is then counted by the rank
  // chunk_owners gives it, into that rank's own counts, and the counts are summed on rank 0
  // (integers: the sums are one process's whatever the ranks). Each rank sends its keys'
  // share (8 bytes per class-mate entry, in a sum over all ranks) and its counts once (4 bytes).
  Status counted(const DescriptorSet& set, std::span<const int> labels, std::span<const std::size_t> ranked,
                 std::size_t tile_meshes, const ProfileOptions& options, MateKeys& mates, std::vector<std::uint32_t>& counts,
                 const std::function<void(std::size_t, std::size_t)>& progress) override;

  // Rank 0: ends the workers' loops (call once the recompute returned). False when a phase
  // ended early (an error on rank 0 or a rank): the workers may still be sending, and the
  // caller must MPI_Abort instead.
  bool finish();
  // Ranks > 0: computes what rank 0 sends until finish().
  void serve();
  // Every rank: the per-rank report, gathered on rank 0 (empty elsewhere). Call after finish/serve.
  std::vector<RankTimes> gather_times();

  // Approximate: the queries split in equal shares over the ranks, in rank order; each rank
  // loads the very index rank 0 searches (its FLANN tree, vectors and removals, broadcast) and
  // sends back only its lists (4 bytes per neighbour). A kd-tree index (not reproducible on
  // load) is searched on rank 0 alone.
  Status search(const AnnIndex& index, std::span<const float> rows, std::span<const std::size_t> which, std::size_t k,
                int checks, unsigned threads, std::span<std::size_t> ids,
                const std::function<void(std::size_t, std::size_t)>& progress) override;

  int rank() const { return rank_; }
  int size() const { return size_; }

 private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  unsigned threads_cap_;
  bool broken_ = false;        // a phase ended early on rank 0
  std::thread receiver_;       // left running only when broken_
  RankTimes times_;

  // Ranks > 0, one job each (mpi_counted.cpp, mpi_search.cpp).
  void serve_counted(const wire::JobHeader& h, const DescriptorSet& set, const ProfileOptions& po, int delay_ms);
  void serve_search(const wire::JobHeader& h, int delay_ms);
};

}  // namespace distinct::mpi
