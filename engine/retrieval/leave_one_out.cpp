// The leave-one-out evaluation of retrieval over a corpus in memory (paper Sec. 5, Table I,
// Figs. 11-12, Table II; statistics ../shared/reference/psb-metrics.md; matching
// ../shared/reference/matching.md). Each classified mesh whose class has another member is a
// query against all the others:
//
//  * each target is represented by the regions Retriever::select() picks by the method's score;
//  * K = 1: distance = min over the query's descriptors of one scale and the target's
//    selected ones. That minimum over the query's descriptors is exactly the stored profile
//    entry (target region, query mesh), so K = 1 needs no descriptor arithmetic at all;
//  * K >= 2: correspondence costs by matrix products of the query's descriptors with the
//    selected ones (all scales), then best_match() per target (RegionMatcher);
//  * strict protocol: a target region's distinction as if the query were not in the
//    database, from the stored profile in O(class size) (distinction/strict.h);
//  * rows "centroid" (the global HSD), "oracle" (the query's own most distinctive descriptor,
//    its class known) and "predicted" (its descriptors of highest predicted distinction),
//    and the fusion of the others with centroid and predicted (fusion.cpp);
//  * reverse evidence (a research setting, research/HISTORY.md): the query's place in each target
//    region's own ranked list, weighted by the region's (strict) distinction.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

#include "retrieval/retriever.h"
#include "util/blas.h"
#include "util/clock.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct::detail {

namespace {

constexpr float kInfF = std::numeric_limits<float>::infinity();

// Ranks every other mesh by d (ties by index) and scores the list for query q.
void score_query(const RetrievalCorpus& c, std::size_t q, const std::vector<float>& d, RetrievalScores& out,
                 std::array<double, kRecallLevels>& pr) {
  const std::vector<std::uint32_t> ranks = relevant_ranks(d, q, c.labels);
  const std::size_t C = c.class_size[std::size_t(c.labels[q])] - 1;
  out = score_relevant_ranks(ranks, c.n - 1, C);
  pr = interpolated_precision(ranks, C);
}

// The mean of rows of the same (method, K, protocol) under several seeds: per query and
// overall, with the standard deviation of the overall means.
EvaluationRow average_rows(std::vector<EvaluationRow>& each) {
  EvaluationRow row = each.front();
  const double k = double(each.size());
  auto fields = {&RetrievalScores::nearest_neighbor, &RetrievalScores::first_tier, &RetrievalScores::second_tier,
                 &RetrievalScores::e_measure, &RetrievalScores::dcg};
  for (std::size_t qi = 0; qi < row.per_query.size(); ++qi)
    for (auto f : fields) {
      double sum = 0;
      for (const EvaluationRow& r : each) sum += r.per_query[qi].*f;
      row.per_query[qi].*f = sum / k;
    }
  row.mean = mean_scores(row.per_query);
  for (auto f : fields) {
    double ss = 0;
    for (const EvaluationRow& r : each) ss += (r.mean.*f - row.mean.*f) * (r.mean.*f - row.mean.*f);
    row.seed_sd.*f = each.size() > 1 ? std::sqrt(ss / (k - 1)) : 0.0;
  }
  for (std::size_t l = 0; l < kRecallLevels; ++l) {
    double sum = 0;
    for (const EvaluationRow& r : each) sum += r.precision[l];
    row.precision[l] = sum / k;
  }
  row.unmatched = row.fallback = 0;
  for (const EvaluationRow& r : each) {  // per seed, on average
    row.unmatched += r.unmatched;
    row.fallback += r.fallback;
  }
  row.unmatched /= each.size();
  row.fallback /= each.size();
  row.seeds = each.size();  // (keep_distances: the first seed's, copied with the row)
  return row;
}

}  // namespace

EvaluationNeeds evaluation_needs(const EvaluationOptions& o) {
  EvaluationNeeds w;
  bool distinction = false, strict = false;
  for (std::size_t k : o.ks) w.k2 |= k > 1;
  for (Protocol p : o.protocols) strict |= p == Protocol::strict;
  w.centroid = o.settings.research.centroid_weight > 0;
  w.predicted = o.settings.research.predicted_weight > 0;
  for (Selection m : o.methods) {
    distinction |= m == Selection::distinction;
    w.likelihood |= m == Selection::likelihood;
    w.saliency |= m == Selection::saliency;
    w.centroid |= m == Selection::centroid;
    w.predicted |= m == Selection::predicted;
  }
  w.strict_distinction = distinction && strict;
  w.descriptors = w.k2 || w.likelihood || o.settings.research.sqrt_descriptors;
  return w;
}

void prepare_retriever(const RetrievalCorpus& c, Retriever& R, const EvaluationOptions& o,
                       const std::vector<std::vector<float>>& raw) {
  const EvaluationNeeds w = evaluation_needs(o);
  std::vector<std::size_t> all_scales(c.S), k1_scales{c.scale_of(o.settings.research.k1_scale)};
  std::iota(all_scales.begin(), all_scales.end(), 0);
  if (w.strict_distinction) R.need_strict(w.k2 || o.settings.research.reverse_weight > 0 ? all_scales : k1_scales);
  if (w.likelihood) R.need_likelihood(w.k2 ? all_scales : k1_scales, &raw);
  if (w.k2 || o.settings.research.sqrt_descriptors) R.need_norms();
  if (o.settings.research.calibrate) R.need_calibration(w.k2 ? all_scales : k1_scales);
  if (o.settings.research.reverse_weight > 0) R.need_places();
}

void evaluate_corpus(const RetrievalCorpus& c, Retriever& R, const EvaluationOptions& o, const EvaluationInputs& in,
                     EvaluationReport& rep) {
  SingleThreadedBlas blas_guard;
  auto progress = [&](const std::string& stage, std::size_t done, std::size_t total) {
    if (in.progress) in.progress(stage, done, total);
  };
  std::vector<std::size_t> queries;
  for (std::size_t q = 0; q < c.n; ++q) {
    if (c.class_size[std::size_t(c.labels[q])] >= 2) queries.push_back(q);
    else ++rep.skipped;
  }
  rep.queries = queries.size();
  if (queries.empty()) fail(ErrorCode::invalid_argument, "no class has two members: nothing to evaluate");
  // Table II: the oracle's scale per query.
  rep.oracle_scale_counts.assign(c.S, 0);
  std::vector<std::pair<std::size_t, std::size_t>> oracle(c.n, {SIZE_MAX, SIZE_MAX});  // (scale, point)
  for (std::size_t q : queries) {
    double best = -1;
    for (std::size_t s = 0; s < c.S; ++s)
      for (std::size_t p = 0; p < c.P; ++p) {
        const double v = c.score[s][q * c.P + p];
        if (!std::isnan(v) && v > best) {
          best = v;
          oracle[q] = {s, p};
        }
      }
    if (oracle[q].first != SIZE_MAX) ++rep.oracle_scale_counts[oracle[q].first];
  }
  const unsigned threads = std::max(1u, o.settings.threads);
  std::vector<SelectionScratch> scratch(threads);
  std::vector<TargetPoints> target_buffers(threads);
  const EvaluationNeeds needs = evaluation_needs(o);
  if (needs.centroid && (!in.centroid || in.centroid->size() != c.n * c.n))
    fail(ErrorCode::internal, "evaluation: the centroid distances were not given");
  const std::vector<float> no_centroid;
  const std::vector<float>& centroid = needs.centroid ? *in.centroid : no_centroid;
  // The predicted part (its row, and the fusion of every other row) depends on the query
  // alone: computed once per query here, not once per row and seed.
  std::vector<float> predicted;
  if (needs.predicted) {
    predicted.assign(c.n * c.n, 0.0f);
    detail::parallel_for(queries.size(), threads, 1, [&](std::size_t b, std::size_t e, unsigned) {
      std::vector<float> d, tmp;
      for (std::size_t qi = b; qi < e; ++qi) {
        std::vector<const float*> rows;
        for (std::size_t s = 0; s < c.S; ++s) rows.push_back(c.prof[s].data() + queries[qi] * c.P * c.n);
        predicted_from_rows(rows, c.P, c.labels, queries[qi], o.settings, d, tmp);
        std::copy(d.begin(), d.end(), predicted.begin() + std::ptrdiff_t(queries[qi] * c.n));
      }
    });
  }
  for (std::size_t qi = 0; qi < queries.size(); ++qi) rep.query_index.push_back(queries[qi]);
  // One leave-one-out pass of (method, K, protocol) under the retriever's seed.
  auto run_row = [&](Selection method, std::size_t K, Protocol protocol, const std::string& stage) {
    EvaluationRow row;
    row.method = method;
    row.k = K;
    row.protocol = protocol;
    std::vector<RetrievalScores> per(queries.size());
    std::vector<std::array<double, kRecallLevels>> prs(queries.size());
    if (o.keep_distances) row.distances.assign(c.n * c.n, 0.0f);
    std::atomic<std::size_t> done{0}, unmatched{0}, fell{0};
    // Matching by descriptors: every target's selection is the same for all queries except
    // under the strict protocol's distinction (the query is left out of its scores), so
    // one matcher (and FLANN index) serves the whole row; otherwise one per query.
    const bool by_descriptors = method != Selection::centroid && method != Selection::oracle && method != Selection::predicted &&
                                (K > 1 || o.settings.research.sqrt_descriptors);
    const bool per_query = method == Selection::distinction && protocol == Protocol::strict;
    // Reverse evidence weighs a target's regions by distinction or random scores; the other
    // rows carry no score in [0, 1] and are left as they are.
    const bool reversed = o.settings.research.reverse_weight > 0 && (method == Selection::distinction || method == Selection::random);
    std::optional<RegionMatcher> shared;
    if (by_descriptors && !per_query) {
      std::vector<std::vector<std::uint32_t>> sel(c.n);
      for (std::size_t t = 0; t < c.n; ++t) sel[t] = R.select(t, method, K, protocol, SIZE_MAX, scratch[0]);
      TargetPoints T;
      R.targets(sel, K, T);
      shared = build_matcher(std::move(T), R.matcher_options(K));
    }
    detail::parallel_for(queries.size(), threads, 1, [&](std::size_t b, std::size_t e, unsigned wi) {
      SelectionScratch& w = scratch[wi];
      std::vector<float> d, tmp, evidence;
      std::vector<std::vector<std::uint32_t>> sel(c.n);
      std::vector<MatchPoint> qpoints;
      TargetPoints& buffers = target_buffers[wi];  // reused from query to query (per_query)
      for (std::size_t qi = b; qi < e; ++qi) {
        const std::size_t q = queries[qi];
        if (method == Selection::centroid) {
          d.assign(centroid.begin() + std::ptrdiff_t(q * c.n), centroid.begin() + std::ptrdiff_t((q + 1) * c.n));
        } else if (method == Selection::oracle) {
          const auto [s, p] = oracle[q];
          d.assign(c.n, kInfF);
          if (s != SIZE_MAX) {
            const float* row_p = c.prof[s].data() + (q * c.P + p) * c.n;
            d.assign(row_p, row_p + c.n);
          }
        } else if (method == Selection::predicted) {
          d.assign(predicted.begin() + std::ptrdiff_t(q * c.n), predicted.begin() + std::ptrdiff_t((q + 1) * c.n));
        } else if (!by_descriptors) {
          R.k1_from_profiles(q, method, protocol, d, w);
        } else {
          std::optional<RegionMatcher> own;
          if (per_query) {
            for (std::size_t t = 0; t < c.n; ++t) {
              if (t == q) {
                sel[t].clear();
              } else {
                sel[t] = R.select(t, method, K, protocol, q, w);
              }
            }
            R.targets(sel, K, buffers);
            own = build_matcher(std::move(buffers), R.matcher_options(K));
          }
          const RegionMatcher& matcher = own ? *own : *shared;
          MatchStats stats;
          if (Status st = matcher.match(R.corpus_query(q, qpoints), K, d, nullptr, q, 1, &stats); !st.ok())
            fail(st.code(), st.message());
          unmatched += stats.unmatched + stats.fallback;
          fell += stats.fallback;
          if (own) buffers = own->release();
        }
        if ((o.settings.research.centroid_weight > 0 || o.settings.research.predicted_weight > 0) && method != Selection::centroid &&
            method != Selection::predicted && method != Selection::oracle) {
          std::vector<FusionPart> parts;
          if (o.settings.research.centroid_weight > 0) parts.push_back({centroid.data() + q * c.n, o.settings.research.centroid_weight});
          if (o.settings.research.predicted_weight > 0) parts.push_back({predicted.data() + q * c.n, o.settings.research.predicted_weight});
          fuse(d, q, parts, tmp);
        }
        if (reversed) {
          R.reverse_evidence(q, method, protocol, evidence, w);
          const double med = median_except(evidence.data(), c.n, q, tmp);
          for (std::size_t t = 0; t < c.n; ++t)
            if (std::isfinite(d[t])) d[t] = float(d[t] / (1.0 + o.settings.research.reverse_weight * evidence[t] / med));
        }
        score_query(c, q, d, per[qi], prs[qi]);
        if (o.keep_distances) {
          d[q] = 0;
          std::copy(d.begin(), d.end(), row.distances.begin() + std::ptrdiff_t(q * c.n));
        }
        if (wi == 0) progress(stage, done.load() + 1, queries.size());
        ++done;
      }
    });
    row.mean = mean_scores(per);
    row.per_query = std::move(per);
    for (std::size_t qi = 0; qi < queries.size(); ++qi)
      for (std::size_t k = 0; k < kRecallLevels; ++k) row.precision[k] += prs[qi][k];
    for (double& v : row.precision) v /= double(queries.size());
    row.unmatched = unmatched.load();
    row.fallback = fell.load();
    progress(stage, queries.size(), queries.size());
    return row;
  };
  for (Selection method : o.methods)
    for (std::size_t K : o.ks) {
      if ((method == Selection::centroid || method == Selection::oracle || method == Selection::predicted) && K != 1) continue;
      // Only distinction depends on the protocol; the others are computed once and reported
      // under each protocol asked for.
      const bool per_protocol = method == Selection::distinction;
      std::vector<EvaluationRow> made;
      for (Protocol protocol : o.protocols) {
        if (!per_protocol && !made.empty()) {
          EvaluationRow copy = made.front();
          copy.protocol = protocol;
          made.push_back(std::move(copy));
          continue;
        }
        const auto tr = Clock::now();
        const std::string stage = std::string(selection_name(method)) + " K=" + std::to_string(K) + " " + protocol_name(protocol);
        EvaluationRow row;
        if (method == Selection::random && o.seeds > 1) {
          // Every seed's row; the mean per query and overall, the spread of the row means.
          std::vector<EvaluationRow> each;
          for (std::size_t k = 0; k < o.seeds; ++k) {
            R.set_seed(o.settings.seed + k);
            each.push_back(run_row(method, K, protocol, stage + " seed " + std::to_string(o.settings.seed + k)));
          }
          R.set_seed(o.settings.seed);
          row = average_rows(each);
        } else {
          row = run_row(method, K, protocol, stage);
        }
        row.seconds = seconds_since(tr);
        made.push_back(std::move(row));
      }
      for (EvaluationRow& r : made) rep.rows.push_back(std::move(r));
    }
}

}  // namespace distinct::detail
