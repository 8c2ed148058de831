// `distinct export DB MESH --out FILE`: a mesh with its stored vertex map (paper Sec. 3.4) as a
// PLY coloured by distinction (Moreland's cool-to-warm map, distinct/render.h), or the values
// as CSV.
#include <algorithm>
#include <cmath>

#include "commands.h"
#include "output.h"
#include "distinct/render.h"

namespace distinct::cli {

void add_export(CLI::App& app, int& exit_code) {
  struct Args {
    std::string db, mesh, out, format = "ply", classification;
    double scale = 0.25;
    bool stretch = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("export", "Write a mesh coloured by its distinction (PLY for MeshLab) or its per-vertex values (CSV)");
  cmd->add_option("db", a->db, "Database file")->required();
  cmd->add_option("mesh", a->mesh, "Mesh name")->required();
  cmd->add_option("--out", a->out, "Output file")->required();
  cmd->add_option("--format", a->format, "ply: coloured mesh with the values as a vertex property; csv: vertex,x,y,z,distinction")
      ->capture_default_str()->check(CLI::IsMember({"ply", "csv"}));
  cmd->add_option("--scale", a->scale, "Which scale's vertex map (x mesh radius)")->capture_default_str();
  cmd->add_option("--classification", a->classification, "Classification (default: the only one)");
  cmd->add_flag("--stretch", a->stretch,
                "Colour from the mesh's own lowest to highest value instead of the fixed 0 (blue) to 1 (red)");
  cmd->callback([a, &exit_code] {
    OpenOptions ro;
    ro.read_only = true;
    auto db = open_or_report(a->db, "export", ro);
    if (!db) {
      exit_code = 1;
      return;
    }
    Result<StoredMesh> m = db->mesh(a->mesh);
    if (!m.ok()) {
      std::cerr << "distinct export: " << m.status().message() << "\n";
      exit_code = 1;
      return;
    }
    ScoreQuery q;
    q.classification = a->classification;
    q.scale = a->scale;
    Result<StoredVertexMap> vm = db->vertex_map(a->mesh, q);
    if (!vm.ok()) {
      std::cerr << "distinct export: " << vm.status().message() << "\n";
      exit_code = 1;
      return;
    }
    double lo = 0, hi = 1;
    if (a->stretch) {
      lo = HUGE_VAL;
      hi = -HUGE_VAL;
      for (float v : vm->values)
        if (!std::isnan(v)) {
          lo = std::min(lo, double(v));
          hi = std::max(hi, double(v));
        }
      if (!(lo <= hi)) lo = 0, hi = 1;
    }
    const Status s = a->format == "csv" ? write_vertex_csv(a->out, m->mesh, vm->values)
                                        : write_colored_ply(a->out, m->mesh, vm->values, lo, hi);
    if (!s.ok()) {
      std::cerr << "distinct export: " << s.message() << "\n";
      exit_code = 1;
      return;
    }
    std::cout << "wrote " << a->out << ": " << m->mesh.vertices.size() << " vertices, distinction at scale " << a->scale
              << " (" << vm->run.method << ", " << (vm->run.fresh ? "fresh" : "stale") << ")";
    if (a->format == "ply") std::cout << ", coloured blue " << lo << " to red " << hi;
    std::cout << "\n";
  });
}

}  // namespace distinct::cli
