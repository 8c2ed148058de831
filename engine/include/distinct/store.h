// The store: one SQLite file holding meshes (with geometry), classifications, descriptor
// parameter sets, regions and descriptors, and what each derived row was computed from.
// Schema: migrations/*.sql, views: sql/views.sql, both documented in the README.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "distinct/ann.h"
#include "distinct/classification.h"
#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/status.h"

namespace distinct {

struct OpenOptions {
  bool create = false;     // create the file (and schema) if it does not exist
  bool read_only = false;  // never write; an out-of-date schema is then an error, not upgraded
  // Test hook: cap the file at this many pages (PRAGMA max_page_count) to simulate a full disk.
  std::int64_t max_pages = 0;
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

struct StoreStatus {
  int schema_version = 0;
  std::string path;
  std::size_t meshes = 0, regions = 0, descriptors = 0, classifications = 0, dropped_triangles = 0;
  std::vector<ParameterSetRow> parameter_sets;
  std::vector<ClassificationRow> classification_rows;
  std::vector<DistinctionRunRow> distinction_runs;
  std::size_t stale_total = 0;   // (mesh, parameter set) pairs needing descriptors
  std::vector<StaleRow> stale;   // the first few of them
};

struct IngestProgress {
  std::size_t done = 0, total = 0;  // files finished / to do
  std::string current;              // file just finished
};

struct IngestFailure {
  std::string path;
  Status status;
};

struct IngestOptions {
  DescribeOptions describe;       // region sampling and scales
  HsdOptions hsd;                 // descriptor parameters
  bool replace = false;           // a different mesh under an existing name replaces it
  bool keep_duplicates = false;   // store identical content under another name too (benchmarks
                                  // such as SHREC 2007 and the PSB contain exact copies)
  std::string classification;     // with class_name: put every ingested mesh into this class
  std::string class_name;
  unsigned threads = 2;           // descriptor workers
  std::size_t batch = 8;          // meshes per write transaction
  std::function<void(const IngestProgress&)> progress;  // called from the calling thread
};

struct IngestReport {
  std::size_t files = 0;       // mesh files found
  std::size_t added = 0, replaced = 0, duplicates = 0;
  std::size_t described = 0;   // stored meshes that got descriptors for this parameter set
  std::vector<IngestFailure> failures;   // files skipped with the reason
  std::vector<std::string> notes;        // e.g. "b.off: same content as mesh a"
  double seconds = 0;
};

struct ClassifyReport {
  std::size_t classes = 0;            // classes defined
  std::size_t assigned = 0;           // meshes placed in a class
  std::size_t absent = 0;             // named models not in the database (kept pending)
  std::vector<std::string> absent_examples;  // the first few of them
  std::int64_t version = 0;           // the classification's version after the import
};

struct RecomputeProgress {
  std::string stage;               // "profiles scale 0.25", "scores"
  std::size_t done = 0, total = 0;  // chunks of that stage
};

struct RecomputeOptions {
  std::string classification;       // empty: the only classification in the database
  std::int64_t parameter_set = 0;   // 0: the only parameter set in the database
  std::vector<double> scales;       // scales to compute (values of the parameter set); empty: all
  Measure measure = Measure::dcg;   // the retrieval statistic that is the distinction
  double sigma = 0.1;               // vertex maps: Gaussian sigma as a fraction of radius_max
  bool vertex_maps = true;
  std::size_t chunk_meshes = 32;    // profile work committed per transaction
  bool memory_map = true;           // read the database through mmap (faster; see recompute.cpp)
  // Approximate distinction (README "Approximate distinction"): rank meshes by each
  // descriptor's `neighbors` nearest descriptors from the scale's FLANN index instead of
  // all-pairs profiles. No profiles are computed or stored; the index is kept in the database.
  bool approximate = false;
  std::size_t neighbors = 256;
  int checks = 1024;                // FLANN leaves visited per query (recall vs time)
  AnnParams ann;
  unsigned threads = 2;
  std::function<void(const RecomputeProgress&)> progress;
};

struct RecomputeReport {
  std::size_t meshes = 0;           // meshes with fresh descriptors: the ranked database
  std::size_t pairs_computed = 0;   // (mesh, target, scale) profiles computed now
  std::size_t pairs_reused = 0;     // ... found fresh in the database
  std::size_t scores = 0;           // (region, scale) distinctions computed
  std::size_t unrankable = 0;       // ... of which NULL (class without another member)
  std::size_t scores_written = 0;   // ... of which differed from the stored run and were written
  std::size_t vertex_maps_written = 0;  // (mesh, scale) vertex maps recomputed (meshes with a changed score)
  bool scores_were_fresh = false;   // nothing changed since the last recompute: nothing written
  double profile_seconds = 0, score_seconds = 0;
  // Approximate runs: FLANN indexes built from scratch (and why), points added to / removed
  // from stored indexes, time to load/update/build them and to search.
  std::size_t ann_built = 0, ann_added = 0, ann_removed = 0;
  std::vector<std::string> ann_build_reasons;
  double ann_index_seconds = 0, ann_search_seconds = 0;
};

// A read-only query's result, every value as text (NULL as absent) with its SQLite type.
struct QueryResult {
  enum class Type { null, integer, real, text, blob };
  struct Value {
    Type type = Type::null;
    std::string text;  // blobs: "<blob N bytes>"
  };
  std::vector<std::string> columns;
  std::vector<std::vector<Value>> rows;
};

// An open database. Not thread-safe: use one Database per thread (SQLite WAL lets readers in
// other processes or threads work while one writes).
class Database {
 public:
  // Opens (and with options.create, creates) the database at `path`, applying missing schema
  // migrations in one transaction. A database written by a newer version is refused and left
  // untouched. Errors: not_found (no file, create not set), corruption (not a distinct
  // database or damaged), not_supported (newer schema), io_error (cannot read/write).
  static Result<std::unique_ptr<Database>> open(const std::string& path, const OpenOptions& options = {});
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  const std::string& path() const;
  int schema_version() const;

  // Ingests mesh files and directories (recursively: .obj, .off, .ply). Each mesh is stored
  // with its regions and descriptors in the same transaction, so a mesh is either complete or
  // absent. Identical content is skipped; a different mesh under an existing name is an error
  // unless options.replace. A file that fails is reported in the result and skipped.
  // Errors (whole call): invalid_argument (bad options or no such path), io_error, corruption.
  Result<IngestReport> ingest(const std::vector<std::string>& paths, const IngestOptions& options = {});

  // Creates or replaces the classification `name` with `classification`'s classes; models are
  // matched to meshes by name, or by "m" + id (PSB files are m<ID>.obj). Absent models are
  // kept pending and attached when a mesh of that name is ingested.
  Result<ClassifyReport> classify(const std::string& name, const Classification& classification,
                                  const std::string& source = "");

  Result<std::vector<MeshRow>> meshes();
  Result<std::vector<ClassRow>> classes(const std::string& classification = "");
  // Removes meshes by name with everything derived from them; not_found names the first unknown.
  Result<std::size_t> remove(const std::vector<std::string>& names);
  // Moves `mesh` into `class_name` of `classification` (the class is created at the root if new).
  Status relabel(const std::string& classification, const std::string& mesh, const std::string& class_name);
  Result<StoreStatus> status(std::size_t stale_limit = 10);
  // Brings distance profiles, distinctions and vertex maps up to date for one parameter set
  // and classification, computing only what is stale: adding k meshes to m costs k x m
  // profile work, removing one none, a new or changed classification only re-ranking.
  // Profiles are committed per chunk of meshes, so an interrupted recompute resumes where it
  // stopped. Errors: invalid_argument (which classification or parameter set is ambiguous).
  Result<RecomputeReport> recompute(const RecomputeOptions& options = {});
  // Runs one read-only SQL statement. Errors: invalid_argument (bad SQL or a write).
  Result<QueryResult> query(const std::string& sql);

 private:
  struct Impl;
  explicit Database(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Parses the plain classification format: one "MESH CLASS" pair per line, '#' comments.
Result<Classification> parse_class_list(const std::string& text, const std::string& name);

}  // namespace distinct
