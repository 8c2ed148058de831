// The gallery's interactive viewer (viewer.h): the page and three.js from the embedded copies,
// and per mesh a data file the page loads as a script (a page opened from file:// may not read
// files): geometry quantized to 16 bits per coordinate, triangles as 16- or 32-bit indices, the
// vertex map of every scale as one byte per vertex (paper Sec. 3.4; the colours need no more),
// and per scale its most distinctive regions (select_regions, as `render --regions`; Fig. 10)
// with their exact scores and, for each, the nearest regions of other meshes: the meshes ranked
// by distance_profiles (a mesh's distance is its closest descriptor's, Sec. 3.3), the closest
// descriptor of each of the first found by a direct pass over that mesh's rows.
#include "viewer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "distinct/distinction.h"
#include "distinct/render.h"
#include "distinct/retrieval.h"
#include "embedded_file.h"
#include "gallery.h"
#include "output.h"
#include "util/atomic_file.h"

namespace distinct::cli {
namespace {

namespace fs = std::filesystem;

// A JSON string (output.h's) that is also safe inside a script file: no "</script>".
std::string js_string(const std::string& s) {
  const std::string json = json_string(s);
  std::string o;
  for (char c : json) o += c == '<' ? std::string("\\u003c") : std::string(1, c);
  return o;
}

std::string num(double v, int digits = 6) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string base64(const std::vector<std::uint8_t>& b) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string o;
  o.reserve((b.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < b.size(); i += 3) {
    const std::uint32_t n = (std::uint32_t(b[i]) << 16) | (i + 1 < b.size() ? std::uint32_t(b[i + 1]) << 8 : 0) |
                            (i + 2 < b.size() ? std::uint32_t(b[i + 2]) : 0);
    o += t[(n >> 18) & 63];
    o += t[(n >> 12) & 63];
    o += i + 1 < b.size() ? t[(n >> 6) & 63] : '=';
    o += i + 2 < b.size() ? t[n & 63] : '=';
  }
  return o;
}

// Written to PATH.part and renamed (util/atomic_file.h): never a half file.
Status write_file(const fs::path& path, const std::string& text) {
  return detail::write_atomically(path.string(), [&](std::ostream& out) { out << text; });
}

struct Neighbour {
  std::string mesh;
  std::size_t point = 0;
  double distance = 0;
  Vec3 centre{};
};

struct ShownRegion {
  std::size_t point = 0;
  double score = 0;
  Vec3 centre{};
  std::vector<Neighbour> nearest;
};

}  // namespace

Result<ViewerSummary> write_viewer(Database& db, const ClassifiedMeshes& members, const std::string& dir,
                                   ColourRanges& colours, const ViewerOptions& o) {
  const fs::path root = fs::path(dir) / "viewer";
  std::error_code ec;
  fs::create_directories(root / "data", ec);
  if (ec) return Status(ErrorCode::io_error, "cannot create " + (root / "data").string() + ": " + ec.message());
  for (std::size_t i = 0; i < kViewerFilesCount; ++i) {
    const EmbeddedFile& f = kViewerFiles[i];
    const std::string name = std::string(f.name) == "viewer.html" ? "index.html"
                             : std::string(f.name) == "LICENSE"   ? "three-LICENSE.txt"
                                                                  : f.name;
    if (Status s = write_file(root / name, f.text()); !s.ok()) return s;
  }
  ViewerSummary summary;
  if (members.meshes.empty()) return summary;

  // Every classified mesh's regions (centres by point index) and class; names and radii by
  // store id (the radius from the meshes row: the geometry is read once, when it is written).
  std::map<std::string, std::string> class_of;
  for (const auto& [mesh, cls] : members.meshes) class_of[mesh] = cls;
  std::map<std::int64_t, std::string> name_of;
  std::map<std::string, double> radius;
  {
    Result<QueryResult> ids = db.query("SELECT id, name, radius_max FROM meshes");
    if (!ids.ok()) return ids.status();
    for (const auto& row : ids->rows) {
      name_of[row[0].integer] = row[1].text;
      radius[row[1].text] = row[2].real;
    }
  }
  std::map<std::string, StoredRegions> regions;
  std::vector<double> scales;
  for (const auto& [mesh, cls] : members.meshes) {
    Result<StoredRegions> r = db.regions(mesh);
    if (!r.ok()) continue;
    if (scales.empty()) scales = r->scales;
    regions.emplace(mesh, std::move(*r));
  }
  if (scales.empty()) return Status(ErrorCode::not_found, "no regions to show");

  // Per scale: each mesh's shown regions and, for each, its nearest regions elsewhere.
  std::map<std::string, std::vector<std::vector<ShownRegion>>> shown;  // mesh -> scale -> regions
  Progress progress;
  for (std::size_t si = 0; si < scales.size(); ++si) {
    progress.update(si, scales.size(), "viewer: nearest regions at scale " + num(scales[si]));
    Result<ScaleDescriptors> sd = db.scale_descriptors(scales[si]);
    if (!sd.ok()) return sd.status();
    const DescriptorSet targets = sd->set();
    const std::size_t dim = sd->dimension, points = sd->points, nm = sd->mesh_ids.size();
    std::map<std::string, std::size_t> row_mesh;  // name -> mesh index in sd
    for (std::size_t l = 0; l < nm; ++l)
      if (auto it = name_of.find(sd->mesh_ids[l]); it != name_of.end()) row_mesh[it->second] = l;
    std::vector<float> queries;
    std::vector<std::pair<std::string, std::size_t>> query_of;  // (mesh, index in shown[mesh][si])
    for (const auto& [mesh, r] : regions) {
      auto& per_scale = shown[mesh];
      per_scale.resize(scales.size());
      const auto own = row_mesh.find(mesh);
      Result<RegionScores> rs = db.region_scores(mesh, colours.query(scales[si]));
      if (!rs.ok() || own == row_mesh.end()) continue;
      std::vector<double> score(rs->scores.size());
      for (std::size_t i = 0; i < score.size(); ++i) score[i] = rs->scores[i] ? *rs->scores[i] : std::nan("");
      for (std::uint32_t p : select_regions(score, rs->centres, 0.3 * radius[mesh], o.regions)) {
        if (p >= points) continue;
        per_scale[si].push_back({p, score[p], rs->centres[p], {}});
        const float* row = sd->values.data() + (own->second * points + p) * dim;
        queries.insert(queries.end(), row, row + dim);
        query_of.emplace_back(mesh, per_scale[si].size() - 1);
      }
    }
    const std::size_t nq = query_of.size();
    if (nq == 0 || nm < 2) continue;
    DescriptorSet qs;
    qs.data = queries;
    qs.dimension = dim;
    qs.mesh_offsets = {0, nq};
    std::vector<float> profile(nq * nm);
    ProfileOptions po;
    po.threads = o.threads;
    if (Status s = distance_profiles(qs, targets, profile, po); !s.ok()) return s;
    for (std::size_t i = 0; i < nq; ++i) {
      const auto& [mesh, k] = query_of[i];
      const std::size_t own = row_mesh[mesh];
      std::vector<std::size_t> order;
      for (std::size_t l = 0; l < nm; ++l)
        if (l != own && class_of.count(name_of[sd->mesh_ids[l]])) order.push_back(l);
      const std::size_t take = std::min(o.neighbours, order.size());
      std::partial_sort(order.begin(), order.begin() + std::ptrdiff_t(take), order.end(), [&](std::size_t a, std::size_t b) {
        return profile[i * nm + a] < profile[i * nm + b] || (profile[i * nm + a] == profile[i * nm + b] && a < b);
      });
      const float* qrow = queries.data() + i * dim;
      ShownRegion& region = shown[mesh][si][k];
      for (std::size_t j = 0; j < take; ++j) {
        const std::size_t l = order[j];
        std::size_t best = 0;
        double best_d = 1e300;
        for (std::size_t p = 0; p < points; ++p) {
          const float* row = sd->values.data() + (l * points + p) * dim;
          double d = 0;
          for (std::size_t c = 0; c < dim; ++c) d += double(qrow[c] - row[c]) * (qrow[c] - row[c]);
          if (d < best_d) best_d = d, best = p;
        }
        const std::string& other = name_of[sd->mesh_ids[l]];
        const auto rit = regions.find(other);
        const Vec3 centre = rit != regions.end() && best < rit->second.centres.size() ? rit->second.centres[best] : Vec3{};
        region.nearest.push_back({other, best, std::sqrt(best_d), centre});
      }
    }
  }

  // One data file per mesh.
  std::ostringstream index;
  index << "distinctViewer.index({\"database\":" << js_string(o.label)
        << ",\"classification\":" << js_string(members.classification) << ",\"range_caption\":"
        << js_string(colours.mode() == "shared" ? "5th-95th percentile of every region score at this scale"
                       : colours.mode() == "unit" ? "the fixed range 0 to 1"
                                                  : "this mesh's own lowest to highest")
        << ",\"scales\":[";
  for (std::size_t s = 0; s < scales.size(); ++s) index << (s ? "," : "") << num(scales[s]);
  index << "],\"colours\":[";
  for (int i = 0; i <= 8; ++i) {
    const Rgb c = cool_warm(i / 8.0);
    index << (i ? "," : "") << "[" << int(c.r) << "," << int(c.g) << "," << int(c.b) << "]";
  }
  index << "],\"meshes\":[";
  bool first = true;
  for (const auto& [mesh, cls] : members.meshes) {
    progress.update(summary.meshes + summary.failed, members.meshes.size(), "viewer: " + mesh);
    auto fail_mesh = [&](const Status& s) {
      std::cerr << "\ndistinct gallery: viewer: " << mesh << ": " << s.message() << "\n";
      ++summary.failed;
    };
    Result<StoredMesh> m = db.mesh(mesh);
    if (!m.ok() || !shown.count(mesh)) {
      fail_mesh(m.ok() ? Status(ErrorCode::not_found, "no regions") : m.status());
      continue;
    }
    const std::size_t n = m->mesh.vertices.size(), t = m->mesh.triangles.size();
    std::vector<std::uint8_t> bin;
    double box[6] = {1e300, 1e300, 1e300, -1e300, -1e300, -1e300};
    for (const Vec3& v : m->mesh.vertices)
      for (int k = 0; k < 3; ++k) box[k] = std::min(box[k], double(v[k])), box[k + 3] = std::max(box[k + 3], double(v[k]));
    auto put16 = [&](std::uint16_t x) { bin.push_back(std::uint8_t(x & 255)), bin.push_back(std::uint8_t(x >> 8)); };
    for (const Vec3& v : m->mesh.vertices)
      for (int k = 0; k < 3; ++k) {
        const double span = box[k + 3] - box[k];
        put16(std::uint16_t(span > 0 ? std::lround((v[k] - box[k]) / span * 65535) : 0));
      }
    while (bin.size() % 4) bin.push_back(0);
    const bool index32 = n > 65535;
    for (const Triangle& tr : m->mesh.triangles)
      for (std::uint32_t i : tr) {
        if (index32) {
          for (int b = 0; b < 4; ++b) bin.push_back(std::uint8_t((i >> (8 * b)) & 255));
        } else {
          put16(std::uint16_t(i));
        }
      }
    std::vector<std::pair<double, double>> ranges;
    bool ok = true;
    for (double scale : scales) {
      Result<StoredVertexMap> vm = db.vertex_map(mesh, colours.query(scale));
      Result<std::pair<double, double>> range = vm.ok() ? colours.range(scale, vm->values)
                                                        : Result<std::pair<double, double>>(vm.status());
      if (!range.ok()) {
        fail_mesh(range.status());
        ok = false;
        break;
      }
      ranges.push_back(*range);
      for (float v : vm->values)
        bin.push_back(std::isnan(v) ? 255 : std::uint8_t(std::lround(std::clamp(double(v), 0.0, 1.0) * 254)));
    }
    if (!ok) continue;
    std::ostringstream js;
    js << "distinctViewer.mesh({\"name\":" << js_string(mesh) << ",\"class\":" << js_string(cls)
       << ",\"vertices\":" << n << ",\"triangles\":" << t << ",\"index32\":" << (index32 ? "true" : "false") << ",\"box\":[";
    for (int k = 0; k < 6; ++k) js << (k ? "," : "") << num(box[k], 9);
    js << "],\"scales\":[";
    for (std::size_t s = 0; s < scales.size(); ++s) js << (s ? "," : "") << num(scales[s]);
    js << "],\"ranges\":[";
    for (std::size_t s = 0; s < ranges.size(); ++s) js << (s ? "," : "") << "[" << num(ranges[s].first) << "," << num(ranges[s].second) << "]";
    js << "],\"regions\":[";
    const auto& per_scale = shown[mesh];
    for (std::size_t s = 0; s < scales.size(); ++s) {
      js << (s ? "," : "") << "[";
      const auto& list = s < per_scale.size() ? per_scale[s] : std::vector<ShownRegion>{};
      for (std::size_t r = 0; r < list.size(); ++r) {
        const ShownRegion& g = list[r];
        js << (r ? "," : "") << "{\"p\":" << g.point << ",\"s\":" << num(g.score) << ",\"c\":[" << num(g.centre[0], 7) << ","
           << num(g.centre[1], 7) << "," << num(g.centre[2], 7) << "],\"nn\":[";
        for (std::size_t j = 0; j < g.nearest.size(); ++j) {
          const Neighbour& nb = g.nearest[j];
          js << (j ? "," : "") << "[" << js_string(nb.mesh) << "," << js_string(class_of[nb.mesh]) << "," << nb.point << ","
             << num(nb.distance) << ",[" << num(nb.centre[0], 7) << "," << num(nb.centre[1], 7) << "," << num(nb.centre[2], 7)
             << "]]";
        }
        js << "]}";
        ++summary.regions;
      }
      js << "]";
    }
    js << "],\"data\":\"" << base64(bin) << "\"});\n";
    const std::string file = file_stem(mesh) + ".js";
    const std::string text = js.str();
    if (Status s = write_file(root / "data" / file, text); !s.ok()) return s;
    summary.bytes += double(text.size());
    index << (first ? "" : ",") << "{\"name\":" << js_string(mesh) << ",\"class\":" << js_string(cls)
          << ",\"file\":" << js_string(file) << "}";
    first = false;
    ++summary.meshes;
  }
  progress.finish();
  index << "]});\n";
  if (Status s = write_file(root / "data" / "index.js", index.str()); !s.ok()) return s;
  return summary;
}

}  // namespace distinct::cli
