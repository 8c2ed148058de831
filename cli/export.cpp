// `distinct export DB MESH --out FILE`: a mesh with its stored vertex map (paper Sec. 3.4) as a
// PLY coloured by distinction (Moreland's cool-to-warm map, distinct/render.h), or the values
// as CSV. `distinct render DB MESH --out FILE.png`: the same colours in a shaded picture, with
// the most distinctive regions as balls (paper Figs. 1, 10).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <tuple>

#include "distinct/retrieval.h"

#include "commands.h"
#include "output.h"
#include "distinct/render.h"
#include "icon.h"

namespace distinct::cli {

void add_export(CLI::App& app, int& exit_code) {
  struct Args {
    std::string db, mesh, out, format = "ply", classification;
    double scale = 0.25;
    bool stretch = false, allow_stale = false;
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
  add_allow_stale_option(cmd, a->allow_stale);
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
    q.allow_stale = a->allow_stale;
    Result<StoredVertexMap> vm = db->vertex_map(a->mesh, q);
    if (!vm.ok()) {
      std::cerr << "distinct export: " << vm.status().message() << "\n";
      exit_code = 1;
      return;
    }
    note_stale(vm->run);
    double lo = 0, hi = 1;
    if (a->stretch) std::tie(lo, hi) = value_range(vm->values);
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

namespace {

// "WxH" or "N" (square).
bool parse_size(const std::string& s, int& w, int& h) {
  char x = 0;
  int a = 0, b = 0;
  if (std::sscanf(s.c_str(), "%d%c%d", &a, &x, &b) == 3 && (x == 'x' || x == 'X')) {
    w = a;
    h = b;
    return true;
  }
  if (std::sscanf(s.c_str(), "%d", &a) == 1 && std::to_string(a) == s) {
    w = h = a;
    return true;
  }
  return false;
}

}  // namespace

void add_render(CLI::App& app, int& exit_code) {
  struct Args {
    std::string db, mesh, out, classification, size = "512x512", view = "auto", range = "shared";
    double scale = 0.25;
    std::size_t regions = 0;
    bool stretch = false, no_bar = false, allow_stale = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("render", "Render a mesh coloured by its distinction to a PNG (on the CPU)");
  cmd->add_option("db", a->db, "Database file")->required();
  cmd->add_option("mesh", a->mesh, "Mesh name")->required();
  cmd->add_option("--out", a->out, "Output PNG file")->required();
  cmd->add_option("--size", a->size, "Image size, WxH or N")->capture_default_str();
  cmd->add_option("--view", a->view,
                  "auto (look at the most distinctive tenth of the surface from outside) or AZ,EL in degrees")
      ->capture_default_str();
  cmd->add_option("--regions", a->regions, "Draw the N most distinctive regions (0.3 radii apart) as balls")
      ->capture_default_str()->check(CLI::Range(std::size_t(0), std::size_t(1000)));
  cmd->add_option("--scale", a->scale, "Which scale's distinction (x mesh radius)")->capture_default_str();
  cmd->add_option("--classification", a->classification, "Classification (default: the only one)");
  add_range_options(cmd, a->range, a->stretch);
  cmd->add_flag("--no-colour-bar", a->no_bar, "Leave out the colour bar below the picture");
  add_allow_stale_option(cmd, a->allow_stale);
  cmd->callback([a, &exit_code] {
    RenderOptions ro;
    if (!parse_size(a->size, ro.width, ro.height)) {
      std::cerr << "distinct render: --size must be WxH or N, not '" << a->size << "'\n";
      exit_code = 2;
      return;
    }
    if (a->view != "auto") {
      View v;
      char comma = 0;
      if (std::sscanf(a->view.c_str(), "%lf%c%lf", &v.azimuth, &comma, &v.elevation) != 3 || comma != ',') {
        std::cerr << "distinct render: --view must be auto or AZ,EL (degrees), not '" << a->view << "'\n";
        exit_code = 2;
        return;
      }
      ro.view = v;
    }
    OpenOptions oo;
    oo.read_only = true;
    auto db = open_or_report(a->db, "render", oo);
    if (!db) {
      exit_code = 1;
      return;
    }
    auto fail = [&](const Status& s) {
      std::cerr << "distinct render: " << s.message() << "\n";
      exit_code = 1;
    };
    Result<StoredMesh> m = db->mesh(a->mesh);
    if (!m.ok()) return fail(m.status());
    ColourRanges colours(*db, a->stretch ? "mesh" : a->range, a->classification, a->allow_stale);
    const ScoreQuery q = colours.query(a->scale);
    Result<StoredVertexMap> vm = db->vertex_map(a->mesh, q);
    if (!vm.ok()) return fail(vm.status());
    note_stale(vm->run);
    Result<std::pair<double, double>> range = colours.range(a->scale, vm->values);
    if (!range.ok()) return fail(range.status());
    std::tie(ro.lo, ro.hi) = *range;
    if (a->regions > 0) {
      Result<RegionScores> rs = db->region_scores(a->mesh, q);
      if (!rs.ok()) return fail(rs.status());
      std::vector<double> score(rs->scores.size());
      for (std::size_t i = 0; i < score.size(); ++i) score[i] = rs->scores[i] ? *rs->scores[i] : std::nan("");
      for (std::uint32_t i : select_regions(score, rs->centres, 0.3 * m->frame.radius_max, a->regions))
        ro.balls.push_back({rs->centres[i], 0.04 * m->frame.radius_max, score[i]});
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (!ro.view) ro.view = auto_view(m->mesh, vm->values);
    Result<Image> img = render_mesh(m->mesh, vm->values, ro);
    if (!img.ok()) return fail(img.status());
    const double ms = 1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!a->no_bar)
      if (Status s = add_colour_bar(*img, ro.lo, ro.hi, colours.caption()); !s.ok()) return fail(s);
    if (Status s = write_png(a->out, *img); !s.ok()) return fail(s);
    const View used = *ro.view;
    std::printf("wrote %s: %dx%d, %zu triangles in %.0f ms, view %.0f,%.0f, distinction at scale %g (%s), "
                "colours %s: blue %.3f to red %.3f\n",
                a->out.c_str(), img->width, img->height, m->mesh.triangles.size(), ms, used.azimuth, used.elevation,
                a->scale, vm->run.fresh ? "fresh" : "stale", colours.mode().c_str(), ro.lo, ro.hi);
  });
}

}  // namespace distinct::cli
