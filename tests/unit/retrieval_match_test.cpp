// Retrieval (paper Sec. 5): greedy selection, interpolated precision, the priority-driven
// multi-point match against brute force, strict leave-one-out distinction against the
// distinction of a database without the query, and the store-backed evaluation and query
// end to end (with their errors).
#include <doctest/doctest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

#include "distinct/distinction.h"
#include "distinct/store.h"
#include "distinct/synth.h"
#include "retrieval/retriever.h"
#include "distinction/strict.h"
#include "demo_files.h"
#include "retrieval_identity.h"
#include "scratch_dir.h"

using namespace distinct;

TEST_CASE("greedy selection takes the best regions at least D apart, up to the cap") {
  const std::vector<double> scores{0.9, 0.8, 0.7, std::nan(""), 0.95, 0.1};
  const std::vector<Vec3> c{{0, 0, 0}, {0.1f, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0.05f, 0, 0}, {3, 0, 0}};
  // 4 first (0.95); 0 and 1 are within 0.5 of it; then 2, then 5 (3 is NaN: never taken).
  CHECK(select_regions(scores, c, 0.5, 0) == std::vector<std::uint32_t>{4, 2, 5});
  CHECK(select_regions(scores, c, 0.5, 2) == std::vector<std::uint32_t>{4, 2});
  CHECK(select_regions(scores, c, 0.0, 0) == std::vector<std::uint32_t>{4, 0, 1, 2, 5});
  // Equal scores: the lower index first.
  const std::vector<double> tie{0.5, 0.5, 0.5};
  CHECK(select_regions(tie, std::vector<Vec3>{{0, 0, 0}, {5, 0, 0}, {9, 0, 0}}, 1.0, 0) == std::vector<std::uint32_t>{0, 1, 2});
}

TEST_CASE("interpolated precision at 20 recall levels, worked by hand") {
  // C = 4; hits at ranks 0, 2, 3 (precisions 1, 2/3, 3/4), the fourth never found.
  const std::uint32_t ranks[] = {0, 2, 3};
  const auto p = interpolated_precision(ranks, 4);
  for (int k = 0; k < 5; ++k) CHECK(p[std::size_t(k)] == doctest::Approx(1.0));       // recall <= 0.25: hit 1
  for (int k = 5; k < 15; ++k) CHECK(p[std::size_t(k)] == doctest::Approx(0.75));     // recall <= 0.75: best of 2/3, 3/4
  for (int k = 15; k < 20; ++k) CHECK(p[std::size_t(k)] == 0.0);                      // recall 1 never reached
}

namespace {

std::vector<MatchPoint> random_points(std::mt19937& rng, std::size_t n) {
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<MatchPoint> p(n);
  for (MatchPoint& m : p) {
    m.position = {u(rng), u(rng), u(rng)};
    Vec3 v{u(rng), u(rng), u(rng)};
    const float l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + 1e-6f;
    m.normal = {v[0] / l, v[1] / l, v[2] / l};
  }
  return p;
}

}  // namespace

TEST_CASE("the priority-driven match finds the brute-force optimum and expands less") {
  std::mt19937 rng(7);
  std::size_t searched = 0, enumerated = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t nq = 4 + std::size_t(trial % 7), nt = 3 + std::size_t(trial % 5), K = 1 + std::size_t(trial % 3);
    const auto q = random_points(rng, nq), t = random_points(rng, nt);
    std::vector<Correspondence> cand;
    std::uniform_real_distribution<float> cost(0, 2);
    for (std::uint32_t j = 0; j < nt; ++j)
      for (std::uint32_t i = 0; i < nq; ++i)
        if (rng() % 3 == 0) cand.push_back({i, j, trial % 4 == 0 ? 1.0f : cost(rng)});  // some with all-equal costs
    MatchCost w;
    w.max_distance_ratio = trial % 2 ? 0.5 : 1.0;
    w.min_separation = trial % 5 == 0 ? 0.3 : 0.0;
    const Match a = best_match(cand, q, t, K, w).value();
    const Match b = best_match_brute_force(cand, q, t, K, w).value();
    CHECK(a.cost == b.cost);  // the same sums in the same order: equal, not just close
    if (std::isfinite(a.cost)) {
      REQUIRE(a.pairs.size() == K);
      for (std::size_t x = 0; x < K; ++x)
        for (std::size_t y = x + 1; y < K; ++y) {
          CHECK(a.pairs[x].query != a.pairs[y].query);
          CHECK(a.pairs[x].target != a.pairs[y].target);
        }
    } else {
      CHECK(a.pairs.empty());
    }
    searched += a.expanded;
    enumerated += b.expanded;
  }
  CHECK(searched < enumerated);
  MESSAGE("partial matches expanded: priority search " << searched << ", brute force " << enumerated);
  // A hand case: two candidates per target; geometry agrees only for the costlier pairing.
  std::vector<MatchPoint> q(4), t(2);
  q[0].position = {0, 0, 0};
  q[1].position = {1, 0, 0};
  q[2].position = {0, 0, 0};
  q[3].position = {3, 0, 0};
  t[0].position = {0, 0, 0};
  t[1].position = {1, 0, 0};
  for (auto* v : {&q, &t})
    for (MatchPoint& m : *v) m.normal = {0, 0, 1};
  const std::vector<Correspondence> c{{0, 0, 0.5f}, {1, 1, 0.5f}, {2, 0, 0.1f}, {3, 1, 0.1f}};
  MatchCost w;
  w.distance_weight = 1;
  w.max_distance_ratio = 1;
  // (2,0)+(3,1): 0.2 + |3 - 1| / 3 = 0.8667; (0,0)+(1,1): 1.0 + 0; (2,0)+(1,1): 0.6 + 0 (q2 = q0).
  const Match m = best_match(c, q, t, 2, w).value();
  CHECK(m.cost == doctest::Approx(0.6));
  CHECK(m.pairs[0].query == 2);
  CHECK(m.pairs[1].query == 1);
  CHECK(best_match(c, q, t, 0, w).status().code() == ErrorCode::invalid_argument);
  const std::vector<Correspondence> bad{{9, 0, 1.0f}};
  CHECK(best_match(bad, q, t, 1, w).status().code() == ErrorCode::invalid_argument);
}

TEST_CASE("the region matcher: exhaustive candidates as by hand, flann with every neighbour the same") {
  std::mt19937 rng(11);
  std::normal_distribution<float> g(0, 1);
  const std::size_t S = 2, dim = 8, P = 9, K = 2, keep = 2;
  const std::vector<std::size_t> sizes{3, 0, 4, 2, 5};  // target 1 has no points
  TargetPoints T;
  T.dim = dim;
  T.start = {0};
  for (std::size_t z : sizes) T.start.push_back(T.start.back() + z);
  const std::size_t M = T.start.back();
  T.desc.assign(S, std::vector<float>(M * dim));
  for (auto& d : T.desc)
    for (float& x : d) x = g(rng);
  T.points = random_points(rng, M);
  std::vector<std::vector<float>> qd(S, std::vector<float>(P * dim));
  for (auto& d : qd)
    for (float& x : d) x = g(rng);
  const std::vector<MatchPoint> qp = random_points(rng, P);
  QueryPoints Q;
  for (auto& d : qd) Q.desc.push_back(d.data());
  Q.points = qp;
  MatcherOptions mo;
  mo.candidates = keep;
  mo.cost.max_distance_ratio = 1.0;
  // By hand: each target point's `keep` cheapest query points by the summed L2 distance (each
  // scale's x the point's scale weight, the alternative one when `skip` is its alt_mesh).
  auto check_by_hand = [&](const TargetPoints& W, std::size_t skip, std::vector<float>& cost) {
    const RegionMatcher m = RegionMatcher::build(W, mo).value();
    std::vector<Match> matches;
    REQUIRE(m.match(Q, K, cost, &matches, skip).ok());
    REQUIRE(cost.size() == sizes.size());
    for (std::size_t t = 0; t < sizes.size(); ++t) {
      std::vector<Correspondence> cand;
      for (std::size_t j = W.start[t]; j < W.start[t + 1]; ++j) {
        std::vector<std::pair<double, std::uint32_t>> c;
        for (std::size_t i = 0; i < P; ++i) {
          double sum = 0;
          for (std::size_t s = 0; s < S; ++s) {
            double d2 = 0;
            for (std::size_t k = 0; k < dim; ++k) d2 += std::pow(double(qd[s][i * dim + k]) - W.desc[s][j * dim + k], 2);
            const double w = W.scale_weight.empty() ? 1.0 : W.alt_mesh[s][j] == skip ? W.alt_weight[s][j] : W.scale_weight[s][j];
            sum += w * std::sqrt(d2);
          }
          c.emplace_back(sum, std::uint32_t(i));
        }
        std::sort(c.begin(), c.end());
        for (std::size_t k = 0; k < keep; ++k) cand.push_back({c[k].second, std::uint32_t(j - W.start[t]), float(c[k].first)});
      }
      const std::span<const MatchPoint> tp(W.points.data() + W.start[t], sizes[t]);
      const Match want = best_match(cand, qp, tp, K, mo.cost).value();
      if (t == skip || sizes[t] < K) {
        CHECK(std::isinf(cost[t]));  // left out (skip), or too few points
        continue;
      }
      CHECK(cost[t] == doctest::Approx(want.cost).epsilon(1e-5));
      REQUIRE(matches[t].pairs.size() == K);
      CHECK(matches[t].pairs[0].query == want.pairs[0].query);
    }
  };
  std::vector<float> cost;
  check_by_hand(T, 3, cost);
  const RegionMatcher ex = RegionMatcher::build(T, mo).value();
  // Scale weights (the other-class calibration): per point and scale, with an alternative
  // for one left-out mesh (here target 2 for some points: used when skip = 2, not when 3).
  {
    TargetPoints W = T;
    std::uniform_real_distribution<float> u(0.5f, 2.0f);
    W.scale_weight.assign(S, std::vector<float>(M));
    W.alt_weight.assign(S, std::vector<float>(M));
    W.alt_mesh.assign(S, std::vector<std::uint32_t>(M, UINT32_MAX));
    for (std::size_t s = 0; s < S; ++s)
      for (std::size_t j = 0; j < M; ++j) {
        W.scale_weight[s][j] = u(rng);
        W.alt_weight[s][j] = u(rng);
        if (j % 2 == 0) W.alt_mesh[s][j] = 2;
      }
    std::vector<float> wcost, wcost2;
    check_by_hand(W, 3, wcost);
    check_by_hand(W, 2, wcost2);
    CHECK(wcost != cost);
    CHECK(wcost[0] != wcost2[0]);  // target 0's alternative weights apply only when 2 is left out
    TargetPoints bad = W;
    bad.alt_weight[1].pop_back();
    CHECK(RegionMatcher::build(bad, mo).status().code() == ErrorCode::invalid_argument);
    bad = W;
    bad.scale_weight[0][1] = -1;
    CHECK(RegionMatcher::build(bad, mo).status().code() == ErrorCode::invalid_argument);
  }
  // FLANN looking up every target point with every leaf visited finds the same candidates.
  MatcherOptions fo = mo;
  fo.search = CandidateSearch::flann;
  fo.neighbors = M;
  fo.checks = 1 << 20;
  std::vector<float> fcost;
  REQUIRE(RegionMatcher::build(T, fo).value().match(Q, K, fcost, nullptr, 3, 2).ok());
  for (std::size_t t = 0; t < sizes.size(); ++t) {
    if (std::isinf(cost[t])) CHECK(std::isinf(fcost[t]));
    else CHECK(fcost[t] == doctest::Approx(cost[t]).epsilon(1e-5));
  }
  // Few neighbours: never cheaper than exhaustive (a subset of its candidates' pairs).
  fo.neighbors = 2;
  REQUIRE(RegionMatcher::build(T, fo).value().match(Q, K, fcost, nullptr, 3).ok());
  for (std::size_t t = 0; t < sizes.size(); ++t)
    if (std::isfinite(fcost[t])) CHECK(fcost[t] >= cost[t] * (1 - 1e-5f));
  // Errors.
  CHECK(ex.match(Q, 0, cost).code() == ErrorCode::invalid_argument);
  QueryPoints missing = Q;
  missing.desc.pop_back();
  CHECK(ex.match(missing, K, cost).code() == ErrorCode::invalid_argument);
  TargetPoints bad = T;
  bad.points.pop_back();
  CHECK(RegionMatcher::build(bad, mo).status().code() == ErrorCode::invalid_argument);
}

TEST_CASE("strict scores (strict_dcg, from its tables) equal the distinction of the database without the query, bit for bit") {
  std::mt19937 rng(3);
  const std::size_t n = 13, P = 3;
  std::vector<int> labels{0, 0, 0, 1, 1, 2, 2, 2, 2, 3, 3, 1, 0};
  std::vector<std::size_t> class_size(4, 0);
  for (int l : labels) ++class_size[std::size_t(l)];
  std::vector<float> prof(n * P * n);
  std::uniform_int_distribution<int> d(0, 6);  // few values: many ties
  for (float& x : prof) x = float(d(rng)) * 0.25f;
  const detail::StrictScale st = detail::build_strict(prof, n, P, labels, class_size, 2);
  std::vector<double> gain, ideal;
  detail::dcg_tables(n, gain, ideal);
  std::size_t nan = 0, checked = 0;
  for (std::size_t r = 0; r < n * P; ++r)
    for (std::size_t q = 0; q < n; ++q) {
      if (q == r / P) continue;
      std::vector<int> without = labels;
      without[q] = -1;
      const double want = distinction(std::span<const float>(prof.data() + r * n, n), r / P, without, Measure::dcg);
      const double tabled = detail::strict_dcg(st, prof, n, P, labels, r, q, gain, ideal);
      if (std::isnan(want)) {
        CHECK(std::isnan(tabled));
        ++nan;
      } else {
        CHECK(tabled == want);
      }
      ++checked;
    }
  CHECK(nan > 0);  // class 3 has two members: without one, the other cannot be ranked
  MESSAGE(checked << " (region, query) pairs, " << nan << " unrankable");
}

namespace {

struct Dir : ScratchDir {
  Dir() : ScratchDir("distinct_retrieval_test") {}
};

// The demo database (4 classes x 4 meshes), 12 points at 3 scales.
std::unique_ptr<Database> build(const Dir& dir, bool recompute = true) {
  const std::string list = write_demo_files(synth::demo_database(5, 4), dir);
  OpenOptions create;
  create.create = true;
  auto db = Database::open(dir / "r.db", create).value();
  IngestOptions io;
  io.points = 12;
  io.scales = std::vector<double>{0.5, 1.0, 2.0};
  db->ingest({dir.path.string()}, io).value();
  REQUIRE(db->classify("demo", parse_class_list(list, "demo").value()).ok());
  if (recompute) REQUIRE(db->recompute().ok());
  return db;
}

}  // namespace

TEST_CASE("evaluation and queries over the store, and their errors") {
  Dir dir;
  auto db = build(dir);
  EvaluationOptions o;
  o.settings = RetrievalSettings::plain();  // exact equalities below; the fused default is tested apart
  o.settings.max_regions = 4;
  o.settings.spacing = 0.2;
  o.keep_distances = true;
  EvaluationReport r = db->evaluate(o).value();
  const std::size_t n = r.meshes;
  CHECK(n >= 16);
  CHECK(r.queries == n);
  std::size_t oracle_total = 0;
  for (std::size_t c : r.oracle_scale_counts) oracle_total += c;
  CHECK(oracle_total == r.queries);
  // distinction, random, likelihood, saliency at K 1 and 3, centroid and oracle at K 1; two
  // protocols each.
  CHECK(r.rows.size() == 2 * (4 * 2 + 2));
  // Saliency was computed once per mesh and kept.
  CHECK(db->query("SELECT count(*) FROM vertex_saliency").value().rows[0][0].text == std::to_string(n));
  {
    // The library's read of it (simplification's saliency weights) is the same per-vertex values.
    const std::vector<float> stored = db->vertex_saliency(r.names[1]).value();
    const StoredMesh sm = db->mesh(r.names[1]).value();
    CHECK(stored == mesh_saliency(sm.mesh).value());
    CHECK(db->vertex_saliency("no_such_mesh").status().code() == ErrorCode::not_found);
  }
  for (const EvaluationRow& row : r.rows) {
    CHECK(row.mean.nearest_neighbor >= 0);
    CHECK(row.mean.dcg <= 1);
    CHECK(row.precision[0] >= row.precision[19]);
    CHECK(row.distances.size() == n * n);
  }
  // The oracle knows the query's class: never below the others' NN on this easy database.
  auto find = [&](Selection m, std::size_t k, Protocol p) -> const EvaluationRow& {
    for (const EvaluationRow& row : r.rows)
      if (row.method == m && row.k == k && row.protocol == p) return row;
    FAIL("row missing");
    return r.rows.front();
  };
  CHECK(find(Selection::oracle, 1, Protocol::strict).mean.nearest_neighbor >= 0.9);
  // A stored mesh queried through the library ranks as the paper protocol's row of it.
  const EvaluationRow& k3 = find(Selection::distinction, 3, Protocol::paper);
  RetrievalQuery q;
  q.k = 3;
  q.top = 0;
  q.settings = o.settings;
  const std::string name = r.names[2];
  RetrievalReport rr = db->retrieve(name, q).value();
  CHECK(rr.targets == n - 1);
  REQUIRE(rr.results.size() == n - 1);
  std::size_t finite = 0;
  for (const RetrievalResult& res : rr.results) {
    CHECK(res.mesh != name);
    const std::size_t t = std::size_t(std::find(r.names.begin(), r.names.end(), res.mesh) - r.names.begin());
    REQUIRE(t < n);
    if (std::isfinite(res.cost)) {
      ++finite;
      CHECK(float(res.cost) == k3.distances[2 * n + t]);
      CHECK(res.pairs.size() == 3);
    }
  }
  CHECK(finite > 0);
  for (std::size_t i = 1; i < rr.results.size(); ++i) CHECK(rr.results[i - 1].cost <= rr.results[i].cost);
  // K = 1 from the stored profiles equals the descriptor distance recomputed from the file.
  RetrievalQuery q1 = q;
  q1.k = 1;
  const RetrievalReport r1 = db->retrieve(name, q1).value();
  const EvaluationRow& k1 = find(Selection::distinction, 1, Protocol::paper);
  for (const RetrievalResult& res : r1.results) {
    const std::size_t t = std::size_t(std::find(r.names.begin(), r.names.end(), res.mesh) - r.names.begin());
    CHECK(res.cost == doctest::Approx(k1.distances[2 * n + t]).epsilon(1e-4));
  }
  // A mesh from outside, described on the fly: its own stored copy comes first at cost ~0.
  const Mesh file = read_mesh(dir / (name + ".off")).value();
  q.k = 3;
  q.top = 3;
  const RetrievalReport outside = db->retrieve(file, "outside.off", q).value();
  REQUIRE(outside.results.size() == 3);
  CHECK(outside.targets == n);
  CHECK(outside.results[0].mesh == name);
  CHECK(outside.results[0].cost < 1e-2);  // zero up to the rounding of |a|^2 + |b|^2 - 2 a.b

  // Prepared once, queried many times: the same answers as a one-off query.
  q.top = 0;
  const PreparedRetrieval prepared = db->prepare_retrieval(q).value();
  CHECK(prepared.targets() == n);
  for (const std::string& other : {r.names[0], r.names[2], r.names[n - 1]}) {
    const RetrievalReport a = db->retrieve(other, prepared).value(), b = db->retrieve(other, q).value();
    REQUIRE(a.results.size() == b.results.size());
    for (std::size_t i = 0; i < a.results.size(); ++i) {
      CHECK(a.results[i].mesh == b.results[i].mesh);
      CHECK(a.results[i].cost == b.results[i].cost);
    }
  }
  {
    auto second = Database::open(dir / "r.db").value();
    const Result<RetrievalReport> foreign = second->retrieve(name, prepared);
    CHECK(foreign.status().code() == ErrorCode::invalid_argument);
  }
  // FLANN candidates: the paper-protocol row of eval and a query agree; with every target
  // region looked up and every leaf visited, the costs are the exhaustive ones.
  RetrievalQuery fq = q;
  fq.settings.search = CandidateSearch::flann;
  fq.settings.research.neighbors = 4 * n;
  fq.settings.research.checks = 1 << 20;
  const RetrievalReport fr = db->retrieve(name, fq).value();
  for (const RetrievalResult& res : fr.results) {
    const std::size_t t = std::size_t(std::find(r.names.begin(), r.names.end(), res.mesh) - r.names.begin());
    if (std::isfinite(k3.distances[2 * n + t])) CHECK(res.cost == doctest::Approx(k3.distances[2 * n + t]).epsilon(1e-4));
    else CHECK(std::isinf(res.cost));
  }
  EvaluationOptions fo = o;
  fo.settings = fq.settings;
  fo.methods = {Selection::distinction};
  fo.ks = {3};
  CHECK(db->evaluate(fo).status().code() == ErrorCode::invalid_argument);  // strict + flann: an index per query
  fo.protocols = {Protocol::paper};
  const EvaluationReport fe = db->evaluate(fo).value();
  for (const RetrievalResult& res : fr.results) {
    const std::size_t t = std::size_t(std::find(r.names.begin(), r.names.end(), res.mesh) - r.names.begin());
    CHECK(float(res.cost) == fe.rows.at(0).distances[2 * n + t]);
  }
  q.top = 3;

  // Square-rooted descriptors: the evaluation's row and a query agree the same way.
  EvaluationOptions so = o;
  so.settings.research.sqrt_descriptors = true;
  so.methods = {Selection::distinction};
  so.protocols = {Protocol::paper};
  so.ks = {3};
  const EvaluationReport sr = db->evaluate(so).value();
  RetrievalQuery sq = q;
  sq.settings.research.sqrt_descriptors = true;
  sq.top = 0;
  std::size_t compared = 0;
  const RetrievalReport srr = db->retrieve(name, sq).value();
  for (const RetrievalResult& res : srr.results) {
    const std::size_t t = std::size_t(std::find(r.names.begin(), r.names.end(), res.mesh) - r.names.begin());
    if (!std::isfinite(res.cost)) continue;
    CHECK(float(res.cost) == sr.rows.at(0).distances[2 * n + t]);
    CHECK(float(res.cost) != k3.distances[2 * n + t]);  // a different metric
    ++compared;
  }
  CHECK(compared > 0);

  // Errors.
  RetrievalQuery big = q;
  big.k = 5;
  CHECK(db->retrieve(name, big).status().code() == ErrorCode::invalid_argument);
  EvaluationOptions bigk = o;
  bigk.ks = {5};
  CHECK(db->evaluate(bigk).status().code() == ErrorCode::invalid_argument);
  EvaluationOptions nocf = o;
  nocf.classification = "nope";
  CHECK(db->evaluate(nocf).status().code() == ErrorCode::not_found);
  CHECK(db->retrieve("no_such_mesh", q).status().code() == ErrorCode::not_found);
  // The paper-protocol selections are stored, fresh; SQL lists them.
  CHECK(r.selection_sets == 4 * 2);
  auto states = [&] {
    Result<StoreStatus> st = db->status();
    REQUIRE(st.ok());
    std::vector<std::string> v;
    for (std::size_t i = 0; i < st->selections.size(); ++i) v.push_back(st->selections[i].state);
    return v;
  };
  CHECK(states() == std::vector<std::string>(8, "fresh"));
  const QueryResult sel = db->query("SELECT count(*), max(rank) FROM selected_regions WHERE method = 'distinction' AND scope = 'all scales'").value();
  CHECK(sel.rows[0][0].text == std::to_string(n * 4));  // 4 regions per mesh at spacing 0.2
  CHECK(sel.rows[0][1].text == "3");
  // Relabel: the stored distinction goes stale, and evaluation says which command fixes it.
  REQUIRE(db->relabel("demo", r.names[0], "elsewhere").ok());
  CHECK(states() == std::vector<std::string>(8, "stale: classification changed"));
  const Result<RetrievalReport> stale_prepared = db->retrieve(name, prepared);
  CHECK(stale_prepared.status().code() == ErrorCode::stale);
  CHECK(stale_prepared.status().message().find("prepare") != std::string::npos);
  CHECK(db->query("SELECT count(*) FROM selected_regions").value().rows[0][0].text == "0");
  Result<EvaluationReport> stale = db->evaluate(o);
  CHECK(stale.status().code() == ErrorCode::stale);
  CHECK(stale.status().message().find("distinct recompute") != std::string::npos);
  // Recomputed: the run is fresh again, but the selections predate it until eval runs again.
  REQUIRE(db->recompute().ok());
  CHECK(states() == std::vector<std::string>(8, "stale: distinction recomputed"));
  REQUIRE(db->evaluate(o).ok());
  CHECK(states() == std::vector<std::string>(8, "fresh"));
}

TEST_CASE("random selection follows a mesh's content, not the id its ingest gave it") {
  Dir dir;
  std::vector<std::string> files;
  const std::string list = write_demo_files(synth::demo_database(3, 3), dir, &files);
  OpenOptions create;
  create.create = true;
  IngestOptions io;
  io.points = 12;
  io.scales = std::vector<double>{0.5, 1.0};
  EvaluationOptions o;
  o.methods = {Selection::random};
  o.ks = {1, 3};
  o.protocols = {Protocol::paper};
  o.settings.max_regions = 4;
  o.settings.spacing = 0.2;
  // The same meshes ingested one by one, forwards into one store and backwards into another.
  auto store = [&](const std::string& name, bool backwards) {
    auto db = Database::open(dir / name, create).value();
    for (std::size_t i = 0; i < files.size(); ++i) db->ingest({files[backwards ? files.size() - 1 - i : i]}, io).value();
    REQUIRE(db->classify("demo", parse_class_list(list, "demo").value()).ok());
    REQUIRE(db->recompute().ok());
    REQUIRE(db->evaluate(o).ok());
    return db;
  };
  auto a = store("forwards.db", false), b = store("backwards.db", true);
  const std::string first = "SELECT id FROM meshes WHERE name = '" + std::filesystem::path(files[0]).stem().string() + "'";
  CHECK(a->query(first).value().rows[0][0].text != b->query(first).value().rows[0][0].text);
  auto chosen = [](Database& db) {
    std::vector<std::string> v;
    const QueryResult rows = db.query("SELECT mesh, scope, rank, point_index FROM selected_regions WHERE method = 'random' "
                                      "ORDER BY mesh, scope, rank").value();
    for (const auto& row : rows.rows)
      v.push_back(row[0].text + " " + row[1].text + " " + row[2].text + " " + row[3].text);
    return v;
  };
  const std::vector<std::string> ca = chosen(*a);
  CHECK(ca.size() >= files.size() * 2);  // up to 4 regions per mesh in each of the K = 1 and K = 3 scopes
  CHECK(ca == chosen(*b));
  // Another seed chooses otherwise.
  o.settings.seed = 2;
  REQUIRE(a->evaluate(o).ok());
  CHECK(chosen(*a) != ca);
  CHECK_THROWS(detail::content_key("not hex at all"));
  CHECK(detail::content_key("00000000000000ff" + std::string(48, '0')) == 255);
  CHECK(detail::content_key("00000000000000FF" + std::string(48, '0')) == 255);  // either case, as before hex_digit
}

TEST_CASE("a store described on the paper's one fine grid describes new meshes the same way") {
  Dir dir;
  std::vector<std::string> files;
  const std::vector<synth::DemoMesh> demo = synth::demo_database(3, 2);
  const std::string list = write_demo_files(demo, dir, &files);
  OpenOptions create;
  create.create = true;
  IngestOptions io;
  io.points = 8;
  io.scales = std::vector<double>{0.5, 1.0};
  io.hsd.grid_scale = 0.5;
  auto db = Database::open(dir / "fine.db", create).value();
  REQUIRE(db->ingest({dir.path.string()}, io).value().added == demo.size());
  CHECK(db->query("SELECT instr(parameters, '\"grid_scale\":0.5') > 0 FROM parameter_sets").value().rows.at(0).at(0).text == "1");
  REQUIRE(db->classify("demo", parse_class_list(list, "demo").value()).ok());
  REQUIRE(db->recompute().ok());
  // A mesh from outside, described from the parameter set's parameters: its stored copy at ~0.
  const Mesh file = read_mesh(files.front()).value();
  RetrievalQuery q;
  q.k = 3;
  q.top = 1;
  const RetrievalReport r = db->retrieve(file, "outside.off", q).value();
  REQUIRE(r.results.size() == 1);
  CHECK(r.results[0].mesh == demo.front().name);
  CHECK(r.results[0].cost < 1e-2);
  // On a per-scale store the same file's own copy is also first, from other descriptors.
  io.hsd.grid_scale = 0;
  auto plain = Database::open(dir / "plain.db", create).value();
  plain->ingest({dir.path.string()}, io).value();
  const StoredDescriptors a = plain->descriptors(demo.front().name).value(), b = db->descriptors(demo.front().name).value();
  REQUIRE(a.values.size() == b.values.size());
  CHECK(a.values != b.values);
}

TEST_CASE("evaluation without a computed distinction names the command that computes it") {
  Dir dir;
  auto db = build(dir, false);
  Result<EvaluationReport> r = db->evaluate();
  CHECK(r.status().code() == ErrorCode::not_found);
  CHECK(r.status().message().find("distinct recompute") != std::string::npos);
  CHECK(db->retrieve(db->meshes().value().front().name).status().code() == ErrorCode::not_found);
}

TEST_CASE("the default query ranks the database as the default evaluation's row (paper protocol)") {
  Dir dir;
  auto db = build(dir);
  distinct::test::check_default_query_is_eval_row(*db, 6);
  // ... the paper's matching too, when both are asked for it.
  RetrievalQuery plain;
  plain.top = 0;
  plain.settings = RetrievalSettings::plain();
  EvaluationOptions o;
  o.methods = {Selection::distinction};
  o.ks = {3};
  o.protocols = {Protocol::paper};
  o.settings = RetrievalSettings::plain();
  o.keep_distances = true;
  const EvaluationReport rep = db->evaluate(o).value();
  const RetrievalReport r = db->retrieve(rep.names[1], plain).value();
  const std::size_t n = rep.names.size();
  for (const RetrievalResult& res : r.results) {
    const std::size_t t = std::size_t(std::find(rep.names.begin(), rep.names.end(), res.mesh) - rep.names.begin());
    REQUIRE(t < n);
    if (std::isfinite(res.cost)) CHECK(res.cost == doctest::Approx(rep.rows[0].distances[n + t]).epsilon(1e-5));
  }
}

TEST_CASE("fused retrieval: the evaluation's row and a query agree, random over seeds, the predicted row") {
  Dir dir;
  auto db = build(dir);
  EvaluationOptions o;
  o.settings.max_regions = 4;
  o.settings.spacing = 0.2;
  o.settings.research.fallback = true;
  o.settings.research.predicted_weight = 1.0;
  o.settings.research.predicted_regions = 5;
  o.settings.research.centroid_weight = 0.5;
  o.methods = {Selection::distinction, Selection::random, Selection::predicted};
  o.ks = {1, 3};
  o.protocols = {Protocol::paper};
  o.seeds = 3;
  o.keep_distances = true;
  const EvaluationReport r = db->evaluate(o).value();
  const std::size_t n = r.meshes;
  REQUIRE(r.rows.size() == 5);  // distinction and random at K 1 and 3, predicted at K 1
  CHECK(r.query_index.size() == r.queries);
  for (const EvaluationRow& row : r.rows) {
    CHECK(row.per_query.size() == r.queries);
    CHECK(row.seeds == (row.method == Selection::random ? 3u : 1u));
    CHECK(row.unmatched == row.fallback);  // the fallback costs every target without a valid K-match
  }
  const EvaluationRow& k3 = r.rows.at(1);
  REQUIRE((k3.method == Selection::distinction && k3.k == 3));
  // A stored mesh as a query: the same fused distances (the query's profile rows are computed
  // from its descriptors there, from the stored profiles here: equal up to rounding).
  RetrievalQuery q;
  q.k = 3;
  q.top = 0;
  q.settings = o.settings;
  for (std::size_t probe : {std::size_t(0), std::size_t(2), n - 1}) {
    const RetrievalReport rr = db->retrieve(r.names[probe], q).value();
    REQUIRE(rr.results.size() == n - 1);
    for (const RetrievalResult& res : rr.results) {
      const std::size_t t = std::size_t(std::find(r.names.begin(), r.names.end(), res.mesh) - r.names.begin());
      REQUIRE(t < n);
      CHECK(std::isfinite(res.cost));
      CHECK(res.cost == doctest::Approx(k3.distances[probe * n + t]).epsilon(1e-3));
    }
  }
  // Calibrated (the default): the set is stored with its calibration and served from it, the
  // same; without calibration the costs differ.
  CHECK(std::stoul(db->query("SELECT count(*) FROM target_set_meshes WHERE calibration IS NOT NULL").value().rows[0][0].text) == n);
  {
    const PreparedRetrieval again = db->prepare_retrieval(q).value();
    CHECK(again.from_target_set());
    const RetrievalReport a = db->retrieve(r.names[2], again).value();
    const RetrievalReport b = db->retrieve(r.names[2], q).value();
    REQUIRE(a.results.size() == b.results.size());
    for (std::size_t i = 0; i < a.results.size(); ++i) CHECK(a.results[i].cost == b.results[i].cost);
    RetrievalQuery raw = q;
    raw.settings.research.calibrate = false;
    const RetrievalReport c = db->retrieve(r.names[2], raw).value();
    bool differ = false;
    for (std::size_t i = 0; i < c.results.size(); ++i) differ |= c.results[i].cost != b.results[i].cost;
    CHECK(differ);
    // A damaged calibration is not served: selected afresh, the same costs again.
    sqlite3* h = nullptr;
    REQUIRE(sqlite3_open((dir / "r.db").c_str(), &h) == SQLITE_OK);
    CHECK(sqlite3_exec(h, "UPDATE target_set_meshes SET calibration = x'0102' WHERE calibration IS NOT NULL AND mesh_id = "
                          "(SELECT min(mesh_id) FROM target_set_meshes)", nullptr, nullptr, nullptr) == SQLITE_OK);
    CHECK(sqlite3_changes(h) >= 1);
    sqlite3_close(h);
    const PreparedRetrieval repaired = db->prepare_retrieval(q).value();
    CHECK_FALSE(repaired.from_target_set());
    const RetrievalReport d = db->retrieve(r.names[2], repaired).value();
    for (std::size_t i = 0; i < d.results.size(); ++i) CHECK(d.results[i].cost == b.results[i].cost);
  }
  // The fused rows differ from the plain ones (both parts take effect).
  EvaluationOptions plain = o;
  plain.settings.research.predicted_weight = 0;
  plain.settings.research.centroid_weight = 0;
  plain.methods = {Selection::distinction};
  plain.ks = {3};
  const EvaluationReport pr = db->evaluate(plain).value();
  CHECK(pr.rows.at(0).distances != k3.distances);
  // Random over 3 seeds: the mean of three one-seed rows.
  double nn = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    EvaluationOptions one = o;
    one.seeds = 1;
    one.settings.seed = seed;
    one.methods = {Selection::random};
    one.ks = {3};
    nn += db->evaluate(one).value().rows.at(0).mean.nearest_neighbor / 3;
  }
  CHECK(r.rows.at(3).method == Selection::random);
  CHECK(r.rows.at(3).mean.nearest_neighbor == doctest::Approx(nn));
  // The predicted row is a K = 1 row of its own and cannot be a query method.
  CHECK(r.rows.at(4).method == Selection::predicted);
  RetrievalQuery bad = q;
  bad.method = Selection::predicted;
  CHECK(db->retrieve(r.names[0], bad).status().code() == ErrorCode::invalid_argument);
  // Reverse evidence is an evaluation option: a query says so instead of ignoring it.
  RetrievalQuery rev = q;
  rev.settings.research.reverse_weight = 0.5;
  const Status st = db->retrieve(r.names[0], rev).status();
  CHECK(st.code() == ErrorCode::invalid_argument);
  CHECK(st.message().find("--reverse-weight") != std::string::npos);
}

namespace {

// Every result of a query (rank order, costs, correspondences) as one comparable value.
std::vector<std::string> ranking(const RetrievalReport& r) {
  std::vector<std::string> v;
  for (const RetrievalResult& x : r.results) {
    std::ostringstream s;
    s << x.mesh << ' ' << x.cost;
    for (const RetrievalMatchPair& p : x.pairs) s << ' ' << p.query_point << '>' << p.target_point << ':' << p.cost;
    v.push_back(s.str());
  }
  return v;
}

}  // namespace

TEST_CASE("target sets: a query from a stored set equals one selected afresh, and a changed input is never served") {
  Dir dir;
  auto db = build(dir);
  auto count = [&](const std::string& table) { return std::stoul(db->query("SELECT count(*) FROM " + table).value().rows[0][0].text); };
  RetrievalQuery q;
  q.settings = RetrievalSettings::plain();
  q.settings.max_regions = 4;
  q.settings.spacing = 0.2;
  q.top = 0;
  const std::vector<std::string> names = [&] {
    const QueryResult rows = db->query("SELECT name FROM meshes ORDER BY id").value();
    std::vector<std::string> v;
    for (const auto& row : rows.rows) v.push_back(row[0].text);
    return v;
  }();
  const std::size_t n = names.size();
  {
    // Another process holds the write lock (an ingest, say): the query neither waits for it
    // nor fails; it just does not store the set.
    sqlite3* raw = nullptr;
    REQUIRE(sqlite3_open((dir / "r.db").c_str(), &raw) == SQLITE_OK);
    REQUIRE(sqlite3_exec(raw, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) == SQLITE_OK);
    const Result<PreparedRetrieval> locked = db->prepare_retrieval(q);
    REQUIRE(locked.ok());
    CHECK_FALSE(locked->from_target_set());
    sqlite3_exec(raw, "ROLLBACK", nullptr, nullptr, nullptr);
    sqlite3_close(raw);
    CHECK(count("target_sets") == 0);
  }
  // The first prepare selects afresh and stores the set; the next is served from it, the same.
  const PreparedRetrieval fresh = db->prepare_retrieval(q).value();
  CHECK_FALSE(fresh.from_target_set());
  CHECK(count("target_sets") == 1);
  CHECK(count("target_set_meshes") == n);
  const PreparedRetrieval stored = db->prepare_retrieval(q).value();
  CHECK(stored.from_target_set());
  CHECK(stored.target_regions() == fresh.target_regions());
  for (const std::string& m : {names[0], names[5], names[n - 1]})
    CHECK(ranking(db->retrieve(m, stored).value()) == ranking(db->retrieve(m, fresh).value()));
  // Settings that do not change the selection share it (K = 2 and 3, --sqrt); those that do, not.
  RetrievalQuery k2 = q, rooted = q, k1 = q, spaced = q, random = q;
  k2.k = 2;
  rooted.settings.research.sqrt_descriptors = true;
  k1.k = 1;
  spaced.settings.spacing = 0.4;
  random.method = Selection::random;
  CHECK(db->prepare_retrieval(k2).value().from_target_set());
  CHECK(db->prepare_retrieval(rooted).value().from_target_set());
  CHECK_FALSE(db->prepare_retrieval(spaced).value().from_target_set());
  for (const RetrievalQuery& other : {k1, random}) {
    // K = 1 and random: from their sets as afresh, also through a read-only open.
    const PreparedRetrieval a = db->prepare_retrieval(other).value(), b = db->prepare_retrieval(other).value();
    CHECK_FALSE(a.from_target_set());
    CHECK(b.from_target_set());
    CHECK(ranking(db->retrieve(names[3], a).value()) == ranking(db->retrieve(names[3], b).value()));
    OpenOptions ro;
    ro.read_only = true;
    auto reader = Database::open(dir / "r.db", ro).value();
    CHECK(ranking(reader->retrieve(names[3], other).value()) == ranking(db->retrieve(names[3], a).value()));
  }
  CHECK(count("target_sets") == 4);
  // A damaged row is not served: the set is selected afresh and replaced.
  {
    sqlite3* raw = nullptr;
    REQUIRE(sqlite3_open((dir / "r.db").c_str(), &raw) == SQLITE_OK);
    CHECK(sqlite3_exec(raw, "UPDATE target_set_meshes SET regions = x'0102' WHERE mesh_id = (SELECT min(mesh_id) FROM target_set_meshes)",
                       nullptr, nullptr, nullptr) == SQLITE_OK);
    CHECK(sqlite3_changes(raw) == 4);  // one row per set
    sqlite3_close(raw);
  }
  const PreparedRetrieval repaired = db->prepare_retrieval(q).value();
  CHECK_FALSE(repaired.from_target_set());
  CHECK(ranking(db->retrieve(names[5], repaired).value()) == ranking(db->retrieve(names[5], fresh).value()));
  CHECK(db->prepare_retrieval(q).value().from_target_set());
  // A class changed: distinction is stale (an error naming the fix, as without sets); random's
  // set was made from other classes, so it is selected afresh.
  REQUIRE(db->relabel("demo", names[1], "elsewhere").ok());
  CHECK(db->prepare_retrieval(q).status().code() == ErrorCode::stale);
  CHECK_FALSE(db->prepare_retrieval(random).value().from_target_set());
  CHECK(db->prepare_retrieval(random).value().from_target_set());
  // Recomputed: a new run, so the distinction set is selected afresh once.
  REQUIRE(db->recompute().ok());
  CHECK_FALSE(db->prepare_retrieval(q).value().from_target_set());
  CHECK(db->prepare_retrieval(q).value().from_target_set());
  // A mesh removed: its row goes with it, and the set is made from other targets.
  REQUIRE(db->remove({names[7]}).ok());
  REQUIRE(db->recompute().ok());
  const PreparedRetrieval after = db->prepare_retrieval(q).value();
  CHECK_FALSE(after.from_target_set());
  CHECK(after.targets() == n - 1);
  CHECK(count("target_set_meshes WHERE mesh_id NOT IN (SELECT id FROM meshes)") == 0);
  // Read-only, with the set out of date: selected afresh, nothing written.
  REQUIRE(db->relabel("demo", names[2], "elsewhere").ok());
  REQUIRE(db->recompute().ok());
  const std::size_t sets = count("target_sets");
  OpenOptions ro;
  ro.read_only = true;
  auto reader = Database::open(dir / "r.db", ro).value();
  CHECK_FALSE(reader->prepare_retrieval(q).value().from_target_set());
  CHECK(count("target_sets") == sets);
  CHECK_FALSE(db->prepare_retrieval(q).value().from_target_set());
  // At most 4 sets per classification are kept, the newest: a fifth selection evicts the oldest.
  const auto newest = [&] { return db->query("SELECT min(id), max(id), count(*) FROM target_sets").value().rows.at(0); };
  for (std::size_t r : {1, 2, 3, 5}) {
    RetrievalQuery other = q;
    other.k = 1;
    other.settings.max_regions = r;
    REQUIRE(db->prepare_retrieval(other).ok());
  }
  CHECK(newest()[2].text == "4");
  CHECK(std::stoul(newest()[1].text) - std::stoul(newest()[0].text) == 3);  // the four made last
  CHECK_FALSE(db->prepare_retrieval(q).value().from_target_set());  // evicted: selected afresh
}

TEST_CASE("schema 18 drops the target sets and selections of schema 17, every row of them, and queries store them again") {
  Dir dir;
  auto db = build(dir);
  RetrievalQuery q;
  q.settings = RetrievalSettings::plain();
  q.settings.max_regions = 4;
  q.settings.spacing = 0.2;
  q.top = 0;
  const std::string name = db->query("SELECT name FROM meshes ORDER BY id LIMIT 1").value().rows.at(0).at(0).text;
  const std::vector<std::string> before = ranking(db->retrieve(name, db->prepare_retrieval(q).value()).value());
  EvaluationOptions o;
  o.methods = {Selection::random};
  o.ks = {1};
  o.protocols = {Protocol::paper};
  REQUIRE(db->evaluate(o).ok());
  auto count = [&](Database& d, const std::string& table) { return d.query("SELECT count(*) FROM " + table).value().rows.at(0).at(0).text; };
  const std::string meshes = count(*db, "meshes");
  CHECK(count(*db, "target_set_meshes") == meshes);
  CHECK(count(*db, "selections") != "0");
  db.reset();
  sqlite3* raw = nullptr;
  REQUIRE(sqlite3_open((dir / "r.db").c_str(), &raw) == SQLITE_OK);
  REQUIRE(sqlite3_exec(raw, "DROP TABLE removed_descriptors; DELETE FROM schema_migrations WHERE version >= 18; PRAGMA user_version = 17;", nullptr, nullptr, nullptr) ==
          SQLITE_OK);
  sqlite3_close(raw);
  db = Database::open(dir / "r.db").value();
  CHECK(db->schema_version() == 19);
  for (const char* t : {"target_sets", "target_set_meshes", "selections"}) CHECK(count(*db, t) == "0");
  // The next query selects afresh (the same ranking) and stores a whole set again.
  const PreparedRetrieval again = db->prepare_retrieval(q).value();
  CHECK_FALSE(again.from_target_set());
  CHECK(ranking(db->retrieve(name, again).value()) == before);
  CHECK(count(*db, "target_set_meshes") == meshes);
  CHECK(db->prepare_retrieval(q).value().from_target_set());
}

TEST_CASE("centroid descriptors are kept per mesh content and descriptor, and recomputed when either changes") {
  Dir dir;
  auto db = build(dir);
  auto count = [&](const std::string& sql) { return std::stoul(db->query(sql).value().rows[0][0].text); };
  EvaluationOptions o;
  o.methods = {Selection::centroid};
  o.ks = {1};
  o.protocols = {Protocol::paper};
  o.keep_distances = true;
  const EvaluationReport first = db->evaluate(o).value();
  const std::size_t n = first.meshes;
  CHECK(count("SELECT count(*) FROM centroid_descriptors") == n);
  // The stored value is the descriptor of the stored mesh.
  const StoredMesh sm = db->mesh(first.names[3]).value();
  const std::vector<float> want = centroid_descriptor(sm.mesh, HarmonicShapeDescriptor()).value();
  const QueryResult row = db->query("SELECT hex(value) FROM centroid_descriptors WHERE mesh_id = " + std::to_string(sm.id)).value();
  std::string hex;
  for (float f : want) {
    const auto* b = reinterpret_cast<const unsigned char*>(&f);
    for (int k = 0; k < 4; ++k) {
      static const char* digits = "0123456789ABCDEF";
      hex += digits[b[k] >> 4];
      hex += digits[b[k] & 15];
    }
  }
  CHECK(row.rows.at(0).at(0).text == hex);
  // A row of other content is not used: recomputed, the same distances.
  {
    sqlite3* raw = nullptr;
    REQUIRE(sqlite3_open((dir / "r.db").c_str(), &raw) == SQLITE_OK);
    CHECK(sqlite3_exec(raw, "UPDATE centroid_descriptors SET mesh_hash = 'other', value = zeroblob(2048)", nullptr, nullptr, nullptr) ==
          SQLITE_OK);
    sqlite3_close(raw);
  }
  const EvaluationReport again = db->evaluate(o).value();
  CHECK(again.rows.at(0).distances == first.rows.at(0).distances);
  CHECK(count("SELECT count(*) FROM centroid_descriptors WHERE mesh_hash = 'other'") == 0);
  // A removed mesh's row goes with it.
  REQUIRE(db->remove({first.names[0]}).ok());
  CHECK(count("SELECT count(*) FROM centroid_descriptors") == n - 1);
}
