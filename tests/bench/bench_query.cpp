// Speed of one retrieval query (paper Sec. 5: 1.2 s per multi-point query, 3 ms for a global
// descriptor): `distinct query DB --mesh NAME` through Database::retrieve for a spread of
// the store's meshes, K = 3 and K = 1. Prints the median and 95th percentile of the
// matching time (descriptor products, candidate lists, priority search, ranking) and of the
// whole call as a user's `distinct query` makes it (reading scores, regions and the selected
// descriptors from the store first).
//
//   bench_query DB [--queries N] [--classification C]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "bench_util.h"
#include "distinct/store.h"

using namespace distinct;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DB [--queries N] [--classification C]\n", argv[0]);
    return 2;
  }
  std::size_t queries = 40;
  std::string classification;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--queries")) queries = std::size_t(std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--classification")) classification = argv[i + 1];
  }
  auto db = bench::open_read_only(argv[1]);
  if (!db) return 1;
  const std::vector<MeshRow> meshes = db->meshes().value();
  for (std::size_t k : {std::size_t(3), std::size_t(1)}) {
    std::vector<double> match, call;
    RetrievalQuery q;
    q.classification = classification;
    q.k = k;
    for (std::size_t i = 0; i < queries; ++i) {
      const std::string& name = meshes[(i * meshes.size()) / queries].name;
      const auto t0 = std::chrono::steady_clock::now();
      Result<RetrievalReport> r = db->retrieve(name, q);
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!r.ok()) {
        std::fprintf(stderr, "%s: %s\n", name.c_str(), r.status().to_string().c_str());
        return 1;
      }
      match.push_back(r->seconds);
      call.push_back(secs);
    }
    auto p95 = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[std::min(v.size() - 1, std::size_t(0.95 * double(v.size())))];
    };
    std::printf("K=%zu, %zu queries against %zu meshes: matching median %.1f ms, p95 %.1f ms; whole call median %.1f ms, p95 %.1f ms\n",
                k, queries, meshes.size() - 1, 1000 * bench::median(match), 1000 * p95(match), 1000 * bench::median(call),
                1000 * p95(call));
  }
  return 0;
}
