// Paired comparison of two retrieval methods over the same queries: the bootstrap confidence
// interval of the mean per-query difference (Efron & Tibshirani 1993, percentile method) and
// the sign test (exact binomial, ties dropped). Used by `distinct eval` to say whether one row
// beats another (docs/retrieval.md "Table I on our data").
#include <algorithm>
#include <cmath>

#include "distinct/evaluation.h"
#include "distinct/retrieval.h"
#include "util/random.h"

namespace distinct {
namespace {

// Two-sided exact sign test: P(X <= min(w, l)) * 2 for X ~ Binomial(w + l, 1/2), capped at 1.
double sign_test(std::size_t wins, std::size_t losses) {
  const std::size_t n = wins + losses, k = std::min(wins, losses);
  if (n == 0) return 1.0;
  double log_half_n = double(n) * std::log(0.5), sum = 0;
  for (std::size_t i = 0; i <= k; ++i)
    sum += std::exp(std::lgamma(double(n) + 1) - std::lgamma(double(i) + 1) - std::lgamma(double(n - i) + 1) + log_half_n);
  return std::min(1.0, 2 * sum);
}

PairedStatistic compare(const std::vector<double>& diff, std::size_t resamples, std::uint64_t seed) {
  PairedStatistic s;
  const std::size_t n = diff.size();
  for (double d : diff) {
    s.mean += d;
    s.wins += d > 0;
    s.losses += d < 0;
  }
  s.mean /= double(n);
  s.sign_p = sign_test(s.wins, s.losses);
  std::vector<double> means(std::max<std::size_t>(1, resamples));
  detail::SplitMix64 r(seed);
  for (double& m : means) {
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += diff[std::size_t(r.uniform() * double(n)) % n];
    m = sum / double(n);
  }
  std::sort(means.begin(), means.end());
  auto at = [&](double q) { return means[std::min(means.size() - 1, std::size_t(q * double(means.size() - 1) + 0.5))]; };
  s.low = at(0.025);
  s.high = at(0.975);
  return s;
}

}  // namespace

Result<PairedComparison> paired_comparison(std::span<const RetrievalScores> a, std::span<const RetrievalScores> b,
                                           std::size_t resamples, std::uint64_t seed) {
  if (a.size() != b.size() || a.empty())
    return Status(ErrorCode::invalid_argument, "paired_comparison: needs the same, non-zero number of queries on both sides");
  PairedComparison out;
  out.queries = a.size();
  std::vector<double> d(a.size());
  auto one = [&](double RetrievalScores::*field, PairedStatistic& to) {
    for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i].*field - b[i].*field;
    to = compare(d, resamples, seed);  // the same resamplings for every statistic
  };
  one(&RetrievalScores::nearest_neighbor, out.nearest_neighbor);
  one(&RetrievalScores::first_tier, out.first_tier);
  one(&RetrievalScores::second_tier, out.second_tier);
  one(&RetrievalScores::e_measure, out.e_measure);
  one(&RetrievalScores::dcg, out.dcg);
  return out;
}

std::vector<EvaluationComparison> compare_rows(const std::vector<EvaluationRow>& rows,
                                               const std::vector<EvaluationRow>& plain_rows, std::size_t resamples) {
  std::vector<EvaluationComparison> out;
  for (const EvaluationRow& d : rows) {
    if (d.method != Selection::distinction) continue;
    const std::string tail = " K=" + std::to_string(d.k) + " " + protocol_name(d.protocol);
    for (const EvaluationRow& x : plain_rows) {
      if (x.k != d.k || x.protocol != d.protocol) continue;
      Result<PairedComparison> c = paired_comparison(d.per_query, x.per_query, resamples, 1);
      if (c.ok()) out.push_back({"distinction - distinction --plain" + tail, *c});
    }
    for (const EvaluationRow& x : rows) {
      if (x.method == Selection::distinction || x.k != d.k || x.protocol != d.protocol) continue;
      Result<PairedComparison> c = paired_comparison(d.per_query, x.per_query, resamples, 1);
      if (c.ok()) out.push_back({"distinction - " + std::string(selection_name(x.method)) + tail, *c});
    }
  }
  return out;
}

}  // namespace distinct
