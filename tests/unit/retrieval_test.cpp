// Retrieval statistics against cases worked by hand, and .cla parsing.
#include <doctest/doctest.h>

#include <cmath>

#include "distinct/classification.h"
#include "distinct/retrieval.h"

using namespace distinct;

TEST_CASE("DCG, tiers, NN and E-measure on small lists worked by hand") {
  // Class of 2 others; ranked list of 5: hit, miss, hit, miss, miss.
  const std::uint8_t g[] = {1, 0, 1, 0, 0};
  const RetrievalScores s = score_ranking(g, 2);
  CHECK(s.nearest_neighbor == 1);
  CHECK(s.first_tier == doctest::Approx(0.5));   // 1 hit in the first 2
  CHECK(s.second_tier == doctest::Approx(1.0));  // 2 hits in the first 4
  // DCG = (1 + 1/log2(3)) / (1 + 1/log2(2)) = (1 + 0.63093) / 2
  CHECK(s.dcg == doctest::Approx((1 + 1 / std::log2(3.0)) / 2));
  // E over the first min(32, 5) = 5: P = 2/5, R = 2/2 -> 2 / (5/2 + 1) = 4/7.
  CHECK(s.e_measure == doctest::Approx(4.0 / 7.0));

  const std::uint8_t perfect[] = {1, 1, 1, 0, 0, 0};
  CHECK(score_ranking(perfect, 3).dcg == doctest::Approx(1.0));
  CHECK(score_ranking(perfect, 3).first_tier == doctest::Approx(1.0));
  const std::uint8_t last[] = {0, 0, 0, 1};
  const RetrievalScores l = score_ranking(last, 1);
  CHECK(l.nearest_neighbor == 0);
  CHECK(l.dcg == doctest::Approx(1 / std::log2(4.0)));
  CHECK(l.second_tier == 0);
  const std::uint8_t none[] = {0, 0};
  CHECK(score_ranking(none, 1).e_measure == 0);
}

TEST_CASE("leave-one-out over a distance matrix, ties broken by index, singletons skipped") {
  // Models 0,1 in class A; 2,3 in B; 4 alone in C. Points on a line: 0, 1, 10, 11, 100.
  const float x[] = {0, 1, 10, 11, 100};
  std::vector<float> d(25);
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) d[i * 5 + j] = std::fabs(x[i] - x[j]);
  const int labels[] = {0, 0, 1, 1, 2};
  const Evaluation ev = evaluate_leave_one_out(d, labels).value();
  CHECK(ev.queries == 4);
  CHECK(ev.skipped == 1);
  CHECK(ev.mean.nearest_neighbor == doctest::Approx(1.0));
  CHECK(ev.mean.dcg == doctest::Approx(1.0));
  // All distances equal: ranking falls back to model order, so model 0's list is 1, 2, 3.
  std::vector<float> flat(9, 1.0f);
  const int l2[] = {0, 1, 0};
  const Evaluation e2 = evaluate_leave_one_out(flat, l2).value();
  // Query 0: list (1, 2): hit at rank 2 -> DCG 1/log2(2) = 1; NN 0. Query 2: list (0, 1): NN 1.
  CHECK(e2.queries == 2);
  CHECK(e2.mean.nearest_neighbor == doctest::Approx(0.5));
  CHECK(evaluate_leave_one_out(flat, std::vector<int>{0, 1}).status().code() == ErrorCode::invalid_argument);
}

TEST_CASE(".cla: hierarchy, empty parents, counts checked") {
  const char* text = "PSB 1\n3 3\n\nanimal 0 0\n\ndog animal 2\n86\n87\n\ncat animal 1\n90\n";
  const Classification c = parse_cla(text, "t.cla").value();
  REQUIRE(c.classes.size() == 3);
  CHECK(c.classes[1].name == "dog");
  CHECK(c.classes[1].parent == "animal");
  CHECK(c.classes[0].parent.empty());
  CHECK(c.classes[1].models == std::vector<std::string>{"86", "87"});
  CHECK(c.model_count() == 3);
  CHECK(parse_cla("PSB 1\n1 2\ndog 0 1\n5\n", "bad.cla").status().message().find("bad.cla") != std::string::npos);
  CHECK_FALSE(parse_cla("PSB 1\n1 1\ndog wolf 1\n5\n", "p.cla").ok());
  CHECK_FALSE(parse_cla("PSB 1\n1 1\ndog 0 3\n5\n", "t.cla").ok());
  CHECK_FALSE(parse_cla("XYZ 1\n", "x.cla").ok());
  CHECK(parse_cla("PSB 2\n", "v.cla").status().code() == ErrorCode::not_supported);
}
