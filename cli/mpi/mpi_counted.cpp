// Exact distinction without profiles over MPI ranks (docs/scale.md "Over MPI ranks"; the
// counting is distinct/profile_runner.h's count_tile, paper Sec. 3.3): every rank counts its
// tiles (chunk_owners of their work) into counts of its own, and the counts are summed on
// rank 0. Messages: the job (send_job), then the plan (labels + 1, the ranked meshes, the
// class-mate offsets, the tiles) and the class-mate keys, broadcast; then two reductions (the
// ranks that failed, the counts).
#include "mpi/mpi_runner.h"

#include <algorithm>
#include <cstdio>

#include "mpi/wire.h"

namespace distinct::mpi {

using namespace wire;

namespace {

// Every rank of a counting job: its own tiles into `counts`, then the number of ranks that
// failed and the counts summed on rank 0. A rank > 0 that fails says why on its stderr.
Status count_share(MPI_Comm comm, int rank, int size, const DescriptorSet& set, std::span<const int> labels,
                   const MateKeys& mates, const std::vector<CountTile>& tiles, const ProfileOptions& po,
                   std::span<std::uint32_t> counts, RankTimes& times, int delay_ms,
                   const std::function<void(std::size_t, std::size_t)>& progress) {
  const std::vector<int> owner = chunk_owners(counted_work(set.mesh_offsets, mates, tiles), size);
  const std::size_t mine = std::size_t(std::count(owner.begin(), owner.end(), rank));
  std::size_t done = 0;
  Status st;
  for (std::size_t t = 0; t < tiles.size() && st.ok(); ++t) {
    if (owner[t] != rank) continue;
    const auto t0 = Clock::now();
    st = count_tile(set, labels, mates, tiles[t], po, counts);
    times.kernel_seconds += seconds_since(t0);
    times.chunks += 1;
    if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    if (progress) progress(++done, mine);
  }
  if (!st.ok() && rank != 0) std::fprintf(stderr, "distinct-mpi rank %d: %s\n", rank, st.message().c_str());
  const auto t_send = Clock::now();
  std::uint64_t failed = st.ok() ? 0 : 1;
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

Status MpiRunner::counted(const DescriptorSet& set, std::span<const int> labels, const MateKeys& mates,
                          const std::vector<CountTile>& tiles, const ProfileOptions& options, std::span<std::uint32_t> counts,
                          const std::function<void(std::size_t, std::size_t)>& progress) {
  ProfileOptions po = options;
  po.threads = std::min(std::max(1u, options.threads), threads_cap_);
  if (size_ == 1) return ProfileRunner::counted(set, labels, mates, tiles, po, counts, progress);
  if (broken_) return Status(ErrorCode::internal, "an earlier MPI phase ended early");
  send_job({kCounted, set.rows(), set.dimension, set.meshes(), po.threads, po.block_rows, tiles.size(), mates.keys.size()},
           set, comm_);
  std::vector<std::uint64_t> plan(labels.begin(), labels.end());  // labels + 1 (unlabelled: 0)
  for (std::uint64_t& l : plan) l += 1;
  plan.push_back(mates.meshes.size());
  plan.insert(plan.end(), mates.meshes.begin(), mates.meshes.end());
  plan.insert(plan.end(), mates.offsets.begin(), mates.offsets.end());
  for (const CountTile& t : tiles) plan.insert(plan.end(), {t.q_begin, t.q_end, t.t_begin, t.t_end, std::uint64_t(t.both)});
  std::uint64_t plan_size = plan.size();
  bcast(&plan_size, 1, comm_);
  bcast(plan.data(), plan.size(), comm_);
  if (!mates.keys.empty()) bcast(const_cast<std::uint64_t*>(mates.keys.data()), mates.keys.size(), comm_);
  return count_share(comm_, rank_, size_, set, labels, mates, tiles, po, counts, times_, 0, progress);
}

void MpiRunner::serve_counted(const JobHeader& h, const DescriptorSet& set, const ProfileOptions& po, int delay_ms) {
  std::uint64_t plan_size = 0;
  bcast(&plan_size, 1, comm_);
  std::vector<std::uint64_t> plan(plan_size);
  bcast(plan.data(), plan.size(), comm_);
  std::vector<int> labels(h.meshes);
  for (std::size_t l = 0; l < h.meshes; ++l) labels[l] = int(plan[l]) - 1;
  MateKeys mates;
  std::size_t at = h.meshes;
  const std::size_t ranked = plan[at++];
  mates.meshes.assign(plan.begin() + std::ptrdiff_t(at), plan.begin() + std::ptrdiff_t(at + ranked));
  at += ranked;
  std::size_t ranked_rows = 0;
  for (std::size_t l : mates.meshes) ranked_rows += set.mesh_offsets[l + 1] - set.mesh_offsets[l];
  mates.offsets.assign(plan.begin() + std::ptrdiff_t(at), plan.begin() + std::ptrdiff_t(at + ranked_rows + 1));
  at += ranked_rows + 1;
  std::vector<CountTile> tiles(h.chunks);
  for (CountTile& t : tiles) {
    t = {plan[at], plan[at + 1], plan[at + 2], plan[at + 3], plan[at + 4] != 0};
    at += 5;
  }
  mates.keys.resize(h.members);
  if (!mates.keys.empty()) bcast(mates.keys.data(), mates.keys.size(), comm_);
  std::vector<std::uint32_t> counts(mates.keys.size(), 0);
  (void)count_share(comm_, rank_, size_, set, labels, mates, tiles, po, counts, times_, delay_ms, {});
}

}  // namespace distinct::mpi
