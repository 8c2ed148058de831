// Retrieval statistics (Shilane, Min, Kazhdan, Funkhouser, "The Princeton Shape Benchmark",
// SMI 2004) as in ../shared/reference/psb-metrics.md; DCG after Jarvelin & Kekalainen 2000
// and the paper's Sec. 3.3.
#include <algorithm>
#include <limits>
#include <cmath>
#include <numeric>

#include "distinct/metrics.h"
#include "distinction/strict.h"

namespace distinct {

double dcg_gain(std::size_t rank) { return rank == 0 ? 1.0 : 1.0 / std::log2(static_cast<double>(rank + 1)); }

namespace {

// DCG of the ideal list: the C relevant models first.
double ideal_dcg(std::size_t class_size) {
  double ideal = 0;
  for (std::size_t p = 0; p < class_size; ++p) ideal += dcg_gain(p);
  return ideal;
}

}  // namespace

RetrievalScores score_ranking(std::span<const std::uint8_t> relevant, std::size_t class_size) {
  std::vector<std::uint32_t> ranks;
  for (std::size_t p = 0; p < relevant.size(); ++p)
    if (relevant[p]) ranks.push_back(static_cast<std::uint32_t>(p));
  return score_relevant_ranks(ranks, relevant.size(), class_size);
}

RetrievalScores score_relevant_ranks(std::span<const std::uint32_t> ranks, std::size_t list_size,
                                     std::size_t class_size) {
  RetrievalScores s;
  const std::size_t n = list_size;  // N - 1
  if (n == 0 || class_size == 0) return s;
  const double c = static_cast<double>(class_size);
  s.nearest_neighbor = !ranks.empty() && ranks[0] == 0 ? 1 : 0;
  std::size_t first = 0, second = 0, e_hits = 0;
  double dcg = 0;
  const std::size_t second_end = std::min(2 * class_size, n), e_end = std::min<std::size_t>(32, n);
  for (const std::uint32_t rank : ranks) {
    const std::size_t p = rank;
    if (p < class_size) ++first;
    if (p < second_end) ++second;
    if (p < e_end) ++e_hits;
    dcg += dcg_gain(p);
  }
  s.first_tier = first / c;
  s.second_tier = second / c;
  if (e_hits > 0) {
    const double precision = double(e_hits) / e_end, recall = e_hits / c;
    s.e_measure = 2 / (1 / precision + 1 / recall);
  }
  s.dcg = dcg / ideal_dcg(class_size);
  return s;
}

RetrievalScores expected_scores(std::span<const std::uint32_t> ranks, std::size_t found, std::size_t unfound_relevant,
                                std::size_t list_size, std::size_t class_size, double tail_gain) {
  RetrievalScores s = score_relevant_ranks(ranks, list_size, class_size);
  const std::size_t rest = list_size > found ? list_size - found : 0;
  if (unfound_relevant == 0 || rest == 0 || class_size == 0) return s;
  const double u = static_cast<double>(unfound_relevant), r = static_cast<double>(rest), c = static_cast<double>(class_size);
  // Expected number of the unfound relevant models among the first `end` ranks.
  auto within = [&](std::size_t end) { return end > found ? u * static_cast<double>(end - found) / r : 0.0; };
  const std::size_t e_end = std::min<std::size_t>(32, list_size);
  if (found == 0) s.nearest_neighbor = u / r;
  s.first_tier += within(std::min(class_size, list_size)) / c;
  s.second_tier += within(std::min(2 * class_size, list_size)) / c;
  // E = 2 P R / (P + R) = 2 hits / (e_end + C): linear in the hits.
  double e_hits = within(e_end);
  for (std::uint32_t rank : ranks) e_hits += rank < e_end;
  s.e_measure = e_hits > 0 ? 2 * e_hits / (static_cast<double>(e_end) + c) : 0;
  s.dcg += u * (tail_gain / r) / ideal_dcg(class_size);
  return s;
}

std::vector<std::uint32_t> relevant_ranks(std::span<const float> row, std::size_t query, std::span<const int> labels) {
  std::vector<std::uint64_t> keys;
  keys.reserve(row.size());
  for (std::size_t t = 0; t < row.size(); ++t)
    if (t != query) keys.push_back(detail::rank_key(std::isnan(row[t]) ? std::numeric_limits<float>::infinity() : row[t], t));
  std::sort(keys.begin(), keys.end());
  std::vector<std::uint32_t> ranks;
  for (std::size_t p = 0; p < keys.size(); ++p)
    if (labels[std::size_t(keys[p] & 0xffffffffu)] == labels[query]) ranks.push_back(std::uint32_t(p));
  return ranks;
}

RetrievalScores mean_scores(std::span<const RetrievalScores> scores) {
  RetrievalScores m;
  for (const RetrievalScores& s : scores) {
    m.nearest_neighbor += s.nearest_neighbor;
    m.first_tier += s.first_tier;
    m.second_tier += s.second_tier;
    m.e_measure += s.e_measure;
    m.dcg += s.dcg;
  }
  if (!scores.empty()) {
    const double inv = 1.0 / double(scores.size());
    m.nearest_neighbor *= inv;
    m.first_tier *= inv;
    m.second_tier *= inv;
    m.e_measure *= inv;
    m.dcg *= inv;
  }
  return m;
}

Result<Evaluation> evaluate_leave_one_out(std::span<const float> distances, std::span<const int> labels) {
  const std::size_t n = labels.size();
  if (distances.size() != n * n) return Status(ErrorCode::invalid_argument, "distance matrix is not labels x labels");
  if (n >= (std::size_t(1) << 32)) return Status(ErrorCode::invalid_argument, "too many models to rank");
  Evaluation ev;
  std::vector<RetrievalScores> per;
  for (std::size_t q = 0; q < n; ++q) {
    const std::size_t c = static_cast<std::size_t>(std::count(labels.begin(), labels.end(), labels[q])) - 1;
    if (c < 1) {
      ++ev.skipped;
      continue;
    }
    per.push_back(score_relevant_ranks(relevant_ranks(distances.subspan(q * n, n), q, labels), n - 1, c));
  }
  ev.queries = per.size();
  ev.mean = mean_scores(per);
  return ev;
}

}  // namespace distinct
