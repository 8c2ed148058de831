// A prepared retrieval's state (PreparedRetrieval::Impl): the targets' selected regions in a
// RegionMatcher, what they were prepared from, and the fusion's parts. Made by query.cpp
// (prepare_retrieval), used by query_run.cpp (retrieve). Internal to store/.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "distinct/evaluation.h"
#include "distinct/store.h"
#include "retrieval/retriever.h"
#include "store/corpus.h"
#include "store/sqlite.h"
#include "store/tables.h"

namespace distinct {

struct PreparedRetrieval::Impl {
  const void* owner = nullptr;     // the Database::Impl it was prepared from
  RetrievalQuery o;
  std::string classification, db_path, fingerprint;
  std::int64_t classification_id = 0, run_id = 0;  // run_id: the distinction selected by (0: none)
  detail::ParameterSetInfo ps;
  detail::SetRecipe recipe;
  std::size_t s1 = 0;
  std::vector<std::int64_t> ids;
  std::vector<std::string> names, class_names;
  std::vector<std::vector<std::uint32_t>> selected;  // per target: region point indices
  RegionMatcher matcher;
  // Fusion (RetrievalSettings::predicted_weight, centroid_weight): the targets' classes, the
  // targets as ranked meshes (ids, content hashes, positions: a stored query's profile rows
  // are read by them), and their centroid descriptors (targets x dim).
  std::vector<int> labels;
  detail::RankedMeshes targets;
  std::vector<float> centroid;
  std::size_t centroid_dim = 0;
  bool from_target_set = false;  // the targets came from a stored target set
  double seconds = 0;
};

namespace detail {

// What the targets of a prepared retrieval were read from: the meshes with fresh descriptors
// of the parameter set (ids, contents) and their classes. A query compares it again.
std::string corpus_fingerprint(const Connection& db, std::int64_t ps, std::int64_t cf);

}  // namespace detail
}  // namespace distinct
