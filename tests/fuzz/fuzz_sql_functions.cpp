// libFuzzer target: the SQL functions' arguments (distinct/sql_functions.h; docs/
// sql-functions.md). A small database is made once; each input is decoded into one call of
// hsd_distance, hsd_norm, similar_regions or retrieve (its first byte chooses which) whose
// arguments take their types (NULL, integer, real, text, blob) and values from the bytes, run
// on a plain SQLite connection with the functions registered, as the loadable extension does.
// Every outcome must be rows or an SQL error: nothing may crash or read out of bounds.
#include <sqlite3.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "distinct/sql_functions.h"
#include "distinct/store.h"
#include "distinct/synth.h"
#include "small_store.h"

namespace {

using namespace distinct;

std::string db_path() {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/distinct_fuzz_sqlfn_" + std::to_string(::getpid());
}

void die(const std::string& what) {
  std::fprintf(stderr, "fuzz_sql_functions: cannot make the database: %s\n", what.c_str());
  std::abort();
}

sqlite3* connection() {
  static sqlite3* db = [] {
    const std::string dir = db_path();
    const std::string path = dir + "/f.db";
    // With its FLANN indexes, so that similar_regions answers from them (exact = 1 scans).
    make_small_store(dir, path, die);
    sqlite3* raw = nullptr;
    if (sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) die("open");
    char* error = nullptr;
    if (register_sql_functions(raw, &error) != SQLITE_OK) die(error ? error : "register");
    return raw;
  }();
  return db;
}

struct Reader {
  const std::uint8_t* p;
  std::size_t n;
  std::uint8_t byte() {
    if (!n) return 0;
    --n;
    return *p++;
  }
  std::int64_t integer() {
    std::int64_t v = 0;
    const int width = 1 + byte() % 8;
    for (int i = 0; i < width; ++i) v = (v << 8) | byte();
    return (byte() & 1) ? -v : v;
  }
  std::string chunk() {
    const std::size_t len = std::min<std::size_t>(n, byte() * 4u);
    std::string s(reinterpret_cast<const char*>(p), len);
    p += len;
    n -= len;
    return s;
  }
};

// Binds argument `i` with a type and value read from the input.
void bind(sqlite3_stmt* s, int i, Reader& r) {
  switch (r.byte() % 6) {
    case 0: sqlite3_bind_null(s, i); break;
    case 1: sqlite3_bind_int64(s, i, r.integer()); break;
    case 2: sqlite3_bind_int64(s, i, r.byte() % 80); break;  // often a real region id, k or flag
    case 3: {
      const double choices[] = {0.5, 1.0, 0.25, -1.0, 1e308, 0.0, 2.0, 0.7};
      sqlite3_bind_double(s, i, choices[r.byte() % 8]);
      break;
    }
    case 4: {
      const std::string t = r.chunk();
      sqlite3_bind_text(s, i, t.data(), int(t.size()), SQLITE_TRANSIENT);
      break;
    }
    default: {
      const std::string b = r.chunk();
      sqlite3_bind_blob(s, i, b.data(), int(b.size()), SQLITE_TRANSIENT);
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sqlite3* db = connection();
  Reader r{data, size};
  static const char* calls[] = {
      "SELECT hsd_distance(?1, ?2)",
      "SELECT hsd_norm(?1)",
      "SELECT * FROM similar_regions(?1, ?2)",
      "SELECT * FROM similar_regions(?1, ?2, ?3)",
      "SELECT * FROM similar_regions(?1, ?2, ?3, ?4, ?5)",
      "SELECT * FROM similar_regions WHERE region = ?1 AND k = ?2 AND include_own = ?3",
      "SELECT * FROM retrieve(?1)",
      "SELECT * FROM retrieve(?1, ?2, ?3, ?4)",
      "SELECT hsd_distance(a.value, ?1) FROM descriptors a LIMIT 3",
      "SELECT s.distance FROM regions g, similar_regions(g.id, ?1) s WHERE g.id < 4",
  };
  const std::size_t which = r.byte() % (sizeof calls / sizeof calls[0]);
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, calls[which], -1, &s, nullptr) != SQLITE_OK) {
    sqlite3_finalize(s);
    return 0;  // a call the planner refuses (missing arguments) is an error, which is fine
  }
  for (int i = 1; i <= sqlite3_bind_parameter_count(s); ++i) bind(s, i, r);
  // Text arguments are made mesh names now and then, so retrieve reaches its ranking.
  if (which == 6 || which == 7)
    if (r.byte() % 2) sqlite3_bind_text(s, 1, (r.byte() % 2) ? "torus" : "cup", -1, SQLITE_STATIC);
  int rows = 0;
  while (sqlite3_step(s) == SQLITE_ROW && rows < 100000) {
    for (int c = 0; c < sqlite3_column_count(s); ++c) (void)sqlite3_column_bytes(s, c);
    ++rows;
  }
  sqlite3_finalize(s);
  return 0;
}
