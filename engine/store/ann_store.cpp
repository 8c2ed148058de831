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

std::string sha256_hex(std::span<const std::uint8_t> bytes) {
  Sha256 h;
  h.update(bytes.data(), bytes.size());
  return h.hex();
}

}  // namespace

void build_ann_index(AnnSync& sync, std::span<const float> rows, std::size_t dimension, const AnnParams& params) {
  Result<AnnIndex> r = AnnIndex::build(rows, dimension, params);
  if (!r.ok()) fail(r.status().code(), r.status().message());
  sync.index = std::move(r).value();
}

void store_ann_index(Connection& db, std::int64_t parameter_set, std::size_t scale, const AnnParams& params,
                     std::size_t dimension, const AnnSync& sync) {
  Result<std::vector<std::uint8_t>> saved = sync.index.save();
  if (!saved.ok()) fail(saved.status().code(), saved.status().message());
  db.prepare(statement("put_ann_index"))
      .bind(1, parameter_set)
      .bind(2, std::int64_t(scale))
      .bind(3, params.describe())
      .bind(4, std::string(AnnIndex::flann_version()))
      .bind(5, std::int64_t(dimension))
      .bind_blob(6, sync.slots.data(), sync.slots.size() * sizeof(std::int64_t))
      .bind(7, std::int64_t(sync.built_points))
      .bind_blob(8, saved->data(), saved->size())
      .bind(9, sha256_hex(*saved))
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
  {
    Statement s = db.prepare(statement("ann_index"));
    s.bind(1, parameter_set).bind(2, std::int64_t(scale));
    if (!s.step()) {
      out.why_built = "no index yet";
    } else if (s.text(0) != params.describe()) {
      out.why_built = "parameters changed (" + s.text(0) + " -> " + params.describe() + ")";
    } else if (s.text(1) != AnnIndex::flann_version()) {
      out.why_built = "written by FLANN " + s.text(1);
    } else if (std::size_t(s.integer(2)) != dimension) {
      out.why_built = "dimension changed";
    } else {
      const auto slots_blob = s.blob(3);
      const auto data = s.blob(5);
      if (slots_blob.size() % sizeof(std::int64_t) != 0 || slots_blob.empty()) {
        out.why_built = "damaged: bad slot list";
      } else if (sha256_hex(data) != s.text(6)) {
        out.why_built = "damaged: checksum mismatch";
      } else {
        out.slots.resize(slots_blob.size() / sizeof(std::int64_t));
        std::memcpy(out.slots.data(), slots_blob.data(), slots_blob.size());
        // The dataset in slot order; removed or vanished regions get zeros (never compared).
        std::vector<float> dataset(out.slots.size() * dimension, 0.0f);
        for (std::size_t k = 0; k < out.slots.size(); ++k) {
          auto it = row_of.find(out.slots[k]);
          if (it != row_of.end())
            std::memcpy(dataset.data() + k * dimension, rows.data() + it->second * dimension, dimension * sizeof(float));
        }
        const std::size_t base = std::size_t(std::max<std::int64_t>(0, s.integer(4)));
        Result<AnnIndex> r = base == 0 || base > out.slots.size()
                                 ? Result<AnnIndex>(Status(ErrorCode::corruption, "bad base point count"))
                                 : AnnIndex::load(data, std::move(dataset), dimension, params, base);
        if (!r.ok()) {
          out.why_built = "damaged: " + r.status().message();
        } else {
          out.index = std::move(r).value();
          built_points = base;
          loaded = true;
        }
      }
    }
  }
  if (loaded) {
    // Removed: slots whose region is gone (or was removed before). Added: regions without a slot.
    std::vector<char> present(n, 0);
    for (std::size_t k = 0; k < out.slots.size(); ++k) {
      auto it = out.slots[k] == 0 ? row_of.end() : row_of.find(out.slots[k]);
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
    // the points of the build: rebuild once the additions reach an eighth of the tree or
    // half of the tree's points are gone.
    const std::size_t added_since = out.index.points() - out.index.base_points();
    const std::size_t live = out.index.live();
    if (8 * added_since > built_points) {
      loaded = false;
      out.why_built = "points added since the build reached 1/8 of it";
    } else if (2 * (live - std::min(live, added_since)) < built_points) {
      loaded = false;
      out.why_built = "half of the built points removed";
    }
  }
  if (!loaded) {
    if (n == 0) fail(ErrorCode::invalid_argument, "no descriptors to index");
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
