// FLANN-backed approximate nearest neighbours (Muja & Lowe, TPAMI 2014; FLANN 1.9.2 as
// Debian ships it, quirks in ../shared/reference/libraries.md): hierarchical k-means or
// randomized kd-trees over owned vectors; lazy removal; saving to and loading from memory
// with the whole stream checked before FLANN sees it (flann_stream.cpp), since FLANN
// terminates the process on a malformed stream (a destructor throws during unwinding) and
// trusts the point numbers it holds. k-means builds are reproducible: k-means++ centres from
// FLANN's rand() seeded before each build, one build at a time (FLANN's random centres come
// from std::random_device, flann/util/random.h UniqueRandom, which no seed reaches).
#include <flann/flann.hpp>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>

#include "ann/flann_stream.h"
#include "distinct/ann.h"
#include "util/blas.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct {

using Distance = flann::L2<float>;
using Base = flann::NNIndex<Distance>;

std::string AnnParams::describe() const {
  if (kind == Kind::kdtree) return "kdtree trees=" + std::to_string(trees);
  return "kmeans branching=" + std::to_string(branching) + " iterations=" + std::to_string(iterations) + " centres=kmeans++";
}

struct AnnIndex::Impl {
  std::size_t dim = 0;
  AnnParams params;
  std::vector<float> base;         // the tree's vectors: FLANN points into them, never moved
  std::unique_ptr<Base> index;
  std::size_t base_n = 0;
  // Tree points removed: marked here, never in FLANN (see remove()).
  std::vector<char> base_removed;
  std::size_t base_removed_count = 0;
  std::vector<float> extra;        // points added since the build, searched exhaustively
  std::vector<char> extra_removed;
  std::size_t extra_live = 0;
};

namespace {

flann::IndexParams flann_params(const AnnParams& p) {
  if (p.kind == AnnParams::Kind::kdtree) return flann::KDTreeIndexParams(p.trees);
  return flann::KMeansIndexParams(p.branching, p.iterations, flann::FLANN_CENTERS_KMEANSPP);
}

flann::flann_algorithm_t flann_kind(const AnnParams& p) {
  return p.kind == AnnParams::Kind::kdtree ? flann::FLANN_INDEX_KDTREE : flann::FLANN_INDEX_KMEANS;
}

std::unique_ptr<Base> make_index(const flann::Matrix<float>& data, const AnnParams& p) {
  if (p.kind == AnnParams::Kind::kdtree) return std::make_unique<flann::KDTreeIndex<Distance>>(data, flann_params(p));
  return std::make_unique<flann::KMeansIndex<Distance>>(data, flann_params(p));
}

Status check_params(const AnnParams& p) {
  if (p.kind == AnnParams::Kind::kmeans && (p.branching < 2 || p.iterations < 1))
    return Status(ErrorCode::invalid_argument, "kmeans index: branching must be >= 2 and iterations >= 1");
  if (p.kind == AnnParams::Kind::kdtree && p.trees < 1) return Status(ErrorCode::invalid_argument, "kdtree index: trees must be >= 1");
  return {};
}

}  // namespace

AnnIndex::AnnIndex() : impl_(std::make_unique<Impl>()) {}
AnnIndex::AnnIndex(AnnIndex&&) noexcept = default;
AnnIndex& AnnIndex::operator=(AnnIndex&&) noexcept = default;
AnnIndex::~AnnIndex() = default;

const char* AnnIndex::flann_version() { return FLANN_VERSION_; }

Result<AnnIndex> AnnIndex::build(std::span<const float> rows, std::size_t dimension, const AnnParams& params) {
  if (Status s = check_params(params); !s.ok()) return s;
  if (dimension == 0 || rows.empty() || rows.size() % dimension != 0)
    return Status(ErrorCode::invalid_argument, "index: points must be a non-empty multiple of the dimension");
  return detail::guarded([&]() -> Result<AnnIndex> {
    AnnIndex a;
    a.impl_->dim = dimension;
    a.impl_->params = params;
    a.impl_->base.assign(rows.begin(), rows.end());
    const std::size_t n = rows.size() / dimension;
    a.impl_->base_n = n;
    a.impl_->base_removed.assign(n, 0);
    flann::Matrix<float> data(a.impl_->base.data(), n, dimension);
    // k-means++ picks its centres with FLANN's generator, the process's rand(): seed it and
    // build one index at a time, so that the same descriptors give the same index. (A
    // kd-tree's build also shuffles with std::random_device: it is not reproducible.)
    static std::mutex one_build;
    const std::lock_guard<std::mutex> lock(one_build);
    flann::seed_random(20071);
    a.impl_->index = make_index(data, params);
    try {
      a.impl_->index->buildIndex();
    } catch (const flann::FLANNException& e) {
      return Status(ErrorCode::internal, std::string("FLANN could not build the index: ") + e.what());
    }
    return a;
  });
}

Result<AnnIndex> AnnIndex::load(std::span<const std::uint8_t> saved, std::vector<float> dataset, std::size_t dimension,
                                const AnnParams& params, std::size_t base_points) {
  if (Status s = check_params(params); !s.ok()) return s;
  if (dimension == 0 || dataset.empty() || dataset.size() % dimension != 0 || base_points == 0 ||
      base_points * dimension > dataset.size())
    return Status(ErrorCode::invalid_argument, "index: dataset must be a multiple of the dimension holding the base points");
  const std::size_t n = base_points, total = dataset.size() / dimension;
  // The stream starts with FLANN's uncompressed header (flann/util/serialization.h,
  // IndexHeaderStruct); check everything FLANN would trust.
  flann::IndexHeaderStruct h;
  if (saved.size() < sizeof h) return Status(ErrorCode::corruption, "index: shorter than its header");
  std::memcpy(&h, saved.data(), sizeof h);
  // Exactly the signature FLANN writes: another one (v1.0) takes another load path.
  if (std::strncmp(h.signature, FLANN_SIGNATURE_, sizeof h.signature) != 0 || h.signature[sizeof h.signature - 1] != '\0')
    return Status(ErrorCode::corruption, "index: not a FLANN " FLANN_SIGNATURE_ " index (bad signature)");
  if (std::string(h.version, strnlen(h.version, sizeof h.version)) != FLANN_VERSION_)
    return Status(ErrorCode::corruption, std::string("index: written by FLANN ") +
                                             std::string(h.version, strnlen(h.version, sizeof h.version)) + ", this is " +
                                             FLANN_VERSION_);
  // The two enums as the integers they are stored as (an enum holding a value it does not
  // name is undefined behaviour to read).
  std::int32_t data_type = 0, index_type = 0;
  static_assert(sizeof(h.data_type) == sizeof data_type && sizeof(h.index_type) == sizeof index_type);
  std::memcpy(&data_type, saved.data() + offsetof(flann::IndexHeaderStruct, data_type), sizeof data_type);
  std::memcpy(&index_type, saved.data() + offsetof(flann::IndexHeaderStruct, index_type), sizeof index_type);
  if (data_type != flann::FLANN_FLOAT32) return Status(ErrorCode::corruption, "index: not of float vectors");
  if (index_type != flann_kind(params)) return Status(ErrorCode::corruption, "index: of another kind than " + params.describe());
  if (h.rows != n) return Status(ErrorCode::corruption, "index: holds " + std::to_string(h.rows) + " points, the dataset " + std::to_string(n));
  if (h.cols != dimension) return Status(ErrorCode::corruption, "index: of dimension " + std::to_string(h.cols));
  if (h.compression != 1 || h.first_block_size == 0 || h.first_block_size > saved.size())
    return Status(ErrorCode::corruption, "index: truncated or not compressed as FLANN writes it");
  // Only a k-means stream can be checked whole (a kd-tree's node layout is not walked here).
  if (params.kind != AnnParams::Kind::kmeans)
    return Status(ErrorCode::not_supported, "index: only k-means indexes are read back (" + params.describe() + ")");
  if (Status s = detail::check_kmeans_stream(saved, n, dimension); !s.ok()) return s;
  return detail::guarded([&]() -> Result<AnnIndex> {
    AnnIndex a;
    a.impl_->dim = dimension;
    a.impl_->params = params;
    a.impl_->extra.assign(dataset.begin() + std::ptrdiff_t(n * dimension), dataset.end());
    a.impl_->extra_removed.assign(total - n, 0);
    a.impl_->extra_live = total - n;
    dataset.resize(n * dimension);
    a.impl_->base = std::move(dataset);
    a.impl_->base_n = n;
    a.impl_->base_removed.assign(n, 0);
    flann::Matrix<float> data(a.impl_->base.data(), n, dimension);
    a.impl_->index = make_index(data, params);
    FILE* f = fmemopen(const_cast<std::uint8_t*>(saved.data()), saved.size(), "rb");
    if (f == nullptr) return Status(ErrorCode::io_error, "index: cannot read it from memory");
    try {
      a.impl_->index->loadIndex(f);
    } catch (const std::exception& e) {  // FLANNException, or bad_alloc
      std::fclose(f);
      return Status(ErrorCode::corruption, std::string("index: FLANN could not read it: ") + e.what());
    }
    std::fclose(f);
    if (a.impl_->index->size() > n) return Status(ErrorCode::corruption, "index: more live points than the dataset");
    return a;
  });
}

Result<std::vector<std::uint8_t>> AnnIndex::save() const {
  if (!impl_->index) return Status(ErrorCode::invalid_argument, "index: nothing built");
  return detail::guarded([&]() -> Result<std::vector<std::uint8_t>> {
    char* buf = nullptr;
    std::size_t size = 0;
    FILE* f = open_memstream(&buf, &size);
    if (f == nullptr) return Status(ErrorCode::io_error, "index: cannot write it to memory");
    try {
      impl_->index->saveIndex(f);
    } catch (const flann::FLANNException& e) {
      std::fclose(f);
      std::free(buf);
      return Status(ErrorCode::internal, std::string("FLANN could not save the index: ") + e.what());
    }
    std::fclose(f);
    std::vector<std::uint8_t> out(reinterpret_cast<std::uint8_t*>(buf), reinterpret_cast<std::uint8_t*>(buf) + size);
    std::free(buf);
    return out;
  });
}

Status AnnIndex::add(std::span<const float> rows) {
  if (!impl_->index) return Status(ErrorCode::invalid_argument, "index: nothing built");
  if (rows.size() % impl_->dim != 0) return Status(ErrorCode::invalid_argument, "index: rows are not a multiple of the dimension");
  return detail::guarded([&]() -> Status {
    impl_->extra.insert(impl_->extra.end(), rows.begin(), rows.end());
    impl_->extra_removed.resize(impl_->extra_removed.size() + rows.size() / impl_->dim, 0);
    impl_->extra_live += rows.size() / impl_->dim;
    return Status();
  });
}

void AnnIndex::remove(std::size_t id) {
  if (!impl_->index) return;
  // A tree point is only marked, never removed from FLANN: FLANN's search skips its removed
  // points uncounted, so what it visits (and so every list) would depend on which points are
  // gone. Marked here, a point is still visited and dropped from the results afterwards: a
  // query's list changes only if it held the point (docs/approximate.md "Approximate distinction").
  if (id < impl_->base_n) {
    if (!impl_->base_removed[id]) {
      impl_->base_removed[id] = 1;
      ++impl_->base_removed_count;
    }
  } else if (id - impl_->base_n < impl_->extra_removed.size() && !impl_->extra_removed[id - impl_->base_n]) {
    impl_->extra_removed[id - impl_->base_n] = 1;
    --impl_->extra_live;
  }
}

std::size_t AnnIndex::points() const { return impl_->base_n + impl_->extra_removed.size(); }
std::size_t AnnIndex::base_points() const { return impl_->base_n; }
std::size_t AnnIndex::live() const { return impl_->base_n - impl_->base_removed_count + impl_->extra_live; }
bool AnnIndex::is_live(std::size_t id) const {
  if (id < impl_->base_n) return !impl_->base_removed[id];
  return id - impl_->base_n < impl_->extra_removed.size() && !impl_->extra_removed[id - impl_->base_n];
}
std::size_t AnnIndex::dimension() const { return impl_->dim; }
const AnnParams& AnnIndex::params() const { return impl_->params; }

std::span<const float> AnnIndex::tree_vectors() const { return impl_->base; }
std::span<const float> AnnIndex::added_vectors() const { return impl_->extra; }

// The k nearest of each query's candidates, nearest first (ties by point number: the order
// does not depend on how the candidates were found): the live points among ids[q * k ..]
// (FLANN's tree results, or a list searched before) and the live points numbered from
// `from` on, searched exhaustively; candidates' distances are FLANN's own (its L2 functor,
// symmetric, and this file is compiled without FMA contraction: the same bits as in FLANN's
// tree search), so that a list can be merged with later points and equal a new search.
void AnnIndex::merge_from(const float* queries, std::size_t rows, std::size_t k, std::size_t from, std::size_t* ids,
                          float* dists, bool recompute) const {
  const std::size_t d = impl_->dim, ne = impl_->extra_removed.size(), first = from - impl_->base_n;
  const Distance distance;
  std::vector<std::pair<float, std::size_t>> cand;
  for (std::size_t r = 0; r < rows; ++r) {
    cand.clear();
    const float* q = queries + r * d;
    for (std::size_t j = 0; j < k; ++j) {
      const std::size_t id = ids[r * k + j];
      if (id == SIZE_MAX || !is_live(id)) continue;
      const float* v = id < impl_->base_n ? impl_->base.data() + id * d : impl_->extra.data() + (id - impl_->base_n) * d;
      cand.emplace_back(recompute ? distance(q, v, d) : dists[r * k + j], id);
    }
    for (std::size_t e = first; e < ne; ++e)
      if (!impl_->extra_removed[e]) cand.emplace_back(distance(q, impl_->extra.data() + e * d, d), impl_->base_n + e);
    const std::size_t keep = std::min(k, cand.size());
    std::partial_sort(cand.begin(), cand.begin() + std::ptrdiff_t(keep), cand.end());
    for (std::size_t j = 0; j < k; ++j) {
      ids[r * k + j] = j < keep ? cand[j].second : SIZE_MAX;
      dists[r * k + j] = j < keep ? cand[j].first : std::numeric_limits<float>::infinity();
    }
  }
}

// Merging lists with points added since: most lists take none of them (a new point enters
// only if nearer than the list's last entry; its number is larger than every entry's, so
// ties keep the list). So every list's last distance is computed with FLANN's functor, every
// new point's with the product formula |q|^2 + |x|^2 - 2 q.x (one sgemm per block); only
// points within the product's worst-case rounding of the last distance (both directions,
// as in distinction/profiles.cpp) get the functor, and only lists a point then enters are
// merged in full (merge_from). So the result is merge_from's, at sgemm speed for the rest.
Status AnnIndex::merge(std::span<const float> queries, std::size_t k, std::size_t from, std::span<std::size_t> ids,
                       unsigned threads) const {
  if (!impl_->index) return Status(ErrorCode::invalid_argument, "index: nothing built");
  const std::size_t d = impl_->dim;
  if (k == 0 || queries.size() % d != 0) return Status(ErrorCode::invalid_argument, "merge: k must be positive, queries whole rows");
  const std::size_t nq = queries.size() / d;
  if (ids.size() != nq * k) return Status(ErrorCode::invalid_argument, "merge: lists must hold queries x k");
  if (from < impl_->base_n || from > points())
    return Status(ErrorCode::invalid_argument, "merge: only points added since the build can be merged into a list");
  for (std::size_t id : ids)
    if (id != SIZE_MAX && id >= from) return Status(ErrorCode::invalid_argument, "merge: a list holds a point numbered from `from` on");
  return detail::guarded([&]() -> Status {
    std::vector<float> added;  // the live points from `from` on, and their squared norms
    std::vector<float> added_norm;
    for (std::size_t e = from - impl_->base_n; e < impl_->extra_removed.size(); ++e)
      if (!impl_->extra_removed[e]) {
        const float* v = impl_->extra.data() + e * d;
        added.insert(added.end(), v, v + d);
        double n = 0;
        for (std::size_t i = 0; i < d; ++i) n += double(v[i]) * v[i];
        added_norm.push_back(float(n));
      }
    const std::size_t na = added_norm.size();
    if (na == 0) return Status();  // nothing to merge: the lists are what a search gives
    const detail::SingleThreadedBlas single;
    const Distance distance;
    const float tol = float(4 * d + 8) * 0x1p-24f;
    const std::size_t block = 256;
    detail::parallel_for(nq, threads, block, [&](std::size_t b, std::size_t end, unsigned) {
      const std::size_t rows = end - b;
      std::vector<float> dot(rows * na);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(rows), int(na), int(d), 1.0f, queries.data() + b * d, int(d),
                  added.data(), int(d), 0.0f, dot.data(), int(na));
      for (std::size_t r = 0; r < rows; ++r) {
        const float* q = queries.data() + (b + r) * d;
        std::size_t* list = ids.data() + (b + r) * k;
        bool enters = list[k - 1] == SIZE_MAX;  // a short list takes every new point
        if (!enters) {
          const std::size_t last = list[k - 1];
          const float* v = last < impl_->base_n ? impl_->base.data() + last * d : impl_->extra.data() + (last - impl_->base_n) * d;
          const float worst = distance(q, v, d);
          double qn = 0;
          for (std::size_t i = 0; i < d; ++i) qn += double(q[i]) * q[i];
          for (std::size_t j = 0; j < na && !enters; ++j) {
            const float approx = (float(qn) + added_norm[j]) - 2.0f * dot[r * na + j];
            if (approx > worst + tol * (float(qn) + added_norm[j] + 2.0f * worst)) continue;  // cannot be nearer
            enters = distance(q, added.data() + j * d, d) < worst;
          }
        }
        if (enters) {
          std::vector<float> dists(k);
          merge_from(q, 1, k, from, list, dists.data(), true);
        }
      }
    });
    return Status();
  });
}

Status AnnIndex::knn(std::span<const float> queries, std::size_t k, int checks, std::span<std::size_t> ids,
                     std::span<float> dists, unsigned threads) const {
  if (!impl_->index) return Status(ErrorCode::invalid_argument, "index: nothing built");
  const std::size_t d = impl_->dim;
  if (k == 0 || queries.size() % d != 0) return Status(ErrorCode::invalid_argument, "knn: k must be positive, queries whole rows");
  const std::size_t nq = queries.size() / d;
  if (ids.size() != nq * k || dists.size() != nq * k) return Status(ErrorCode::invalid_argument, "knn: outputs must hold queries x k");
  if (checks < 1) return Status(ErrorCode::invalid_argument, "knn: checks must be positive");
  std::fill(ids.begin(), ids.end(), SIZE_MAX);
  std::fill(dists.begin(), dists.end(), std::numeric_limits<float>::infinity());
  return detail::guarded([&]() -> Status {
    flann::SearchParams sp(checks);
    sp.cores = 1;
    // Up to 256 queries per task, fewer when that would leave a thread idle.
    const std::size_t block = std::clamp<std::size_t>(nq / std::max(1u, threads), 16, 256);
    std::atomic<bool> failed{false};
    detail::parallel_for(nq, threads, block, [&](std::size_t b, std::size_t end, unsigned) {
      const std::size_t rows = end - b;
      flann::Matrix<float> q(const_cast<float*>(queries.data()) + b * d, rows, d);
      flann::Matrix<std::size_t> mi(ids.data() + b * k, rows, k);
      flann::Matrix<float> md(dists.data() + b * k, rows, k);
      try {
        impl_->index->knnSearch(q, mi, md, k, sp);
      } catch (...) {
        failed = true;
      }
      // FLANN's list without the removed points, merged with every point added since the build.
      merge_from(queries.data() + b * d, rows, k, impl_->base_n, ids.data() + b * k, dists.data() + b * k, false);
    });
    if (failed) return Status(ErrorCode::internal, "FLANN search failed");
    return Status();
  });
}

}  // namespace distinct
