// Multi-point matching with priority-driven search (paper Sec. 5; Funkhouser & Shilane,
// "Partial matching of 3D shapes with priority-driven search", SGP 2006, as outlined in
// ../shared/reference/matching.md): the cost of a K-match sums descriptor costs and
// pairwise geometric-consistency terms, all non-negative, so a best-first search over partial
// matches returns the optimum while expanding few of them.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>

#include "distinct/retrieval.h"

namespace distinct {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double dot(const Vec3& a, const Vec3& b) { return double(a[0]) * b[0] + double(a[1]) * b[1] + double(a[2]) * b[2]; }

// The problem with candidates sorted by target point (then cost): a partial match is a chain
// of candidate indices with strictly increasing target points.
struct Problem {
  std::vector<Correspondence> c;     // sorted
  std::vector<std::size_t> next;     // next[i]: first candidate whose target exceeds c[i]'s
  std::span<const MatchPoint> q, t;
  MatchCost w;
  std::size_t K = 0;

  // Cost of the pair term between chosen candidate a and new candidate b; NaN if invalid.
  double pair(const Correspondence& a, const Correspondence& b) const {
    if (a.query == b.query || a.target == b.target) return std::nan("");
    const MatchPoint &qa = q[a.query], &qb = q[b.query], &ta = t[a.target], &tb = t[b.target];
    Vec3 u, v;
    for (int k = 0; k < 3; ++k) {
      u[k] = qb.position[k] - qa.position[k];
      v[k] = tb.position[k] - ta.position[k];
    }
    const double dq = std::sqrt(dot(u, u)), dt = std::sqrt(dot(v, v));
    if (dq < w.min_separation || dt < w.min_separation) return std::nan("");
    const double longest = std::max(dq, dt);
    const double ratio = longest > 0 ? std::abs(dq - dt) / longest : 0.0;
    if (ratio > w.max_distance_ratio) return std::nan("");
    double normal = 0;
    if (w.normal_weight != 0) {
      Vec3 un{}, vn{};
      for (int k = 0; k < 3; ++k) {
        un[k] = dq > 0 ? float(u[k] / dq) : 0.0f;
        vn[k] = dt > 0 ? float(v[k] / dt) : 0.0f;
      }
      normal = (std::abs(std::abs(dot(qa.normal, qb.normal)) - std::abs(dot(ta.normal, tb.normal))) +
                std::abs(std::abs(dot(qa.normal, un)) - std::abs(dot(ta.normal, vn))) +
                std::abs(std::abs(dot(qb.normal, un)) - std::abs(dot(tb.normal, vn)))) / 3.0;
    }
    return w.distance_weight * ratio + w.normal_weight * normal;
  }

  // pair() of candidates i < j, computed once (candidate lists up to kCached long).
  static constexpr std::size_t kCached = 2048;
  mutable std::vector<double> cache;  // c.size()^2, -1: not yet computed
  double pair_of(std::size_t i, std::size_t j) const {
    if (c.size() > kCached) return pair(c[i], c[j]);
    double& v = cache[i * c.size() + j];
    if (v == -1.0) v = pair(c[i], c[j]);
    return v;
  }

  // What adding candidate j to `chain` adds to the cost (NaN: invalid). Both searches
  // accumulate exactly these amounts in chain order, so equal matches have equal costs.
  double added(std::span<const std::size_t> chain, std::size_t j) const {
    double a = c[j].cost;
    for (std::size_t i : chain) {
      const double p = pair_of(i, j);
      if (std::isnan(p)) return p;
      a += p;
    }
    return a;
  }
};

Status prepare(Problem& p, std::span<const Correspondence> candidates, std::span<const MatchPoint> query,
               std::span<const MatchPoint> target, std::size_t K, const MatchCost& cost) {
  if (K == 0) return Status(ErrorCode::invalid_argument, "match: K must be at least 1");
  for (const Correspondence& c : candidates)
    if (c.query >= query.size() || c.target >= target.size() || !(c.cost >= 0))
      return Status(ErrorCode::invalid_argument, "match: a candidate's point index is out of range or its cost negative");
  p.c.assign(candidates.begin(), candidates.end());
  std::stable_sort(p.c.begin(), p.c.end(), [](const Correspondence& a, const Correspondence& b) {
    return a.target != b.target ? a.target < b.target : a.cost < b.cost;
  });
  p.next.resize(p.c.size());
  for (std::size_t i = p.c.size(), first = p.c.size(); i-- > 0;) {
    if (i + 1 < p.c.size() && p.c[i + 1].target != p.c[i].target) first = i + 1;
    p.next[i] = first;
  }
  if (p.c.size() <= Problem::kCached) p.cache.assign(p.c.size() * p.c.size(), -1.0);
  p.q = query;
  p.t = target;
  p.w = cost;
  p.K = K;
  return Status();
}

Match finish(const Problem& p, double cost, const std::vector<std::size_t>& chain, std::size_t expanded) {
  Match m;
  m.cost = cost;
  m.expanded = expanded;
  if (cost < kInf)
    for (std::size_t i : chain) m.pairs.push_back(p.c[i]);
  return m;
}

}  // namespace

Result<Match> best_match(std::span<const Correspondence> candidates, std::span<const MatchPoint> query,
                         std::span<const MatchPoint> target, std::size_t K, const MatchCost& cost) {
  Problem p;
  if (Status s = prepare(p, candidates, query, target, K, cost); !s.ok()) return s;
  // Partial matches as a tree of nodes (candidate, parent); the queue holds (cost, node).
  struct Node {
    std::size_t candidate, parent, depth;
  };
  std::vector<Node> nodes;
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  double best = kInf;
  std::vector<std::size_t> best_chain, chain;
  auto chain_of = [&](std::size_t node, std::vector<std::size_t>& out) {
    out.clear();
    for (std::size_t n = node; n != SIZE_MAX; n = nodes[n].parent) out.push_back(nodes[n].candidate);
    std::reverse(out.begin(), out.end());
  };
  auto offer = [&](std::size_t parent, std::size_t depth, std::size_t j, double c) {
    if (!(c < best)) return;  // cannot beat the best complete match: pruned
    if (depth == K) {
      best = c;
      best_chain = chain;
      best_chain.push_back(j);
      return;
    }
    nodes.push_back({j, parent, depth});
    queue.push({c, nodes.size() - 1});
  };
  // A first bound: complete matches built greedily (each step the cheapest valid extension)
  // from the few cheapest single correspondences, so that pruning starts at once. Each is a
  // real chain summed in chain order, so the optimum's cost is unchanged.
  {
    std::vector<std::size_t> order(p.c.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    const std::size_t starts = std::min<std::size_t>(4, order.size());
    std::partial_sort(order.begin(), order.begin() + std::ptrdiff_t(starts), order.end(),
                      [&](std::size_t a, std::size_t b) { return p.c[a].cost != p.c[b].cost ? p.c[a].cost < p.c[b].cost : a < b; });
    for (std::size_t s = 0; s < starts; ++s) {
      chain.assign(1, order[s]);
      double c = p.c[order[s]].cost;
      while (chain.size() < K && c < best) {
        std::size_t pick = SIZE_MAX;
        double pick_add = kInf;
        for (std::size_t j = p.next[chain.back()]; j < p.c.size(); ++j) {
          const double a = p.added(chain, j);
          if (!std::isnan(a) && a < pick_add) {
            pick_add = a;
            pick = j;
          }
        }
        if (pick == SIZE_MAX) break;
        chain.push_back(pick);
        c += pick_add;
      }
      if (chain.size() == K && c < best) {
        best = c;
        best_chain = chain;
      }
    }
  }
  chain.clear();
  for (std::size_t j = 0; j < p.c.size(); ++j) offer(SIZE_MAX, 1, j, p.c[j].cost);
  std::size_t expanded = 0;
  while (!queue.empty()) {
    const auto [c, node] = queue.top();
    queue.pop();
    if (!(c < best)) break;  // everything left costs at least the best complete match
    ++expanded;
    chain_of(node, chain);
    const std::size_t depth = nodes[node].depth;
    for (std::size_t j = p.next[nodes[node].candidate]; j < p.c.size(); ++j) {
      const double a = p.added(chain, j);
      if (!std::isnan(a)) offer(node, depth + 1, j, c + a);
    }
  }
  return finish(p, best, best_chain, expanded);
}

Result<Match> best_match_brute_force(std::span<const Correspondence> candidates, std::span<const MatchPoint> query,
                                     std::span<const MatchPoint> target, std::size_t K, const MatchCost& cost) {
  Problem p;
  if (Status s = prepare(p, candidates, query, target, K, cost); !s.ok()) return s;
  double best = kInf;
  std::vector<std::size_t> best_chain, chain;
  std::size_t visited = 0;
  auto rec = [&](auto&& self, std::size_t from, double c) -> void {
    if (chain.size() == K) {
      if (c < best) {
        best = c;
        best_chain = chain;
      }
      return;
    }
    ++visited;
    for (std::size_t j = from; j < p.c.size(); ++j) {
      const double a = chain.empty() ? p.c[j].cost : p.added(chain, j);
      if (std::isnan(a)) continue;
      chain.push_back(j);
      self(self, p.next[j], c + a);
      chain.pop_back();
    }
  };
  rec(rec, 0, 0.0);
  return finish(p, best, best_chain, visited);
}

}  // namespace distinct
