// Retrieval statistics of ranked lists, exactly as the Princeton Shape Benchmark tools
// compute them (../shared/reference/psb-metrics.md). Distinction (paper Sec. 3.3) is the DCG.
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
