// FLANN against faiss for the approximate mode (issue 41 item 3; docs/scale.md "Which index
// library"; Muja & Lowe 2014, Malkov & Yashunin 2018 (HNSW), Jegou et al. 2011 (IVF-PQ)).
// On one scale of a store's descriptors, for sampled queries: the exact k nearest
// descriptors (sgemm) and the exact distinction of each query's region (its full profile row,
// distinction/profiles.cpp); then for each index its build time, serialized size, query time
// on one core, recall@k, and the agreement of the approximate distinction its k neighbours
// give (neighbor_distinctions, as `recompute --approx` scores) with the exact one (query time:
// the median of three searches of all the queries): mean
// absolute difference and Spearman correlation over the queries, and, paired over the queries
// against FLANN at its default (1024 checks), the mean difference of the per-query absolute
// error with its 95% bootstrap interval (2,000 resamplings of the queries, seeded).
//   ./build/tests/bench_ann DB CLASSIFICATION [QUERIES=1000] [K=256] [SCALE_INDEX=0] [ONLY]
// ONLY: run only the indexes whose names hold one of these comma-separated texts.
#include <cblas.h>
#include <faiss/IndexFlat.h>
#include <faiss/IndexHNSW.h>
#include <faiss/IndexIVFPQ.h>
#include <faiss/IndexRefine.h>
#include <faiss/impl/io.h>
#include <faiss/index_io.h>
#include <flann/flann.hpp>
#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "bench_util.h"
#include "distinct/distinction.h"
#include "distinct/store.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Spearman's rank correlation (average ranks for ties) of two equal-length series.
double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  auto ranks = [](const std::vector<double>& v) {
    std::vector<std::size_t> o(v.size());
    std::iota(o.begin(), o.end(), std::size_t(0));
    std::sort(o.begin(), o.end(), [&](std::size_t x, std::size_t y) { return v[x] < v[y]; });
    std::vector<double> r(v.size());
    for (std::size_t i = 0; i < o.size();) {
      std::size_t j = i;
      while (j + 1 < o.size() && v[o[j + 1]] == v[o[i]]) ++j;
      for (std::size_t t = i; t <= j; ++t) r[o[t]] = 0.5 * double(i + j);
      i = j + 1;
    }
    return r;
  };
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  const double n = double(a.size()), ma = std::accumulate(ra.begin(), ra.end(), 0.0) / n,
               mb = std::accumulate(rb.begin(), rb.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// The mean of x and its 95% percentile bootstrap interval (2,000 resamplings, seeded).
std::array<double, 3> bootstrap_mean(const std::vector<double>& x) {
  const std::size_t n = x.size();
  std::mt19937_64 rng(20071);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  std::vector<double> means(2000);
  for (double& mean : means) {
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += x[pick(rng)];
    mean = sum / double(n);
  }
  std::sort(means.begin(), means.end());
  return {std::accumulate(x.begin(), x.end(), 0.0) / double(n), means[49], means[1949]};
}

// An index under test: build(data) then search(queries, k, setting) -> row ids (k per query).
struct Library {
  std::string name;
  std::vector<int> settings;  // FLANN checks / HNSW efSearch / IVF nprobe
  std::function<double(const std::vector<float>&, std::size_t n, std::size_t d)> build;  // returns serialized bytes
  std::function<void(const std::vector<float>&, std::size_t nq, std::size_t k, int setting, std::vector<std::int64_t>&)> search;
};

static int run(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_ann DB CLASSIFICATION [QUERIES=1000] [K=256] [SCALE_INDEX=0] [ONLY]\n");
    return 2;
  }
  const std::size_t nq_want = argc > 3 ? std::stoul(argv[3]) : 1000, k = argc > 4 ? std::stoul(argv[4]) : 256;
  const std::size_t scale_index = argc > 5 ? std::stoul(argv[5]) : 0;
  const std::unique_ptr<distinct::Database> opened = bench::open_read_only(argv[1]);
  if (!opened) return 1;
  distinct::Database& db = *opened;
  const std::vector<double> scale_values = bench::scale_values(db);
  if (scale_index >= scale_values.size()) {
    std::fprintf(stderr, "bench_ann: the store has %zu scales\n", scale_values.size());
    return 2;
  }
  distinct::ScaleDescriptors sd = db.scale_descriptors(scale_values[scale_index]).value();
  const std::size_t d = sd.dimension, P = sd.points, m = sd.mesh_ids.size(), n = m * P;
  // Dense labels from the classification.
  std::map<std::int64_t, int> label_of;
  std::map<std::string, int> class_id;
  const distinct::QueryResult cls =
      db.query("SELECT mesh_id, class FROM mesh_classes WHERE classification = ?", {}, {std::string(argv[2])}).value();
  for (const auto& row : cls.rows) label_of[std::stoll(row[0].text)] = class_id.emplace(row[1].text, int(class_id.size())).first->second;
  std::vector<int> labels(m, -1);
  for (std::size_t l = 0; l < m; ++l)
    if (label_of.count(sd.mesh_ids[l])) labels[l] = label_of[sd.mesh_ids[l]];
  // Queries: every (n / nq)-th row.
  std::vector<std::size_t> qi;
  for (std::size_t i = 0; i < nq_want && i * (n / nq_want) < n; ++i) qi.push_back(i * (n / nq_want));
  const std::size_t nq = qi.size();
  std::vector<float> q(nq * d);
  for (std::size_t i = 0; i < nq; ++i) std::memcpy(&q[i * d], &sd.values[qi[i] * d], d * sizeof(float));
  std::vector<std::uint32_t> row_mesh(nq);
  for (std::size_t i = 0; i < nq; ++i) row_mesh[i] = std::uint32_t(qi[i] / P);
  // Exact: distinction from the full profile rows, and the k nearest rows.
  distinct::DescriptorSet all = sd.set();
  distinct::DescriptorSet qs;
  qs.data = q;
  qs.dimension = d;
  for (std::size_t i = 0; i <= nq; ++i) qs.mesh_offsets.push_back(i);
  std::vector<float> prof(nq * m);
  distinct::ProfileOptions po;
  const auto t_exact = Clock::now();
  if (distinct::Status s = distinct::distance_profiles(qs, all, prof, po); !s.ok()) throw std::runtime_error(s.message());
  const std::vector<double> exact =
      distinct::distinctions(prof, m, row_mesh, labels, distinct::Measure::dcg, 2).value();
  std::vector<float> xn(n);
  for (std::size_t j = 0; j < n; ++j) {
    double a = 0;
    for (std::size_t t = 0; t < d; ++t) a += double(sd.values[j * d + t]) * sd.values[j * d + t];
    xn[j] = float(a);
  }
  std::vector<std::vector<std::int64_t>> truth(nq);
  std::vector<float> g(std::size_t(64) * n);
  for (std::size_t b = 0; b < nq; b += 64) {
    const std::size_t rows = std::min<std::size_t>(64, nq - b);
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(rows), int(n), int(d), 1.0f, &q[b * d], int(d), sd.values.data(),
                int(d), 0.0f, g.data(), int(n));
    for (std::size_t r = 0; r < rows; ++r) {
      std::vector<std::pair<float, std::int64_t>> dist(n);
      for (std::size_t j = 0; j < n; ++j) dist[j] = {xn[j] - 2 * g[r * n + j], std::int64_t(j)};
      std::partial_sort(dist.begin(), dist.begin() + std::ptrdiff_t(k), dist.end());
      for (std::size_t t = 0; t < k; ++t) truth[b + r].push_back(dist[t].second);
    }
  }
  const double exact_seconds = since(t_exact);
  // Per query: |approximate - exact| (NaN where either is NaN).
  auto agreement = [&](const std::vector<std::int64_t>& ids, double& mad, double& rho, std::vector<double>& err) {
    std::vector<std::uint32_t> nm(nq * k);
    for (std::size_t i = 0; i < nq * k; ++i) nm[i] = ids[i] < 0 ? std::uint32_t(m) : std::uint32_t(std::size_t(ids[i]) / P);
    const std::vector<double> approx = distinct::neighbor_distinctions(nm, k, row_mesh, labels, distinct::Measure::dcg, 2).value();
    std::vector<double> a, b;
    mad = 0;
    err.assign(nq, std::nan(""));
    for (std::size_t i = 0; i < nq; ++i)
      if (!std::isnan(exact[i]) && !std::isnan(approx[i])) {
        a.push_back(exact[i]);
        b.push_back(approx[i]);
        err[i] = std::fabs(exact[i] - approx[i]);
        mad += err[i];
      }
    mad /= double(a.size());
    rho = spearman(a, b);
  };
  // The libraries. Each searches on one core (the recompute spreads queries over its threads).
  omp_set_num_threads(1);
  std::unique_ptr<flann::Index<flann::L2<float>>> fl;
  std::unique_ptr<faiss::Index> fi;
  std::unique_ptr<faiss::Index> quantizer, inner;
  std::vector<Library> libs;
  libs.push_back({"flann kmeans branching=64 kmeans++", {1024, 256, 4096},  // the reference first
                  [&](const std::vector<float>& x, std::size_t rows, std::size_t dim) {
                    flann::Matrix<float> dataset(const_cast<float*>(x.data()), rows, dim);
                    fl = std::make_unique<flann::Index<flann::L2<float>>>(dataset, flann::KMeansIndexParams(64, 5, flann::FLANN_CENTERS_KMEANSPP));
                    std::srand(1);
                    fl->buildIndex();
                    const std::string path = "/tmp/bench_ann_flann_" + std::to_string(::getpid());
                    fl->save(path);
                    FILE* f = std::fopen(path.c_str(), "rb");
                    std::fseek(f, 0, SEEK_END);
                    const double bytes = double(std::ftell(f));
                    std::fclose(f);
                    std::remove(path.c_str());
                    return bytes;
                  },
                  [&](const std::vector<float>& qq, std::size_t rows, std::size_t kk, int checks, std::vector<std::int64_t>& out) {
                    std::vector<std::size_t> ids(rows * kk);
                    std::vector<float> dists(rows * kk);
                    flann::Matrix<float> queries(const_cast<float*>(qq.data()), rows, d);
                    flann::Matrix<std::size_t> mi(ids.data(), rows, kk);
                    flann::Matrix<float> md(dists.data(), rows, kk);
                    fl->knnSearch(queries, mi, md, kk, flann::SearchParams(checks));
                    out.assign(ids.begin(), ids.end());
                  }});
  auto faiss_bytes = [&]() {
    faiss::VectorIOWriter w;
    faiss::write_index(fi.get(), &w);
    return double(w.data.size());
  };
  auto faiss_search = [&](const std::vector<float>& qq, std::size_t rows, std::size_t kk, std::vector<std::int64_t>& out) {
    std::vector<float> dist(rows * kk);
    std::vector<faiss::Index::idx_t> ids(rows * kk);
    fi->search(faiss::Index::idx_t(rows), qq.data(), faiss::Index::idx_t(kk), dist.data(), ids.data());
    out.assign(ids.begin(), ids.end());
  };
  libs.push_back({"faiss HNSW32 efConstruction=80", {256, 512, 1024},
                  [&](const std::vector<float>& x, std::size_t rows, std::size_t dim) {
                    omp_set_num_threads(2);  // the build on both cores (FLANN's builds on one)
                    auto h = std::make_unique<faiss::IndexHNSWFlat>(int(dim), 32);
                    h->hnsw.efConstruction = 80;
                    h->add(faiss::Index::idx_t(rows), x.data());
                    fi = std::move(h);
                    omp_set_num_threads(1);
                    return faiss_bytes();
                  },
                  [&](const std::vector<float>& qq, std::size_t rows, std::size_t kk, int ef, std::vector<std::int64_t>& out) {
                    static_cast<faiss::IndexHNSWFlat*>(fi.get())->hnsw.efSearch = ef;
                    faiss_search(qq, rows, kk, out);
                  }});
  libs.push_back({"faiss IVF-PQ64 + exact refine x4", {16, 64, 256},
                  [&](const std::vector<float>& x, std::size_t rows, std::size_t dim) {
                    omp_set_num_threads(2);
                    // ~4 sqrt(n) lists, each trained from at least 39 points (faiss's minimum).
                    const std::size_t nlist = std::max<std::size_t>(
                        1, std::min(std::max<std::size_t>(64, std::size_t(4 * std::sqrt(double(rows)))), rows / 39));
                    quantizer = std::make_unique<faiss::IndexFlatL2>(int(dim));
                    auto ivf = std::make_unique<faiss::IndexIVFPQ>(quantizer.get(), int(dim), nlist, 64, 8);
                    const std::size_t train = std::min(rows, nlist * 64);
                    std::vector<float> sample(train * dim);
                    for (std::size_t i = 0; i < train; ++i)
                      std::memcpy(&sample[i * dim], &x[(i * (rows / train)) * dim], dim * sizeof(float));
                    ivf->train(faiss::Index::idx_t(train), sample.data());
                    ivf->add(faiss::Index::idx_t(rows), x.data());
                    inner = std::move(ivf);
                    auto refine = std::make_unique<faiss::IndexRefineFlat>(inner.get(), x.data());
                    refine->k_factor = 4;
                    fi = std::move(refine);
                    omp_set_num_threads(1);
                    faiss::VectorIOWriter w;
                    faiss::write_index(inner.get(), &w);  // the codes (the refine keeps the float vectors)
                    return double(w.data.size());
                  },
                  [&](const std::vector<float>& qq, std::size_t rows, std::size_t kk, int nprobe, std::vector<std::int64_t>& out) {
                    static_cast<faiss::IndexIVFPQ*>(inner.get())->nprobe = std::size_t(nprobe);
                    faiss_search(qq, rows, kk, out);
                  }});
  if (argc > 6) {  // ONLY: comma-separated parts of names
    std::vector<std::string> only;
    std::stringstream ss(argv[6]);
    for (std::string part; std::getline(ss, part, ',');) only.push_back(part);
    std::erase_if(libs, [&](const Library& l) {
      return std::none_of(only.begin(), only.end(), [&](const std::string& o) { return l.name.find(o) != std::string::npos; });
    });
  }
  std::printf("%zu descriptors (%zu meshes x %zu points, scale %g), %zu queries, k = %zu; exact (sgemm + profiles) %.2f ms a query\n", n,
              m, P, scale_values[scale_index], nq, k, 1e3 * exact_seconds / double(nq));
  std::printf("%-36s %8s %9s %10s %10s %8s %10s %9s  %s\n", "index", "setting", "build s", "index MB", "query ms", "recall", "mean |d|",
              "Spearman", "|d| - FLANN 1024's, paired [95% bootstrap]");
  std::vector<double> reference;  // FLANN at 1024 checks (measured first): the errors the others are paired with
  for (Library& lib : libs) {
    const auto t_build = Clock::now();
    const double bytes = lib.build(sd.values, n, d);
    const double build = since(t_build);
    for (int setting : lib.settings) {
      // The median of three timed searches of every query (the lists are the same each time).
      std::vector<std::int64_t> ids;
      std::vector<double> times;
      for (int rep = 0; rep < 3; ++rep) {
        const auto t_q = Clock::now();
        lib.search(q, nq, k, setting, ids);
        times.push_back(since(t_q));
      }
      std::sort(times.begin(), times.end());
      const double per = 1e3 * times[1] / double(nq);
      std::size_t hit = 0;
      for (std::size_t i = 0; i < nq; ++i) {
        std::set<std::int64_t> want(truth[i].begin(), truth[i].end());
        for (std::size_t t = 0; t < k; ++t) hit += want.count(ids[i * k + t]);
      }
      double mad = 0, rho = 0;
      std::vector<double> err;
      agreement(ids, mad, rho, err);
      const bool is_reference = lib.name.rfind("flann", 0) == 0 && setting == 1024;
      if (is_reference) reference = err;
      std::string paired = is_reference ? "(the reference)" : "";
      if (!reference.empty() && !is_reference) {
        std::vector<double> diff;
        for (std::size_t i = 0; i < nq; ++i)
          if (!std::isnan(err[i]) && !std::isnan(reference[i])) diff.push_back(err[i] - reference[i]);
        const std::array<double, 3> b = bootstrap_mean(diff);
        char buf[96];
        std::snprintf(buf, sizeof buf, "%+.4f [%+.4f, %+.4f]", b[0], b[1], b[2]);
        paired = buf;
      }
      std::printf("%-36s %8d %9.1f %10.1f %10.3f %8.3f %10.4f %9.4f  %s\n", lib.name.c_str(), setting, build, bytes / 1e6, per,
                  double(hit) / double(nq * k), mad, rho, paired.c_str());
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
