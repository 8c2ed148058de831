// Distinction of a descriptor (paper Sec. 3.3): rank the other meshes by their distance in
// the descriptor's profile and score the list with a retrieval statistic; DCG is the paper's
// choice, nearest neighbour, first tier and E-measure its cheaper alternatives (statistics as
// ../shared/reference/psb-metrics.md, shared with retrieval/metrics.cpp).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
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

// The statistic of a scored list that is the distinction.
double pick(const RetrievalScores& s, Measure measure) {
  switch (measure) {
    case Measure::dcg: return s.dcg;
    case Measure::nearest_neighbor: return s.nearest_neighbor;
    case Measure::first_tier: return s.first_tier;
    case Measure::e_measure: return s.e_measure;
  }
  return s.dcg;
}

// Scratch reused across rows of one thread. Only the ranks of the relevant meshes matter to
// every measure, so instead of sorting the whole list the ranker sorts the C relevant
// distances and counts, for each of them, the other meshes ahead of it: O(N C) comparisons
// that vectorize, against O(N log N) branchy ones for a sort. Each distance is keyed with its
// mesh index ((float bits << 32) | index: non-negative floats order as their bits), which
// gives the order "by distance, ties by mesh index" as plain integer comparisons.
struct Ranker {
  std::vector<std::uint64_t> relevant, others;
  std::vector<std::uint32_t> ranks;

  static std::uint64_t key(float d, std::size_t l) {
    d = d + 0.0f;  // -0 -> +0
    std::uint32_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    if (bits >> 31) bits = 0;  // negative (never produced by a distance): rank first
    return (std::uint64_t(bits) << 32) | std::uint64_t(l);
  }

  double score(std::span<const float> profile, std::size_t own, std::span<const int> labels, Measure measure) {
    const int cls = labels[own];
    if (cls < 0) return std::numeric_limits<double>::quiet_NaN();
    relevant.clear();
    others.clear();
    for (std::size_t l = 0; l < labels.size(); ++l) {
      if (l == own || labels[l] < 0) continue;
      (labels[l] == cls ? relevant : others).push_back(key(profile[l], l));
    }
    const std::size_t c = relevant.size(), n = c + others.size();
    if (c == 0) return std::numeric_limits<double>::quiet_NaN();
    std::sort(relevant.begin(), relevant.end());
    // ranks[j] = j + number of other meshes ahead of the j-th relevant one.
    ranks.assign(c, 0);
    for (std::uint64_t o : others) {
      std::uint32_t ahead = 0;  // relevant meshes ahead of o
      for (std::size_t j = 0; j < c; ++j) ahead += relevant[j] < o;
      if (ahead < c) ++ranks[ahead];
    }
    for (std::size_t j = 0, behind = 0; j < c; ++j) {
      behind += ranks[j];
      ranks[j] = std::uint32_t(j + behind);
    }
    return pick(score_relevant_ranks(ranks, n, c), measure);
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

std::vector<double> neighbor_distinctions(std::span<const std::uint32_t> neighbour_mesh, std::size_t k,
                                          std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                          Measure measure, unsigned threads) {
  const std::size_t rows = row_mesh.size(), meshes = labels.size();
  std::vector<double> out(rows, std::numeric_limits<double>::quiet_NaN());
  if (k == 0 || neighbour_mesh.size() != rows * k) return out;
  // Ranked meshes (labelled ones), class sizes, and the DCG gain summed over each tail of the
  // list of the meshes other than the query's own: ranks [f, n).
  std::size_t labelled = 0;
  std::vector<std::size_t> class_count;
  for (int l : labels)
    if (l >= 0) {
      ++labelled;
      if (std::size_t(l) >= class_count.size()) class_count.resize(std::size_t(l) + 1, 0);
      ++class_count[std::size_t(l)];
    }
  const std::size_t n = labelled > 0 ? labelled - 1 : 0;
  std::vector<double> tail(n + 1, 0.0);
  for (std::size_t p = n; p-- > 0;) tail[p] = tail[p + 1] + dcg_gain(p);
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    std::vector<std::uint32_t> seen(meshes, std::uint32_t(-1));  // row that last met each mesh
    std::vector<std::uint32_t> ranks;
    constexpr std::size_t chunk = 256;
    for (std::size_t start; (start = next.fetch_add(chunk)) < rows;)
      for (std::size_t i = start; i < std::min(rows, start + chunk); ++i) {
        const std::size_t own = row_mesh[i];
        const int cls = labels[own];
        if (cls < 0 || class_count[std::size_t(cls)] < 2) continue;
        const std::size_t c = class_count[std::size_t(cls)] - 1;
        ranks.clear();
        std::size_t found = 0;
        for (std::size_t j = 0; j < k; ++j) {
          const std::uint32_t l = neighbour_mesh[i * k + j];
          if (l >= meshes || l == own || labels[l] < 0 || seen[l] == std::uint32_t(i)) continue;
          seen[l] = std::uint32_t(i);
          if (labels[l] == cls) ranks.push_back(std::uint32_t(found));
          ++found;
        }
        out[i] = pick(expected_scores(ranks, found, c - ranks.size(), n, c, tail[std::min(found, n)]), measure);
      }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < std::max(1u, threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return out;
}

std::vector<float> vertex_map(const Mesh& mesh, std::span<const Vec3> centres, std::span<const double> scores,
                              double sigma) {
  const std::span<const double> one[] = {scores};
  return std::move(vertex_maps(mesh, centres, one, sigma)[0]);
}

namespace {

// exp(x) for x in [-87, 0] in single precision (Cephes expf: Cody-Waite reduction by ln 2, a
// degree-5 polynomial, the power of two built in the exponent bits; about 1 ulp), inline
// and without branches. Not valid under -ffast-math (which would fold the rounding away).
inline float exp_nonpositive(float x) {
  // Round to nearest by adding and subtracting 1.5 * 2^23.
  constexpr float magic = 12582912.0f;
  const float n = (x * 1.44269504088896341f + magic) - magic;
  const float r = (x - n * 0.693359375f) + n * 2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const std::uint32_t bits = std::uint32_t(std::int32_t(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace

std::vector<std::vector<float>> vertex_maps(const Mesh& mesh, std::span<const Vec3> centres,
                                            std::span<const std::span<const double>> scores, double sigma) {
  const std::size_t layers = scores.size(), n = centres.size();
  std::vector<std::vector<float>> out(layers, std::vector<float>(mesh.vertices.size(), std::numeric_limits<float>::quiet_NaN()));
  // Centres as arrays (the distance loop vectorizes), scores centre-major with NaN as 0 and
  // a 0/1 mask of which are scored. Per vertex: all squared distances, then only the centres
  // within 5 sigma (weight above exp(-12.5) = 3.7e-6; leaving out the rest changes a
  // weighted average by less than that fraction) get a weight, computed once for all layers.
  std::vector<float> cx(n), cy(n), cz(n), d2(n), value(n * layers), mask(n * layers);
  std::vector<std::uint32_t> near(n);
  std::vector<float> near_d2(n), weight(n);
  for (std::size_t k = 0; k < n; ++k) {
    cx[k] = centres[k][0];
    cy[k] = centres[k][1];
    cz[k] = centres[k][2];
    for (std::size_t j = 0; j < layers; ++j) {
      const bool scored = !std::isnan(scores[j][k]);
      value[k * layers + j] = scored ? float(scores[j][k]) : 0.0f;
      mask[k * layers + j] = scored ? 1.0f : 0.0f;
    }
  }
  const float inv = float(1.0 / (2 * sigma * sigma));
  const float cutoff = float(25 * sigma * sigma);
  const float *px = cx.data(), *py = cy.data(), *pz = cz.data();
  float* pd = d2.data();
  float* pw = weight.data();
  std::vector<float> num(layers), den(layers);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const float x = mesh.vertices[v][0], y = mesh.vertices[v][1], z = mesh.vertices[v][2];
    for (std::size_t k = 0; k < n; ++k) pd[k] = (px[k] - x) * (px[k] - x) + (py[k] - y) * (py[k] - y) + (pz[k] - z) * (pz[k] - z);
    std::size_t within = 0;
    for (std::size_t k = 0; k < n; ++k) {
      near[within] = std::uint32_t(k);
      near_d2[within] = pd[k];
      within += pd[k] <= cutoff;
    }
    // The exponentials over the compacted list: a branch-free loop that vectorizes.
    for (std::size_t i = 0; i < within; ++i) pw[i] = exp_nonpositive(-near_d2[i] * inv);
    std::fill(num.begin(), num.end(), 0.0f);
    std::fill(den.begin(), den.end(), 0.0f);
    for (std::size_t i = 0; i < within; ++i) {
      const float w = pw[i];
      const float* val = value.data() + near[i] * layers;
      const float* msk = mask.data() + near[i] * layers;
      for (std::size_t j = 0; j < layers; ++j) {
        num[j] += w * val[j];
        den[j] += w * msk[j];
      }
    }
    for (std::size_t j = 0; j < layers; ++j)
      if (den[j] > 0) out[j][v] = num[j] / den[j];
  }
  return out;
}

}  // namespace distinct
