// Retrieval beyond the paper's Sec. 5 (docs/retrieval.md "Retrieval", "What each choice adds"): the
// query side's predicted distinction, the fallback for targets without a valid K-match, and the
// paired comparison eval prints.
#include <doctest/doctest.h>

#include <cmath>
#include <random>

#include "distinct/retrieval.h"

using namespace distinct;

namespace {

std::vector<MatchPoint> line_points(std::size_t n, float step) {
  std::vector<MatchPoint> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    p[i].position = {step * float(i), 0, 0};
    p[i].normal = {0, 0, 1};
  }
  return p;
}

}  // namespace

TEST_CASE("predicted query distinction: excess DCG by hand, class margin, skips and errors") {
  // 5 targets: classes 0 0 1 1 2. Point 0 ranks both class-0 targets first, point 1 ranks the
  // targets in index order shuffled across classes, point 2 reaches nothing.
  const std::vector<int> labels{0, 0, 1, 1, 2};
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> best{
      1, 2, 5, 6, 7,            // point 0: 0 0 | 1 1 2
      3, 5, 1, 4, 2,            // point 1: ranks t2 t4 t0 t3 t1 = classes 1 2 0 1 0
      inf, inf, inf, inf, inf,  // point 2
  };
  const auto e = predict_query_points(best, 3, labels, QueryPrediction::excess_dcg).value();
  // gains: ranks 0..4 -> 1, 1, 1/log2 3, 1/2, 1/log2 5; all five sum to G5.
  const double g2 = 1 / std::log2(3.0), g4 = 1 / std::log2(5.0), G5 = 1 + 1 + g2 + 0.5 + g4;
  // Point 0, class 0 at ranks 0, 1: DCG 1, expected 2/5 x G5 / 2.
  CHECK(e[0] == doctest::Approx(1.0 - 0.4 * G5 / 2.0));
  // Point 1: class 0 at ranks 2, 4: (g2 + g4) / 2 - 0.4 G5 / 2; class 1 at 0, 3: (1 + 0.5) / 2 - same;
  // class 2 at rank 1: 1 - 0.2 G5 / 1. The largest is class 2's.
  const double c0 = (g2 + g4) / 2 - 0.4 * G5 / 2, c1 = 1.5 / 2 - 0.4 * G5 / 2, c2 = 1 - 0.2 * G5;
  CHECK(e[1] == doctest::Approx(std::max({c0, c1, c2})));
  CHECK(std::isnan(e[2]));
  const auto m = predict_query_points(best, 3, labels, QueryPrediction::class_margin).value();
  CHECK(m[0] == doctest::Approx(1.0 - 1.0 / 5.0));  // class 0 at 1, class 1 at 5
  CHECK(m[1] == doctest::Approx(1.0 - 1.0 / 2.0));  // class 1 at 1, class 2 at 2
  CHECK(std::isnan(m[2]));
  // Leaving target 0 out: point 0's best class-0 cost is 2, class 1's 5.
  const std::vector<std::uint8_t> skip{1, 0, 0, 0, 0};
  CHECK(predict_query_points(best, 3, labels, QueryPrediction::class_margin, skip).value()[0] == doctest::Approx(1.0 - 2.0 / 5.0));
  // A random order scores about 0 excess: over many shuffled rows the mean is near 0.
  std::mt19937 rng(5);
  std::vector<int> many(60);
  for (std::size_t t = 0; t < many.size(); ++t) many[t] = int(t % 6);
  std::vector<float> rows(200 * many.size());
  std::uniform_real_distribution<float> u(0, 1);
  for (float& x : rows) x = u(rng);
  const auto r = predict_query_points(rows, 200, many, QueryPrediction::excess_dcg).value();
  double mean = 0;
  for (double v : r) mean += v / double(r.size());
  CHECK(mean > 0.0);    // the max over six classes of a zero-mean excess
  CHECK(mean < 0.15);   // ... but far below a point that retrieves its class (0.6 above)
  CHECK(predict_query_points(best, 2, labels, QueryPrediction::excess_dcg).status().code() == ErrorCode::invalid_argument);
  CHECK(predict_query_points(best, 3, labels, QueryPrediction::excess_dcg, std::vector<std::uint8_t>{1}).status().code() ==
        ErrorCode::invalid_argument);
  QueryPrediction p;
  CHECK(parse_query_prediction("class-margin", p));
  CHECK(p == QueryPrediction::class_margin);
  CHECK_FALSE(parse_query_prediction("margin", p));
}


TEST_CASE("the fallback costs targets whose every K-match breaks the distance ratio") {
  // One target with two points 1 apart; the query's two points are 4 apart: ratio 0.75 > 0.5.
  TargetPoints T;
  T.dim = 1;
  T.start = {0, 2};
  T.desc = {{0, 1}};
  T.points = line_points(2, 1);
  const std::vector<float> qd{0, 1};
  const std::vector<MatchPoint> qp = line_points(2, 4);
  QueryPoints Q;
  Q.desc = {qd.data()};
  Q.points = qp;
  MatcherOptions mo;
  mo.cost.normal_weight = 0;
  std::vector<float> cost;
  MatchStats st;
  REQUIRE(RegionMatcher::build(T, mo).value().match(Q, 2, cost, nullptr, SIZE_MAX, 1, &st).ok());
  CHECK(std::isinf(cost[0]));
  CHECK(st.unmatched == 1);
  CHECK(st.fallback == 0);
  mo.fallback = true;
  REQUIRE(RegionMatcher::build(T, mo).value().match(Q, 2, cost, nullptr, SIZE_MAX, 1, &st).ok());
  CHECK(cost[0] == doctest::Approx(0.75));  // descriptors 0 + 0, distance term 1 x 0.75
  CHECK(st.fallback == 1);
  CHECK(st.unmatched == 0);
  // A target with one point for K = 2: its best single correspondence, x 2.
  TargetPoints one = T;
  one.start = {0, 1};
  one.desc = {{0.5f}};
  one.points.resize(1);
  REQUIRE(RegionMatcher::build(one, mo).value().match(Q, 2, cost, nullptr, SIZE_MAX, 1, &st).ok());
  CHECK(cost[0] == doctest::Approx(2 * 0.5));
  CHECK(st.fallback == 1);
}

TEST_CASE("paired comparison: mean difference, bootstrap interval, sign test") {
  std::vector<RetrievalScores> a(40), b(40);
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i].nearest_neighbor = i < 30 ? 1 : 0;  // a wins 30 - 10 on NN
    b[i].nearest_neighbor = i < 10 ? 1 : 0;
    a[i].dcg = b[i].dcg = 0.5;               // equal on DCG
  }
  const PairedComparison c = paired_comparison(a, b, 2000, 3).value();
  CHECK(c.queries == 40);
  CHECK(c.nearest_neighbor.mean == doctest::Approx(0.5));
  CHECK(c.nearest_neighbor.wins == 20);
  CHECK(c.nearest_neighbor.losses == 0);
  CHECK(c.nearest_neighbor.low > 0.3);
  CHECK(c.nearest_neighbor.high < 0.7);
  CHECK(c.nearest_neighbor.sign_p == doctest::Approx(2 * std::pow(0.5, 20)));
  CHECK(c.dcg.mean == 0.0);
  CHECK(c.dcg.low == 0.0);
  CHECK(c.dcg.high == 0.0);
  CHECK(c.dcg.sign_p == 1.0);
  // Same seed, same interval; sizes must agree.
  CHECK(paired_comparison(a, b, 2000, 3).value().nearest_neighbor.low == c.nearest_neighbor.low);
  b.pop_back();
  CHECK(paired_comparison(a, b).status().code() == ErrorCode::invalid_argument);
  CHECK(paired_comparison(std::vector<RetrievalScores>{}, std::vector<RetrievalScores>{}).status().code() ==
        ErrorCode::invalid_argument);
}
