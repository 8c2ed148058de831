// The store's side of retrieval (paper Sec. 5; docs/retrieval.md "How it ranks"): what `distinct eval` and
// queries read from the store as a RetrievalCorpus (retrieval/retriever.h), and what they keep
// there per mesh (saliency, centroid descriptors). Internal; store/evaluate.cpp and
// store/query.cpp are its users.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "distinct/descriptor.h"
#include "distinct/mesh.h"
#include "distinct/sample.h"
#include "retrieval/retriever.h"
#include "store/sqlite.h"
#include "store/tables.h"

namespace distinct::detail {

// How the meshes of a parameter set were sampled and described (its stored record).
struct SetRecipe {
  SamplingOptions sampling;
  HsdOptions hsd;
};

// What retrieval reads from the store: the classified meshes with fresh descriptors of one
// parameter set, in mesh id order.
struct Corpus : RetrievalCorpus {
  ParameterSetInfo ps;
  std::string classification, db_path;
  std::int64_t classification_id = 0;
  HsdOptions hsd;
  SamplingOptions sampling;
  std::vector<std::string> hashes, names, class_names;  // per mesh
  std::vector<std::int64_t> region_ids;         // n x P
  std::int64_t run_id = 0;                      // the exact dcg run the scores are from
  std::string run_computed_at;
};

// What load_corpus reads beyond the meshes and their classes. `run`: only check that the
// classification's exact distinction is fresh (and note its id), as `scores` does.
struct LoadWhat {
  bool regions = true, profiles = false, descriptors = false, scores = true, run = false;
  // Accept the newest exact run when stale (RetrievalQuery::allow_stale): absent scores are NaN.
  bool allow_stale = false;
};

// The corpus of parameter set ps_id (0: the only one) and a classification (empty: the only
// one): the header always; regions, scores (failing unless the exact distinction is fresh),
// descriptors and profiles as `what` says. Errors name the command that fixes them.
Corpus load_corpus(const Connection& db, const std::string& db_path, std::int64_t ps_id, const std::string& classification,
                   const LoadWhat& what);

// Per region of corpus `c` at `scale` (n x P): its smallest and second smallest stored profile
// distance to a mesh of another class (+infinity: none) and the mesh of the smallest (UINT32_MAX:
// none; ties: the lower index), streamed from table profiles in one scan: memory n x P, not the
// n x P x n of the profiles (what the other-class calibration needs, Retriever::set_nearest_other).
// Fails stale unless every pair of the corpus has a row of the meshes' contents; allow_stale:
// a missing one is no distance.
void nearest_other_class(const Connection& db, const Corpus& c, std::size_t scale, bool allow_stale, std::vector<float>& o1,
                         std::vector<float>& o2, std::vector<std::uint32_t>& a1);

// Mesh saliency per vertex of each mesh (ids, content hashes, names, geometry): the stored
// values where they are of the current content, else computed (in parallel) and, when the
// database is writable, stored in vertex_saliency.
std::vector<std::vector<float>> vertex_saliencies(Connection& db, bool writable, const std::vector<std::int64_t>& ids,
                                                  const std::vector<std::string>& hashes, const std::vector<std::string>& names,
                                                  const std::vector<Mesh>& meshes, unsigned threads);

// Saliency at every region centre of the corpus (n x P), from vertex_saliencies().
std::vector<double> region_saliency(Connection& db, bool writable, const Corpus& c, unsigned threads);

// The centroid descriptor of each mesh (ids, content hashes, names), n x dim: the stored ones
// where they are of the current content and descriptor, else computed from the stored
// geometry (in parallel) and, when the database is writable, stored in centroid_descriptors.
std::vector<float> stored_centroids(Connection& db, bool writable, const std::vector<std::int64_t>& ids,
                                    const std::vector<std::string>& hashes, const std::vector<std::string>& names,
                                    const HsdOptions& options, unsigned threads);

// The centroid descriptors of every corpus mesh, as n x n distances.
std::vector<float> centroid_distances(Connection& db, bool writable, const Corpus& c, unsigned threads);

}  // namespace distinct::detail
