// Exact distinction without profiles over MPI ranks (docs/scale.md "Over MPI ranks"; the
// class-mate pass and the counting are distinct/profile_runner.h's mate_keys and count_tile,
// paper Sec. 3.3): every rank computes the class-mate keys of its share of the classes
// (mate_keys' balance of their work) and the keys are summed on every rank (each entry is
// computed by one rank, the others' are 0); then every rank counts its tiles (chunk_owners of
// their work) into counts of its own, and the counts are summed on rank 0. Nothing of the
// pass stays serial on rank 0. Messages: the job (send_job), the plan (labels + 1, the ranked
// meshes) broadcast; then the ranks that failed the pass and the keys, summed on every rank;
// then the ranks that failed counting and the counts, summed on rank 0.
#include "mpi/mpi_runner.h"

#include <algorithm>
#include <cstdio>

#include "mpi/wire.h"

namespace distinct::mpi {

using namespace wire;

namespace {

// Every rank of a counting job, after the plan: its classes' keys, the keys summed on every
// rank, its own tiles into `counts`, then the number of ranks that failed and the counts
// summed on rank 0. A rank > 0 that fails says why on its stderr.
Status count_share(MPI_Comm comm, int rank, int size, const DescriptorSet& set, std::span<const int> labels,
                   std::span<const std::size_t> ranked, std::size_t tile_meshes, const ProfileOptions& po, MateKeys& mates,
                   std::vector<std::uint32_t>& counts, RankTimes& times, int delay_ms,
                   const std::function<void(std::size_t, std::size_t)>& progress) {
  auto complain = [rank](const Status& st) {
    if (!st.ok() && rank != 0) std::fprintf(stderr, "distinct-mpi rank %d: %s\n", rank, st.message().c_str());
  };
  const auto t_mates = Clock::now();
  Status st = mate_keys(set, labels, ranked, po, mates, rank, size);
  times.kernel_seconds += seconds_since(t_mates);
  complain(st);
  const auto t_keys = Clock::now();
  std::uint64_t failed = st.ok() ? 0 : 1;
  allreduce_sum(&failed, 1, comm);  // every rank stops here when one failed: the keys' sizes may differ
  if (failed > 0) {
    if (!st.ok()) return st;
    return Status(ErrorCode::internal, std::to_string(failed) + " rank(s) failed the class-mate pass (see their messages)");
  }
  if (!mates.keys.empty()) allreduce_sum(mates.keys.data(), mates.keys.size(), comm);
  (rank == 0 ? times.wait_seconds : times.send_seconds) += seconds_since(t_keys);
  if (rank != 0) times.bytes_sent += double(mates.keys.size() * sizeof(std::uint64_t));
  const std::vector<CountTile> tiles = count_tiles(set.meshes(), mates, tile_meshes);
  counts.assign(mates.keys.size(), 0);
  const std::vector<int> owner = chunk_owners(counted_work(set.mesh_offsets, mates, tiles), size);
  const std::size_t mine = std::size_t(std::count(owner.begin(), owner.end(), rank));
  std::size_t done = 0;
  for (std::size_t t = 0; t < tiles.size() && st.ok(); ++t) {
    if (owner[t] != rank) continue;
    const auto t0 = Clock::now();
    st = count_tile(set, labels, mates, tiles[t], po, counts);
    times.kernel_seconds += seconds_since(t0);
    times.chunks += 1;
    if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    if (progress) progress(++done, mine);
  }
  complain(st);
  const auto t_send = Clock::now();
  failed = st.ok() ? 0 : 1;
  reduce_sum(&failed, 1, rank == 0, comm);
  if (!counts.empty()) reduce_sum(counts.data(), counts.size(), rank == 0, comm);
  if (rank != 0) {
    times.send_seconds += seconds_since(t_send);
    times.bytes_sent += double(counts.size() * sizeof(std::uint32_t));
  } else {
    times.wait_seconds += seconds_since(t_send);
  }
  if (!st.ok()) return st;
  if (rank == 0 && failed > 0) return Status(ErrorCode::internal, std::to_string(failed) + " rank(s) failed counting (see their messages)");
  return {};
}

}  // namespace

Status MpiRunner::counted(const DescriptorSet& set, std::span<const int> labels, std::span<const std::size_t> ranked,
                          std::size_t tile_meshes, const ProfileOptions& options, MateKeys& mates,
                          std::vector<std::uint32_t>& counts, const std::function<void(std::size_t, std::size_t)>& progress) {
  ProfileOptions po = options;
  po.threads = std::min(std::max(1u, options.threads), threads_cap_);
  if (size_ == 1) return ProfileRunner::counted(set, labels, ranked, tile_meshes, po, mates, counts, progress);
  if (broken_) return Status(ErrorCode::internal, "an earlier MPI phase ended early");
  if (labels.size() != set.meshes()) return Status(ErrorCode::invalid_argument, "counted: one label per mesh of the set");
  send_job({kCounted, set.rows(), set.dimension, set.meshes(), po.threads, po.block_rows, tile_meshes, ranked.size()}, set,
           comm_);
  std::vector<std::uint64_t> plan(labels.begin(), labels.end());  // labels + 1 (unlabelled: 0), the ranked meshes
  for (std::uint64_t& l : plan) l += 1;
  plan.insert(plan.end(), ranked.begin(), ranked.end());
  bcast(plan.data(), plan.size(), comm_);
  return count_share(comm_, rank_, size_, set, labels, ranked, tile_meshes, po, mates, counts, times_, 0, progress);
}

void MpiRunner::serve_counted(const JobHeader& h, const DescriptorSet& set, const ProfileOptions& po, int delay_ms) {
  std::vector<std::uint64_t> plan(h.meshes + h.members);
  bcast(plan.data(), plan.size(), comm_);
  std::vector<int> labels(h.meshes);
  for (std::size_t l = 0; l < h.meshes; ++l) labels[l] = int(plan[l]) - 1;
  const std::vector<std::size_t> ranked(plan.begin() + std::ptrdiff_t(h.meshes), plan.end());
  MateKeys mates;
  std::vector<std::uint32_t> counts;
  (void)count_share(comm_, rank_, size_, set, labels, ranked, h.chunks, po, mates, counts, times_, delay_ms, {});
}

}  // namespace distinct::mpi
