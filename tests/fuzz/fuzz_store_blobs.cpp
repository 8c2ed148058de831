// libFuzzer target: the blobs the engine reads back from a database (mesh vertices and
// triangles, descriptors, distance profiles, vertex maps, saliency, the FLANN index and its
// slots). A template database is made once; each input replaces one blob (its first byte
// chooses which) and the reads and recomputes that decode it run. A blob of the wrong size or
// with out-of-range contents must be corruption, an index whose bytes no longer match their
// checksum is rebuilt; nothing may read out of bounds or crash.
#include <sqlite3.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "distinct/store.h"
#include "distinct/synth.h"
#include "small_store.h"

namespace {

using namespace distinct;

std::string temp_dir() {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/distinct_fuzz_blobs_" + std::to_string(::getpid());
}

const std::string& work_path() {
  static const std::string p = temp_dir() + "/work.db";
  return p;
}

std::string template_bytes;

void die(const std::string& what) {
  std::fprintf(stderr, "fuzz_store_blobs: cannot make the template database: %s\n", what.c_str());
  std::abort();
}

void make_template() {
  const std::string dir = temp_dir();
  const std::string path = dir + "/template.db";
  {
    auto db = make_small_store(dir, path, die);
    if (!db->vertex_saliency("sphere").ok()) die("saliency");
  }
  sqlite3* raw = nullptr;
  sqlite3_open(path.c_str(), &raw);
  sqlite3_exec(raw, "PRAGMA journal_mode = DELETE", nullptr, nullptr, nullptr);  // one self-contained file
  sqlite3_close(raw);
  std::ifstream in(path, std::ios::binary);
  template_bytes.assign(std::istreambuf_iterator<char>(in), {});
}

// Where a fuzzed blob goes: the first row of each blob column.
const char* const kTargets[] = {
    "UPDATE meshes SET vertices = ?1 WHERE id = (SELECT min(id) FROM meshes)",
    "UPDATE meshes SET triangles = ?1 WHERE id = (SELECT min(id) FROM meshes)",
    "UPDATE descriptors SET value = ?1 WHERE (region_id, scale_index) = (SELECT region_id, scale_index FROM descriptors LIMIT 1)",
    "UPDATE profiles SET distances = ?1 WHERE (parameter_set_id, scale_index, mesh_id, target_id) = "
    "(SELECT parameter_set_id, scale_index, mesh_id, target_id FROM profiles LIMIT 1)",
    "UPDATE vertex_maps SET vertex_values = ?1 WHERE (run_id, mesh_id, scale_index) = "
    "(SELECT run_id, mesh_id, scale_index FROM vertex_maps LIMIT 1)",
    "UPDATE vertex_saliency SET vertex_values = ?1",
    "UPDATE ann_indexes SET index_data = ?1 WHERE id = (SELECT min(id) FROM ann_indexes)",
    "UPDATE ann_indexes SET slots = ?1 WHERE id = (SELECT min(id) FROM ann_indexes)",
};

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  make_template();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  if (template_bytes.empty()) make_template();
  const std::string& path = work_path();
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
  {
    std::ofstream out(path, std::ios::binary);
    out.write(template_bytes.data(), std::streamsize(template_bytes.size()));
  }
  {
    sqlite3* raw = nullptr;
    sqlite3_open(path.c_str(), &raw);
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(raw, kTargets[data[0] % std::size(kTargets)], -1, &s, nullptr);
    sqlite3_bind_blob(s, 1, data + 1, int(size - 1), SQLITE_TRANSIENT);
    sqlite3_step(s);
    sqlite3_finalize(s);
    sqlite3_close(raw);
  }
  OpenOptions o;
  o.lock_timeout_seconds = 0.1;
  Result<std::unique_ptr<Database>> opened = Database::open(path, o);
  if (!opened.ok()) return 0;
  Database& db = **opened;
  for (const char* name : {"sphere", "torus"}) {
    (void)db.mesh(name);
    (void)db.descriptors(name);
    (void)db.vertex_map(name);
    (void)db.vertex_saliency(name);
  }
  RecomputeOptions exact;
  exact.threads = 1;
  exact.check_integrity = false;  // the file is sound; its contents are what is fuzzed
  (void)db.recompute(exact);
  RecomputeOptions approx = exact;
  approx.approximate = true;
  approx.neighbors = 8;
  approx.checks = 16;
  (void)db.recompute(approx);
  return 0;
}
