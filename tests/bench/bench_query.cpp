// Speed of one retrieval query (paper Sec. 5: 1.2 s per multi-point query, 3 ms for a global
// descriptor) against a store, stored meshes as queries (each left out of the targets).
//
// For K = 3 and K = 1 and each candidate search (exhaustive, flann), the targets are prepared
// once (Database::prepare_retrieval: selection, selected descriptors, FLANN index; read from
// the stored target set when there is a valid one, migrations/0008_target_sets.sql) and then
// every query is timed through Database::retrieve: reading the query's descriptors and
// regions, matching, ranking. Prints the median and 95th percentile per query, the flann /
// exhaustive ratio of medians in the same run, and the preparation time; then the whole cold
// call as one `distinct query` makes it (prepare + query) for a few meshes.
//
//   bench_query DB [--queries N] [--classification C] [--threads T] [--neighbors K] [--checks C] [--index kmeans|kdtree]
//   [--plain]  (the paper's matching; without it the default every command ranks with: calibrated
//              distances fused with the centroid and the query's predicted descriptors)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "bench_util.h"
#include "distinct/store.h"

using namespace distinct;

namespace {
double p95(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(0.95 * double(v.size())))];
}
double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

static int run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DB [--queries N] [--classification C] [--threads T] [--neighbors K] [--checks C] [--index kmeans|kdtree] [--plain]\n", argv[0]);
    return 2;
  }
  std::size_t queries = 40;
  RetrievalQuery base;
  for (int i = 2; i < argc; ++i)
    if (!std::strcmp(argv[i], "--plain")) base.settings = RetrievalSettings::plain();
  for (int i = 2; i < argc; i += 2) {
    if (!std::strcmp(argv[i], "--plain")) {
      --i;  // a flag: no value
      continue;
    }
    if (i + 1 >= argc) break;
    if (!std::strcmp(argv[i], "--queries")) queries = std::size_t(std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--classification")) base.classification = argv[i + 1];
    else if (!std::strcmp(argv[i], "--threads")) base.settings.threads = unsigned(std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--neighbors")) base.settings.research.neighbors = std::size_t(std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--checks")) base.settings.research.checks = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--index")) base.settings.research.index.kind = std::strcmp(argv[i + 1], "kdtree") ? AnnParams::Kind::kmeans : AnnParams::Kind::kdtree;
  }
  auto db = bench::open_read_only(argv[1]);
  if (!db) return 1;
  const std::vector<MeshRow> meshes = db->meshes().value();
  std::vector<std::string> names;
  for (std::size_t i = 0; i < queries; ++i) names.push_back(meshes[(i * meshes.size()) / queries].name);
  std::printf("%zu queries, %u threads per query\n", queries, base.settings.threads);
  for (std::size_t k : {std::size_t(3), std::size_t(1)}) {
    double exhaustive_median = 0;
    for (CandidateSearch search : {CandidateSearch::exhaustive, CandidateSearch::flann}) {
      RetrievalQuery q = base;
      q.k = k;
      q.settings.search = search;
      const auto t0 = std::chrono::steady_clock::now();
      Result<PreparedRetrieval> prepared = db->prepare_retrieval(q);
      const double prep = since(t0);
      if (!prepared.ok()) {
        std::fprintf(stderr, "prepare: %s\n", prepared.status().to_string().c_str());
        return 1;
      }
      std::vector<double> call;
      for (const std::string& name : names) {
        const auto t1 = std::chrono::steady_clock::now();
        Result<RetrievalReport> r = db->retrieve(name, *prepared);
        call.push_back(since(t1));
        if (!r.ok()) {
          std::fprintf(stderr, "%s: %s\n", name.c_str(), r.status().to_string().c_str());
          return 1;
        }
      }
      const double med = bench::median(call);
      if (search == CandidateSearch::exhaustive) exhaustive_median = med;
      std::printf("K=%zu %-10s against %zu meshes (%zu regions): per query median %.1f ms, p95 %.1f ms (%.2fx exhaustive); prepared in %.2f s (%s)\n",
                  k, candidate_search_name(search), prepared->targets() - 1, prepared->target_regions(), 1000 * med,
                  1000 * p95(call), med / exhaustive_median, prep, prepared->from_target_set() ? "from the stored target set" : "selected afresh");
    }
  }
  std::vector<double> cold;
  RetrievalQuery q = base;
  const bool stored = db->prepare_retrieval(q).value().from_target_set();
  for (std::size_t i = 0; i < std::min<std::size_t>(5, names.size()); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!db->retrieve(names[i], q).ok()) return 1;
    cold.push_back(since(t0));
  }
  std::printf("whole call (prepare + query, as one `distinct query`), K=3 exhaustive: median %.0f ms over %zu (%s)\n",
              1000 * bench::median(cold), cold.size(),
              stored ? "targets from the stored target set" : "targets selected afresh: no target set stored yet, which a writable query makes");
  return 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
