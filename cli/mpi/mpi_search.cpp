// The approximate mode's searches over MPI ranks (docs/scale.md "Over MPI ranks";
// the index is distinct/ann.h's FLANN k-means tree, Muja & Lowe 2014): the queries are split in
// equal shares, in rank order, and every rank searches its share in the very index rank 0
// holds, so the lists are those of one process (a query's list depends only on the index).
//
// Messages: the job header (kind kSearch; rows = queries, meshes = index points, block_rows =
// the tree's points, chunks = k, members = checks), then broadcast {tree bytes, removed points,
// branching, iterations, trees}, the FLANN tree, the tree's vectors and the added points' (into
// one buffer on the ranks), the removed points; then
// rank 0 -> r: rank r's queries (tag 2); r -> 0: a header {error code, ids, message bytes}
// (tag 1), then the ids (4 bytes each, UINT32_MAX where a list is short; tag 2) or the message
// (tag 3).
#include "mpi/mpi_runner.h"

#include <algorithm>
#include <numeric>

#include "mpi/wire.h"

namespace distinct::mpi {

using namespace wire;

namespace {

constexpr std::uint32_t kNone = UINT32_MAX;

// Queries [first, second) of n are rank r's.
std::pair<std::size_t, std::size_t> share(std::size_t n, int r, int size) {
  return {n * std::size_t(r) / std::size_t(size), n * std::size_t(r + 1) / std::size_t(size)};
}

// The index's description sent before it: stream bytes, removed points, then AnnParams.
constexpr int kMetaWords = 9;

}  // namespace

Status MpiRunner::search(const AnnIndex& index, std::span<const float> rows, std::span<const std::size_t> which,
                         std::size_t k, int checks, unsigned threads, std::span<std::size_t> ids,
                         const std::function<void(std::size_t, std::size_t)>& progress) {
  const unsigned th = std::min(std::max(1u, threads), threads_cap_);
  if (size_ == 1 || index.params().kind == AnnParams::Kind::kdtree)
    return ProfileRunner::search(index, rows, which, k, checks, th, ids, progress);
  if (broken_) return Status(ErrorCode::internal, "an earlier MPI phase ended early");
  if (Status s = check_search(index, rows, which, k, ids); !s.ok()) return s;
  if (index.points() >= kNone) return Status(ErrorCode::invalid_argument, "search: too many index points for 4-byte lists");
  const std::size_t d = index.dimension(), n = which.size();
  Result<std::vector<std::uint8_t>> tree = index.save();
  if (!tree.ok()) return tree.status();
  std::vector<std::uint64_t> removed;
  for (std::size_t p = 0; p < index.points(); ++p)
    if (!index.is_live(p)) removed.push_back(p);
  const AnnParams& params = index.params();
  JobHeader h{kSearch, n, d, index.points(), th, index.base_points(), k, std::uint64_t(checks)};
  bcast(reinterpret_cast<std::uint64_t*>(&h), kHeaderWords, comm_);
  std::uint64_t meta[kMetaWords] = {tree->size(), removed.size(), std::uint64_t(params.kind), std::uint64_t(params.branching),
                                    std::uint64_t(params.iterations), std::uint64_t(params.lists),
                                    std::uint64_t(params.subquantizers), std::uint64_t(params.bits), std::uint64_t(params.refine)};
  bcast(meta, kMetaWords, comm_);
  bcast(reinterpret_cast<char*>(tree->data()), tree->size(), comm_);
  for (std::span<const float> part : {index.tree_vectors(), index.added_vectors()})
    if (!part.empty()) bcast(const_cast<float*>(part.data()), part.size(), comm_);
  if (!removed.empty()) bcast(removed.data(), removed.size(), comm_);
  std::vector<float> q;
  for (int r = 1; r < size_; ++r) {
    const auto [b, e] = share(n, r, size_);
    q.resize((e - b) * d);
    for (std::size_t i = b; i < e; ++i) std::copy_n(rows.data() + which[i] * d, d, q.data() + (i - b) * d);
    send(q.data(), q.size(), r, kDataTag, comm_);
  }
  q = {};
  const auto [b0, e0] = share(n, 0, size_);
  const auto t_own = Clock::now();
  Status first = ProfileRunner::search(index, rows, which.subspan(b0, e0 - b0), k, checks, th,
                                       ids.subspan(b0 * k, (e0 - b0) * k), progress);
  times_.kernel_seconds += seconds_since(t_own);
  times_.chunks += 1;
  // Every rank's answer is taken, also after an error, so that no rank is left sending.
  const auto t_wait = Clock::now();
  std::vector<std::uint32_t> got;
  for (int r = 1; r < size_; ++r) {
    std::uint64_t head[3];
    recv(head, 3, r, kHeaderTag, comm_);
    const auto [b, e] = share(n, r, size_);
    if (head[0] != 0) {
      std::string message(head[2], '\0');
      recv(message.data(), message.size(), r, kMessageTag, comm_);
      if (first.ok()) first = Status(ErrorCode(head[0]), "rank " + std::to_string(r) + ": " + message);
      continue;
    }
    got.resize(head[1]);
    recv(got.data(), got.size(), r, kDataTag, comm_);
    if (got.size() != (e - b) * k) {
      if (first.ok()) first = Status(ErrorCode::internal, "rank " + std::to_string(r) + " sent a malformed result");
      continue;
    }
    for (std::size_t j = 0; j < got.size(); ++j) ids[b * k + j] = got[j] == kNone ? SIZE_MAX : std::size_t(got[j]);
  }
  times_.wait_seconds += seconds_since(t_wait);
  return first;
}

void MpiRunner::serve_search(const JobHeader& h, int delay_ms) {
  std::uint64_t meta[kMetaWords];
  bcast(meta, kMetaWords, comm_);
  std::vector<std::uint8_t> tree(meta[0]);
  bcast(reinterpret_cast<char*>(tree.data()), tree.size(), comm_);
  std::vector<float> data(h.meshes * h.dimension);  // the tree's vectors, then the added ones
  const std::size_t tree_floats = h.block_rows * h.dimension;
  bcast(data.data(), tree_floats, comm_);
  if (data.size() > tree_floats) bcast(data.data() + tree_floats, data.size() - tree_floats, comm_);
  std::vector<std::uint64_t> removed(meta[1]);
  if (!removed.empty()) bcast(removed.data(), removed.size(), comm_);
  const auto [b, e] = share(h.rows, rank_, size_);
  const std::size_t d = h.dimension, k = h.chunks, n = e - b;
  std::vector<float> q(n * d);
  recv(q.data(), q.size(), 0, kDataTag, comm_);
  const auto t = Clock::now();
  AnnParams params;  // a kmeans or ivfpq index (a kd-tree is searched on rank 0 alone)
  params.kind = meta[2] == std::uint64_t(AnnParams::Kind::ivfpq) ? AnnParams::Kind::ivfpq : AnnParams::Kind::kmeans;
  params.branching = int(meta[3]);
  params.iterations = int(meta[4]);
  params.lists = int(meta[5]);
  params.subquantizers = int(meta[6]);
  params.bits = int(meta[7]);
  params.refine = int(meta[8]);
  std::vector<std::uint32_t> out;
  Status st;
  Result<AnnIndex> index = AnnIndex::load(tree, std::move(data), d, params, h.block_rows);
  if (!index.ok()) {
    st = index.status();
  } else {
    for (std::uint64_t p : removed) index->remove(p);
    std::vector<std::size_t> which(n), ids(n * k);
    std::iota(which.begin(), which.end(), std::size_t(0));
    const unsigned threads = std::min<unsigned>(unsigned(h.threads), threads_cap_);
    st = ProfileRunner::search(*index, q, which, k, int(h.members), threads, ids, {});
    out.resize(ids.size());
    for (std::size_t j = 0; j < ids.size(); ++j) out[j] = ids[j] == SIZE_MAX ? kNone : std::uint32_t(ids[j]);
  }
  times_.kernel_seconds += seconds_since(t);
  times_.chunks += 1;
  // For the kill test only (tests/mpi/mpi_test.sh): a pause before the lists go back.
  if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
  const auto t_send = Clock::now();
  std::uint64_t head[3] = {std::uint64_t(st.code()), st.ok() ? out.size() : 0, st.ok() ? 0 : st.message().size()};
  send(head, 3, 0, kHeaderTag, comm_);
  if (!st.ok()) {
    send(st.message().data(), st.message().size(), 0, kMessageTag, comm_);
  } else {
    send(out.data(), out.size(), 0, kDataTag, comm_);
    times_.bytes_sent += double(out.size() * sizeof(std::uint32_t));
  }
  times_.send_seconds += seconds_since(t_send);
}

}  // namespace distinct::mpi
