// The store's long jobs: the options and reports of ingest, classify and recompute (paper
// Sec. 3.1-3.4 through the store). Part of distinct/store.h (which includes it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "distinct/ann.h"
#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/profile_runner.h"
#include "distinct/status.h"

namespace distinct {

struct IngestProgress {
  std::size_t done = 0, total = 0;  // files finished / to do
  std::string current;              // file just finished
};

struct IngestFailure {
  std::string path;
  Status status;
};

struct IngestOptions {
  // Region sampling: a database remembers how it was made. Each of points, seed and scales
  // left unset is taken from the base parameter set: `parameter_set` if given, else the
  // database's only one, else (an empty database) the defaults of SamplingOptions and
  // DescribeOptions (128 points, seed 1, scales 0.25, 0.5, 1, 2). Setting one to a value other
  // than the base set's makes (or reuses) another parameter set; IngestReport says which.
  // With several parameter sets and no `parameter_set`, all three must be set.
  std::int64_t parameter_set = 0;
  std::optional<std::uint32_t> points;        // regions per mesh, 1 .. kMaxRegionPoints
  std::optional<std::uint64_t> seed;          // sampling seed
  std::optional<std::vector<double>> scales;  // region radius / radius_max, each positive, finite, <= 100
  HsdOptions hsd;                 // descriptor parameters (not remembered: other values are another set)
  bool replace = false;           // a different mesh under an existing name replaces it
  bool keep_duplicates = false;   // store identical content under another name too (benchmarks
                                  // such as SHREC 2007 and the PSB contain exact copies)
  std::string classification;     // with class_name: put every ingested mesh into this class
  std::string class_name;
  unsigned threads = 2;           // descriptor workers
  std::size_t batch = 8;          // meshes per write transaction
  bool check_integrity = true;    // PRAGMA quick_check before writing: corruption if damaged
  std::function<void(const IngestProgress&)> progress;  // called from the calling thread
};

struct IngestReport {
  std::size_t files = 0;       // mesh files found
  std::size_t added = 0, replaced = 0, duplicates = 0;
  std::size_t described = 0;   // stored meshes that got descriptors for this parameter set
  std::int64_t parameter_set_id = 0;   // the set described with (0: nothing was stored)
  bool parameter_set_created = false;  // ... created by this ingest
  std::size_t parameter_sets_before = 0;  // sets the database had before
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
  bool unchanged = false;             // the import equals what was stored: nothing was written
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
  // Vertex maps (Sec. 3.4) are computed when read (Database::vertex_map), from the run's scores.
  // With store_vertex_maps the run also keeps them in the vertex_maps table (for SQL readers),
  // rewriting those of the meshes with a changed score; without it the run's stored maps are
  // dropped (an add or remove changes most meshes' scores: rewriting every map was half of it).
  bool store_vertex_maps = false;
  std::size_t chunk_meshes = 32;    // profile work committed per transaction
  // Without profiles: meshes per counted tile (distinct/profile_runner.h, CountTile); 0: about
  // 16,384 descriptors a tile (the kernel's serial part per tile is then ~2% of its work).
  std::size_t tile_meshes = 0;
  // Exact runs store their distance profiles (what `eval`, the strict protocol and cheap
  // relabels and removals read) while they would take at most this many bytes (estimated:
  // meshes x (meshes - 1) x scales pairs of points floats plus a row's keys); above it the run
  // keeps only each region's class-mate distances and ranks (docs/scale.md "Exact without
  // profiles"): the same scores, O(meshes x points) storage. 0: never store profiles.
  std::uint64_t profile_budget = std::uint64_t(4) << 30;
  bool memory_map = false;          // read the database through mmap, not read() (slower here: docs/measurements.md)
  // Approximate distinction (docs/approximate.md "Approximate distinction"): rank meshes by each
  // descriptor's `neighbors` nearest descriptors from the scale's FLANN index instead of
  // all-pairs profiles. No profiles are computed or stored; the index is kept in the database.
  bool approximate = false;
  std::size_t neighbors = 256;
  // Search effort per query (recall vs time): FLANN leaves visited, or faiss lists probed;
  // 0: the index's default (AnnParams::default_checks).
  int checks = 0;
  AnnParams ann;                    // kmeans (FLANN, the default) or ivfpq (faiss)
  unsigned threads = 2;
  // PRAGMA quick_check of what the run writes before writing it (the schema and freelist, the
  // run's tables, the profiles before pairs are stored): corruption if damaged. Damage
  // elsewhere in the file is left to `status` / Database::status(check), which reads every page.
  bool check_integrity = true;
  std::function<void(const RecomputeProgress&)> progress;
  // Who computes the exact profiles' chunks, the counted tiles and the approximate searches
  // (distinct/profile_runner.h); null: this process. Not owned; distinct-mpi passes its MPI runner.
  ProfileRunner* runner = nullptr;
};

struct RecomputeReport {
  std::size_t meshes = 0;           // meshes with fresh descriptors: the ranked database
  std::size_t pairs_computed = 0;   // (mesh, target, scale) profiles computed now
  bool profiles_stored = false;     // an exact run that keeps its profiles (within profile_budget)
  std::size_t pairs_reused = 0;     // ... found fresh in the database
  std::size_t scores = 0;           // (region, scale) distinctions computed
  std::size_t unrankable = 0;       // ... of which NULL (class without another member)
  std::size_t scores_written = 0;   // ... of which differed from the stored run and were written
  // (region, scale) profile rows ranked now: all of them, but after a relabel only those of
  // the classes a mesh left or joined (the others cannot change; docs/measurements.md "Incremental steps").
  std::size_t rows_ranked = 0;
  // (region, scale) re-scored from the run's stored class-mate ranks and the distances to the
  // meshes added or removed since, without reading their profile rows (docs/distinction.md).
  std::size_t rows_rescored = 0;
  std::size_t vertex_maps_written = 0;  // (mesh, scale) vertex maps stored (store_vertex_maps: meshes with a changed score)
  bool scores_were_fresh = false;   // nothing changed since the last recompute: nothing written
  // Tables, indexes and triggers the file lacked (dropped outside distinct) and made again,
  // empty, before the run: what they held is recomputed (the run is not taken as fresh).
  std::vector<std::string> restored;
  double profile_seconds = 0, score_seconds = 0;
  // Where the profile time goes: reading descriptors, the distance kernel, writing profile rows
  // (including their commits; from scratch on a second thread while the kernel runs, so
  // only the time the kernel then waited for the writes adds to the whole).
  double descriptor_read_seconds = 0, kernel_seconds = 0, profile_write_seconds = 0, profile_write_wait_seconds = 0;
  double profile_read_seconds = 0;  // reading the stored profiles (values and freshness), one pass per scale
  double vertex_map_seconds = 0;  // computing and writing vertex maps (part of score_seconds)
  // Approximate runs: FLANN indexes built from scratch (and why), points added to / removed
  // from stored indexes, time to load/update/build them and to search.
  std::size_t ann_built = 0, ann_added = 0, ann_removed = 0;
  int ann_checks = 0;  // the search effort used (RecomputeOptions::checks, or the index's default for 0)
  std::vector<std::string> ann_build_reasons;
  // Approximate runs' neighbour lists (one per region and scale; docs/approximate.md "Approximate
  // distinction"): searched in the index (new meshes, lists holding a removed point, all after
  // a rebuild), merged with the points added since they were searched (the other lists
  // when points were added), and kept as stored (the rest: a relabel searches nothing).
  std::size_t ann_lists_searched = 0, ann_lists_merged = 0, ann_lists_kept = 0;
  // ann_index_seconds: reading, updating and storing indexes, and waiting for builds (a scale's
  // index is built on a second thread while the scale before it is searched).
  double ann_index_seconds = 0, ann_search_seconds = 0;
};

}  // namespace distinct
