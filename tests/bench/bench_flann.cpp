// Choosing the FLANN index (issue 4, ../shared/reference/libraries.md: "kd-tree recall
// collapses on hard 512-dim data; measure recall against exact search on real descriptors").
// For each scale of a store's descriptors: exact k nearest neighbours of sampled queries by
// brute force (sgemm), then for each FLANN configuration its build time, query time and
// recall (fraction of the exact k neighbours it returns), and how many distinct meshes the
// exact k neighbours cover (what an approximate distinction gets to rank).
//   ./build/tests/bench_flann DB [QUERIES=1000] [K=256] [SCALES=0,1,2,3] [ONLY]
// ONLY: run only the configurations whose name holds that text (e.g. "branching=64").
#include <cblas.h>
#include <flann/flann.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "bench_util.h"
#include "distinct/store.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Scale {
  std::vector<float> data;         // rows x dim
  std::vector<std::int64_t> mesh;  // mesh id per row
  std::size_t dim = 0;
};

// One scale's descriptors through the library's bulk read (rows grouped by mesh).
Scale load(distinct::Database& db, const std::vector<double>& scales, int scale) {
  Scale s;
  if (scale < 0 || std::size_t(scale) >= scales.size()) return s;
  distinct::Result<distinct::ScaleDescriptors> d = db.scale_descriptors(scales[std::size_t(scale)]);
  if (!d.ok()) {
    std::fprintf(stderr, "bench_flann: %s\n", d.status().to_string().c_str());
    return s;
  }
  s.dim = d->dimension;
  s.data = std::move(d->values);
  s.mesh.resize(d->region_ids.size());
  for (std::size_t row = 0; row < s.mesh.size(); ++row) s.mesh[row] = d->mesh_ids[row / d->points];
  return s;
}

struct Config {
  std::string name;
  flann::IndexParams params;
  std::vector<int> checks;
};

}  // namespace

static int run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_flann DB [QUERIES=1000] [K=256] [SCALES=0,1,2,3]\n");
    return 2;
  }
  const std::size_t nq = argc > 2 ? std::stoul(argv[2]) : 1000, k = argc > 3 ? std::stoul(argv[3]) : 256;
  std::vector<int> scales;
  for (const char* p = argc > 4 ? argv[4] : "0,1,2,3"; *p;) {
    scales.push_back(std::atoi(p));
    while (*p && *p != ',') ++p;
    if (*p == ',') ++p;
  }
  const std::unique_ptr<distinct::Database> opened = bench::open_read_only(argv[1]);
  if (!opened) return 1;
  distinct::Database& db = *opened;
  const std::vector<double> scale_values = bench::scale_values(db);
  std::vector<Config> configs = {
      {"kdtree trees=4", flann::KDTreeIndexParams(4), {256, 1024, 4096}},
      {"kdtree trees=8", flann::KDTreeIndexParams(8), {256, 1024, 4096}},
      {"kmeans branching=16 iter=5", flann::KMeansIndexParams(16, 5), {256, 1024, 4096}},
      {"kmeans branching=32 iter=5", flann::KMeansIndexParams(32, 5), {256, 1024, 4096}},
      {"kmeans branching=64 iter=5", flann::KMeansIndexParams(64, 5), {256, 1024, 4096}},
      // The stored index's centres (AnnParams: reproducible, seeded; random centres are not).
      {"kmeans branching=64 iter=5 kmeans++", flann::KMeansIndexParams(64, 5, flann::FLANN_CENTERS_KMEANSPP), {256, 1024, 4096}},
      {"hierarchical branching=32 trees=4", flann::HierarchicalClusteringIndexParams(32, flann::FLANN_CENTERS_RANDOM, 4, 100),
       {256, 1024, 4096}},
  };
  if (argc > 5)
    std::erase_if(configs, [&](const Config& c) { return std::string(c.name).find(argv[5]) == std::string::npos; });
  std::printf("%-34s %5s %7s %9s %12s %8s\n", "index", "scale", "checks", "build s", "query ms", "recall");
  for (int scale : scales) {
    Scale s = load(db, scale_values, scale);
    const std::size_t n = s.mesh.size(), d = s.dim;
    if (n == 0) continue;
    // Queries: every (n / nq)-th row.
    std::vector<std::size_t> qi;
    for (std::size_t i = 0; i < nq && i * (n / nq) < n; ++i) qi.push_back(i * (n / nq));
    std::vector<float> q(qi.size() * d);
    for (std::size_t i = 0; i < qi.size(); ++i) std::memcpy(&q[i * d], &s.data[qi[i] * d], d * sizeof(float));
    // Exact: |q|^2 + |x|^2 - 2 q.x, top k per query.
    std::vector<float> xn(n);
    for (std::size_t j = 0; j < n; ++j) {
      double a = 0;
      for (std::size_t t = 0; t < d; ++t) a += double(s.data[j * d + t]) * s.data[j * d + t];
      xn[j] = float(a);
    }
    const auto t_exact = Clock::now();
    std::vector<std::vector<std::size_t>> truth(qi.size());
    std::vector<float> g(std::size_t(256) * n);
    double mesh_cover = 0;
    for (std::size_t b = 0; b < qi.size(); b += 256) {
      const std::size_t rows = std::min<std::size_t>(256, qi.size() - b);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(rows), int(n), int(d), 1.0f, &q[b * d], int(d), s.data.data(),
                  int(d), 0.0f, g.data(), int(n));
      for (std::size_t r = 0; r < rows; ++r) {
        std::vector<std::pair<float, std::size_t>> all(n);
        for (std::size_t j = 0; j < n; ++j) all[j] = {xn[j] - 2 * g[r * n + j], j};
        std::partial_sort(all.begin(), all.begin() + std::ptrdiff_t(k), all.end());
        std::set<std::int64_t> meshes;
        for (std::size_t t = 0; t < k; ++t) {
          truth[b + r].push_back(all[t].second);
          meshes.insert(s.mesh[all[t].second]);
        }
        mesh_cover += double(meshes.size());
      }
    }
    std::printf("%-34s %5d %7s %9s %12.3f %8s   (%zu descriptors; exact %zu-NN cover %.1f meshes on average)\n",
                "exact (sgemm)", scale, "-", "-", 1e3 * since(t_exact) / double(qi.size()), "1.000", n, k,
                mesh_cover / double(qi.size()));
    flann::Matrix<float> dataset(s.data.data(), n, d);
    for (const Config& c : configs) {
      const auto t_build = Clock::now();
      flann::Index<flann::L2<float>> index(dataset, c.params);
      index.buildIndex();
      const double build = since(t_build);
      for (int checks : c.checks) {
        flann::Matrix<float> queries(q.data(), qi.size(), d);
        std::vector<std::size_t> ids(qi.size() * k);
        std::vector<float> dists(qi.size() * k);
        flann::Matrix<std::size_t> mi(ids.data(), qi.size(), k);
        flann::Matrix<float> md(dists.data(), qi.size(), k);
        flann::SearchParams sp(checks);
        const auto t_q = Clock::now();
        index.knnSearch(queries, mi, md, k, sp);
        const double per = 1e3 * since(t_q) / double(qi.size());
        std::size_t hit = 0;
        for (std::size_t i = 0; i < qi.size(); ++i) {
          std::set<std::size_t> want(truth[i].begin(), truth[i].end());
          for (std::size_t t = 0; t < k; ++t) hit += want.count(ids[i * k + t]);
        }
        std::printf("%-34s %5d %7d %9.2f %12.3f %8.3f\n", c.name.c_str(), scale, checks, build, per,
                    double(hit) / double(qi.size() * k));
        std::fflush(stdout);
      }
    }
  }
  return 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
