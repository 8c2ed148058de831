// Recompute: brings a distinction run up to date, computing only what is stale (README
// "Distinction"). Stages, each in its own place:
//   inputs       parameter set, classification, ranked meshes, labels    store/tables.cpp
//   profiles     per scale: the stored ones read in one pass, which pairs are missing
//                (distinction/pair_cover.cpp), exact distance profiles for those
//                (distinction/profiles.cpp, paper Sec. 3.3), stored per pair (on a second
//                thread beside the kernel when from scratch) and patched into the matrix
//   scores       exact: distinctions() over each scale's matrix in memory (distinction/measures.cpp);
//                approx: the scale's FLANN index kept up to date (store/ann_store.cpp), the
//                stored neighbour lists brought up to date with it (searched or merged,
//                search_scale) and scored by neighbor_distinctions() (distinction/measures.cpp)
//   vertex maps  computed when read (store/read.cpp); stored only when asked, then for the
//                meshes with a changed score (distinction/vertex_maps.cpp, Sec. 3.4)
// This file only orders the stages and decides what is fresh: a profile pair while both
// meshes' content hashes match; a run while its classification version, ranked meshes,
// method and sigma match (a fresh run ends the recompute before anything is read). Profiles
// commit per chunk of meshes (a kill loses one chunk); a run is then updated in place,
// writing only the scores that changed.
#include "store/recompute.h"

#include "distinction/reuse_plan.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <set>
#include <tuple>
#include <unordered_map>
#include "distinct/profile_runner.h"
#include "distinction/pair_cover.h"
#include "store/ann_store.h"
#include "store/database_impl.h"
#include "store/schema.h"
#include "store/tables.h"
#include "util/clock.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct {
namespace detail {

Result<RecomputeReport> Recompute::run() {
  if (!(o_.sigma > 0) || !std::isfinite(o_.sigma)) return Status(ErrorCode::invalid_argument, "sigma must be positive");
  if (o_.approximate && (o_.neighbors == 0 || o_.checks < 0))
    return Status(ErrorCode::invalid_argument, "--neighbors must be positive and --checks not negative");
  resolve();
  if (meshes_.size() < 2) return report_;
  {  // Profiles kept while they fit the budget: m (m - 1) pairs a scale of points floats and a row's keys.
    const double m = double(meshes_.size());
    const double bytes = m * (m - 1) * double(scale_idx_.size()) * (double(ps_.points) * sizeof(float) + kProfileRowOverhead);
    free_ = !o_.approximate && bytes > double(o_.profile_budget);
    report_.profiles_stored = !o_.approximate && !free_;
  }
  // Profiles gone wholesale (the table dropped and made again, or emptied, by hand) while a
  // run stands: every pair is computed again, on the full path (evaluation reads them all).
  profiles_lost_ = !o_.approximate && !free_ && std::any_of(scale_idx_.begin(), scale_idx_.end(), [&](std::size_t si) {
                     return !detail::profiles_exist(db_, ps_.id, si);
                   });
  // The integrity check covers what this run can write, not the whole file (at 907 meshes
  // the profiles are 2.2 GB of 3.5 and a relabel writes none of them): the run, its scores
  // and maps, the ANN tables when approximate; the profiles just before pairs are stored.
  std::vector<std::string> tables{"distinction_runs", "distinctions", "vertex_maps", "run_ranks", "run_mate_keys", "removed_meshes"};
  if (o_.approximate) tables.insert(tables.end(), {"ann_indexes", "ann_neighbor_lists", "ann_removed_points"});
  // A run computed from these very inputs is the answer: nothing is read or computed (its
  // scores came from fresh profiles; profiles missing since are computed when next needed).
  if (run_is_fresh(tables)) {
    report_.scores_were_fresh = true;
    return report_;
  }
  // Pairs will be stored when a ranked mesh is new to the run (or there is none): then the
  // profiles are checked in the same pass, beside the reads (otherwise just before storing).
  std::vector<std::string> first = tables;
  if (!o_.approximate && !free_ && meshes_new_to_run()) {
    first.push_back("profiles");
    profiles_checked_ = true;
  }
  if (check_) checked_ = std::async(std::launch::async, check_, first);
  const auto t_prof = Clock::now();
  std::vector<std::vector<double>> scores(ps_.scales.size());
  ranks_.assign(ps_.scales.size(), {});
  if (!o_.approximate && !rerank_relabelled() && !rank_joined_left()) {
    ranks_.assign(ps_.scales.size(), {});
    report_.rows_ranked = report_.rows_rescored = 0;
    for (std::size_t scale : scale_idx_)
      if (Status s = update_profiles(scale); !s.ok()) return s;
  }
  if (!o_.approximate) {
    const std::size_t m = meshes_.size(), all = m * (m - 1) * scale_idx_.size();
    report_.pairs_reused = free_ ? 0 : all - std::min(report_.pairs_computed, all);
  }
  report_.profile_seconds = seconds_since(t_prof) - early_score_seconds_;
  const auto t_score = Clock::now();
  regions();
  await_check();
  if (o_.approximate)
    if (Status s = approximate_scores(scores); !s.ok()) return s;
  if (Status s = write_run(scores); !s.ok()) return s;
  report_.score_seconds = seconds_since(t_score) + early_score_seconds_;
  return report_;
}

void Recompute::resolve() {
  ps_ = detail::resolve_parameter_set(db_, o_.parameter_set);
  cf_ = detail::resolve_classification(db_, o_.classification);
  if (o_.scales.empty()) {
    for (std::size_t i = 0; i < ps_.scales.size(); ++i) scale_idx_.push_back(i);
  } else {
    for (double want : o_.scales) scale_idx_.push_back(detail::scale_index(ps_, want));
  }
  meshes_ = detail::ranked_meshes(db_, ps_.id);
  report_.meshes = meshes_.size();
  if (o_.approximate) report_.ann_checks = checks();
  inputs_.labels = detail::class_ids(db_, cf_.id, meshes_);
  labels_ = detail::dense_labels(inputs_.labels);
  key_ = {ps_.id, cf_.id, measure_name(o_.measure),
          o_.approximate ? "approx checks=" + std::to_string(checks()) + " " + o_.ann.describe() : std::string("exact"),
          o_.approximate ? std::int64_t(o_.neighbors) : 0};
  inputs_.classification_version = cf_.version;
  inputs_.fingerprint = meshes_.fingerprint();
  inputs_.sigma = o_.sigma;
  exact_.assign(ps_.scales.size(), {});
  row_mesh_.resize(meshes_.size() * ps_.points);
  for (std::size_t i = 0; i < row_mesh_.size(); ++i) row_mesh_[i] = std::uint32_t(i / ps_.points);
}

DescriptorSet Recompute::load_descriptors(std::size_t scale) {
  if (x_scale_ != scale) {  // (the descriptors do not change during a recompute)
    const auto t_read = Clock::now();
    detail::read_scale_descriptors(db_, ps_, scale, regions(), x_);
    report_.descriptor_read_seconds += seconds_since(t_read);
    x_scale_ = scale;
  }
  DescriptorSet set;
  set.data = x_;
  set.dimension = ps_.dimension;
  set.mesh_offsets.resize(meshes_.size() + 1);
  for (std::size_t l = 0; l <= meshes_.size(); ++l) set.mesh_offsets[l] = l * ps_.points;
  return set;
}

const detail::RegionTable& Recompute::regions() {
  if (regions_.ids.empty()) regions_ = detail::read_regions(db_, ps_, meshes_);
  return regions_;
}

const detail::MeshIdRanges& Recompute::ranges() {
  if (!ranges_) ranges_ = detail::mesh_id_ranges(regions(), ps_.points);
  return *ranges_;
}

void Recompute::await_check() {
  if (!checked_.valid()) return;
  detail::fail_if_damaged(db_.path(), checked_.get());
}

bool Recompute::run_is_fresh(const std::vector<std::string>& tables) {
  const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
  if (!run) return false;
  const detail::RunInputs& in = run->inputs;
  if (in.classification_version != inputs_.classification_version || in.fingerprint != inputs_.fingerprint ||
      in.sigma != inputs_.sigma)
    return false;
  if (detail::run_score_count(db_, run->id) != meshes_.size() * ps_.points * scale_idx_.size()) return false;
  if (profiles_lost_) return false;
  // Maps asked to be stored and some missing (the run was computed without): written then.
  if (o_.store_vertex_maps) {
    const std::vector<std::size_t> have = detail::vertex_map_counts(db_, run->id, meshes_);
    for (std::size_t n : have)
      if (n != scale_idx_.size()) return false;
  }
  // A run of an earlier schema: its labels are the current ones (the version is the same).
  if (in.labels.empty()) {
    if (check_) detail::fail_if_damaged(db_.path(), check_(tables));
    detail::set_run_labels(db_, run->id, inputs_.labels);
  }
  return true;
}

bool Recompute::meshes_new_to_run() {
  const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
  if (!run) return true;
  if (run->inputs.fingerprint == inputs_.fingerprint) return false;
  std::vector<std::int64_t> ids;
  std::vector<std::string> hashes;
  if (!detail::parse_fingerprint(run->inputs.fingerprint, ids, hashes)) return true;
  std::unordered_map<std::int64_t, std::string> was;
  for (std::size_t i = 0; i < ids.size(); ++i) was.emplace(ids[i], hashes[i]);
  for (const detail::RankedMesh& mesh : meshes_.meshes) {
    const auto it = was.find(mesh.id);
    if (it == was.end() || it->second != mesh.hash) return true;
  }
  return false;
}


}  // namespace detail


Result<RecomputeReport> Database::recompute(const RecomputeOptions& options) {
  return detail::guarded([&]() -> Result<RecomputeReport> {
    impl_->require_writable();
    if (options.approximate && options.ann.kind == AnnParams::Kind::kdtree)
      return Status(ErrorCode::invalid_argument,
                    "approximate distinction keeps a kmeans or ivfpq index (" + options.ann.describe() +
                        " is not reproducible and is not read back)");
    detail::Connection& db = *impl_->db;
    std::vector<std::string> restored;
    for (const detail::SchemaObject& o : detail::restore_schema(db)) restored.push_back(o.type + " " + o.name);
    // Recompute reads the whole profile table (and all descriptors) per scale.
    const detail::ScopedMmap mapped(db, options.memory_map);
    detail::Recompute::Check check;
    if (options.check_integrity)
      check = [path = impl_->path](const std::vector<std::string>& tables) {
        const detail::Connection own(path, false, true);
        return detail::damage(own, tables);
      };
    Result<RecomputeReport> report = detail::Recompute(db, options, std::move(check)).run();
    if (report.ok()) report->restored = std::move(restored);
    return report;
  });
}

}  // namespace distinct
