// `distinct simplify DB MESH --faces N --weight distinction|saliency|none --out FILE.ply`:
// distinction-weighted quadric simplification (paper Sec. 6.1, distinct/simplify.h).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <tuple>

#include "commands.h"
#include "icon.h"
#include "output.h"
#include "distinct/render.h"
#include "distinct/retrieval.h"
#include "distinct/simplify.h"

namespace distinct::cli {

void add_simplify(CLI::App& app, int& exit_code) {
  struct Args {
    std::string db, mesh, out, weight = "distinction", classification;
    std::size_t faces = 0;
    double scale = 0.25;
    bool allow_stale = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("simplify", "Simplify a mesh by quadric edge collapse, weighted by distinction (paper Sec. 6.1)");
  cmd->add_option("db", a->db, "Database file")->required();
  cmd->add_option("mesh", a->mesh, "Mesh name")->required();
  cmd->add_option("--faces", a->faces, "Target triangle count")->required();
  cmd->add_option("--weight", a->weight,
                  "distinction (the stored vertex map), saliency (Lee et al. 2005, computed) or none (plain Garland-Heckbert)")
      ->capture_default_str()->check(CLI::IsMember({"distinction", "saliency", "none"}));
  cmd->add_option("--scale", a->scale, "--weight distinction: which scale's vertex map")->capture_default_str();
  cmd->add_option("--classification", a->classification, "Classification (default: the only one)");
  cmd->add_option("--out", a->out, "Output PLY (coloured by the weight each vertex kept)")->required();
  add_allow_stale_option(cmd, a->allow_stale);
  cmd->callback([a, &exit_code] {
    auto db = open_or_report(a->db, "simplify");  // writable: saliency computed is kept
    if (!db) {
      exit_code = 1;
      return;
    }
    auto fail = [&](const Status& s) {
      std::cerr << "distinct simplify: " << s.message() << "\n";
      exit_code = 1;
    };
    Result<StoredMesh> m = db->mesh(a->mesh);
    if (!m.ok()) return fail(m.status());
    SimplifyOptions so;
    so.target_faces = a->faces;
    if (a->weight == "distinction") {
      ScoreQuery q;
      q.classification = a->classification;
      q.scale = a->scale;
      q.allow_stale = a->allow_stale;
      Result<StoredVertexMap> vm = db->vertex_map(a->mesh, q);
      if (!vm.ok()) return fail(vm.status());
      note_stale(vm->run);
      so.weights = vm->values;
      for (float& w : so.weights)
        if (std::isnan(w)) w = 0;
    } else if (a->weight == "saliency") {
      Result<std::vector<float>> s = db->vertex_saliency(a->mesh);
      if (!s.ok()) return fail(s.status());
      so.weights = std::move(*s);
    }
    const auto t0 = std::chrono::steady_clock::now();
    Result<SimplifyResult> r = simplify(m->mesh, so);
    if (!r.ok()) return fail(Status(r.status().code(), a->mesh + ": " + r.status().message()));
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<float> shown = r->weights;
    double lo = 0, hi = 1;
    if (shown.empty()) {
      shown.assign(r->mesh.vertices.size(), std::numeric_limits<float>::quiet_NaN());
    } else {
      std::tie(lo, hi) = value_range(shown);
    }
    if (Status s = write_colored_ply(a->out, r->mesh, shown, lo, hi, "weight"); !s.ok()) return fail(s);
    std::printf("wrote %s: %zu -> %zu triangles (%s weights, %zu vertices welded, %zu collapses) in %.2f s\n", a->out.c_str(),
                m->mesh.triangles.size(), r->mesh.triangles.size(), a->weight.c_str(), r->welded, r->collapses, secs);
    if (r->mesh.triangles.size() != a->faces)
      std::printf("  reached %zu triangles, not the %zu asked for: any further edge collapse would leave fewer or flip a "
                  "triangle\n",
                  r->mesh.triangles.size(), a->faces);
  });
}

}  // namespace distinct::cli
