// Query-side distinction (paper Sec. 5, the future work it names: "improving the selection of
// descriptors from the query shape"; Sec. 3.3 for the DCG it predicts). The query's class is
// unknown, so a query point's distinction is predicted from how its cheapest correspondences
// with the labelled targets rank them: excess DCG (the DCG the list would have for the class it
// favours most, less a random order's) or the class margin (Lowe 2004's ratio test, between the
// best and the second-best class rather than between points).
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "distinct/retrieval.h"
#include "util/text.h"

namespace distinct {

const char* query_prediction_name(QueryPrediction p) {
  switch (p) {
    case QueryPrediction::none: return "none";
    case QueryPrediction::excess_dcg: return "excess-dcg";
    case QueryPrediction::class_margin: return "class-margin";
    case QueryPrediction::dcg_z: return "dcg-z";
  }
  return "none";
}

bool parse_query_prediction(const std::string& name, QueryPrediction& out) {
  return detail::parse_named(name, {QueryPrediction::none, QueryPrediction::excess_dcg, QueryPrediction::dcg_z, QueryPrediction::class_margin},
                             query_prediction_name, out);
}

Result<std::vector<double>> predict_query_points(std::span<const float> best, std::size_t P, std::span<const int> labels,
                                                 QueryPrediction kind, std::span<const std::uint8_t> skip) {
  const std::size_t n = labels.size();
  if (best.size() != P * n) return Status(ErrorCode::invalid_argument, "predict_query_points: best must hold P x targets values");
  if (!skip.empty() && skip.size() != n) return Status(ErrorCode::invalid_argument, "predict_query_points: one skip flag per target");
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> out(P, kNaN);
  if (kind == QueryPrediction::none || n == 0) return out;
  std::vector<std::size_t> list;  // targets ranked
  int classes = 0;
  for (std::size_t t = 0; t < n; ++t) {
    if (!skip.empty() && skip[t]) continue;
    list.push_back(t);
    classes = std::max(classes, labels[t] + 1);
  }
  const std::size_t N = list.size();
  std::vector<std::size_t> size(std::size_t(classes), 0);
  for (std::size_t t : list)
    if (labels[t] >= 0) ++size[std::size_t(labels[t])];
  // gain_sum[k] = sum of dcg_gain(r) for r < k.
  std::vector<double> gain_sum(N + 1, 0.0);
  for (std::size_t r = 0; r < N; ++r) gain_sum[r + 1] = gain_sum[r] + dcg_gain(r);
  double gain_var = 0;  // population variance of the N ranks' gains
  for (std::size_t r = 0; r < N; ++r) gain_var += std::pow(dcg_gain(r) - gain_sum[N] / double(N), 2) / double(N);
  std::vector<double> acc(static_cast<std::size_t>(classes));
  std::vector<std::size_t> order(N);
  for (std::size_t i = 0; i < P; ++i) {
    const float* row = best.data() + i * n;
    if (kind == QueryPrediction::class_margin) {
      std::fill(acc.begin(), acc.end(), std::numeric_limits<double>::infinity());
      for (std::size_t t : list)
        if (labels[t] >= 0) acc[std::size_t(labels[t])] = std::min(acc[std::size_t(labels[t])], double(row[t]));
      double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
      for (double d : acc) {
        if (d < d1) {
          d2 = d1;
          d1 = d;
        } else if (d < d2) {
          d2 = d;
        }
      }
      if (std::isfinite(d1)) out[i] = std::isfinite(d2) && d2 > 0 ? 1.0 - d1 / d2 : 1.0;
      continue;
    }
    // excess_dcg: rank the targets by cost (ties by target index; +infinity last).
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      const float x = row[list[a]], y = row[list[b]];
      return x != y ? x < y : a < b;
    });
    std::fill(acc.begin(), acc.end(), 0.0);
    bool reachable = false;
    for (std::size_t r = 0; r < N; ++r) {
      const std::size_t t = list[order[r]];
      if (labels[t] < 0) continue;
      if (std::isfinite(row[t])) reachable = true;
      acc[std::size_t(labels[t])] += dcg_gain(r);
    }
    if (!reachable) continue;
    double top = -std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < size.size(); ++c) {
      if (size[c] == 0) continue;
      if (kind == QueryPrediction::dcg_z) {
        const double nc = double(size[c]), var = nc * gain_var * (double(N) - nc) / std::max(1.0, double(N) - 1);
        if (var > 0) top = std::max(top, (acc[c] - nc * gain_sum[N] / double(N)) / std::sqrt(var));
        continue;
      }
      const double ideal = gain_sum[size[c]];
      const double expected = double(size[c]) / double(N) * gain_sum[N] / ideal;
      top = std::max(top, acc[c] / ideal - expected);
    }
    out[i] = top;
  }
  return out;
}

}  // namespace distinct
