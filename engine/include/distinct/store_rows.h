// What the store holds, as rows (Database::meshes(), classifications(), status(), ...), and how
// a database is opened. Part of distinct/store.h (which includes it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "distinct/status.h"

namespace distinct {

struct OpenOptions {
  bool create = false;     // create the file (and schema) if it does not exist
  bool read_only = false;  // never write; an out-of-date schema is then an error, not upgraded
  // Test hook: cap the file at this many pages (PRAGMA max_page_count) to simulate a full disk.
  std::int64_t max_pages = 0;
  // One process writes at a time (SQLite's write lock; readers never wait in WAL mode). A
  // writer that finds the lock held waits for it, up to this long (default: as long as it
  // takes, so an ingest started during a long recompute runs after it), then fails io_error
  // "database is locked".
  double lock_timeout_seconds = std::numeric_limits<double>::infinity();
  // Called once when a wait for the lock has lasted a second (the CLI says it is waiting).
  std::function<void()> on_lock_wait;
};

struct MeshRow {
  std::int64_t id = 0;
  std::string name;          // unique; the file stem unless ingested otherwise
  std::string source_path;   // where it came from
  std::string format;        // obj | off | ply
  std::string content_hash;  // SHA-256 of the stored geometry
  std::size_t vertices = 0, triangles = 0, dropped_triangles = 0;
  double radius_max = 0;
  std::size_t regions = 0;   // stored regions over all parameter sets
};

struct ClassRow {
  std::string classification;
  std::string name;
  std::string parent;        // empty at the root
  std::size_t members = 0;   // meshes directly in this class
};

struct ClassificationRow {
  std::string name;
  std::int64_t version = 0;  // bumped by every change; derived scores record it
  std::string source;        // imported from
  std::size_t classes = 0, members = 0;
  std::size_t pending = 0;   // named models not in the database (attached when ingested)
};

struct ParameterSetRow {
  std::int64_t id = 0;
  std::string kind;          // descriptor kind
  int version = 0;           // descriptor version
  std::string parameters;    // descriptor parameters, canonical JSON
  std::size_t dimension = 0, points = 0;
  std::uint64_t seed = 0;
  std::string scales;        // JSON array
  std::size_t meshes = 0;    // meshes with stored descriptors (fresh or stale)
};

// What a parameter set's learned map (IngestOptions::hsd.projection) was learned on, against
// a classification's members (Database::projection_use).
struct ProjectionUse {
  std::string id;                    // the map's id; empty: the descriptors are not mapped
  bool provenance = false;           // the map names its training meshes (Projection::trained_on)
  std::size_t trained_meshes = 0;    // how many it names
  std::size_t members = 0;           // the classification's members with descriptors
  std::size_t members_trained = 0;   // of them, those whose content is among the training meshes
};

struct StaleRow {
  std::string mesh;
  std::int64_t parameter_set_id = 0;
  std::string reason;        // "missing" or "mesh changed"
};

struct DistinctionRunRow {
  std::string classification;
  std::int64_t parameter_set_id = 0;
  std::string measure;
  std::string computed_at;
  std::string state;  // "fresh", "stale: classification changed", "stale: meshes changed"
  std::string method;         // "exact", or "approx checks=... <index parameters>"
  std::size_t neighbors = 0;  // approx: nearest descriptors per query
};

// A stored set of retrieval selections (view selection_status).
struct SelectionRow {
  std::string classification, method, scope, settings;
  std::size_t meshes = 0, regions = 0;
  std::string state;  // "fresh" or "stale: ..."
};

// A stored query target set (table target_sets): what a one-off query reads instead of
// selecting the targets' regions afresh.
struct TargetSetRow {
  std::string classification, selection, created_at;
  std::size_t meshes = 0, bytes = 0;
};

struct StoreStatus {
  int schema_version = 0;
  std::string path;
  std::size_t meshes = 0, regions = 0, descriptors = 0, classifications = 0, dropped_triangles = 0;
  std::vector<ParameterSetRow> parameter_sets;
  std::vector<ClassificationRow> classification_rows;
  std::vector<DistinctionRunRow> distinction_runs;
  std::vector<SelectionRow> selections;  // retrieval selections kept by `distinct eval`
  std::vector<TargetSetRow> target_sets;  // kept by queries (docs/retrieval.md "Queries from the store")
  std::size_t stale_total = 0;   // (mesh, parameter set) pairs needing descriptors
  std::vector<StaleRow> stale;   // the first few of them
  bool checked = false;               // the file was checked (PRAGMA quick_check)
  bool deep = false;                  // ... and every blob's size (status(..., deep = true))
  bool incomplete = false;            // tables dropped outside distinct (named in damage): nothing else was read
  std::vector<std::string> damage;    // what the check found (empty: sound)
};

}  // namespace distinct
