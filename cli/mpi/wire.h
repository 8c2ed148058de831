// The wire format of distinct-mpi (see mpi_runner.cpp's header for the messages): job kinds and
// tags, messages in pieces (MPI counts are int), the job header, the chunk plan's sizes and
// which rank owns each chunk (every rank derives the same owners from the same plan).
#pragma once

#include <mpi.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <thread>
#include <vector>

#include "mpi/mpi_runner.h"

namespace distinct::mpi::wire {

enum Kind : std::uint64_t { kExit = 0, kSymmetric = 1, kCross = 2, kCounted = 3, kSearch = 4 };
enum Tag : int { kHeaderTag = 1, kDataTag = 2, kMessageTag = 3 };
using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr std::size_t kPiece = std::size_t(1) << 27;  // elements per message piece (< INT_MAX)

// Waits for a request by polling: OpenMPI's blocking waits spin a core.
inline void wait_polling(MPI_Request& r) {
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
inline MPI_Datatype type_of<float>() { return MPI_FLOAT; }
template <>
inline MPI_Datatype type_of<std::uint64_t>() { return MPI_UINT64_T; }
template <>
inline MPI_Datatype type_of<char>() { return MPI_CHAR; }
template <>
inline MPI_Datatype type_of<std::uint32_t>() { return MPI_UINT32_T; }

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

// Sums every rank's `data` into every rank's (in place), by polling.
template <class T>
void allreduce_sum(T* data, std::size_t n, MPI_Comm comm) {
  for (std::size_t at = 0; at < n; at += kPiece) {
    MPI_Request r;
    MPI_Iallreduce(MPI_IN_PLACE, data + at, int(std::min(kPiece, n - at)), type_of<T>(), MPI_SUM, comm, &r);
    wait_polling(r);
  }
}

// Sums every rank's `data` into rank 0's (in place there), by polling.
template <class T>
void reduce_sum(T* data, std::size_t n, bool root, MPI_Comm comm) {
  for (std::size_t at = 0; at < n; at += kPiece) {
    MPI_Request r;
    MPI_Ireduce(root ? MPI_IN_PLACE : data + at, data + at, int(std::min(kPiece, n - at)), type_of<T>(), MPI_SUM, 0, comm, &r);
    wait_polling(r);
  }
}

struct JobHeader {
  std::uint64_t kind = kExit, rows = 0, dimension = 0, meshes = 0, threads = 1, block_rows = 0, chunks = 0, members = 0;
};
constexpr std::size_t kHeaderWords = sizeof(JobHeader) / sizeof(std::uint64_t);

// Rank 0: a job's header, mesh offsets and descriptors (its plan follows).
inline void send_job(JobHeader h, const DescriptorSet& set, MPI_Comm comm) {
  bcast(reinterpret_cast<std::uint64_t*>(&h), kHeaderWords, comm);
  std::vector<std::uint64_t> off(set.mesh_offsets.begin(), set.mesh_offsets.end());
  bcast(off.data(), off.size(), comm);
  bcast(const_cast<float*>(set.data.data()), set.data.size(), comm);
}

// The sizes of chunk results, from the set's mesh offsets.
inline std::size_t symmetric_result_floats(const std::vector<std::size_t>& off, SymmetricChunk c) {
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

// Which rank computes each chunk: balance_owners of the chunks' work (their descriptor pairs).
// Every rank derives the same owners from the same plan.
inline std::vector<int> chunk_owners(const std::vector<std::uint64_t>& work, int size) { return balance_owners(work, size); }

inline std::vector<std::uint64_t> symmetric_work(const std::vector<std::size_t>& off, const std::vector<SymmetricChunk>& chunks) {
  std::vector<std::uint64_t> w;
  for (const SymmetricChunk& c : chunks) w.push_back((off[c.end] - off[c.begin]) * (off.back() - off[c.begin]));
  return w;
}

// A counting tile's work: its query rows times its target rows.
inline std::vector<std::uint64_t> counted_work(const std::vector<std::size_t>& off, const MateKeys& mates,
                                               const std::vector<CountTile>& tiles) {
  std::vector<std::uint64_t> w;
  for (const CountTile& t : tiles) {
    std::uint64_t rows = 0;
    for (std::size_t k = t.q_begin; k < t.q_end; ++k) rows += off[mates.meshes[k] + 1] - off[mates.meshes[k]];
    w.push_back(rows * (off[t.t_end] - off[t.t_begin]));
  }
  return w;
}

inline std::vector<std::uint64_t> cross_work(const std::vector<std::size_t>& off, const std::vector<std::vector<std::size_t>>& members) {
  std::vector<std::uint64_t> w;
  for (const auto& mem : members) {
    std::uint64_t rows = 0;
    for (std::size_t l : mem) rows += off[l + 1] - off[l];
    w.push_back(rows * off.back());
  }
  return w;
}

}  // namespace distinct::mpi::wire
