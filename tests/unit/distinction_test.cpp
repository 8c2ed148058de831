// Distinction (paper Sec. 3.3-3.4): blocked exact profiles against brute force (several
// blocks, a mesh larger than a block, empty meshes), symmetry, measures against hand-worked
// lists, unrankable descriptors, vertex maps.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "distinct/distinction.h"
#include "distinct/profile_runner.h"
#include "distinct/retrieval.h"
#include "util/random.h"

using namespace distinct;

namespace {

struct RandomSet {
  std::vector<float> data;
  DescriptorSet set;
};

RandomSet random_set(const std::vector<std::size_t>& sizes, std::size_t dim, std::uint64_t seed) {
  RandomSet r;
  detail::SplitMix64 rng(seed);
  r.set.dimension = dim;
  r.set.mesh_offsets = {0};
  for (std::size_t n : sizes) r.set.mesh_offsets.push_back(r.set.mesh_offsets.back() + n);
  r.data.resize(r.set.rows() * dim);
  for (float& v : r.data) v = float(rng.uniform());
  r.set.data = r.data;
  return r;
}

std::vector<float> brute_force(const DescriptorSet& q, const DescriptorSet& t) {
  std::vector<float> out(q.rows() * t.meshes(), std::numeric_limits<float>::infinity());
  for (std::size_t i = 0; i < q.rows(); ++i)
    for (std::size_t l = 0; l < t.meshes(); ++l)
      for (std::size_t b = t.mesh_offsets[l]; b < t.mesh_offsets[l + 1]; ++b) {
        double s = 0;
        for (std::size_t k = 0; k < q.dimension; ++k) {
          const double d = double(q.data[i * q.dimension + k]) - t.data[b * t.dimension + k];
          s += d * d;
        }
        out[i * t.meshes() + l] = std::min(out[i * t.meshes() + l], float(std::sqrt(s)));
      }
  return out;
}

void check_close(const std::vector<float>& a, const std::vector<float>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::isinf(a[i]) || std::isinf(b[i])) {
      CHECK(a[i] == b[i]);
      continue;
    }
    worst = std::max(worst, std::fabs(double(a[i]) - b[i]));
  }
  MESSAGE("worst absolute difference from brute force: " << worst);
  CHECK(worst < 1e-5);  // nearest found by the product formula, distance computed directly
}

}  // namespace

TEST_CASE("blocked self profiles equal brute force across block boundaries") {
  const RandomSet r = random_set({3, 1, 7, 2, 0, 5, 4, 1, 6}, 24, 5);
  for (std::size_t block : {std::size_t(5), std::size_t(8), std::size_t(1000)}) {
    for (unsigned threads : {1u, 2u}) {
      std::vector<float> out(r.set.rows() * r.set.meshes());
      ProfileOptions o;
      o.block_rows = block;
      o.threads = threads;
      REQUIRE(self_distance_profiles(r.set, out, o).ok());
      check_close(out, brute_force(r.set, r.set));
    }
  }
}

TEST_CASE("self profiles computed chunk by chunk fill the same matrix") {
  const RandomSet r = random_set({3, 1, 7, 2, 5, 4, 1, 6}, 16, 6);
  std::vector<float> out(r.set.rows() * r.set.meshes(), -1.0f);
  for (std::size_t begin : {0, 3, 5}) {
    ProfileOptions o;
    o.block_rows = 6;
    o.chunk_begin = begin;
    o.chunk_end = begin == 0 ? 3 : begin == 3 ? 5 : 8;
    REQUIRE(self_distance_profiles(r.set, out, o).ok());
  }
  check_close(out, brute_force(r.set, r.set));
}

TEST_CASE("rectangular profiles (queries vs targets) equal brute force") {
  const RandomSet q = random_set({2, 3, 1}, 16, 8), t = random_set({4, 1, 3, 2, 5}, 16, 9);
  std::vector<float> out(q.set.rows() * t.set.meshes());
  ProfileOptions o;
  o.block_rows = 4;
  REQUIRE(distance_profiles(q.set, t.set, out, o).ok());
  check_close(out, brute_force(q.set, t.set));
  std::vector<float> wrong(3);
  CHECK(distance_profiles(q.set, t.set, wrong).code() == ErrorCode::invalid_argument);
}

TEST_CASE("cross profiles give both directions of a rectangular pair in one pass") {
  const RandomSet q = random_set({2, 0, 3, 1}, 16, 18), t = random_set({4, 1, 3, 0, 2, 5}, 16, 19);
  for (std::size_t block : {std::size_t(3), std::size_t(1000)}) {
    std::vector<float> out(q.set.rows() * t.set.meshes()), back(t.set.rows() * q.set.meshes());
    ProfileOptions o;
    o.block_rows = block;
    REQUIRE(cross_distance_profiles(q.set, t.set, out, back, o).ok());
    check_close(out, brute_force(q.set, t.set));
    check_close(back, brute_force(t.set, q.set));
  }
  std::vector<float> out(q.set.rows() * t.set.meshes()), wrong(5);
  CHECK(cross_distance_profiles(q.set, t.set, out, wrong).code() == ErrorCode::invalid_argument);
}

// Clusters of near-identical unit descriptors (512 dimensions, as stored): within a mesh the
// rows differ by ~3e-3, so their squared distances to a query differ by about what the
// product formula's rounding can move them, and the nearest by the product is often not the
// nearest. Every path that computes a profile must give the nearest's distance, bit for bit.
TEST_CASE("profiles of near-tied descriptors: the nearest's distance, the same on every path") {
  constexpr std::size_t dim = 512;
  const std::vector<std::size_t> sizes = {9, 4, 12, 7, 10, 3, 8};
  RandomSet r = random_set(sizes, dim, 77);
  detail::SplitMix64 rng(78);
  std::vector<float> centre(dim);
  for (float& v : centre) v = float(rng.uniform() - 0.5);
  for (std::size_t i = 0; i < r.set.rows(); ++i) {
    float* x = r.data.data() + i * dim;
    double n = 0;
    for (std::size_t k = 0; k < dim; ++k) {
      x[k] = centre[k] + 1.3e-4f * float(rng.uniform() - 0.5);
      n += double(x[k]) * x[k];
    }
    for (std::size_t k = 0; k < dim; ++k) x[k] = float(x[k] / std::sqrt(n));
  }
  const std::size_t m = r.set.meshes(), rows = r.set.rows();
  std::vector<float> whole(rows * m);
  REQUIRE(self_distance_profiles(r.set, whole).ok());
  // Against the double-precision nearest: the product's pick alone is off by up to ~1e-4 here.
  const std::vector<float> brute = brute_force(r.set, r.set);
  double worst = 0;
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t l = 0; l < m; ++l)
      if (l != std::size_t(std::upper_bound(r.set.mesh_offsets.begin(), r.set.mesh_offsets.end(), i) -
                           r.set.mesh_offsets.begin() - 1))
        worst = std::max(worst, std::fabs(double(whole[i * m + l]) - brute[i * m + l]));
  MESSAGE("near ties: worst difference from the double-precision nearest " << worst);
  CHECK(worst < 1e-7);
  // Other blockings, threads, symmetric chunks of 1 and 3 meshes, and the incremental path.
  for (std::size_t block : {std::size_t(5), std::size_t(13)})
    for (unsigned threads : {1u, 2u}) {
      ProfileOptions o;
      o.block_rows = block;
      o.threads = threads;
      std::vector<float> out(rows * m);
      REQUIRE(self_distance_profiles(r.set, out, o).ok());
      CHECK(out == whole);
      for (std::size_t chunk : {std::size_t(1), std::size_t(3)}) {
        std::vector<float> by_chunk(rows * m, -1.0f);
        for (const SymmetricChunk& c : symmetric_chunks(m, chunk)) REQUIRE(compute_symmetric_chunk(r.set, c, o, by_chunk).ok());
        CHECK(by_chunk == whole);
      }
      for (std::size_t l = 0; l < m; ++l) {
        std::vector<float> out_rows, back;
        const std::vector<std::size_t> members = {l};
        REQUIRE(compute_cross_chunk(r.set, members, o, out_rows, back).ok());
        const std::size_t r0 = r.set.mesh_offsets[l], n = r.set.mesh_offsets[l + 1] - r0;
        bool same = true;
        for (std::size_t i = 0; i < n; ++i)
          for (std::size_t b = 0; b < m; ++b) same = same && (b == l || out_rows[i * m + b] == whole[(r0 + i) * m + b]);
        for (std::size_t y = 0; y < rows; ++y)
          if (y < r0 || y >= r0 + n) same = same && back[y] == whole[y * m + l];
        CHECK_MESSAGE(same, "incremental rows of mesh " << l << " differ from the whole matrix's");
      }
    }
  // The incremental chunk from blocks of whole meshes handed in one by one, in another order
  // (how a recompute streams a scale from storage): the same out and back, bit for bit.
  // The rows of some meshes of the set, mesh after mesh, as a set of their own.
  struct Gathered {
    std::vector<float> rows;
    DescriptorSet set;
  };
  auto gather = [&](const std::vector<std::size_t>& meshes) {
    Gathered g;
    g.set.dimension = dim;
    g.set.mesh_offsets = {0};
    for (std::size_t l : meshes) {
      g.rows.insert(g.rows.end(), r.data.begin() + std::ptrdiff_t(r.set.mesh_offsets[l] * dim),
                    r.data.begin() + std::ptrdiff_t(r.set.mesh_offsets[l + 1] * dim));
      g.set.mesh_offsets.push_back(g.set.mesh_offsets.back() + sizes[l]);
    }
    g.set.data = g.rows;
    return g;
  };
  for (const std::vector<std::size_t>& members : {std::vector<std::size_t>{3}, std::vector<std::size_t>{1, 4}}) {
    std::vector<float> out_rows, back;
    REQUIRE(compute_cross_chunk(r.set, members, {}, out_rows, back).ok());
    const Gathered q = gather(members);
    for (const std::vector<std::vector<std::size_t>>& blocks :
         {std::vector<std::vector<std::size_t>>{{6, 0}, {3}, {1, 4, 2, 5}},
          std::vector<std::vector<std::size_t>>{{0}, {1}, {2}, {3}, {4}, {5}, {6}}}) {
      std::vector<float> out2(out_rows.size(), -1.0f), back2(back.size(), -1.0f);
      for (const std::vector<std::size_t>& meshes : blocks) {
        const Gathered b = gather(meshes);
        REQUIRE(compute_cross_block(q.set, b.set, meshes, r.set.mesh_offsets, {}, out2, back2).ok());
      }
      CHECK(out2 == out_rows);
      CHECK(back2 == back);
    }
    // A block mesh with other rows than the set's is refused.
    std::vector<float> out2(out_rows.size()), back2(back.size());
    DescriptorSet b;
    b.dimension = dim;
    b.mesh_offsets = {0, 2};
    b.data = std::span<const float>(r.data).first(2 * dim);
    const std::vector<std::size_t> wrong = {0};
    CHECK(compute_cross_block(q.set, b, wrong, r.set.mesh_offsets, {}, out2, back2).code() == ErrorCode::invalid_argument);
  }
}

TEST_CASE("distinction is the DCG of the profile's ranking, unrankable gives NaN") {
  // Own mesh 0 (class 0); others: 1 (class 0), 2 (class 1), 3 (class 0), 4 unlabelled.
  const float profile[] = {0, 0.5f, 0.2f, 0.9f, 0.1f};
  const int labels[] = {0, 0, 1, 0, -1};
  // Ranking without the own and unlabelled meshes: 2 (miss), 1 (hit), 3 (hit); C = 2.
  const std::uint8_t g[] = {0, 1, 1};
  CHECK(distinction(profile, 0, labels, Measure::dcg) == doctest::Approx(score_ranking(g, 2).dcg));
  CHECK(distinction(profile, 0, labels, Measure::dcg) == doctest::Approx((1.0 + 1 / std::log2(3.0)) / 2.0));
  CHECK(distinction(profile, 0, labels, Measure::nearest_neighbor) == 0);
  CHECK(distinction(profile, 0, labels, Measure::first_tier) == doctest::Approx(0.5));
  CHECK(distinction(profile, 0, labels, Measure::e_measure) == doctest::Approx(score_ranking(g, 2).e_measure));
  // Mesh 2 is alone in class 1: it cannot be ranked. Unlabelled meshes have no distinction.
  CHECK(std::isnan(distinction(profile, 2, labels, Measure::dcg)));
  CHECK(std::isnan(distinction(profile, 4, labels, Measure::dcg)));
  // Ties are broken by mesh index: equal distances rank mesh 1 before mesh 2.
  const float tie[] = {0, 0.3f, 0.3f};
  const int l2[] = {0, 1, 0};
  CHECK(distinction(tie, 0, l2, Measure::nearest_neighbor) == 0);
  Measure m;
  CHECK(parse_measure("ft", m));
  CHECK(m == Measure::first_tier);
  CHECK_FALSE(parse_measure("auc", m));
}

TEST_CASE("every measure equals a plain sort of the whole list, with ties and unlabelled meshes") {
  // The ranker counts the meshes ahead of each relevant one instead of sorting; check it
  // against the obvious implementation: stable sort by distance, then score_ranking.
  detail::SplitMix64 rng(77);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t n = 2 + rng.next() % 60;
    std::vector<float> profile(n);
    std::vector<int> labels(n);
    for (std::size_t l = 0; l < n; ++l) {
      profile[l] = float(rng.next() % 8) * 0.25f;  // many ties
      labels[l] = int(rng.next() % 5) - 1;        // -1: unlabelled
    }
    const std::size_t own = rng.next() % n;
    std::vector<std::size_t> order;
    for (std::size_t l = 0; l < n; ++l)
      if (l != own && labels[l] >= 0) order.push_back(l);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return profile[a] < profile[b]; });
    std::vector<std::uint8_t> relevant;
    std::size_t c = 0;
    for (std::size_t l : order) {
      relevant.push_back(labels[l] == labels[own]);
      c += relevant.back();
    }
    for (Measure m : {Measure::dcg, Measure::nearest_neighbor, Measure::first_tier, Measure::e_measure}) {
      const double got = distinction(profile, own, labels, m);
      if (labels[own] < 0 || c == 0) {
        CHECK(std::isnan(got));
        continue;
      }
      const RetrievalScores s = score_ranking(relevant, c);
      const double want = m == Measure::dcg ? s.dcg
                          : m == Measure::nearest_neighbor ? s.nearest_neighbor
                          : m == Measure::first_tier ? s.first_tier
                                                     : s.e_measure;
      CHECK(got == doctest::Approx(want).epsilon(1e-12));
    }
  }
}

TEST_CASE("distinctions over a profile matrix match row-by-row calls, on any number of threads") {
  const RandomSet r = random_set({4, 4, 4, 4, 4, 4}, 8, 3);
  std::vector<float> prof(r.set.rows() * r.set.meshes());
  REQUIRE(self_distance_profiles(r.set, prof).ok());
  std::vector<std::uint32_t> row_mesh;
  for (std::size_t l = 0; l < r.set.meshes(); ++l)
    for (std::size_t i = r.set.mesh_offsets[l]; i < r.set.mesh_offsets[l + 1]; ++i) row_mesh.push_back(std::uint32_t(l));
  const int labels[] = {0, 0, 1, 1, 2, -1};
  const std::vector<double> one = distinctions(prof, 6, row_mesh, labels, Measure::dcg, 1).value();
  const std::vector<double> two = distinctions(prof, 6, row_mesh, labels, Measure::dcg, 2).value();
  for (std::size_t i = 0; i < row_mesh.size(); ++i) {
    const double expect = distinction(std::span(prof).subspan(i * 6, 6), row_mesh[i], labels, Measure::dcg);
    CHECK((std::isnan(expect) ? std::isnan(one[i]) && std::isnan(two[i]) : one[i] == expect && two[i] == expect));
  }
}

TEST_CASE("a planted class signature makes its descriptors distinctive") {
  // 4 classes x 5 meshes x 6 descriptors; descriptor 0 of every mesh carries its class's
  // signature, the rest are noise: descriptor 0 must score far higher.
  const std::size_t classes = 4, per = 5, n = 6, dim = 32;
  std::vector<std::size_t> sizes(classes * per, n);
  RandomSet r = random_set(sizes, dim, 21);
  detail::SplitMix64 rng(4);
  std::vector<std::vector<float>> sig(classes, std::vector<float>(dim));
  for (auto& s : sig)
    for (float& v : s) v = float(3 * rng.uniform());
  std::vector<int> labels;
  for (std::size_t m = 0; m < classes * per; ++m) {
    labels.push_back(int(m / per));
    float* x = r.data.data() + (m * n) * dim;
    for (std::size_t k = 0; k < dim; ++k) x[k] = sig[m / per][k] + 0.1f * float(rng.uniform());
  }
  std::vector<float> prof(r.set.rows() * r.set.meshes());
  REQUIRE(self_distance_profiles(r.set, prof).ok());
  std::vector<std::uint32_t> row_mesh;
  for (std::size_t m = 0; m < classes * per; ++m)
    for (std::size_t i = 0; i < n; ++i) row_mesh.push_back(std::uint32_t(m));
  const std::vector<double> d = distinctions(prof, classes * per, row_mesh, labels, Measure::dcg).value();
  double planted = 0, noise = 0;
  for (std::size_t i = 0; i < d.size(); ++i) (i % n == 0 ? planted : noise) += d[i];
  planted /= double(classes * per);
  noise /= double(classes * per * (n - 1));
  MESSAGE("mean DCG: planted " << planted << ", noise " << noise);
  CHECK(planted == doctest::Approx(1.0));
  CHECK(noise < 0.6);
}

namespace {

// The Gaussian-weighted average of the scored centres' scores at `v` over every centre, in
// double precision, weights relative to the nearest scored centre (the exact definition).
double gaussian_average(const Vec3& v, std::span<const Vec3> centres, std::span<const double> scores, double sigma) {
  double nearest = INFINITY;
  std::vector<double> d2(centres.size());
  for (std::size_t k = 0; k < centres.size(); ++k) {
    d2[k] = 0;
    for (int q = 0; q < 3; ++q) d2[k] += std::pow(double(v[q]) - centres[k][q], 2);
    if (!std::isnan(scores[k])) nearest = std::min(nearest, d2[k]);
  }
  double num = 0, den = 0;
  for (std::size_t k = 0; k < centres.size(); ++k) {
    if (std::isnan(scores[k])) continue;
    const double w = std::exp(-(d2[k] - nearest) / (2 * sigma * sigma));
    num += w * scores[k];
    den += w;
  }
  return num / den;
}

}  // namespace

TEST_CASE("vertex maps: Gaussian-weighted averages of region scores") {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0.5f, 0, 0}, {5, 5, 5}};
  m.triangles = {{0, 1, 2}};
  const Vec3 centres[] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const double scores[] = {0.0, 1.0, std::nan("")};
  const std::vector<float> v = vertex_map(m, centres, scores, 0.1).value();
  CHECK(v[0] == doctest::Approx(0.0).epsilon(1e-6));
  CHECK(v[1] == doctest::Approx(1.0));
  CHECK(v[2] == doctest::Approx(0.5));        // equidistant
  CHECK(v[3] == doctest::Approx(1.0));       // far from every centre: the nearest scored one dominates, never NaN
  const double flat[] = {0.7, 0.7, 0.7};
  const std::vector<float> wide = vertex_map(m, centres, flat, 10.0).value();
  for (float x : wide) CHECK(x == doctest::Approx(0.7));
}

TEST_CASE("vertex maps of several layers match a double-precision Gaussian average of each") {
  detail::SplitMix64 rng(11);
  Mesh m;
  for (int v = 0; v < 500; ++v) m.vertices.push_back({float(rng.uniform()), float(rng.uniform()), float(rng.uniform())});
  std::vector<Vec3> centres;
  std::vector<std::vector<double>> layers(3);
  for (int k = 0; k < 37; ++k) {  // not a multiple of any vector width
    centres.push_back({float(rng.uniform()), float(rng.uniform()), float(rng.uniform())});
    layers[0].push_back(rng.uniform());
    layers[1].push_back(k % 4 == 0 ? std::nan("") : rng.uniform());  // some unscored regions
    layers[2].push_back(std::nan(""));                               // none scored
  }
  const double sigma = 0.15;
  const std::span<const double> spans[] = {layers[0], layers[1], layers[2]};
  const std::vector<std::vector<float>> got = vertex_maps(m, centres, spans, sigma).value();
  REQUIRE(got.size() == 3);
  double worst = 0;
  for (std::size_t j = 0; j < 2; ++j)
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
      const double want = gaussian_average(m.vertices[v], centres, layers[j], sigma);
      REQUIRE_FALSE(std::isnan(got[j][v]));
      worst = std::max(worst, std::fabs(got[j][v] - want));
    }
  MESSAGE("largest difference from the double-precision average: " << worst);
  CHECK(worst < 1e-5);
  for (float x : got[2]) CHECK(std::isnan(x));
  // The single-layer call is the same computation.
  const std::vector<float> one = vertex_map(m, centres, layers[1], sigma).value();
  CHECK(std::equal(one.begin(), one.end(), got[1].begin(), [](float a, float b) { return a == b || (std::isnan(a) && std::isnan(b)); }));
}

TEST_CASE("vertex maps with sparse centres: no NaN anywhere and within the stated bound of the exact average") {
  // 32 centres on a unit sphere and sigma = 0.05: most vertices lie beyond 5 sigma of every
  // centre (where the old cut-off left NaN) and many between two centres at unequal distances.
  detail::SplitMix64 rng(5);
  std::vector<Vec3> centres;
  std::vector<double> scores;
  for (int k = 0; k < 32; ++k) {
    const double z = 2 * rng.uniform() - 1, phi = 6.283185307179586 * rng.uniform(), r = std::sqrt(1 - z * z);
    centres.push_back({float(r * std::cos(phi)), float(r * std::sin(phi)), float(z)});
    scores.push_back(rng.uniform());
  }
  Mesh m;
  for (int v = 0; v < 2000; ++v)
    m.vertices.push_back({float(3 * rng.uniform() - 1.5), float(3 * rng.uniform() - 1.5), float(3 * rng.uniform() - 1.5)});
  const double sigma = 0.05;
  const std::vector<float> got = vertex_map(m, centres, scores, sigma).value();
  double worst = 0;
  std::size_t far = 0;
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    REQUIRE_FALSE(std::isnan(got[v]));
    worst = std::max(worst, std::fabs(got[v] - gaussian_average(m.vertices[v], centres, scores, sigma)));
    double nearest = INFINITY;
    for (const Vec3& c : centres) {
      double d2 = 0;
      for (int q = 0; q < 3; ++q) d2 += std::pow(double(m.vertices[v][q]) - c[q], 2);
      nearest = std::min(nearest, d2);
    }
    far += nearest > 25 * sigma * sigma;
  }
  MESSAGE(far << " of 2000 vertices beyond 5 sigma of every centre; largest difference from the exact average: " << worst);
  CHECK(far > 1000);
  CHECK(worst < 32 * 1.6e-8 + 1e-6);  // the documented bound (1.5e-8 per region left out) plus float32 rounding
  // A vertex between two centres 4.9 and 5.1 sigma away: both count (the old cut-off kept only the first).
  Mesh two;
  two.vertices = {{0, 0, 0}};
  const Vec3 pair[] = {{float(4.9 * sigma), 0, 0}, {float(-5.1 * sigma), 0, 0}};
  const double pair_scores[] = {1.0, 0.0};
  const float edge = vertex_map(two, pair, pair_scores, sigma).value()[0];
  const double w = std::exp(-(5.1 * 5.1 - 4.9 * 4.9) / 2);
  CHECK(edge == doctest::Approx(1 / (1 + w)).epsilon(1e-5));
}

TEST_CASE("expected scores of a partly known list are the mean over every order of the unknown tail") {
  // List of 7: the first 2 known (relevant at rank 1), 5 unknown of which 2 relevant; C = 3.
  const std::vector<std::uint8_t> head = {0, 1};
  const std::size_t n = 7, c = 3;
  std::vector<int> tail = {0, 0, 0, 1, 1};  // int: GCC 12 misreports next_permutation on bytes
  RetrievalScores mean;
  int orders = 0;
  std::sort(tail.begin(), tail.end());
  do {
    std::vector<std::uint8_t> list = head;
    for (int t : tail) list.push_back(std::uint8_t(t));
    const RetrievalScores s = score_ranking(list, c);
    mean.nearest_neighbor += s.nearest_neighbor;
    mean.first_tier += s.first_tier;
    mean.second_tier += s.second_tier;
    mean.e_measure += s.e_measure;
    mean.dcg += s.dcg;
    ++orders;
  } while (std::next_permutation(tail.begin(), tail.end()));
  double tail_gain = 0;
  for (std::size_t p = 2; p < n; ++p) tail_gain += dcg_gain(p);
  const std::uint32_t ranks[] = {1};
  const RetrievalScores e = expected_scores(ranks, 2, 2, n, c, tail_gain);
  CHECK(e.nearest_neighbor == doctest::Approx(mean.nearest_neighbor / orders));
  CHECK(e.first_tier == doctest::Approx(mean.first_tier / orders));
  CHECK(e.second_tier == doctest::Approx(mean.second_tier / orders));
  CHECK(e.e_measure == doctest::Approx(mean.e_measure / orders));
  CHECK(e.dcg == doctest::Approx(mean.dcg / orders));
  // Nothing known: the nearest neighbour is relevant with probability u / n.
  CHECK(expected_scores({}, 0, 3, n, c, tail_gain + 1 + dcg_gain(1)).nearest_neighbor == doctest::Approx(3.0 / 7));
}

TEST_CASE("neighbour distinctions equal the exact ones when the lists reach every mesh") {
  detail::SplitMix64 rng(5);
  const std::size_t meshes = 12, rows = 40, k = 30;
  std::vector<int> labels(meshes);
  for (std::size_t l = 0; l < meshes; ++l) labels[l] = l == 11 ? -1 : int(l % 3);
  std::vector<float> prof(rows * meshes);
  std::vector<std::uint32_t> row_mesh(rows), nb(rows * k, UINT32_MAX);
  for (std::size_t i = 0; i < rows; ++i) {
    row_mesh[i] = std::uint32_t(i % meshes);
    for (std::size_t l = 0; l < meshes; ++l) prof[i * meshes + l] = float(rng.uniform());
    // The neighbour list: every mesh in distance order (ties impossible here), with the own
    // mesh and repeats of nearer meshes mixed in, as descriptor neighbours would be.
    std::vector<std::uint32_t> order(meshes);
    for (std::size_t l = 0; l < meshes; ++l) order[l] = std::uint32_t(l);
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return prof[i * meshes + a] < prof[i * meshes + b]; });
    std::size_t j = 0;
    nb[i * k + j++] = row_mesh[i];
    for (std::size_t t = 0; t < meshes && j < k; ++t) {
      nb[i * k + j++] = order[t];
      if (t % 2 == 1 && j < k) nb[i * k + j++] = order[t - 1];
    }
  }
  for (Measure m : {Measure::dcg, Measure::nearest_neighbor, Measure::first_tier, Measure::e_measure}) {
    const std::vector<double> approx = neighbor_distinctions(nb, k, row_mesh, labels, m).value();
    const std::vector<double> exact = distinctions(prof, meshes, row_mesh, labels, m).value();
    for (std::size_t i = 0; i < rows; ++i) {
      if (std::isnan(exact[i])) {
        CHECK(std::isnan(approx[i]));
      } else {
        CHECK(approx[i] == doctest::Approx(exact[i]).epsilon(1e-12));
      }
    }
  }
  // Lists that stop early: scores stay in [0, 1] and meet the exact ones on average.
  std::vector<std::uint32_t> short_nb(rows * 3);
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < 3; ++j) short_nb[i * 3 + j] = nb[i * k + j];
  const std::vector<double> short_scores = neighbor_distinctions(short_nb, 3, row_mesh, labels, Measure::dcg).value();
  for (double v : short_scores)
    if (!std::isnan(v)) CHECK((v >= 0 && v <= 1));
}
