// The scalar SQL functions (docs/sql-functions.md): hsd_distance, the L2 distance of two
// descriptor blobs (the paper's descriptor distance, Sec. 3.3), and hsd_norm, measured in
// double from the float32 values, which may lie unaligned in the blobs.
#include <sqlite3.h>

#include <cmath>
#include <cstring>
#include <string>

#include "sqlfn/vtab.h"

namespace distinct::detail {
namespace {

bool descriptor_arg(sqlite3_context* ctx, sqlite3_value* v, const char* fn, const float** data, int* count) {
  if (sqlite3_value_type(v) != SQLITE_BLOB) {
    sqlite3_result_error(ctx, (std::string(fn) + ": a descriptor must be a blob of float32 values").c_str(), -1);
    return false;
  }
  const int bytes = sqlite3_value_bytes(v);
  if (bytes <= 0 || bytes % 4 != 0) {
    sqlite3_result_error(ctx, (std::string(fn) + ": a descriptor blob of " + std::to_string(bytes) +
                               " bytes is not a whole number of float32 values").c_str(), -1);
    return false;
  }
  *data = static_cast<const float*>(sqlite3_value_blob(v));
  *count = bytes / 4;
  return true;
}

// Reads a float32 that may be unaligned in the blob.
float at(const float* p, int i) {
  float f;
  std::memcpy(&f, reinterpret_cast<const unsigned char*>(p) + std::size_t(i) * 4, 4);
  return f;
}

}  // namespace

void hsd_distance(sqlite3_context* ctx, int, sqlite3_value** argv) {
  if (sqlite3_value_type(argv[0]) == SQLITE_NULL || sqlite3_value_type(argv[1]) == SQLITE_NULL) {
    sqlite3_result_null(ctx);
    return;
  }
  const float *a = nullptr, *b = nullptr;
  int na = 0, nb = 0;
  if (!descriptor_arg(ctx, argv[0], "hsd_distance", &a, &na) || !descriptor_arg(ctx, argv[1], "hsd_distance", &b, &nb))
    return;
  if (na != nb) {
    sqlite3_result_error(ctx, ("hsd_distance: descriptors of different lengths (" + std::to_string(na) + " and " +
                               std::to_string(nb) + " values)").c_str(), -1);
    return;
  }
  double s = 0;
  for (int i = 0; i < na; ++i) {
    const double d = double(at(a, i)) - double(at(b, i));
    s += d * d;
  }
  // SQLite stores a NaN result as NULL, the answer for a NULL argument: say it instead.
  if (!std::isfinite(s)) {
    sqlite3_result_error(ctx, "hsd_distance: a descriptor holds a value that is not finite (NaN or infinity)", -1);
    return;
  }
  sqlite3_result_double(ctx, std::sqrt(s));
}

void hsd_norm(sqlite3_context* ctx, int, sqlite3_value** argv) {
  if (sqlite3_value_type(argv[0]) == SQLITE_NULL) {
    sqlite3_result_null(ctx);
    return;
  }
  const float* a = nullptr;
  int n = 0;
  if (!descriptor_arg(ctx, argv[0], "hsd_norm", &a, &n)) return;
  double s = 0;
  for (int i = 0; i < n; ++i) s += double(at(a, i)) * at(a, i);
  if (!std::isfinite(s)) {
    sqlite3_result_error(ctx, "hsd_norm: the descriptor holds a value that is not finite (NaN or infinity)", -1);
    return;
  }
  sqlite3_result_double(ctx, std::sqrt(s));
}

}  // namespace distinct::detail
