// Persisted FLANN indexes (issue 4): validated before FLANN reads them
// (../shared/reference/libraries.md: a bad stream terminates the process), updated with added
// and removed descriptors, rebuilt when their parameters change or they drift too far from
// their last build.
#include "store/ann_store.h"

#include <algorithm>
#include <cstring>
#include <unordered_map>

#include "store/schema.h"
#include "util/failure.h"
#include "util/sha256.h"

namespace distinct::detail {

namespace {

// The removed points of an index (kept by the trigger of migrations/0011 when their region
// went): writes the vectors of the tree's into `dataset` and returns which slots are removed
// (also where the region id was given to a new region since). A removal not yet matched to
// its point is matched by the region id its slot still holds; one of a point beside the tree
// (searched exhaustively: its vector is not needed) or of no point is dropped.
std::vector<char> removed_points(Connection& db, std::int64_t parameter_set, std::size_t scale,
                                 std::span<const std::int64_t> slots, std::size_t base, std::size_t dimension,
                                 std::vector<float>& dataset) {
  std::vector<char> gone(slots.size(), 0);
  std::unordered_map<std::int64_t, std::size_t> slot_of;
  for (std::size_t k = 0; k < slots.size(); ++k)
    if (slots[k] != 0) slot_of[slots[k]] = k;
  std::vector<std::pair<std::int64_t, std::size_t>> found;  // (row, point)
  std::vector<std::int64_t> drop;
  {
    Statement s = db.prepare(statement("ann_removed_points"));
    s.bind(1, parameter_set).bind(2, std::int64_t(scale));
    while (s.step()) {
      std::size_t k = SIZE_MAX;
      if (s.type(2) != SQLITE_NULL) {
        if (s.integer(2) >= 0 && std::size_t(s.integer(2)) < slots.size()) k = std::size_t(s.integer(2));
      } else if (auto it = slot_of.find(s.integer(1)); it != slot_of.end()) {
        k = it->second;
        slot_of.erase(it);
        found.emplace_back(s.integer(0), k);
      }
      if (k != SIZE_MAX) gone[k] = 1;
      const auto value = s.blob(3);
      if (k == SIZE_MAX || k >= base || value.size() != dimension * sizeof(float)) {
        drop.push_back(s.integer(0));
        continue;
      }
      std::memcpy(dataset.data() + k * dimension, value.data(), value.size());
    }
  }
  for (const auto& [row, k] : found)
    if (k < base) db.prepare(statement("set_ann_removed_point")).bind(1, row).bind(2, std::int64_t(k)).run();
  for (std::int64_t row : drop) db.prepare(statement("drop_ann_removed_point")).bind(1, row).run();
  return gone;
}

// The library that wrote an index of these parameters, as column flann_version holds it:
// FLANN's version, or "faiss 1.7.3" for an ivfpq index.
bool is_faiss(const std::string& algorithm) {
  AnnParams p;
  return AnnParams::parse(algorithm, p) && p.kind == AnnParams::Kind::ivfpq;
}
std::string library_version(const std::string& algorithm) {
  return is_faiss(algorithm) ? std::string("faiss ") + AnnIndex::faiss_version() : std::string(AnnIndex::flann_version());
}

}  // namespace

bool read_ann_tree(Connection& db, std::int64_t parameter_set, std::size_t scale, std::size_t dimension,
                   const std::string& params, StoredAnnTree& out, std::string& why) {
  Statement s = db.prepare(statement("ann_index"));
  s.bind(1, parameter_set).bind(2, std::int64_t(scale));
  if (!s.step()) {
    why = "no index yet";
    return false;
  }
  out.params = s.text(0);
  if (!params.empty() && out.params != params) {
    why = "parameters changed (" + out.params + " -> " + params + ")";
    return false;
  }
  if (s.text(1) != library_version(out.params)) {
    why = "written by " + std::string(is_faiss(out.params) ? "" : "FLANN ") + s.text(1);
    return false;
  }
  if (std::size_t(s.integer(2)) != dimension) {
    why = "dimension changed";
    return false;
  }
  const auto slots = s.blob(3);
  const auto data = s.blob(5);
  if (slots.size() % sizeof(std::int64_t) != 0 || slots.empty()) {
    why = "damaged: bad slot list";
    return false;
  }
  if (sha256_hex(data.data(), data.size()) != s.text(6)) {
    why = "damaged: checksum mismatch";
    return false;
  }
  const std::int64_t base = s.integer(4);
  if (base <= 0 || std::size_t(base) > slots.size() / sizeof(std::int64_t)) {
    why = "damaged: bad base point count";
    return false;
  }
  out.slots.resize(slots.size() / sizeof(std::int64_t));
  std::memcpy(out.slots.data(), slots.data(), slots.size());
  out.base = std::size_t(base);
  out.tree.assign(data.begin(), data.end());
  out.sha256 = s.text(6);
  return true;
}

void build_ann_index(AnnSync& sync, std::span<const float> rows, std::size_t dimension, const AnnParams& params) {
  Result<AnnIndex> r = AnnIndex::build(rows, dimension, params);
  if (!r.ok()) fail(r.status().code(), r.status().message());
  sync.index = std::move(r).value();
}

void store_ann_index(Connection& db, std::int64_t parameter_set, std::size_t scale, const AnnParams& params,
                     std::size_t dimension, AnnSync& sync) {
  Result<std::vector<std::uint8_t>> saved = sync.index.save();
  if (!saved.ok()) fail(saved.status().code(), saved.status().message());
  sync.sha256 = sha256_hex(saved->data(), saved->size());
  db.prepare(statement("put_ann_index"))
      .bind(1, parameter_set)
      .bind(2, std::int64_t(scale))
      .bind(3, params.describe())
      .bind(4, library_version(params.describe()))
      .bind(5, std::int64_t(dimension))
      .bind_blob(6, sync.slots.data(), sync.slots.size() * sizeof(std::int64_t))
      .bind(7, std::int64_t(sync.built_points))
      .bind_blob(8, saved->data(), saved->size())
      .bind(9, sync.sha256)
      .run();
}

AnnSync sync_ann_index(Connection& db, std::int64_t parameter_set, std::size_t scale, const AnnParams& params,
                       std::span<const float> rows, std::size_t dimension, std::span<const std::int64_t> region_ids,
                       bool defer_build) {
  AnnSync out;
  const std::size_t n = region_ids.size();
  if (rows.size() != n * dimension) fail(ErrorCode::internal, "sync_ann_index: rows do not match region ids");
  std::unordered_map<std::int64_t, std::size_t> row_of;
  for (std::size_t i = 0; i < n; ++i) row_of[region_ids[i]] = i;
  std::size_t built_points = 0;
  bool loaded = false;
  std::vector<char> gone;  // slots whose region was removed (ann_removed_points)
  {
    StoredAnnTree tree;
    if (read_ann_tree(db, parameter_set, scale, dimension, params.describe(), tree, out.why_built)) {
      out.slots = std::move(tree.slots);
      const std::size_t base = tree.base;
      // The dataset in slot order: the regions' descriptors, and for the tree's removed
      // points the descriptors they were built with (FLANN still visits them).
      std::vector<float> dataset(out.slots.size() * dimension, 0.0f);
      gone = removed_points(db, parameter_set, scale, out.slots, base, dimension, dataset);
      for (std::size_t k = 0; k < out.slots.size(); ++k) {
        auto it = gone[k] ? row_of.end() : row_of.find(out.slots[k]);
        if (it != row_of.end())
          std::memcpy(dataset.data() + k * dimension, rows.data() + it->second * dimension, dimension * sizeof(float));
      }
      Result<AnnIndex> r = AnnIndex::load(tree.tree, std::move(dataset), dimension, params, base);
      if (!r.ok()) {
        out.why_built = "damaged: " + r.status().message();
        out.slots.clear();
      } else {
        out.index = std::move(r).value();
        out.sha256 = tree.sha256;
        built_points = base;
        loaded = true;
      }
    }
  }
  if (loaded) {
    // Removed: slots whose region is gone (or was removed before). Added: regions without a slot.
    std::vector<char> present(n, 0);
    for (std::size_t k = 0; k < out.slots.size(); ++k) {
      auto it = out.slots[k] == 0 || gone[k] ? row_of.end() : row_of.find(out.slots[k]);
      if (it == row_of.end() || present[it->second]) {
        if (out.slots[k] != 0) ++out.removed;
        out.index.remove(k);
        out.slots[k] = 0;
      } else {
        present[it->second] = 1;
      }
    }
    std::vector<float> fresh;
    for (std::size_t i = 0; i < n; ++i)
      if (!present[i]) {
        fresh.insert(fresh.end(), rows.begin() + std::ptrdiff_t(i * dimension), rows.begin() + std::ptrdiff_t((i + 1) * dimension));
        out.slots.push_back(region_ids[i]);
        ++out.added;
      }
    if (Status st = out.index.add(fresh); !st.ok()) fail(st.code(), st.message());
    // Points added since the build are searched exhaustively, and the tree was shaped by
    // the points of the build; its removed points are still visited (and dropped from the
    // results), so lists near them come out short: rebuild once the additions or the
    // removals reach an eighth of the tree.
    const std::size_t added_since = out.index.points() - out.index.base_points();
    std::size_t removed_base = 0;
    for (std::size_t k = 0; k < out.index.base_points(); ++k) removed_base += !out.index.is_live(k);
    if (8 * added_since > built_points) {
      loaded = false;
      out.why_built = "points added since the build reached 1/8 of it";
    } else if (8 * removed_base > built_points) {
      loaded = false;
      out.why_built = "points removed since the build reached 1/8 of it";
    }
  }
  if (!loaded) {
    if (n == 0) fail(ErrorCode::invalid_argument, "no descriptors to index");
    db.prepare(statement("drop_ann_removed_points")).bind(1, parameter_set).bind(2, std::int64_t(scale)).run();
    out.slots.assign(region_ids.begin(), region_ids.end());
    out.built = true;
    out.added = n;
    built_points = n;
  }
  out.built_points = built_points;
  if (out.built && defer_build) return out;
  if (out.built) build_ann_index(out, rows, dimension, params);
  if (out.built || out.added > 0 || out.removed > 0) store_ann_index(db, parameter_set, scale, params, dimension, out);
  return out;
}

}  // namespace distinct::detail

namespace distinct::detail {

std::vector<NeighborListStamp> read_neighbor_lists(Connection& db, std::int64_t parameter_set, std::size_t scale,
                                                   const std::string& search, const RankedMeshes& meshes, std::size_t points,
                                                   std::size_t k, std::vector<std::size_t>& ids) {
  std::vector<NeighborListStamp> out(meshes.size());
  ids.assign(meshes.size() * points * k, SIZE_MAX);
  std::vector<std::int64_t> unranked;
  {
    Statement s = db.prepare(statement("neighbor_lists"));
    s.bind(1, parameter_set).bind(2, std::int64_t(scale)).bind(3, search);
    while (s.step()) {
      const std::size_t l = meshes.find(s.integer(0));
      if (l == SIZE_MAX) {
        unranked.push_back(s.integer(0));
        continue;
      }
      const auto blob = s.blob(4);
      if (blob.size() != points * k * sizeof(std::int32_t) || s.integer(3) < 0) continue;  // damaged: searched again
      NeighborListStamp& st = out[l];
      st.present = true;
      st.content_hash = s.text(1);
      st.index_sha256 = s.text(2);
      st.index_points = std::size_t(s.integer(3));
      std::size_t* to = ids.data() + l * points * k;
      for (std::size_t j = 0; j < points * k; ++j) {
        std::int32_t v;
        std::memcpy(&v, blob.data() + j * sizeof v, sizeof v);
        to[j] = v < 0 ? SIZE_MAX : std::size_t(v);
      }
    }
  }
  for (std::int64_t id : unranked)
    db.prepare(statement("drop_neighbor_lists_of_mesh")).bind(1, parameter_set).bind(2, std::int64_t(scale)).bind(3, search).bind(4, id).run();
  return out;
}

void write_neighbor_lists(Connection& db, std::int64_t parameter_set, std::size_t scale, const std::string& search,
                          const RankedMesh& mesh, const std::string& index_sha256, std::size_t index_points,
                          std::span<const std::size_t> ids) {
  std::vector<std::int32_t> blob(ids.size());
  for (std::size_t j = 0; j < ids.size(); ++j) {
    if (ids[j] != SIZE_MAX && ids[j] > std::size_t(INT32_MAX)) fail(ErrorCode::invalid_argument, "an index of more than 2^31 points");
    blob[j] = ids[j] == SIZE_MAX ? -1 : std::int32_t(ids[j]);
  }
  db.prepare(statement("put_neighbor_lists"))
      .bind(1, parameter_set)
      .bind(2, std::int64_t(scale))
      .bind(3, search)
      .bind(4, mesh.id)
      .bind(5, mesh.hash)
      .bind(6, index_sha256)
      .bind(7, std::int64_t(index_points))
      .bind_blob(8, blob.data(), blob.size() * sizeof(std::int32_t))
      .run();
}

void drop_neighbor_lists_of_other_builds(Connection& db, std::int64_t parameter_set, std::size_t scale,
                                         const std::string& index_sha256) {
  db.prepare(statement("drop_neighbor_lists_of_other_builds")).bind(1, parameter_set).bind(2, std::int64_t(scale)).bind(3, index_sha256).run();
}

}  // namespace distinct::detail
