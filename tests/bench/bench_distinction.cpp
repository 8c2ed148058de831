// Distinction benchmark (issue 4): (1) all-pairs distance throughput against a plain
// cblas_sgemm of the same shape measured in the same run; (2) a full exact recompute
// (profiles + DCG) for a database of SHREC07's size and (3) of the Princeton test split's size,
// on random descriptors; with peak memory. Random data is fine for timing: the work does not
// depend on the values.
//
// (4) With --store DB (a store after ingest + classify, not recomputed): the same work on the
// store's real descriptors in memory (whole matrix, then in recompute's chunks of 32 meshes),
// beside a full `recompute` through the store on a copy of DB, so the store path's ratio to
// the kernel is measured in one run. With --store only (4) runs.
//
// It also scores profiles rounded to float16 and bfloat16 (the compact forms considered for
// storage) against the exact float32 scores, with the store's own labels.
//
//   bench_distinction [--n ROWS] [--skip-shrec] [--skip-psb] [--repeat R]
//   bench_distinction --store DB [--classification C] [--mmap] [--no-chunked] [--kernel-scales N]
#include <cblas.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "bench_util.h"
#include "distinct/distinction.h"
#include "distinct/store.h"
#include "util/random.h"

using namespace distinct;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

std::vector<float> random_rows(std::size_t rows, std::size_t dim, std::uint64_t seed) {
  std::vector<float> x(rows * dim);
  detail::SplitMix64 rng(seed);
  for (float& v : x) v = float(rng.uniform());
  return x;
}

DescriptorSet grouped(const std::vector<float>& x, std::size_t dim, std::size_t meshes, std::size_t per_mesh) {
  DescriptorSet s;
  s.data = x;
  s.dimension = dim;
  for (std::size_t l = 0; l <= meshes; ++l) s.mesh_offsets.push_back(l * per_mesh);
  return s;
}

// A full recompute of `meshes` x `per` descriptors at `scales` scales: profiles, then DCG.
void recompute(const char* name, std::size_t meshes, std::size_t per, std::size_t scales, std::size_t classes) {
  const std::size_t dim = 512, rows = meshes * per;
  std::vector<int> labels(meshes);
  for (std::size_t l = 0; l < meshes; ++l) labels[l] = int(l % classes);
  std::vector<std::uint32_t> row_mesh(rows);
  for (std::size_t i = 0; i < rows; ++i) row_mesh[i] = std::uint32_t(i / per);
  double t_prof = 0, t_rank = 0;
  std::vector<float> prof(rows * meshes);
  for (std::size_t s = 0; s < scales; ++s) {
    const std::vector<float> x = random_rows(rows, dim, 100 + s);
    const DescriptorSet set = grouped(x, dim, meshes, per);
    auto t0 = Clock::now();
    if (!self_distance_profiles(set, prof).ok()) std::fprintf(stderr, "profiles failed\n");
    t_prof += seconds_since(t0);
    t0 = Clock::now();
    const std::vector<double> d = distinctions(prof, meshes, row_mesh, labels, Measure::dcg, 2).value();
    t_rank += seconds_since(t0);
    if (d.size() != rows) std::fprintf(stderr, "distinctions failed\n");
  }
  const double pairs = double(rows) * double(rows) * double(scales);
  std::printf("%s: %zu meshes x %zu descriptors x %zu scales = %zu descriptors\n", name, meshes, per, scales,
              rows * scales);
  std::printf("  profiles %.1f s (%.0f GFLOP/s counting 2 x 512 flops for each of the %.3g ordered pairs), "
              "DCG ranking %.1f s, total %.1f s; profile storage %.0f MB per scale; peak RSS %.0f MB\n",
              t_prof, pairs * 1024 / t_prof / 1e9, pairs, t_rank, t_prof + t_rank,
              double(rows) * meshes * 4 / 1e6, peak_rss_mb());
}

// (4): the kernel on a store's real descriptors, whole and chunked, against a recompute through
// the store (on a copy), all in this run.
// kernel_scales > 0: time the in-memory kernel on that many scales and scale the times up to
// all of them (every scale is the same work); chunked: also time it in recompute's chunks.
int store_path(const std::string& path, const std::string& classification, bool mmap, std::size_t kernel_scales, bool chunked_too) {
  namespace fs = std::filesystem;
  const std::string copy = (fs::temp_directory_path() / "bench_distinction_store.db").string();
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(copy + ext);
  fs::copy_file(path, copy);
  double whole = 0, chunked = 0, rank = 0;
  std::size_t meshes = 0, rows = 0, scales = 0;
  // Compact profiles, measured once (first pass): scores from profiles rounded to half
  // precision (and to bfloat16) against the exact ones, with the store's real labels.
  struct Rounding {
    const char* name;
    float (*round)(float);
    std::size_t differ = 0, total = 0;
    double worst = 0, sum = 0;
  };
  std::vector<Rounding> roundings = {
      {"float16", [](float v) { return float(_Float16(v)); }},
      {"bfloat16", [](float v) {
         std::uint32_t b;
         std::memcpy(&b, &v, 4);
         b = (b + 0x7fffu + ((b >> 16) & 1u)) & 0xffff0000u;  // round to nearest even
         std::memcpy(&v, &b, 4);
         return v;
       }}};
  bool measure_rounding = true;
  auto in_memory = [&]() -> int {
    whole = chunked = rank = 0;
    scales = 0;
    const std::unique_ptr<distinct::Database> db = bench::open_read_only(path);
    if (!db) return 1;
    const distinct::QueryResult sc =
        db->query("SELECT j.value FROM parameter_sets p, json_each(p.scales) j ORDER BY p.id, j.key").value();
    std::size_t timed = 0;
    for (const auto& row : sc.rows) {
      ++scales;
      if (kernel_scales && timed == kernel_scales) continue;
      ++timed;
      distinct::ScaleDescriptors d = db->scale_descriptors(std::stod(row[0].text)).value();
      const DescriptorSet set = d.set();
      meshes = set.meshes();
      rows = set.rows();
      std::vector<float> prof(rows * meshes);
      auto t0 = Clock::now();
      if (!self_distance_profiles(set, prof).ok()) return 1;
      whole += seconds_since(t0);
      std::vector<std::uint32_t> row_mesh(rows);
      for (std::size_t i = 0; i < rows; ++i) row_mesh[i] = std::uint32_t(i / d.points);
      std::vector<int> labels(meshes, -1);
      {
        std::map<std::int64_t, std::size_t> at;
        for (std::size_t l = 0; l < meshes; ++l) at[d.mesh_ids[l]] = l;
        std::map<std::string, int> dense;
        const distinct::QueryResult cls =
            db->query("SELECT mesh_id, class FROM mesh_classes WHERE classification = " +
                         (classification.empty() ? std::string("(SELECT min(name) FROM classifications)")
                                                 : "'" + classification + "'"))
                .value();
        for (const auto& r : cls.rows)
          if (auto it = at.find(std::stoll(r[0].text)); it != at.end())
            labels[it->second] = dense.emplace(r[1].text, int(dense.size())).first->second;
      }
      t0 = Clock::now();
      const std::vector<double> exact = distinctions(prof, meshes, row_mesh, labels, Measure::dcg, 2).value();
      rank += seconds_since(t0);
      for (Rounding& rd : roundings) {
        if (!measure_rounding) break;
        std::vector<float> rounded(prof.size());
        for (std::size_t i = 0; i < prof.size(); ++i) rounded[i] = rd.round(prof[i]);
        const std::vector<double> got = distinctions(rounded, meshes, row_mesh, labels, Measure::dcg, 2).value();
        for (std::size_t i = 0; i < got.size(); ++i) {
          if (std::isnan(exact[i]) && std::isnan(got[i])) continue;
          const double e = std::fabs(got[i] - exact[i]);
          ++rd.total;
          rd.differ += e != 0;
          rd.worst = std::max(rd.worst, e);
          rd.sum += e;
        }
      }
      if (!chunked_too) continue;
      ProfileOptions po;
      t0 = Clock::now();
      for (std::size_t c = 0; c < meshes; c += 32) {
        po.chunk_begin = c;
        po.chunk_end = std::min(meshes, c + 32);
        if (!self_distance_profiles(set, prof, po).ok()) return 1;
      }
      chunked += seconds_since(t0);
    }
    const double up = double(scales) / double(timed);
    whole *= up;
    chunked *= up;
    rank *= up;
    return 0;
  };
  if (in_memory() != 0) return 1;
  measure_rounding = false;
  const double whole_before = whole, chunked_before = chunked;
  auto db = distinct::Database::open(copy).value();
  distinct::RecomputeOptions o;
  o.classification = classification;
  o.memory_map = mmap;
  const auto t0 = Clock::now();
  distinct::Result<distinct::RecomputeReport> r = db->recompute(o);
  const double store = seconds_since(t0);
  if (!r.ok()) {
    std::fprintf(stderr, "%s\n", r.status().to_string().c_str());
    return 1;
  }
  if (in_memory() != 0) return 1;
  std::printf("store %s: %zu meshes x %zu descriptors x %zu scales (real descriptors)\n", path.c_str(), meshes, rows / meshes,
              scales);
  if (kernel_scales && kernel_scales < scales)
    std::printf("  (in-memory kernel timed on %zu of the %zu scales, times scaled up to all)\n", kernel_scales, scales);
  if (chunked_too)
    std::printf("  kernel in memory: profiles %.1f s whole, %.1f s in chunks of 32 meshes (before the store run; after it: "
                "%.1f s, %.1f s); DCG ranking %.1f s\n",
                whole_before, chunked_before, whole, chunked, rank);
  else
    std::printf("  kernel in memory: profiles %.1f s (before the store run; after it: %.1f s); DCG ranking %.1f s\n",
                whole_before, whole, rank);
  std::printf("  recompute through the store: %.1f s: profiles %.1f s (reading descriptors %.1f s, kernel %.1f s, writing %zu "
              "pairs %.1f s beside the kernel, of which it waited %.1f s), scores %.1f s, vertex maps %.1f s\n",
              store, r->profile_seconds, r->descriptor_read_seconds, r->kernel_seconds, r->pairs_computed,
              r->profile_write_seconds, r->profile_write_wait_seconds, r->score_seconds - r->vertex_map_seconds,
              r->vertex_map_seconds);
  std::printf("  ratio store / kernel (whole profiles + ranking, mean of before and after): %.2fx\n",
              store / (0.5 * (whole_before + whole) + rank));
  for (const Rounding& rd : roundings)
    if (rd.total) std::printf("  profiles as %s (half the bytes): %zu of %zu DCG scores differ from float32's, largest by %.3g, mean %.3g\n",
                rd.name, rd.differ, rd.total, rd.worst, rd.total ? rd.sum / double(rd.total) : 0.0);
  db.reset();
  std::printf("  database file after the recompute: %.0f MB (before: %.0f MB)\n", double(fs::file_size(copy)) / 1e6,
              double(fs::file_size(path)) / 1e6);
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(copy + ext);
  return 0;
}

}  // namespace

static int run(int argc, char** argv) {
  std::size_t n = 20000;
  int repeat = 3;
  bool shrec = true, psb = true;
  std::string store, classification;
  bool mmap = false, chunked = true;
  std::size_t kernel_scales = 0;
  for (int i = 1; i < argc; ++i) {
    if (i + 1 < argc && !std::strcmp(argv[i], "--store")) store = argv[++i];
    if (i + 1 < argc && !std::strcmp(argv[i], "--classification")) classification = argv[++i];
    if (!std::strcmp(argv[i], "--mmap")) mmap = true;
    if (!std::strcmp(argv[i], "--no-chunked")) chunked = false;
    if (i + 1 < argc && !std::strcmp(argv[i], "--kernel-scales")) kernel_scales = std::size_t(std::atol(argv[++i]));
    if (i + 1 < argc && !std::strcmp(argv[i], "--n")) n = std::size_t(std::atol(argv[++i]));
    else if (i + 1 < argc && !std::strcmp(argv[i], "--repeat")) repeat = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--skip-shrec")) shrec = false;
    else if (!std::strcmp(argv[i], "--skip-psb")) psb = false;
  }
  if (!store.empty()) return store_path(store, classification, mmap, kernel_scales, chunked);
  const std::size_t dim = 512, per = 128, meshes = n / per;
  n = meshes * per;
  const std::vector<float> x = random_rows(n, dim, 1);
  const DescriptorSet set = grouped(x, dim, meshes, per);

  // (1) Plain sgemm of the same shape (n x n x 512, 2 threads) against the profile computation.
  std::vector<float> c(n * n);
  std::vector<double> t_gemm, t_prof;
  std::vector<float> prof(n * meshes);
  openblas_set_num_threads(2);
  for (int r = 0; r < repeat; ++r) {
    auto t0 = Clock::now();
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(n), int(n), int(dim), 1.0f, x.data(), int(dim), x.data(),
                int(dim), 0.0f, c.data(), int(n));
    t_gemm.push_back(seconds_since(t0));
    t0 = Clock::now();
    if (!self_distance_profiles(set, prof).ok()) return 1;
    t_prof.push_back(seconds_since(t0));
  }
  c.clear();
  c.shrink_to_fit();
  const double flops = double(n) * double(n) * 2 * dim;
  const double g = flops / bench::median(t_gemm) / 1e9, p = flops / bench::median(t_prof) / 1e9;
  std::printf("all-pairs %zu x %zu x %zu (medians of %d): cblas_sgemm %.3f s = %.0f GFLOP/s; profiles %.3f s = %.0f "
              "GFLOP/s-equivalent (2 x 512 flops per ordered pair): %.0f%% of sgemm\n",
              n, n, dim, repeat, bench::median(t_gemm), g, bench::median(t_prof), p, 100 * p / g);
  if (shrec) recompute("SHREC07-size recompute", 400, 128, 4, 20);
  if (psb) recompute("Princeton-test-size recompute", 907, 128, 4, 92);
  return 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
