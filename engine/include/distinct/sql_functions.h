// SQL that asks "what looks like this?" (docs/sql-functions.md): descriptor distance, nearest
// regions and retrieval as SQLite functions over the store's own file. Registered on every
// connection the library opens (so `distinct sql` and Database::query have them), and by the
// loadable extension libdistinct_sqlite.so for the sqlite3 shell or any binding:
//   hsd_distance(a, b)   L2 distance of two descriptor blobs (float32); NULL if either is NULL
//   hsd_norm(a)          L2 norm of a descriptor blob
//   similar_regions      table-valued: (rank, region_id, mesh, point_index, distance, method)
//     WHERE region = ID AND k = K [AND scale = S] [AND include_own = 1] [AND exact = 1]
//     or similar_regions(ID, K [, S [, include_own [, exact]]]); from the stored FLANN index
//     when it covers the scale's fresh descriptors (method 'index'), else an exact scan
//   retrieve             table-valued: (rank, mesh, class, cost)
//     retrieve(MESH [, k_points [, top [, method [, classification]]]]): what
//     `distinct query --mesh MESH` ranks
// Every function only reads; errors are SQL errors naming the argument or the stale input.
#pragma once

struct sqlite3;

namespace distinct {

// The most rows similar_regions returns per call.
inline constexpr int kMaxSimilarRegions = 10000;

// Registers the functions on `db`. Returns SQLITE_OK, or an SQLite error code with *error set
// to a message from sqlite3_mprintf (when error is not null).
int register_sql_functions(sqlite3* db, char** error);

}  // namespace distinct
