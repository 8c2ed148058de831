// The profile chunks of an exact recompute over MPI ranks: see mpi_runner.h.
//
// Messages (all on the runner's communicator):
//   a job, broadcast by rank 0: a header (kind, rows, dimension, meshes, threads, block rows,
//     chunks, members), the mesh offsets, the descriptors (in pieces: MPI counts are int), and
//     the plan (symmetric: each chunk's first and end mesh; cross: each chunk's member count
//     and the members);
//   a result, rank r -> 0 for each chunk c it owns (chunk_owners): a header {c, error code, floats,
//     message bytes} (tag 1), then the floats (tag 2, in pieces) or the error message (tag 3).
//     Symmetric: the chunk's rows at meshes >= begin, then the rows of later meshes at the
//     chunk's meshes; cross: `out`, then `back`.
#include "mpi/mpi_runner.h"

#include "mpi/wire.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>

namespace distinct::mpi {
namespace {

using namespace wire;

// State shared by rank 0's computing thread and its receiver thread; on the heap so that an
// abandoned receiver (a phase that ended early) never touches freed memory.
struct Inbox {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<char> arrived;
  std::vector<std::vector<float>> results;  // cross: each chunk's out + back until delivered
  Status error;
  bool abandoned = false;  // set by rank 0 when it gives up: the receiver touches nothing more
  double wait_seconds = 0;
};

}  // namespace

MpiRunner::MpiRunner(MPI_Comm comm, unsigned threads_cap) : comm_(comm), threads_cap_(std::max(1u, threads_cap)) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

MpiRunner::~MpiRunner() {
  if (receiver_.joinable()) receiver_.detach();  // only when broken_: the caller aborts
}

// Rank 0's side of one phase: the job is broadcast, then the receiver thread takes the other
// ranks' results while this thread computes its own chunks and delivers every chunk in order.
// `unpack(c, floats, inbox)` stores a received result (called under the inbox lock);
// `compute(c)` computes an own chunk; `deliver(c)` hands chunk c to the recompute.
namespace {

template <class Unpack, class Compute, class Deliver>
Status run_phase(MPI_Comm comm, const std::vector<int>& owner, const std::shared_ptr<Inbox>& inbox,
                 std::thread& receiver, bool& broken, RankTimes& times,
                 std::function<std::size_t(std::size_t)> result_floats, Unpack unpack, Compute compute, Deliver deliver) {
  const std::size_t chunks = owner.size();
  inbox->arrived.assign(chunks, 0);
  std::size_t expected = 0;
  for (int o : owner) expected += o != 0;
  receiver = std::thread([comm, expected, inbox, result_floats, unpack]() mutable {
    std::vector<float> buf;
    for (std::size_t k = 0; k < expected; ++k) {
      MPI_Status st;
      for (;;) {
        int flag = 0;
        MPI_Iprobe(MPI_ANY_SOURCE, kHeaderTag, comm, &flag, &st);
        if (flag) break;
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      std::uint64_t h[4];
      MPI_Recv(h, 4, MPI_UINT64_T, st.MPI_SOURCE, kHeaderTag, comm, MPI_STATUS_IGNORE);
      if (h[1] != 0) {
        std::string message(h[3], '\0');
        recv(message.data(), message.size(), st.MPI_SOURCE, kMessageTag, comm);
        std::lock_guard lock(inbox->mu);
        inbox->error = Status(ErrorCode(h[1]), "rank " + std::to_string(st.MPI_SOURCE) + ": " + message);
        inbox->cv.notify_all();
        return;
      }
      if (h[0] >= inbox->arrived.size() || h[2] != result_floats(h[0])) {
        std::lock_guard lock(inbox->mu);
        inbox->error = Status(ErrorCode::internal, "rank " + std::to_string(st.MPI_SOURCE) + " sent a malformed result");
        inbox->cv.notify_all();
        return;
      }
      buf.resize(h[2]);
      recv(buf.data(), buf.size(), st.MPI_SOURCE, kDataTag, comm);
      std::lock_guard lock(inbox->mu);
      if (inbox->abandoned) return;
      unpack(std::size_t(h[0]), buf, *inbox);
      inbox->arrived[h[0]] = 1;
      inbox->cv.notify_all();
    }
  });
  auto give_up = [&](Status s) {
    std::lock_guard lock(inbox->mu);
    inbox->abandoned = true;
    broken = true;
    return s;
  };
  std::size_t next = 0;
  auto deliver_ready = [&]() -> Status {
    for (;;) {
      {
        std::lock_guard lock(inbox->mu);
        if (!inbox->error.ok()) return inbox->error;
        if (next >= chunks || !inbox->arrived[next]) return {};
      }
      if (Status s = deliver(next); !s.ok()) return s;
      ++next;
    }
  };
  for (std::size_t c = 0; c < chunks; ++c) {
    if (owner[c] != 0) continue;
    const auto t = Clock::now();
    Status s = compute(c);
    times.kernel_seconds += seconds_since(t);
    times.chunks += 1;
    if (!s.ok()) return give_up(s);
    {
      std::lock_guard lock(inbox->mu);
      inbox->arrived[c] = 1;
    }
    if (Status d = deliver_ready(); !d.ok()) return give_up(d);
  }
  while (next < chunks) {
    const auto t = Clock::now();
    {
      std::unique_lock lock(inbox->mu);
      inbox->cv.wait(lock, [&] { return !inbox->error.ok() || inbox->arrived[next]; });
    }
    times.wait_seconds += seconds_since(t);
    if (Status d = deliver_ready(); !d.ok()) return give_up(d);
  }
  receiver.join();
  return {};
}

}  // namespace

Status MpiRunner::symmetric(const DescriptorSet& set, const std::vector<SymmetricChunk>& chunks,
                            const ProfileOptions& options, std::span<float> prof,
                            const std::function<Status(std::size_t)>& ready) {
  ProfileOptions po = options;
  po.threads = std::min(std::max(1u, options.threads), threads_cap_);
  if (size_ == 1) return ProfileRunner::symmetric(set, chunks, po, prof, ready);
  if (broken_) return Status(ErrorCode::internal, "an earlier MPI phase ended early");
  send_job({kSymmetric, set.rows(), set.dimension, set.meshes(), po.threads, po.block_rows, chunks.size(), 0}, set, comm_);
  std::vector<std::uint64_t> plan;
  for (const SymmetricChunk& c : chunks) plan.insert(plan.end(), {c.begin, c.end});
  bcast(plan.data(), plan.size(), comm_);
  const std::vector<std::size_t>& offsets = set.mesh_offsets;
  auto inbox = std::make_shared<Inbox>();
  float* matrix = prof.data();
  return run_phase(
      comm_, chunk_owners(symmetric_work(offsets, chunks), size_), inbox, receiver_, broken_, times_,
      [offsets, chunks](std::size_t c) { return symmetric_result_floats(offsets, chunks[c]); },
      [offsets, chunks, matrix](std::size_t c, const std::vector<float>& buf, Inbox&) {
        walk_symmetric(offsets, chunks[c], [&](std::size_t to, std::size_t from, std::size_t n) {
          std::memcpy(matrix + to, buf.data() + from, n * sizeof(float));
        });
      },
      [&](std::size_t c) { return compute_symmetric_chunk(set, chunks[c], po, prof); },
      [&](std::size_t c) { return ready(c); });
}

Status MpiRunner::cross(const DescriptorSet& set, const std::vector<std::vector<std::size_t>>& members,
                        const ProfileOptions& options,
                        const std::function<Status(std::size_t, std::span<const float>, std::span<const float>)>& ready) {
  ProfileOptions po = options;
  po.threads = std::min(std::max(1u, options.threads), threads_cap_);
  if (size_ == 1) return ProfileRunner::cross(set, members, po, ready);
  if (broken_) return Status(ErrorCode::internal, "an earlier MPI phase ended early");
  std::vector<std::uint64_t> counts, flat;
  for (const auto& mem : members) {
    counts.push_back(mem.size());
    flat.insert(flat.end(), mem.begin(), mem.end());
  }
  send_job({kCross, set.rows(), set.dimension, set.meshes(), po.threads, po.block_rows, members.size(), flat.size()}, set,
           comm_);
  bcast(counts.data(), counts.size(), comm_);
  bcast(flat.data(), flat.size(), comm_);
  // Sizes of chunk c's out (its members' rows x meshes) and back (rows x members).
  auto out_floats = [&set, &members](std::size_t c) {
    std::size_t rows = 0;
    for (std::size_t l : members[c]) rows += set.mesh_offsets[l + 1] - set.mesh_offsets[l];
    return rows * set.meshes();
  };
  std::vector<std::size_t> out_size(members.size()), total(members.size());
  for (std::size_t c = 0; c < members.size(); ++c) {
    out_size[c] = out_floats(c);
    total[c] = out_size[c] + set.rows() * members[c].size();
  }
  auto inbox = std::make_shared<Inbox>();
  inbox->results.resize(members.size());
  return run_phase(
      comm_, chunk_owners(cross_work(set.mesh_offsets, members), size_), inbox, receiver_, broken_, times_, [total](std::size_t c) { return total[c]; },
      [](std::size_t c, std::vector<float>& buf, Inbox& in) { in.results[c] = std::move(buf); },
      [&](std::size_t c) {
        std::vector<float> out, back;
        Status s = compute_cross_chunk(set, members[c], po, out, back);
        out.insert(out.end(), back.begin(), back.end());
        std::lock_guard lock(inbox->mu);
        inbox->results[c] = std::move(out);
        return s;
      },
      [&](std::size_t c) {
        std::vector<float> r;
        {
          std::lock_guard lock(inbox->mu);
          r = std::move(inbox->results[c]);
        }
        const std::span<const float> all(r);
        return ready(c, all.subspan(0, out_size[c]), all.subspan(out_size[c]));
      });
}

bool MpiRunner::finish() {
  if (rank_ != 0 || size_ == 1) return !broken_;
  if (broken_) return false;
  JobHeader h;
  bcast(reinterpret_cast<std::uint64_t*>(&h), kHeaderWords, comm_);
  return true;
}

void MpiRunner::serve() {
  if (rank_ == 0) return;
  // For the kill tests only (tests/mpi/mpi_test.sh): a pause after each chunk this rank
  // computes, so that a run lasts long enough to be killed between commits. Changes no value.
  const char* delay_env = std::getenv("DISTINCT_MPI_TEST_DELAY_MS");
  const int delay_ms = delay_env ? std::atoi(delay_env) : 0;
  std::vector<float> prof, out, back;
  for (;;) {
    JobHeader h;
    const auto t_wait = Clock::now();
    bcast(reinterpret_cast<std::uint64_t*>(&h), kHeaderWords, comm_);
    times_.wait_seconds += seconds_since(t_wait);
    if (h.kind == kExit) return;
    if (h.kind == kSearch) {
      serve_search(h, delay_ms);
      continue;
    }
    std::vector<std::uint64_t> off(h.meshes + 1);
    bcast(off.data(), off.size(), comm_);
    std::vector<float> data(h.rows * h.dimension);
    bcast(data.data(), data.size(), comm_);
    DescriptorSet set;
    set.data = data;
    set.dimension = h.dimension;
    set.mesh_offsets.assign(off.begin(), off.end());
    const std::vector<std::size_t>& offsets = set.mesh_offsets;
    ProfileOptions po;
    po.threads = std::min<unsigned>(unsigned(h.threads), threads_cap_);
    po.block_rows = h.block_rows;
    if (h.kind == kCounted) {
      serve_counted(h, set, po, delay_ms);
      continue;
    }
    std::vector<SymmetricChunk> chunks;
    std::vector<std::vector<std::size_t>> members;
    if (h.kind == kSymmetric) {
      std::vector<std::uint64_t> plan(2 * h.chunks);
      bcast(plan.data(), plan.size(), comm_);
      for (std::size_t c = 0; c < h.chunks; ++c) chunks.push_back({plan[2 * c], plan[2 * c + 1]});
    } else {
      std::vector<std::uint64_t> counts(h.chunks), flat(h.members);
      bcast(counts.data(), counts.size(), comm_);
      bcast(flat.data(), flat.size(), comm_);
      std::size_t at = 0;
      for (std::uint64_t n : counts) {
        members.emplace_back(flat.begin() + std::ptrdiff_t(at), flat.begin() + std::ptrdiff_t(at + n));
        at += n;
      }
    }
    if (h.kind == kSymmetric) prof.resize(h.rows * h.meshes);  // only this rank's chunks' entries are written
    std::vector<float> packed;
    const std::vector<int> owner =
        chunk_owners(h.kind == kSymmetric ? symmetric_work(offsets, chunks) : cross_work(offsets, members), size_);
    for (std::size_t c = 0; c < h.chunks; ++c) {
      if (owner[c] != rank_) continue;
      const auto t = Clock::now();
      Status s;
      if (h.kind == kSymmetric) {
        s = compute_symmetric_chunk(set, chunks[c], po, prof);
        if (s.ok()) {
          packed.resize(symmetric_result_floats(offsets, chunks[c]));
          walk_symmetric(offsets, chunks[c], [&](std::size_t from, std::size_t to, std::size_t n) {
            std::memcpy(packed.data() + to, prof.data() + from, n * sizeof(float));
          });
        }
      } else {
        s = compute_cross_chunk(set, members[c], po, out, back);
        packed = std::move(out);
        packed.insert(packed.end(), back.begin(), back.end());
      }
      times_.kernel_seconds += seconds_since(t);
      times_.chunks += 1;
      if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
      const auto t_send = Clock::now();
      std::uint64_t header[4] = {c, std::uint64_t(s.code()), s.ok() ? packed.size() : 0, s.message().size()};
      send(header, 4, 0, kHeaderTag, comm_);
      if (!s.ok()) {
        send(s.message().data(), s.message().size(), 0, kMessageTag, comm_);
        break;  // rank 0 gives up the phase and aborts
      }
      send(packed.data(), packed.size(), 0, kDataTag, comm_);
      times_.bytes_sent += double(packed.size() * sizeof(float));
      times_.send_seconds += seconds_since(t_send);
    }
  }
}

std::vector<RankTimes> MpiRunner::gather_times() {
  double mine[5] = {times_.kernel_seconds, times_.send_seconds, times_.wait_seconds, times_.chunks, times_.bytes_sent};
  std::vector<double> all(rank_ == 0 ? 5 * std::size_t(size_) : 0);
  MPI_Gather(mine, 5, MPI_DOUBLE, all.data(), 5, MPI_DOUBLE, 0, comm_);
  std::vector<RankTimes> out;
  for (int r = 0; rank_ == 0 && r < size_; ++r)
    out.push_back({all[5 * r], all[5 * r + 1], all[5 * r + 2], all[5 * r + 3], all[5 * r + 4]});
  return out;
}

}  // namespace distinct::mpi
