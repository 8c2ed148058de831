// An app that links the installed distinct package (README "Use it from C++"):
//   app DB MESH [OUT]   opens DB read-only, prints the ten most distinctive regions of MESH at
//                       the smallest scale and writes its vertex map to OUT (CSV: x,y,z,distinction
//                       per vertex; default MESH_distinction.csv)
//   app                 the same on a small database it first builds from the built-in demo
//                       shapes (ingest, classify, recompute), for mug_00
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <distinct/store.h>
#include <distinct/synth.h>
#include <distinct/version.h>

namespace fs = std::filesystem;

namespace {

int fail(const distinct::Status& s) {
  std::fprintf(stderr, "app: %s\n", s.to_string().c_str());
  return 1;
}

// A classified database of 3 meshes per demo class, 16 regions each, distinction computed.
distinct::Status build_demo(const fs::path& dir) {
  fs::remove_all(dir);
  fs::create_directories(dir / "meshes");
  std::string classes;
  for (const distinct::synth::DemoMesh& m : distinct::synth::demo_database(1, 3)) {
    if (distinct::Status s = distinct::write_off(m.mesh, (dir / "meshes" / (m.name + ".off")).string()); !s.ok()) return s;
    classes += m.name + " " + m.cls + "\n";
  }
  distinct::OpenOptions create;
  create.create = true;
  auto db = distinct::Database::open((dir / "demo.db").string(), create);
  if (!db.ok()) return db.status();
  distinct::IngestOptions ingest;
  ingest.points = 16;
  if (auto r = (*db)->ingest({(dir / "meshes").string()}, ingest); !r.ok()) return r.status();
  auto list = distinct::parse_class_list(classes, "classes");
  if (!list.ok()) return list.status();
  if (auto r = (*db)->classify("demo", *list); !r.ok()) return r.status();
  if (auto r = (*db)->recompute(); !r.ok()) return r.status();
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  static_assert(DISTINCT_VERSION >= 100, "distinct 0.1 or later");
  std::fprintf(stderr, "app: linked against distinct %s\n", DISTINCT_VERSION_STRING);
  std::string db_path, mesh_name = "mug_00", out_path;
  const fs::path scratch = fs::temp_directory_path() / "distinct_consumer";
  if (argc >= 3) {
    db_path = argv[1];
    mesh_name = argv[2];
    out_path = argc >= 4 ? argv[3] : mesh_name + "_distinction.csv";
  } else {
    if (distinct::Status s = build_demo(scratch); !s.ok()) return fail(s);
    db_path = (scratch / "demo.db").string();
    out_path = (scratch / "mug_00_distinction.csv").string();
  }

  // Open read-only: an app that only reads never changes the file.
  distinct::OpenOptions read_only;
  read_only.read_only = true;
  auto opened = distinct::Database::open(db_path, read_only);
  if (!opened.ok()) return fail(opened.status());
  distinct::Database& db = **opened;

  // The smallest scale of the database's parameter set.
  auto regions = db.regions(mesh_name);
  if (!regions.ok()) return fail(regions.status());
  distinct::ScoreQuery query;  // the only classification, DCG
  query.scale = *std::min_element(regions->scales.begin(), regions->scales.end());

  // Scores come with their run; a stale run is an error unless query.allow_stale is set.
  auto scores = db.region_scores(mesh_name, query);
  if (!scores.ok()) return fail(scores.status());
  std::vector<std::size_t> order;
  for (std::size_t p = 0; p < scores->scores.size(); ++p)
    if (scores->scores[p]) order.push_back(p);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return *scores->scores[a] > *scores->scores[b]; });
  std::printf("%s: %zu regions at scale %g, classification %s (%s, %s)\n", mesh_name.c_str(), scores->scores.size(), query.scale,
              scores->run.classification.c_str(), scores->run.method.c_str(), scores->run.state.c_str());
  std::printf("rank  region  distinction  centre\n");
  for (std::size_t k = 0; k < std::min<std::size_t>(10, order.size()); ++k) {
    const std::size_t p = order[k];
    const distinct::Vec3& c = scores->centres[p];
    std::printf("%4zu  %6lld  %11.4f  (%.3f, %.3f, %.3f)\n", k + 1, static_cast<long long>(scores->region_ids[p]),
                *scores->scores[p], c[0], c[1], c[2]);
  }

  // The vertex map, beside the mesh's vertices.
  auto mesh = db.mesh(mesh_name);
  auto map = db.vertex_map(mesh_name, query);
  if (!mesh.ok()) return fail(mesh.status());
  if (!map.ok()) return fail(map.status());
  if (map->values.size() != mesh->mesh.vertices.size())
    return fail(distinct::Status(distinct::ErrorCode::corruption, mesh_name + ": vertex map does not match the mesh"));
  std::ofstream out(out_path);
  out << "x,y,z,distinction\n";
  for (std::size_t v = 0; v < mesh->mesh.vertices.size(); ++v) {
    const distinct::Vec3& p = mesh->mesh.vertices[v];
    out << p[0] << ',' << p[1] << ',' << p[2] << ',' << map->values[v] << '\n';
  }
  out.close();
  if (!out) return fail(distinct::Status(distinct::ErrorCode::io_error, out_path + ": write failed"));
  std::printf("wrote the vertex map of %zu vertices to %s\n", mesh->mesh.vertices.size(), out_path.c_str());
  if (argc < 3) fs::remove_all(scratch);
  return 0;
}
