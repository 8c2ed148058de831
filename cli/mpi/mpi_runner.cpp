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

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>

namespace distinct::mpi {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

enum Kind : std::uint64_t { kExit = 0, kSymmetric = 1, kCross = 2 };
enum Tag : int { kHeaderTag = 1, kDataTag = 2, kMessageTag = 3 };
constexpr std::size_t kPiece = std::size_t(1) << 27;  // elements per message piece (< INT_MAX)

// Waits for a request by polling: OpenMPI's blocking waits spin a core.
void wait_polling(MPI_Request& r) {
  for (;;) {
    int done = 0;
    MPI_Test(&r, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

template <class T>
MPI_Datatype type_of();
template <>
MPI_Datatype type_of<float>() { return MPI_FLOAT; }
template <>
MPI_Datatype type_of<std::uint64_t>() { return MPI_UINT64_T; }
template <>
MPI_Datatype type_of<char>() { return MPI_CHAR; }

template <class T>
void bcast(T* data, std::size_t n, MPI_Comm comm) {
  for (std::size_t at = 0; at < n; at += kPiece) {  // n is known to every rank: none calls for n == 0
    MPI_Request r;
    MPI_Ibcast(data + at, int(std::min(kPiece, n - at)), type_of<T>(), 0, comm, &r);
    wait_polling(r);
  }
}

template <class T>
void send(const T* data, std::size_t n, int to, int tag, MPI_Comm comm) {
  for (std::size_t at = 0; at < n; at += kPiece) {
    MPI_Request r;
    MPI_Isend(const_cast<T*>(data + at), int(std::min(kPiece, n - at)), type_of<T>(), to, tag, comm, &r);
    wait_polling(r);
  }
}

template <class T>
void recv(T* data, std::size_t n, int from, int tag, MPI_Comm comm) {
  for (std::size_t at = 0; at < n; at += kPiece) {
    MPI_Request r;
    MPI_Irecv(data + at, int(std::min(kPiece, n - at)), type_of<T>(), from, tag, comm, &r);
    wait_polling(r);
  }
}

struct JobHeader {
  std::uint64_t kind = kExit, rows = 0, dimension = 0, meshes = 0, threads = 1, block_rows = 0, chunks = 0, members = 0;
};
constexpr std::size_t kHeaderWords = sizeof(JobHeader) / sizeof(std::uint64_t);

// Rank 0: a job's header, mesh offsets and descriptors (its plan follows).
void send_job(JobHeader h, const DescriptorSet& set, MPI_Comm comm) {
  bcast(reinterpret_cast<std::uint64_t*>(&h), kHeaderWords, comm);
  std::vector<std::uint64_t> off(set.mesh_offsets.begin(), set.mesh_offsets.end());
  bcast(off.data(), off.size(), comm);
  bcast(const_cast<float*>(set.data.data()), set.data.size(), comm);
}

// The sizes of chunk results, from the set's mesh offsets.
std::size_t symmetric_result_floats(const std::vector<std::size_t>& off, SymmetricChunk c) {
  const std::size_t m = off.size() - 1, rows = off.back();
  return (off[c.end] - off[c.begin]) * (m - c.begin) + (rows - off[c.end]) * (c.end - c.begin);
}

// A symmetric chunk's entries of the full matrix `prof` <-> the packed result.
template <class Copy>
void walk_symmetric(const std::vector<std::size_t>& off, SymmetricChunk c, Copy&& copy) {
  const std::size_t m = off.size() - 1, rows = off.back();
  std::size_t at = 0;
  for (std::size_t r = off[c.begin]; r < off[c.end]; ++r, at += m - c.begin) copy(r * m + c.begin, at, m - c.begin);
  for (std::size_t r = off[c.end]; r < rows; ++r, at += c.end - c.begin) copy(r * m + c.begin, at, c.end - c.begin);
}

// Which rank computes each chunk: in chunk order, each to the rank with the least work so far
// (ties: the lowest rank), the work of a chunk being its descriptor pairs. Every rank derives
// the same owners from the same plan.
std::vector<int> chunk_owners(const std::vector<std::uint64_t>& work, int size) {
  std::vector<std::uint64_t> load(std::size_t(size), 0);
  std::vector<int> owner(work.size());
  for (std::size_t c = 0; c < work.size(); ++c) {
    const auto least = std::min_element(load.begin(), load.end());
    owner[c] = int(least - load.begin());
    *least += work[c];
  }
  return owner;
}

std::vector<std::uint64_t> symmetric_work(const std::vector<std::size_t>& off, const std::vector<SymmetricChunk>& chunks) {
  std::vector<std::uint64_t> w;
  for (const SymmetricChunk& c : chunks) w.push_back((off[c.end] - off[c.begin]) * (off.back() - off[c.begin]));
  return w;
}

std::vector<std::uint64_t> cross_work(const std::vector<std::size_t>& off, const std::vector<std::vector<std::size_t>>& members) {
  std::vector<std::uint64_t> w;
  for (const auto& mem : members) {
    std::uint64_t rows = 0;
    for (std::size_t l : mem) rows += off[l + 1] - off[l];
    w.push_back(rows * off.back());
  }
  return w;
}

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
