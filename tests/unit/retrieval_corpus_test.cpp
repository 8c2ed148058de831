// The leave-one-out evaluation over a corpus built by hand (engine/retrieval/retriever.h,
// leave_one_out.cpp): no database. Six meshes of two alternating classes, two regions each
// at one scale: region 0 is class-specific (class 0 near x = 0, class 1 near x = 10), region
// 1 is shared by every mesh (a row of points 0.1 apart, so its nearest other mesh is always
// of the other class).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "retrieval/retriever.h"

using namespace distinct;

namespace {

detail::RetrievalCorpus two_class_corpus(double score0, double score1) {
  detail::RetrievalCorpus c;
  c.n = 6;
  c.P = 2;
  c.S = 1;
  c.dim = 2;
  c.scales = {1.0};
  for (std::size_t i = 0; i < c.n; ++i) {
    c.ids.push_back(std::int64_t(i + 1));
    c.keys.push_back(std::uint64_t(i + 1));
    c.labels.push_back(int(i % 2));
    c.radius.push_back(1.0);
    c.centres.push_back({0, 0, 0});
    c.centres.push_back({1, 0, 0});
    c.normals.push_back({0, 0, 1});
    c.normals.push_back({0, 0, 1});
  }
  c.class_size = {3, 3};
  c.desc.assign(1, std::vector<float>(c.n * c.P * c.dim));
  for (std::size_t i = 0; i < c.n; ++i) {
    float* d = c.desc[0].data() + i * c.P * c.dim;
    d[0] = float(10 * c.labels[i]) + 0.01f * float(i);  // region 0
    d[1] = 0;
    d[2] = 50 + 0.1f * float(i);  // region 1
    d[3] = 50;
  }
  // Profiles: the distance of each region to the closest region of each mesh (0 to its own).
  c.prof.assign(1, std::vector<float>(c.n * c.P * c.n));
  for (std::size_t r = 0; r < c.n * c.P; ++r)
    for (std::size_t l = 0; l < c.n; ++l) {
      float best = std::numeric_limits<float>::infinity();
      for (std::size_t p = 0; p < c.P; ++p) {
        const float* a = c.desc[0].data() + r * c.dim;
        const float* b = c.desc[0].data() + (l * c.P + p) * c.dim;
        best = std::min(best, std::hypot(a[0] - b[0], a[1] - b[1]));
      }
      c.prof[0][r * c.n + l] = best;
    }
  c.score.assign(1, std::vector<double>(c.n * c.P));
  for (std::size_t i = 0; i < c.n; ++i) {
    c.score[0][i * c.P] = score0;
    c.score[0][i * c.P + 1] = score1;
  }
  return c;
}

EvaluationOptions one_region(std::vector<Selection> methods) {
  EvaluationOptions o;
  o.methods = std::move(methods);
  o.ks = {1};
  o.protocols = {Protocol::paper};
  o.settings = RetrievalSettings::plain();
  o.settings.max_regions = 1;
  o.settings.threads = 1;
  return o;
}

EvaluationReport run(const detail::RetrievalCorpus& c, const EvaluationOptions& o, const std::vector<float>* centroid = nullptr) {
  detail::Retriever R(c, o.settings);
  detail::prepare_retriever(c, R, o, {});
  detail::EvaluationInputs in;
  in.centroid = centroid;
  EvaluationReport rep;
  detail::evaluate_corpus(c, R, o, in, rep);
  return rep;
}

}  // namespace

TEST_CASE("evaluate_corpus: the selection decides K = 1 retrieval, the oracle row, Table II") {
  // Region 0 most distinctive: each target is its class-specific region, every query finds its class.
  const detail::RetrievalCorpus good = two_class_corpus(0.9, 0.1);
  const EvaluationReport a = run(good, one_region({Selection::distinction, Selection::oracle}));
  REQUIRE(a.rows.size() == 2);
  CHECK(a.queries == 6);
  CHECK(a.query_index.size() == 6);
  CHECK(a.oracle_scale_counts == std::vector<std::size_t>{6});
  for (const EvaluationRow& r : a.rows) {
    CHECK(r.mean.nearest_neighbor == doctest::Approx(1.0));
    CHECK(r.mean.first_tier == doctest::Approx(1.0));
    CHECK(r.per_query.size() == 6);
  }
  // Region 1 most distinctive (wrongly): each target is its shared region, whose nearest
  // query region is that of the mesh next in the row, always of the other class.
  const detail::RetrievalCorpus bad = two_class_corpus(0.1, 0.9);
  const EvaluationReport b = run(bad, one_region({Selection::distinction}));
  CHECK(b.rows[0].mean.nearest_neighbor == doctest::Approx(0.0));
}

TEST_CASE("evaluate_corpus: centroid distances given, fusion, random over seeds, bad input") {
  const detail::RetrievalCorpus c = two_class_corpus(0.1, 0.9);
  // A centroid matrix that separates the classes perfectly (row = query).
  std::vector<float> centroid(c.n * c.n);
  for (std::size_t q = 0; q < c.n; ++q)
    for (std::size_t t = 0; t < c.n; ++t)
      centroid[q * c.n + t] = float(c.labels[q] != c.labels[t]) + 0.001f * float(q > t ? q - t : t - q);
  EvaluationOptions o = one_region({Selection::centroid, Selection::distinction});
  const EvaluationReport a = run(c, o, &centroid);
  CHECK(a.rows[0].mean.nearest_neighbor == doctest::Approx(1.0));  // centroid
  CHECK(a.rows[1].mean.nearest_neighbor == doctest::Approx(0.0));  // distinction, the wrong region
  // Fused with a heavy centroid weight, the wrong region is outvoted.
  o.settings.research.centroid_weight = 10;
  const EvaluationReport f = run(c, o, &centroid);
  CHECK(f.rows[1].mean.nearest_neighbor == doctest::Approx(1.0));
  // Fusion or the centroid row without the centroid distances is an error, not a guess.
  CHECK_THROWS(run(c, o, nullptr));
  // Random over 3 seeds: the mean of the seeds' rows, with their spread.
  EvaluationOptions r = one_region({Selection::random});
  r.seeds = 3;
  const EvaluationReport s = run(c, r);
  REQUIRE(s.rows.size() == 1);
  CHECK(s.rows[0].seeds == 3);
  CHECK(s.rows[0].per_query.size() == 6);
  CHECK(s.rows[0].seed_sd.nearest_neighbor >= 0);
  // A class of one member is skipped, not averaged.
  detail::RetrievalCorpus odd = c;
  odd.labels[5] = 2;
  odd.class_size = {3, 2, 1};
  const EvaluationReport k = run(odd, one_region({Selection::distinction}));
  CHECK(k.skipped == 1);
  CHECK(k.queries == 5);
}

TEST_CASE("evaluate_corpus: the other-class calibration, worked from the profiles with the query left out") {
  const detail::RetrievalCorpus c = two_class_corpus(0.1, 0.9);
  EvaluationOptions o = one_region({Selection::distinction});
  o.settings.max_regions = 2;
  o.settings.spacing = 0;
  o.settings.research.calibrate = true;
  o.keep_distances = true;
  const EvaluationReport rep = run(c, o);
  REQUIRE(rep.rows.size() == 1);
  // By hand: the median over regions of the distance to the nearest other-class mesh, and
  // each target region's distance to q divided by its nearest other-class mesh's that is not q.
  std::vector<float> nearest;
  for (std::size_t r = 0; r < c.n * c.P; ++r) {
    float o1 = INFINITY;
    for (std::size_t l = 0; l < c.n; ++l)
      if (c.labels[l] != c.labels[r / c.P]) o1 = std::min(o1, c.prof[0][r * c.n + l]);
    nearest.push_back(o1);
  }
  std::vector<float> sorted = nearest;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  std::size_t alternative = 0;
  for (std::size_t q = 0; q < c.n; ++q)
    for (std::size_t t = 0; t < c.n; ++t) {
      if (t == q) continue;
      double want = INFINITY;
      for (std::size_t p = 0; p < c.P; ++p) {
        const std::size_t r = t * c.P + p;
        float o1 = INFINITY;
        for (std::size_t l = 0; l < c.n; ++l)
          if (l != q && c.labels[l] != c.labels[t]) o1 = std::min(o1, c.prof[0][r * c.n + l]);
        alternative += o1 != nearest[r];
        want = std::min(want, c.prof[0][r * c.n + q] * median / std::max<double>(o1, 1e-3 * median));
      }
      CHECK(rep.rows[0].distances[q * c.n + t] == doctest::Approx(want).epsilon(1e-5));
    }
  CHECK(alternative > 0);  // some region's nearest other-class mesh was the query itself
  // Off, the distances are the profiles' own.
  o.settings.research.calibrate = false;
  const EvaluationReport raw = run(c, o);
  CHECK(raw.rows[0].distances != rep.rows[0].distances);
}

TEST_CASE("evaluate_corpus: reverse evidence, worked from the profiles with the query left out") {
  // Scores that differ by region and mesh, so the weights matter.
  detail::RetrievalCorpus c = two_class_corpus(0.1, 0.9);
  EvaluationOptions o = one_region({Selection::distinction, Selection::random});
  o.protocols = {Protocol::strict, Protocol::paper};
  o.settings.max_regions = 2;
  o.settings.spacing = 0;
  o.keep_distances = true;
  const EvaluationReport base = run(c, o);
  o.settings.research.reverse_weight = 0.5;
  o.settings.research.reverse_gamma = 2;
  const EvaluationReport rev = run(c, o);
  REQUIRE(base.rows.size() == 4);
  REQUIRE(rev.rows.size() == 4);
  const std::size_t n = c.n;
  // By hand, from the definition: region r of target t ranks every mesh l != t by (profile,
  // index); its strict distinction is the DCG of its class-mates in that list with q taken
  // out (their class one smaller when q is one of them); q's place is its position in the list.
  auto place = [&](std::size_t r, std::size_t t, std::size_t q) {
    std::size_t before = 0;
    for (std::size_t l = 0; l < n; ++l)
      if (l != t && l != q && (c.prof[0][r * n + l] < c.prof[0][r * n + q] || (c.prof[0][r * n + l] == c.prof[0][r * n + q] && l < q)))
        ++before;
    return before;
  };
  auto dcg_without_q = [&](std::size_t r, std::size_t t, std::size_t q) {
    std::vector<std::size_t> list;
    for (std::size_t l = 0; l < n; ++l)
      if (l != t && l != q) list.push_back(l);
    std::sort(list.begin(), list.end(), [&](std::size_t a, std::size_t b) {
      const float da = c.prof[0][r * n + a], db = c.prof[0][r * n + b];
      return da < db || (da == db && a < b);
    });
    double dcg = 0, ideal = 0;
    std::size_t mates = 0;
    for (std::size_t k = 0; k < list.size(); ++k)
      if (c.labels[list[k]] == c.labels[t]) {
        dcg += dcg_gain(k);
        ideal += dcg_gain(mates++);
      }
    return mates ? dcg / ideal : 0.0;
  };
  std::size_t changed = 0;
  for (std::size_t row = 0; row < 4; ++row) {
    const EvaluationRow& b = base.rows[row];
    const EvaluationRow& v = rev.rows[row];
    REQUIRE(b.method == v.method);
    REQUIRE(b.protocol == v.protocol);
    for (std::size_t q = 0; q < n; ++q) {
      std::vector<double> e(n, 0.0);
      for (std::size_t t = 0; t < n; ++t) {
        if (t == q) continue;
        double num = 0, den = 0;
        for (std::size_t p = 0; p < c.P; ++p) {
          const std::size_t r = t * c.P + p;
          const double x = b.method == Selection::random ? detail::random_score(o.settings.seed, c.keys[t], p)
                           : b.protocol == Protocol::strict ? dcg_without_q(r, t, q)
                                                            : c.score[0][r];
          num += x * x * dcg_gain(place(r, t, q));
          den += x * x;
        }
        e[t] = num / den;
      }
      std::vector<double> others;
      for (std::size_t t = 0; t < n; ++t)
        if (t != q) others.push_back(e[t]);
      std::sort(others.begin(), others.end());
      const double med = others[others.size() / 2];
      for (std::size_t t = 0; t < n; ++t) {
        if (t == q) continue;
        const double want = b.distances[q * n + t] / (1 + 0.5 * e[t] / med);
        CHECK(v.distances[q * n + t] == doctest::Approx(want).epsilon(1e-5));
        changed += v.distances[q * n + t] != b.distances[q * n + t];
      }
    }
  }
  CHECK(changed > 0);
  // Both regions are selected under either protocol, so only the weights tell strict from
  // paper: a strict row weighted by the stored scores would make these equal.
  CHECK(base.rows[0].distances == base.rows[1].distances);
  CHECK(rev.rows[0].distances != rev.rows[1].distances);
}
