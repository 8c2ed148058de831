// The library's read side at real size (issue 8): how long an app waits for what the store
// holds, through the public API. For each scale, the bulk read of every descriptor
// (Database::scale_descriptors, what retrieval and evaluation load) against a same-run
// baseline that steps the same blobs through SQLite and copies each into one buffer (the
// least any reader does: no ids, no checks), warm (reused) and new (first touch of fresh
// memory, as any new array pays; the ratio is against this one); then the
// per-mesh reads of every mesh (geometry, regions, scores, vertex maps). Medians of REPEATS.
//   ./build/tests/bench_read DB [REPEATS=5] [CLASSIFICATION]
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "bench_util.h"
#include "distinct/store.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Steps every descriptor blob of one scale and sums their sizes: SQLite's own cost.
double raw_scan(const std::string& path, std::size_t scale, std::size_t& bytes, bool fresh_buffer) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  const auto t = Clock::now();
  sqlite3_prepare_v2(db,
                     "SELECT r.mesh_id, r.point_index, d.value FROM regions r JOIN descriptors d ON d.region_id = r.id "
                     "WHERE d.scale_index = ?1",
                     -1, &st, nullptr);
  sqlite3_bind_int64(st, 1, sqlite3_int64(scale));
  bytes = 0;
  // warm: reused across calls, its pages already mapped; new: allocated now without being
  // filled, so its pages are first touched by the copy.
  static std::vector<unsigned char> warm(std::size_t(110) << 20);
  std::unique_ptr<unsigned char[]> fresh(fresh_buffer ? new unsigned char[std::size_t(110) << 20] : nullptr);
  unsigned char* sink = fresh_buffer ? fresh.get() : warm.data();
  while (sqlite3_step(st) == SQLITE_ROW) {
    const std::size_t n = std::size_t(sqlite3_column_bytes(st, 2));
    if (bytes + n > (std::size_t(110) << 20)) break;
    std::memcpy(sink + bytes, sqlite3_column_blob(st, 2), n);
    bytes += n;
  }
  const double s = since(t);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return s;
}

}  // namespace

static int run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_read DB [REPEATS=5] [CLASSIFICATION]\n");
    return 2;
  }
  const std::string path = argv[1];
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
  const std::unique_ptr<distinct::Database> opened = bench::open_read_only(path);
  if (!opened) return 1;
  distinct::Database& db = *opened;
  const distinct::StoreStatus status = db.status().value();
  if (status.parameter_sets.size() != 1) {
    std::fprintf(stderr, "bench_read: expects a database with one parameter set\n");
    return 1;
  }
  std::vector<double> scales;
  {
    distinct::QueryResult q = db.query("SELECT j.value FROM parameter_sets p, json_each(p.scales) j ORDER BY j.key").value();
    for (const auto& row : q.rows) scales.push_back(std::stod(row[0].text));
  }
  std::printf("%s: %zu meshes, %zu points, %zu scales; medians of %d\n", path.c_str(), status.meshes,
              status.parameter_sets[0].points, scales.size(), repeats);
  std::printf("%-8s %8s %9s %12s %16s %16s %8s\n", "scale", "rows", "MB", "bulk read s", "raw, warm buf s", "raw, new buf s",
              "ratio");
  for (std::size_t s = 0; s < scales.size(); ++s) {
    std::vector<double> bulk, raw, raw_fresh;
    std::size_t rows = 0, bytes = 0;
    for (int r = 0; r < repeats; ++r) {
      const auto t = Clock::now();
      distinct::Result<distinct::ScaleDescriptors> d = db.scale_descriptors(scales[s]);
      bulk.push_back(since(t));
      if (!d.ok()) {
        std::fprintf(stderr, "%s\n", d.status().to_string().c_str());
        return 1;
      }
      rows = d->region_ids.size();
      raw.push_back(raw_scan(path, s, bytes, false));
      raw_fresh.push_back(raw_scan(path, s, bytes, true));
    }
    std::printf("%-8g %8zu %9.1f %12.3f %16.3f %16.3f %7.2fx\n", scales[s], rows, double(rows) * 2048 / 1e6, bench::median(bulk),
                bench::median(raw), bench::median(raw_fresh), bench::median(bulk) / bench::median(raw_fresh));
  }
  // Per-mesh reads of every mesh at the smallest scale.
  distinct::ScoreQuery q;
  q.scale = scales.front();
  if (argc > 3) q.classification = argv[3];
  q.allow_stale = true;
  const std::vector<distinct::MeshRow> meshes = db.meshes().value();
  struct Kind {
    const char* name;
    std::vector<double> seconds;
  } kinds[] = {{"mesh (geometry)", {}}, {"regions", {}}, {"region_scores", {}}, {"vertex_map", {}}};
  std::size_t failures = 0;
  for (int r = 0; r < repeats; ++r) {
    double t_mesh = 0, t_regions = 0, t_scores = 0, t_map = 0;
    for (const distinct::MeshRow& m : meshes) {
      auto t = Clock::now();
      failures += !db.mesh(m.name).ok();
      t_mesh += since(t);
      t = Clock::now();
      failures += !db.regions(m.name).ok();
      t_regions += since(t);
      t = Clock::now();
      failures += !db.region_scores(m.name, q).ok();
      t_scores += since(t);
      t = Clock::now();
      failures += !db.vertex_map(m.name, q).ok();
      t_map += since(t);
    }
    kinds[0].seconds.push_back(t_mesh);
    kinds[1].seconds.push_back(t_regions);
    kinds[2].seconds.push_back(t_scores);
    kinds[3].seconds.push_back(t_map);
  }
  std::printf("per-mesh reads of all %zu meshes (scale %g):\n", meshes.size(), q.scale);
  for (const Kind& k : kinds)
    std::printf("  %-16s %8.3f s in all, %7.3f ms per mesh\n", k.name, bench::median(k.seconds), 1e3 * bench::median(k.seconds) / double(meshes.size()));
  if (failures) std::printf("  (%zu reads failed: run recompute first)\n", failures / std::size_t(repeats));
  return 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
