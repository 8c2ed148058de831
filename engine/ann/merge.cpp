// Neighbour lists merged with the points added to an AnnIndex since its build (the
// incremental steps of approximate distinction, docs/approximate.md "Approximate
// distinction"): a merged list equals what a new search returns. Compiled without FMA
// contraction (engine/CMakeLists.txt), so that FLANN's L2 functor gives here the bits it gives
// in FLANN's tree search.
#include <algorithm>
#include <cstddef>
#include <limits>
#include <utility>
#include <vector>

#include "ann/index_impl.h"
#include "util/blas.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct {

// The k nearest of each query's candidates, nearest first (ties by point number: the order
// does not depend on how the candidates were found): the live points among ids[q * k ..]
// (FLANN's tree results, or a list searched before) and the live points numbered from
// `from` on, searched exhaustively; candidates' distances are FLANN's own (its L2 functor,
// symmetric, and this file is compiled without FMA contraction: the same bits as in FLANN's
// tree search), so that a list can be merged with later points and equal a new search.
// With `candidates` (`per` a query: an ivfpq search's), those are the list's candidates,
// their distances computed here, and ids / dists only written.
void AnnIndex::merge_from(const float* queries, std::size_t rows, std::size_t k, std::size_t from, std::size_t* ids,
                          float* dists, bool recompute, const std::size_t* candidates, std::size_t per) const {
  const std::size_t d = impl_->dim, ne = impl_->extra_removed.size(), first = from - impl_->base_n;
  const Distance distance;
  std::vector<std::pair<float, std::size_t>> cand;
  for (std::size_t r = 0; r < rows; ++r) {
    cand.clear();
    const float* q = queries + r * d;
    const std::size_t* in = candidates != nullptr ? candidates + r * per : ids + r * k;
    for (std::size_t j = 0; j < (candidates != nullptr ? per : k); ++j) {
      const std::size_t id = in[j];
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
  if (!impl_->built()) return Status(ErrorCode::invalid_argument, "index: nothing built");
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

}  // namespace distinct
