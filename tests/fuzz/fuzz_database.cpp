// libFuzzer target: an arbitrary file opened as a distinct database, read-only (status with
// the integrity check, listings, every read of the first meshes, SQL) and then for writing
// (schema checks and migrations). Whatever the bytes, the result is a clear error or data:
// never a crash, a hang or a read out of bounds. SQLite parses the file; the engine must
// survive what it hands back (odd schema versions, blobs of any size, NULLs, missing rows).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

#include "distinct/store.h"

namespace {

std::string scratch_path() {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/distinct_fuzz_db_" + std::to_string(::getpid()) + ".db";
}

void remove_files(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace distinct;
  static const std::string path = scratch_path();
  remove_files(path);
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  }
  for (bool read_only : {true, false}) {
    OpenOptions o;
    o.read_only = read_only;
    o.lock_timeout_seconds = 0.1;
    Result<std::unique_ptr<Database>> db = Database::open(path, o);
    if (!db.ok()) continue;
    Database& d = **db;
    (void)d.status(10, true);
    (void)d.classes();
    QueryLimits limits;
    limits.timeout_seconds = 1;
    (void)d.query("SELECT * FROM mesh_classes", limits);
    Result<std::vector<MeshRow>> meshes = d.meshes();
    if (!meshes.ok()) continue;
    std::size_t n = 0;
    for (const MeshRow& m : *meshes) {
      if (++n > 3) break;
      (void)d.mesh(m.name);
      (void)d.regions(m.name);
      (void)d.descriptors(m.name);
      (void)d.vertex_map(m.name);
    }
  }
  remove_files(path);
  return 0;
}
