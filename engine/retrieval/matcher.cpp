// One query against many targets (paper Sec. 5, ../shared/reference/matching.md): candidate
// correspondences, each costed by the sum over scales of its descriptors' L2 distances, then
// best_match() (match.cpp) per target. The candidates come from matrix products of the query's
// descriptors with every target point's (exact), or from each query point's nearest target
// points in a FLANN index (Muja & Lowe 2014) over their concatenated descriptors, the pairs
// found then costed exactly ("start from the best few 1-correspondences per target, found by
// nearest-neighbour lookup", as the reference outlines).
#include <cblas.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "distinct/retrieval.h"
#include "util/failure.h"
#include "util/norms.h"
#include "util/parallel.h"
#include "util/text.h"

namespace distinct {

const char* candidate_search_name(CandidateSearch s) { return s == CandidateSearch::flann ? "flann" : "exhaustive"; }

bool parse_candidate_search(const std::string& name, CandidateSearch& out) {
  return detail::parse_named(name, {CandidateSearch::exhaustive, CandidateSearch::flann}, candidate_search_name, out);
}

namespace {

constexpr float kInfF = std::numeric_limits<float>::infinity();

using detail::l2_from_gram;
using detail::squared_norm;

struct BlockScratch {
  std::vector<float> gram, cost;
  std::vector<std::pair<float, std::uint32_t>> best;
  std::vector<Correspondence> cand;
};

}  // namespace

struct RegionMatcher::Impl {
  TargetPoints t;
  MatcherOptions o;
  std::size_t n = 0, M = 0;
  std::vector<std::uint32_t> target_of;   // M -> target
  std::optional<AnnIndex> index;          // flann

  // Per target: its candidates (indices among its own points) and best_match, then the
  // fallback (MatcherOptions::fallback) when no valid K-match exists. Returns whether the
  // fallback gave the cost.
  bool finish_target(std::size_t target, std::vector<Correspondence>& cand, const QueryPoints& q, std::size_t K,
                     std::vector<float>& cost, std::vector<Match>* matches) const {
    const std::size_t first = t.start[target];
    std::span<const MatchPoint> tp(t.points.data() + first, t.start[target + 1] - first);
    Result<Match> m = best_match(cand, q.points, tp, K, o.cost);
    if (!m.ok()) detail::fail(m.status().code(), m.status().message());
    bool fell = false;
    if (!std::isfinite(m->cost) && o.fallback && !cand.empty()) {
      MatchCost relaxed = o.cost;
      relaxed.max_distance_ratio = std::numeric_limits<double>::infinity();
      relaxed.min_separation = 0;
      Result<Match> r = best_match(cand, q.points, tp, K, relaxed);
      if (r.ok() && !std::isfinite(r->cost)) {
        // Fewer than K distinct points on one side: the best match of as many as there are.
        std::vector<std::uint32_t> qs, ts;
        for (const Correspondence& c : cand) {
          qs.push_back(c.query);
          ts.push_back(c.target);
        }
        std::sort(qs.begin(), qs.end());
        std::sort(ts.begin(), ts.end());
        const std::size_t k = std::min({K, std::size_t(std::unique(qs.begin(), qs.end()) - qs.begin()),
                                        std::size_t(std::unique(ts.begin(), ts.end()) - ts.begin())});
        if (k >= 1 && k < K) {
          r = best_match(cand, q.points, tp, k, relaxed);
          if (r.ok()) r->cost *= double(K) / double(k);
        }
      }
      if (r.ok() && std::isfinite(r->cost)) {
        m = std::move(r);
        fell = true;
      }
    }
    cost[target] = float(m->cost);
    if (matches) (*matches)[target] = std::move(*m);
    return fell;
  }
};

RegionMatcher::RegionMatcher() : impl_(std::make_unique<Impl>()) {}
RegionMatcher::RegionMatcher(RegionMatcher&&) noexcept = default;
RegionMatcher& RegionMatcher::operator=(RegionMatcher&&) noexcept = default;
RegionMatcher::~RegionMatcher() = default;

std::size_t RegionMatcher::targets() const { return impl_->n; }
std::size_t RegionMatcher::points() const { return impl_->M; }
const MatcherOptions& RegionMatcher::options() const { return impl_->o; }

TargetPoints RegionMatcher::release() {
  TargetPoints t = std::move(impl_->t);
  impl_ = std::make_unique<Impl>();
  return t;
}

Result<RegionMatcher> RegionMatcher::build(TargetPoints targets, const MatcherOptions& options) {
  return detail::guarded([&]() -> Result<RegionMatcher> {
    RegionMatcher rm;
    Impl& m = *rm.impl_;
    m.o = options;
    m.t = std::move(targets);
    const TargetPoints& t = m.t;
    if (t.start.empty() || t.start.front() != 0 || !std::is_sorted(t.start.begin(), t.start.end()))
      return Status(ErrorCode::invalid_argument, "matcher: target offsets must start at 0 and not decrease");
    m.n = t.start.size() - 1;
    m.M = t.start.back();
    if (t.points.size() != m.M) return Status(ErrorCode::invalid_argument, "matcher: one match point per target point");
    if (t.dim == 0) return Status(ErrorCode::invalid_argument, "matcher: descriptor dimension 0");
    if (m.o.scales.empty())
      for (std::size_t s = 0; s < t.desc.size(); ++s) m.o.scales.push_back(s);
    if (m.o.scales.empty()) return Status(ErrorCode::invalid_argument, "matcher: no descriptor scale to compare");
    if (m.o.candidates == 0) return Status(ErrorCode::invalid_argument, "matcher: candidates must be at least 1");
    m.t.norm.resize(t.desc.size());
    for (std::size_t s : m.o.scales) {
      if (s >= t.desc.size() || t.desc[s].size() != m.M * t.dim)
        return Status(ErrorCode::invalid_argument, "matcher: descriptors of scale " + std::to_string(s) + " do not hold M x dim values");
      if (m.t.norm[s].size() == m.M) continue;  // given
      m.t.norm[s].resize(m.M);
      for (std::size_t j = 0; j < m.M; ++j) m.t.norm[s][j] = squared_norm(t.desc[s].data() + j * t.dim, t.dim);
    }
    const bool calibrated = !t.scale_weight.empty();
    if (calibrated && (t.scale_weight.size() != t.desc.size() || t.alt_weight.size() != t.desc.size() ||
                       t.alt_mesh.size() != t.desc.size()))
      return Status(ErrorCode::invalid_argument, "matcher: scale weights must be empty or one list per scale");
    for (std::size_t s = 0; calibrated && s < t.desc.size(); ++s) {
      const bool used = std::find(m.o.scales.begin(), m.o.scales.end(), s) != m.o.scales.end();
      if (used && (t.scale_weight[s].size() != m.M || t.alt_weight[s].size() != m.M || t.alt_mesh[s].size() != m.M))
        return Status(ErrorCode::invalid_argument, "matcher: scale weights of scale " + std::to_string(s) + " must be one per target point");
      for (std::size_t j = 0; used && j < m.M; ++j)
        if (!(t.scale_weight[s][j] >= 0) || !std::isfinite(t.scale_weight[s][j]) || !(t.alt_weight[s][j] >= 0) ||
            !std::isfinite(t.alt_weight[s][j]))
          return Status(ErrorCode::invalid_argument, "matcher: scale weights must be finite and >= 0");
    }
    m.target_of.resize(m.M);
    for (std::size_t k = 0; k < m.n; ++k)
      for (std::size_t j = t.start[k]; j < t.start[k + 1]; ++j) m.target_of[j] = std::uint32_t(k);
    if (m.o.search == CandidateSearch::flann && m.M > 0) {
      if (m.o.neighbors == 0 || m.o.checks < 1)
        return Status(ErrorCode::invalid_argument, "matcher: flann needs neighbors >= 1 and checks >= 1");
      const std::size_t S = m.o.scales.size(), D = S * t.dim;
      std::vector<float> rows(m.M * D);
      for (std::size_t j = 0; j < m.M; ++j)
        for (std::size_t a = 0; a < S; ++a)
          std::memcpy(rows.data() + j * D + a * t.dim, t.desc[m.o.scales[a]].data() + j * t.dim, t.dim * sizeof(float));
      Result<AnnIndex> idx = AnnIndex::build(rows, D, m.o.index);
      if (!idx.ok()) return idx.status();
      m.index = std::move(*idx);
    }
    return rm;
  });
}

Status RegionMatcher::match(const QueryPoints& q, std::size_t K, std::vector<float>& cost, std::vector<Match>* matches,
                            std::size_t skip, unsigned threads, MatchStats* stats) const {
  const Impl& m = *impl_;
  const std::size_t P = q.points.size(), dim = m.t.dim, n = m.n;
  if (K == 0) return Status(ErrorCode::invalid_argument, "match: K must be at least 1");
  if (P == 0) return Status(ErrorCode::invalid_argument, "match: the query has no points");
  for (std::size_t s : m.o.scales)
    if (s >= q.desc.size() || !q.desc[s]) return Status(ErrorCode::invalid_argument, "match: the query lacks descriptors of a cost scale");
  return detail::guarded([&]() -> Status {
    cost.assign(n, kInfF);
    if (matches) matches->assign(n, Match{});
    MatchStats local;
    MatchStats& st = stats ? *stats : local;
    st = MatchStats{};
    std::atomic<std::size_t> fell{0};
    auto count = [&] {
      st.fallback = fell.load();
      st.unmatched = 0;
      for (std::size_t t = 0; t < n; ++t) st.unmatched += t != skip && !std::isfinite(cost[t]);
    };
    if (m.M == 0) {
      count();
      return Status();
    }
    std::vector<std::vector<float>> qnorm(m.t.norm.size());
    for (std::size_t s : m.o.scales) {
      qnorm[s].resize(P);
      for (std::size_t i = 0; i < P; ++i) qnorm[s][i] = squared_norm(q.desc[s] + i * dim, dim);
    }
    const std::size_t keep = std::min(m.o.candidates, P);
    // Target point j's multiplier of its scale-s distances (TargetPoints::scale_weight).
    const bool calibrated = !m.t.scale_weight.empty();
    auto scale_weight = [&](std::size_t s, std::size_t j) -> float {
      if (!calibrated) return 1.0f;
      return m.t.alt_mesh[s][j] == skip ? m.t.alt_weight[s][j] : m.t.scale_weight[s][j];
    };

    if (m.o.search == CandidateSearch::exhaustive) {
      // The costs of target points [j0, j0 + Mb) against every query point, summed over
      // scales into out[(j - j0) * P + i]: per scale one product (block points x query points).
      auto block_costs = [&](std::size_t j0, std::size_t Mb, float* out, std::vector<float>& gram) {
        gram.resize(Mb * P);
        bool first = true;
        for (std::size_t s : m.o.scales) {
          cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(Mb), int(P), int(dim), 1.0f, m.t.desc[s].data() + j0 * dim,
                      int(dim), q.desc[s], int(dim), 0.0f, gram.data(), int(P));
          const float* tn = m.t.norm[s].data() + j0;
          const float* qn = qnorm[s].data();
          for (std::size_t j = 0; j < Mb; ++j) {
            float* row = out + j * P;
            const float* g = gram.data() + j * P;
            const float w = scale_weight(s, j0 + j);
            if (first)
              for (std::size_t i = 0; i < P; ++i) row[i] = w * l2_from_gram(tn[j], qn[i], g[i]);
            else
              for (std::size_t i = 0; i < P; ++i) row[i] += w * l2_from_gram(tn[j], qn[i], g[i]);
          }
          first = false;
        }
      };
      // Per target: each of its points keeps its cheapest query points, then the match.
      // rows: the target's first point's cost row.
      auto finish = [&](std::size_t target, const float* rows, BlockScratch& w) {
        w.best.resize(P);
        w.cand.clear();
        for (std::size_t j = m.t.start[target]; j < m.t.start[target + 1]; ++j) {
          const float* row = rows + (j - m.t.start[target]) * P;
          for (std::size_t i = 0; i < P; ++i) w.best[i] = {row[i], std::uint32_t(i)};
          std::partial_sort(w.best.begin(), w.best.begin() + std::ptrdiff_t(keep), w.best.end());
          for (std::size_t c = 0; c < keep; ++c)
            w.cand.push_back({w.best[c].second, std::uint32_t(j - m.t.start[target]), w.best[c].first});
        }
        if (m.finish_target(target, w.cand, q, K, cost, matches)) ++fell;
      };
      constexpr std::size_t kGrain = 64;
      // One pass over blocks of targets: their costs (a block's fit in cache), candidates and matches.
      detail::parallel_for(n, threads, kGrain, [&](std::size_t b, std::size_t e, unsigned) {
        const std::size_t j0 = m.t.start[b], Mb = m.t.start[e] - j0;
        if (Mb == 0) return;
        // Reused per thread: fresh buffers of this size come from mmap, page-faulted in and
        // zeroed every time.
        static thread_local BlockScratch w;
        w.cost.resize(Mb * P);
        block_costs(j0, Mb, w.cost.data(), w.gram);
        for (std::size_t target = b; target < e; ++target)
          if (target != skip) finish(target, w.cost.data() + (m.t.start[target] - j0) * P, w);
      });
      count();
      return Status();
    }

    // flann: each query point's nearest target points, costed exactly.
    const std::size_t S = m.o.scales.size(), D = S * dim, k = std::min(m.o.neighbors, m.M);
    std::vector<float> rows(P * D);
    for (std::size_t i = 0; i < P; ++i)
      for (std::size_t a = 0; a < S; ++a)
        std::memcpy(rows.data() + i * D + a * dim, q.desc[m.o.scales[a]] + i * dim, dim * sizeof(float));
    std::vector<std::size_t> ids(P * k);
    std::vector<float> d2(P * k);
    if (Status found = m.index->knn(rows, k, m.o.checks, ids, d2, threads); !found.ok()) return found;
    struct Hit {
      std::uint32_t point, query;
      float cost;
    };
    std::vector<Hit> hits(P * k, Hit{0, 0, kInfF});
    detail::parallel_for(P, threads, 16, [&](std::size_t b, std::size_t e, unsigned) {
      for (std::size_t i = b; i < e; ++i)
        for (std::size_t r = 0; r < k; ++r) {
          const std::size_t j = ids[i * k + r];
          if (j == SIZE_MAX || m.target_of[j] == skip) continue;
          float c = 0;
          for (std::size_t s : m.o.scales)
            c += scale_weight(s, j) * l2_from_gram(qnorm[s][i], m.t.norm[s][j],
                                                   cblas_sdot(int(dim), q.desc[s] + i * dim, 1, m.t.desc[s].data() + j * dim, 1));
          hits[i * k + r] = {std::uint32_t(j), std::uint32_t(i), c};
        }
    });
    std::erase_if(hits, [](const Hit& h) { return h.cost == kInfF; });
    std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
      return a.point != b.point ? a.point < b.point : a.cost != b.cost ? a.cost < b.cost : a.query < b.query;
    });
    // Runs of one target: [first hit of target t, first hit of the next).
    std::vector<std::size_t> from(n + 1, hits.size());
    for (std::size_t h = hits.size(); h-- > 0;) from[m.target_of[hits[h].point]] = h;
    for (std::size_t t = n; t-- > 0;) from[t] = std::min(from[t], from[t + 1]);
    detail::parallel_for(n, threads, 16, [&](std::size_t b, std::size_t e, unsigned) {
      std::vector<Correspondence> cand;
      for (std::size_t target = b; target < e; ++target) {
        if (target == skip || from[target] == from[target + 1]) continue;
        cand.clear();
        std::size_t run = 0;
        for (std::size_t h = from[target]; h < from[target + 1]; ++h) {
          run = h > from[target] && hits[h].point == hits[h - 1].point ? run + 1 : 0;
          if (run < keep) cand.push_back({hits[h].query, std::uint32_t(hits[h].point - m.t.start[target]), hits[h].cost});
        }
        if (m.finish_target(target, cand, q, K, cost, matches)) ++fell;
      }
    });
    count();
    return Status();
  });
}

}  // namespace distinct
