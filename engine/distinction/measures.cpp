// Distinction of a descriptor (paper Sec. 3.3): rank the other meshes by their distance in
// the descriptor's profile and score the list with a retrieval statistic; DCG is the paper's
// choice, nearest neighbour, first tier and E-measure its cheaper alternatives (statistics as
// ../shared/reference/psb-metrics.md, shared with retrieval/metrics.cpp).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <thread>

#include "distinct/distinction.h"
#include "distinct/retrieval.h"

namespace distinct {

const char* measure_name(Measure m) {
  switch (m) {
    case Measure::dcg: return "dcg";
    case Measure::nearest_neighbor: return "nn";
    case Measure::first_tier: return "ft";
    case Measure::e_measure: return "e";
  }
  return "dcg";
}

bool parse_measure(const std::string& name, Measure& out) {
  for (Measure m : {Measure::dcg, Measure::nearest_neighbor, Measure::first_tier, Measure::e_measure})
    if (name == measure_name(m)) {
      out = m;
      return true;
    }
  return false;
}

namespace {

// Scratch reused across rows of one thread.
struct Ranker {
  std::vector<std::uint32_t> order;
  std::vector<std::uint8_t> relevant;

  double score(std::span<const float> profile, std::size_t own, std::span<const int> labels, Measure measure) {
    const int cls = labels[own];
    if (cls < 0) return std::numeric_limits<double>::quiet_NaN();
    order.clear();
    std::size_t class_size = 0;
    for (std::size_t l = 0; l < labels.size(); ++l) {
      if (l == own || labels[l] < 0) continue;
      order.push_back(std::uint32_t(l));
      class_size += labels[l] == cls;
    }
    if (class_size == 0) return std::numeric_limits<double>::quiet_NaN();
    auto closer = [&](std::uint32_t a, std::uint32_t b) {
      return profile[a] < profile[b] || (profile[a] == profile[b] && a < b);
    };
    // Only the first K ranks matter for NN, FT and E; DCG needs the whole list.
    std::size_t needed = order.size();
    if (measure == Measure::nearest_neighbor) needed = 1;
    else if (measure == Measure::first_tier) needed = class_size;
    else if (measure == Measure::e_measure) needed = std::min<std::size_t>(32, order.size());
    needed = std::min(needed, order.size());
    if (needed < order.size()) {
      std::partial_sort(order.begin(), order.begin() + std::ptrdiff_t(needed), order.end(), closer);
    } else {
      std::sort(order.begin(), order.end(), closer);
    }
    relevant.assign(order.size(), 0);
    for (std::size_t p = 0; p < needed; ++p) relevant[p] = labels[order[p]] == cls;
    // Ranks past `needed` do not enter NN, FT or E (relevant stays 0 there).
    const RetrievalScores s = score_ranking(relevant, class_size);
    switch (measure) {
      case Measure::dcg: return s.dcg;
      case Measure::nearest_neighbor: return s.nearest_neighbor;
      case Measure::first_tier: return s.first_tier;
      case Measure::e_measure: return s.e_measure;
    }
    return s.dcg;
  }
};

}  // namespace

double distinction(std::span<const float> profile, std::size_t own, std::span<const int> labels, Measure measure) {
  Ranker r;
  return r.score(profile, own, labels, measure);
}

std::vector<double> distinctions(std::span<const float> profiles, std::size_t meshes,
                                 std::span<const std::uint32_t> row_mesh, std::span<const int> labels, Measure measure,
                                 unsigned threads) {
  const std::size_t rows = row_mesh.size();
  std::vector<double> out(rows, std::numeric_limits<double>::quiet_NaN());
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    Ranker r;
    constexpr std::size_t chunk = 256;
    for (std::size_t start; (start = next.fetch_add(chunk)) < rows;)
      for (std::size_t i = start; i < std::min(rows, start + chunk); ++i)
        out[i] = r.score(profiles.subspan(i * meshes, meshes), row_mesh[i], labels, measure);
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < std::max(1u, threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return out;
}

std::vector<float> vertex_map(const Mesh& mesh, std::span<const Vec3> centres, std::span<const double> scores,
                              double sigma) {
  std::vector<float> out(mesh.vertices.size(), std::numeric_limits<float>::quiet_NaN());
  // Centres with a score, as arrays (the distance loop vectorizes). Weights below
  // exp(-12.5) = 3.7e-6 (beyond 5 sigma) are skipped: that changes a weighted average by less
  // than that fraction and saves most of the exponentials.
  std::vector<float> cx, cy, cz, d2;
  std::vector<double> score;
  for (std::size_t p = 0; p < centres.size(); ++p)
    if (!std::isnan(scores[p])) {
      cx.push_back(centres[p][0]);
      cy.push_back(centres[p][1]);
      cz.push_back(centres[p][2]);
      score.push_back(scores[p]);
    }
  const std::size_t n = score.size();
  d2.resize(n);
  const double inv = 1.0 / (2 * sigma * sigma);
  const float cutoff = float(25 * sigma * sigma);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const float x = mesh.vertices[v][0], y = mesh.vertices[v][1], z = mesh.vertices[v][2];
    for (std::size_t p = 0; p < n; ++p) d2[p] = (cx[p] - x) * (cx[p] - x) + (cy[p] - y) * (cy[p] - y) + (cz[p] - z) * (cz[p] - z);
    double num = 0, den = 0;
    for (std::size_t p = 0; p < n; ++p) {
      if (d2[p] > cutoff) continue;
      const double w = std::exp(-double(d2[p]) * inv);
      num += w * score[p];
      den += w;
    }
    if (den > 0) out[v] = float(num / den);
  }
  return out;
}

}  // namespace distinct
