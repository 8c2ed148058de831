// Retrieval statistics of ranked lists, exactly as the Princeton Shape Benchmark tools
// compute them (../shared/reference/psb-metrics.md). Distinction (paper Sec. 3.3) is the DCG
// of a region's ranked list, so these belong to the distinction stage (distinction/metrics.cpp);
// retrieval (distinct/retrieval.h, which includes this header) scores its lists with them too.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "distinct/status.h"

namespace distinct {

struct RetrievalScores {
  double nearest_neighbor = 0;  // G_1
  double first_tier = 0;        // hits in the first C / C
  double second_tier = 0;       // hits in the first min(2C, N-1) / C
  double e_measure = 0;         // F1 over the first min(32, N-1)
  double dcg = 0;               // normalized discounted cumulative gain over the whole list
};

// Scores one ranked list. `relevant[p]` says whether the model at 0-based rank p is in the
// query's class (the query itself excluded from the list); `class_size` = C, the number of
// other members of the query's class. REQUIRES: class_size >= 1.
RetrievalScores score_ranking(std::span<const std::uint8_t> relevant, std::size_t class_size);

// The same from the 0-based ranks of the relevant models alone, ascending, in a list of
// `list_size` (N - 1) models. REQUIRES: ranks.size() <= class_size, class_size >= 1, ranks < list_size.
RetrievalScores score_relevant_ranks(std::span<const std::uint32_t> ranks, std::size_t list_size, std::size_t class_size);

// DCG gain of 0-based rank p: 1 at rank 0, 1 / log2(p + 1) after.
double dcg_gain(std::size_t rank);

// Expected scores of a list of which only the first `found` ranks are known (`ranks`: the
// 0-based ranks of the relevant models among them, ascending); the other list_size - found
// models follow in unknown order, `unfound_relevant` of them relevant. Every statistic is a
// sum over where the relevant models lie, so its expectation over all orders of the unknown
// tail counts each unfound relevant model at the statistic's mean over ranks
// [found, list_size). `tail_gain` = sum of dcg_gain over those ranks (callers scoring many
// lists of one length precompute it). With found == list_size this is score_relevant_ranks.
RetrievalScores expected_scores(std::span<const std::uint32_t> ranks, std::size_t found, std::size_t unfound_relevant,
                                std::size_t list_size, std::size_t class_size, double tail_gain);

// The 0-based ranks, ascending, of the models of the query's class when `row` (the query's
// distances to every model; entry `query` ignored) ranks every other model by distance, ties
// by model index, NaN as +infinity. REQUIRES: distances >= 0, row.size() == labels.size() < 2^32.
std::vector<std::uint32_t> relevant_ranks(std::span<const float> row, std::size_t query, std::span<const int> labels);

// The mean of each statistic over a set of queries (micro average; zeros when empty).
RetrievalScores mean_scores(std::span<const RetrievalScores> scores);

// Leave-one-out evaluation over a full distance matrix.
struct Evaluation {
  RetrievalScores mean;       // micro average over the rankable queries
  std::size_t queries = 0;    // queries averaged
  std::size_t skipped = 0;    // queries whose class has no other member (C < 1)
};

// `distances` is n x n row-major (row = query); `labels[i]` is the class of model i.
// Each query ranks every other model by distance, ties broken by model index.
// Errors: invalid_argument on mismatched sizes.
Result<Evaluation> evaluate_leave_one_out(std::span<const float> distances, std::span<const int> labels);

}  // namespace distinct
