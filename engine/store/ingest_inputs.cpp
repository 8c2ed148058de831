// Ingest's inputs (see store/ingest.h): which files are meshes, the arguments expanded into
// files, the content hash of a mesh, and the sampling of the parameter set an ingest uses
// (paper Sec. 3.1: 128 points per mesh by default, four scales).
#include "store/ingest.h"

#include <algorithm>
#include <cstdio>

#include "store/schema.h"
#include "store/tables.h"
#include "util/failure.h"
#include "util/sha256.h"

namespace distinct::detail {

namespace fs = std::filesystem;

namespace {
constexpr double kMaxScale = 100;  // region radius / radius_max: beyond 2 a region is the whole mesh
}  // namespace

bool is_mesh_file(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".obj" || ext == ".off" || ext == ".ply";
}

std::string hash_geometry(const Mesh& m) {
  Sha256 h;
  h.update(m.vertices.data(), m.vertices.size() * sizeof(Vec3));
  h.update(m.triangles.data(), m.triangles.size() * sizeof(Triangle));
  return h.hex();
}

std::string scales_json(const std::vector<double>& scales) {
  std::string s = "[";
  char buf[32];
  for (std::size_t i = 0; i < scales.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", scales[i]);
    if (i) s += ',';
    s += buf;
  }
  return s + "]";
}

// The sampling an ingest uses: each option left unset comes from the base parameter set
// (store.h, IngestOptions). `sets` receives how many parameter sets the database has.
Result<DescribeOptions> sampling_for(const Connection& db, const IngestOptions& o, std::size_t& sets) {
  DescribeOptions d;  // the defaults, for an empty database
  bool have_base = false;
  std::int64_t base_id = 0;
  {
    Statement s = db.prepare(statement("parameter_sets_sampling"));
    while (s.step()) {
      ++sets;
      if (o.parameter_set != 0 ? s.integer(0) == o.parameter_set : sets == 1) {
        have_base = true;
        base_id = s.integer(0);
        d.sampling.count = std::uint32_t(s.integer(1));
        d.sampling.seed = std::uint64_t(s.integer(2));
      }
    }
  }
  if (o.parameter_set != 0 && !have_base)
    return Status(ErrorCode::not_found, "no parameter set " + std::to_string(o.parameter_set) + " (see `distinct status`)");
  if (o.parameter_set == 0 && sets > 1 && !(o.points && o.seed && o.scales))
    return Status(ErrorCode::invalid_argument, "the database has " + std::to_string(sets) +
                                                   " parameter sets: choose one with --parameter-set (see `distinct status`), "
                                                   "or give --points, --seed and --scales");
  if (have_base) d.scales = resolve_parameter_set(db, base_id).scales;
  if (o.points) d.sampling.count = *o.points;
  if (o.seed) d.sampling.seed = *o.seed;
  if (o.scales) d.scales = *o.scales;
  if (d.sampling.count == 0 || d.sampling.count > kMaxRegionPoints)
    return Status(ErrorCode::invalid_argument, "points per mesh must be 1 to " + std::to_string(kMaxRegionPoints));
  if (d.scales.empty()) return Status(ErrorCode::invalid_argument, "no scales given");
  for (double s : d.scales)
    if (!(s > 0) || !(s <= kMaxScale))
      return Status(ErrorCode::invalid_argument, "scales must be positive and at most " + std::to_string(int(kMaxScale)));
  return d;
}

std::vector<std::string> expand_mesh_files(const std::vector<std::string>& paths, std::vector<IngestFailure>& failures) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<std::string> found;
      for (auto it = fs::recursive_directory_iterator(p, fs::directory_options::skip_permission_denied, ec);
           !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
        if (it->is_regular_file(ec) && is_mesh_file(it->path())) found.push_back(it->path().string());
      if (ec) failures.push_back({p, Status(ErrorCode::io_error, p + ": " + ec.message())});
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(p, ec)) {
      files.push_back(p);
    } else {
      failures.push_back({p, Status(ErrorCode::not_found, p + ": no such file or directory")});
    }
  }
  return files;
}

}  // namespace distinct::detail
