// Approximate nearest neighbours over owned vectors (Muja & Lowe, TPAMI 2014; FLANN 1.9.2 as
// Debian ships it, quirks in ../shared/reference/libraries.md): FLANN's hierarchical k-means or
// randomized kd-trees, or faiss's IVF-PQ (ivfpq.cpp) whose candidates are re-ranked here with
// exact distances; lazy removal; points added since the build searched beside the index;
// saving to and loading from memory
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
#include "ann/index_impl.h"
#include "distinct/ann.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct {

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
  if (p.kind == AnnParams::Kind::ivfpq && (p.lists < 0 || p.subquantizers < 0 || p.bits < 0 || p.bits > 8 || p.refine < 1))
    return Status(ErrorCode::invalid_argument, "ivfpq index: lists, subquantizers and bits (<= 8) must be >= 0 (0: chosen), refine >= 1");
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
    if (params.kind == AnnParams::Kind::ivfpq) {
      Result<std::unique_ptr<detail::IvfPq>> ivf = detail::IvfPq::build(a.impl_->base.data(), n, dimension, params);
      if (!ivf.ok()) return ivf.status();
      a.impl_->ivf = std::move(*ivf);
      return a;
    }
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
  auto adopt = [&](AnnIndex& a) {
    a.impl_->dim = dimension;
    a.impl_->params = params;
    a.impl_->extra.assign(dataset.begin() + std::ptrdiff_t(n * dimension), dataset.end());
    a.impl_->extra_removed.assign(total - n, 0);
    a.impl_->extra_live = total - n;
    dataset.resize(n * dimension);
    a.impl_->base = std::move(dataset);
    a.impl_->base_n = n;
    a.impl_->base_removed.assign(n, 0);
  };
  if (params.kind == AnnParams::Kind::ivfpq) {
    Result<std::unique_ptr<detail::IvfPq>> ivf = detail::IvfPq::load(saved, n, dimension, params);
    if (!ivf.ok()) return ivf.status();
    return detail::guarded([&]() -> Result<AnnIndex> {
      AnnIndex a;
      adopt(a);
      a.impl_->ivf = std::move(*ivf);
      return a;
    });
  }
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
    adopt(a);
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
  if (!impl_->built()) return Status(ErrorCode::invalid_argument, "index: nothing built");
  if (impl_->ivf) return detail::guarded([&]() -> Result<std::vector<std::uint8_t>> { return impl_->ivf->save(); });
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
  if (!impl_->built()) return Status(ErrorCode::invalid_argument, "index: nothing built");
  if (rows.size() % impl_->dim != 0) return Status(ErrorCode::invalid_argument, "index: rows are not a multiple of the dimension");
  return detail::guarded([&]() -> Status {
    impl_->extra.insert(impl_->extra.end(), rows.begin(), rows.end());
    impl_->extra_removed.resize(impl_->extra_removed.size() + rows.size() / impl_->dim, 0);
    impl_->extra_live += rows.size() / impl_->dim;
    return Status();
  });
}

void AnnIndex::remove(std::size_t id) {
  if (!impl_->built()) return;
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

Status AnnIndex::knn(std::span<const float> queries, std::size_t k, int checks, std::span<std::size_t> ids,
                     std::span<float> dists, unsigned threads) const {
  if (!impl_->built()) return Status(ErrorCode::invalid_argument, "index: nothing built");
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
      if (impl_->ivf) {
        // refine x k candidates by code, ranked by exact distance with the points added since.
        const std::size_t per = std::min(impl_->base_n, k * std::size_t(impl_->params.refine));
        std::vector<std::size_t> cand(rows * per);
        try {
          impl_->ivf->search(queries.data() + b * d, rows, per, checks, cand.data());
        } catch (...) {
          failed = true;
        }
        merge_from(queries.data() + b * d, rows, k, impl_->base_n, ids.data() + b * k, dists.data() + b * k, true, cand.data(),
                   per);
        return;
      }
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
    if (failed) return Status(ErrorCode::internal, impl_->ivf ? "faiss search failed" : "FLANN search failed");
    return Status();
  });
}

}  // namespace distinct
