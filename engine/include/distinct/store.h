// The store: one SQLite file holding meshes (with geometry), classifications, descriptor
// parameter sets, regions and descriptors, and what each derived row was computed from.
// Schema: migrations/*.sql, views: sql/views.sql, both documented in the README.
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
#include "distinct/classification.h"
#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/evaluation.h"
#include "distinct/profile_runner.h"
#include "distinct/status.h"
#include "distinct/store_reads.h"
#include "distinct/store_rows.h"
#include "distinct/store_work.h"

namespace distinct {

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
  // Removes meshes by name with everything derived from them; not_found names the first unknown
  // (nothing is removed then). A name given twice is removed once.
  Result<std::size_t> remove(const std::vector<std::string>& names);
  // Moves `mesh` into `class_name` of `classification` (the class is created at the root if
  // new). An unknown classification is not_found unless `create_classification` is set, so a
  // mistyped name does not silently start a new one. An empty name is the only
  // classification (invalid_argument when there are several), or "default" when there is none
  // and `create_classification` is set.
  Status relabel(const std::string& classification, const std::string& mesh, const std::string& class_name,
                 bool create_classification = false);
  // With `check`, also reads every page (PRAGMA quick_check, ~0.7 s per GB cached, up to
  // ~20 s per GB from disk) and reports damage in StoreStatus::damage.
  // Tables, indexes and triggers missing from the file (dropped outside distinct) are always
  // reported in StoreStatus::damage (recompute makes them again). With `deep`, also every
  // stored blob's size against what its row says it holds (geometry, descriptors and their
  // count per region, profiles, vertex maps, index slots): a shortened blob is damage even
  // where SQLite's pages are sound.
  Result<StoreStatus> status(std::size_t stale_limit = 10, bool check = true, bool deep = false);
  // Brings distance profiles, distinctions and vertex maps up to date for one parameter set
  // and classification, computing only what is stale: adding k meshes to m costs k x m
  // profile work, removing one none, a new or changed classification only re-ranking.
  // Profiles are committed per chunk of meshes, so an interrupted recompute resumes where it
  // stopped. Errors: invalid_argument (bad options; several parameter sets or classifications
  // and none chosen; a scale the parameter set lacks; a read-only database), not_found (no
  // parameter set or classification, or not the one named), corruption (stored rows that do
  // not match their parameter set), io_error and resource_limit (the disk or memory).
  Result<RecomputeReport> recompute(const RecomputeOptions& options = {});
  // Runs one read-only SQL statement: SELECT, WITH, EXPLAIN, and read-only PRAGMAs that
  // inspect the schema or the file (table_info, index_list, integrity_check, user_version,
  // ...). ATTACH, DETACH, pragmas that set anything, fts3_tokenizer() and load_extension()
  // are refused by an authorizer before the statement runs (docs/store.md "SQL"). Errors:
  // invalid_argument (bad SQL, a write, a refused operation, more than one statement),
  // resource_limit (a limit of `limits` was reached; the message names it).
  // `parameters` are bound to the statement's `?`s in order (as many as it has).
  Result<QueryResult> query(const std::string& sql, const QueryLimits& limits = {},
                            const std::vector<QueryParameter>& parameters = {});

  // Reads (any database, read-only ones included). Errors common to all: not_found (no such
  // mesh, parameter set, classification or run), invalid_argument (an ambiguous default: the
  // database has several parameter sets or classifications; a scale the set lacks),
  // corruption (stored rows that do not match their schema).
  //
  // The stored mesh, by name or by id.
  Result<StoredMesh> mesh(const std::string& name);
  Result<StoredMesh> mesh(std::int64_t id);
  // The regions of `mesh` for `parameter_set` (0: the only one).
  Result<StoredRegions> regions(const std::string& mesh, std::int64_t parameter_set = 0);
  // Its descriptors at one scale (a value of the set's scales), or at all with nullopt.
  Result<StoredDescriptors> descriptors(const std::string& mesh, std::int64_t parameter_set = 0,
                                        std::optional<double> scale = std::nullopt);
  // Every fresh descriptor of one scale of a parameter set, in one pass (for retrieval and
  // evaluation, which load a database at a time).
  Result<ScaleDescriptors> scale_descriptors(double scale, std::int64_t parameter_set = 0);
  // The stored FLANN index of the scale of `fresh` (scale_descriptors' result, whose rows give
  // the index its points); see StoredAnnIndex. Errors: only reading ones (an unusable index
  // is a result, not an error).
  Result<StoredAnnIndex> stored_ann_index(const ScaleDescriptors& fresh);
  // The distinction of each region of `mesh` from the run `query` names, with the run's
  // freshness. Errors also: stale (the run is out of date and !query.allow_stale), not_found
  // (no run: recompute first).
  Result<RegionScores> region_scores(const std::string& mesh, const ScoreQuery& query = {});
  // The vertex map of `mesh` from that run; errors as region_scores, and not_found when the
  // run was computed without vertex maps.
  Result<StoredVertexMap> vertex_map(const std::string& mesh, const ScoreQuery& query = {});
  // The `lower` and `upper` quantiles (0 <= lower <= upper <= 1; nearest rank) of the region
  // scores of the run `query` names at its scale, over every mesh. Errors as region_scores,
  // invalid_argument for quantiles out of order or range, not_found when the run has no
  // rankable score at that scale.
  Result<ScoreRange> score_range(const ScoreQuery& query = {}, double lower = kScoreRangeLower,
                                 double upper = kScoreRangeUpper);

  // ---- Retrieval (paper Sec. 5; distinct/evaluation.h, docs/retrieval.md "How it ranks") ----
  //
  // Leave-one-out retrieval over every classified mesh with fresh descriptors: each query
  // ranks every other mesh, each represented by the regions its method selects, and the
  // lists are scored as the PSB tools do. Needs the exact distinction (dcg) of the
  // classification and its distance profiles: errors not_found / stale name the recompute
  // command; invalid_argument for K = 0, K above the regions selected, or nothing to rank.
  Result<EvaluationReport> evaluate(const EvaluationOptions& options = {});
  // A descriptor map learned from this database's classified meshes (distinct/projection.h),
  // to describe a database with (IngestOptions::hsd.projection): another one, or this one for
  // queries from outside it. Its trained_on names every classified mesh's content: a metric
  // fitted on the meshes it later ranks has seen those queries' classes (projection_use).
  // Errors: not_found (no such classification or parameter set), invalid_argument (nothing to
  // learn from).
  Result<LearnedProjection> learn_projection(const std::string& classification = "", std::int64_t parameter_set = 0,
                                             const ProjectionLearning& options = {});
  // Whether a parameter set's descriptors are mapped by a learned projection, and how many of
  // a classification's members (classified meshes with descriptors: evaluate's queries) the
  // map was learned on. Errors: not_found (no such classification or parameter set).
  Result<ProjectionUse> projection_use(const std::string& classification = "", std::int64_t parameter_set = 0);
  // The meshes of the store ranked for one query: a stored mesh by name (left out of the
  // targets), or any mesh (sampled and described like the store's meshes). Target regions
  // are selected by the stored scores (the paper's protocol). Errors as evaluate, and
  // invalid_argument for a mesh the descriptor cannot describe.
  Result<RetrievalReport> retrieve(const std::string& mesh, const RetrievalQuery& query = {});
  Result<RetrievalReport> retrieve(const Mesh& mesh, const std::string& label, const RetrievalQuery& query = {});
  // Mesh saliency (Lee et al. 2005) at every vertex of `mesh`: the stored values
  // (vertex_saliency, shared with retrieval's saliency selection) when they are of the mesh's
  // current content, else computed and, unless the database is read-only, stored.
  Result<std::vector<float>> vertex_saliency(const std::string& mesh);
  // For many queries: read the targets' selection and descriptors (and build the FLANN index
  // when `settings.search` is flann) once, then answer each query from memory. A query
  // through `prepared` fails with `stale` when the distinction it selected by, the meshes or
  // their classes changed since, and with invalid_argument when it was prepared from another
  // open database. Errors of prepare_retrieval as retrieve's.
  Result<PreparedRetrieval> prepare_retrieval(const RetrievalQuery& query = {});
  Result<RetrievalReport> retrieve(const std::string& mesh, const PreparedRetrieval& prepared);
  Result<RetrievalReport> retrieve(const Mesh& mesh, const std::string& label, const PreparedRetrieval& prepared);

  // The store's state, opaque outside the library (store/database_impl.h).
  struct Impl;

 private:
  explicit Database(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace distinct

