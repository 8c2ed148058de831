// What the read API returns (Database::query, mesh(), regions(), descriptors(),
// scale_descriptors(), region_scores(), vertex_map(), stored_ann_index()). Part of
// distinct/store.h (which includes it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "distinct/ann.h"
#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/mesh.h"
#include "distinct/status.h"

namespace distinct {

// A read-only query's result: each value with its SQLite type; integers, reals and text as
// SQLite's text form of the value, blobs as their bytes.
struct QueryResult {
  enum class Type { null, integer, real, text, blob };
  struct Value {
    Type type = Type::null;
    std::string text;                 // integer / real / text (empty for NULL and blobs)
    std::vector<std::uint8_t> bytes;  // blob: its bytes (empty otherwise)
    // integer / real: the value itself (text is SQLite's form, 15 significant digits for reals)
    std::int64_t integer = 0;
    double real = 0;
  };
  std::vector<std::string> columns;
  std::vector<std::vector<Value>> rows;
};

// Limits of Database::query, so one statement cannot run or grow without end (a recursive
// CTE of 1e9 rows). 0 turns a limit off.
struct QueryLimits {
  double timeout_seconds = 60;                  // wall time, checked every 10,000 SQLite steps
  std::size_t max_rows = 1'000'000;             // rows returned
  std::size_t max_bytes = std::size_t(1) << 30; // bytes of values returned (text and blobs)
};

// ---- Reading back what the store holds (README "Use it from C++"). Every read returns
// copies the caller owns; arrays are contiguous and copied once from SQLite. ----

// A stored mesh: its geometry as ingested and its normalization frame.
struct StoredMesh {
  std::int64_t id = 0;
  std::string name;
  Mesh mesh;           // vertices and triangles, as read_mesh produced them at ingest
  SurfaceFrame frame;  // centre, radius_max (the unit of the scales), radius_rms, area
};

// The regions of one mesh for one parameter set, by point index.
struct StoredRegions {
  std::int64_t mesh_id = 0, parameter_set_id = 0;
  std::vector<std::int64_t> region_ids;  // regions.id: the key of distinctions in SQL
  std::vector<Vec3> centres;             // region centres on the surface
  std::vector<Vec3> normals;             // unit normals there
  std::vector<double> scales;            // the parameter set's scales (x radius_max)
  bool fresh = false;                    // computed from the mesh's current content
};

// Descriptors of one mesh: for each scale listed, points x dimension floats, row-major.
struct StoredDescriptors {
  std::int64_t mesh_id = 0, parameter_set_id = 0;
  std::vector<std::size_t> scale_indices;  // which scales of the parameter set, in order
  std::vector<double> scales;              // their values
  std::size_t points = 0, dimension = 0;
  bool fresh = false;                      // computed from the mesh's current content
  std::vector<float> values;               // [scale (as listed)][point][dimension]
  const float* at(std::size_t listed_scale, std::size_t point) const {
    return values.data() + (listed_scale * points + point) * dimension;
  }
};

// Every descriptor of one scale of a parameter set, over all meshes whose descriptors are
// fresh (the database recompute ranks): rows grouped by mesh (ascending id), by point within.
struct ScaleDescriptors {
  std::int64_t parameter_set_id = 0;
  std::size_t scale_index = 0;
  double scale = 0;
  std::size_t points = 0, dimension = 0;  // per mesh; floats per row
  std::vector<std::int64_t> mesh_ids;     // one per mesh
  std::vector<std::int64_t> region_ids;   // one per row
  std::vector<float> values;              // rows x dimension
  // A view for the distinction kernels (valid while this object lives).
  DescriptorSet set() const;
};

// Which distinction run to read.
struct ScoreQuery {
  std::string classification;      // empty: the only classification
  std::int64_t parameter_set = 0;  // 0: the only parameter set
  double scale = 1.0;              // a scale of the parameter set (x radius_max)
  Measure measure = Measure::dcg;
  // Which run, when runs of several methods stand side by side: "exact", "approx" (any
  // approximate setting), a full method string as `distinct status` shows it, or "" (any).
  // Of the runs that match, a fresh one is preferred, then the newest.
  std::string method;
  // A stale run (its classification or the ranked meshes changed since it was computed) is
  // an error, ErrorCode::stale, unless this is set; then it is returned with fresh == false.
  bool allow_stale = false;
};

// The run scores come from, and whether it is still fresh (view distinction_status).
struct RunInfo {
  std::int64_t run_id = 0;
  std::string classification, measure, method, computed_at;
  std::size_t neighbors = 0;  // approx runs: nearest descriptors per query
  double sigma = 0;           // vertex maps: Gaussian sigma / radius_max
  std::string state;          // "fresh", "stale: classification changed", "stale: meshes changed"
  bool fresh = false;
};

// Distinction of each region of a mesh at one scale, by point index.
struct RegionScores {
  RunInfo run;
  std::vector<std::int64_t> region_ids;
  std::vector<Vec3> centres;
  // The score in [0, 1]; empty where the region cannot be ranked (stored NULL: its class has
  // no other member, or the mesh is unclassified) or has no stored score.
  std::vector<std::optional<double>> scores;
};

// The quantiles of score_range's default: the pictures' shared colour range (5th to 95th
// percentile of the run's region scores).
inline constexpr double kScoreRangeLower = 0.05, kScoreRangeUpper = 0.95;

// Quantiles of every region score of one run at one scale (the whole database's, not one
// mesh's): what a picture's colour map spans so that meshes compare and the range that occurs
// fills the colours (docs/pictures.md "Colour ranges").
struct ScoreRange {
  RunInfo run;
  double lo = 0, hi = 1;     // the lower and upper quantile asked for
  std::size_t count = 0;     // rankable scores they are taken from
};

// Distinction of each vertex of a mesh at one scale (Sec. 3.4); NaN where no region is near.
struct StoredVertexMap {
  RunInfo run;
  std::vector<float> values;  // one per vertex of StoredMesh::mesh
};

// The stored FLANN index of one scale (recompute --approx builds it), for searches that must
// give what the index gives: usable when it covers exactly the scale's fresh descriptors
// (every point of its tree a fresh region, none missing, nothing added beside the tree or
// removed since the build); otherwise `why` says why not (no index, another FLANN build or
// dimension, damage, points added or removed since).
struct StoredAnnIndex {
  bool usable = false;
  std::string why;
  AnnIndex index;
  std::vector<std::int64_t> region_ids;  // per point of `index`
};

// A value bound to a `?` of Database::query's statement, in order.
using QueryParameter = std::variant<std::nullptr_t, std::int64_t, double, std::string>;

}  // namespace distinct
