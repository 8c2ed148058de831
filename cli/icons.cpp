// `distinct icon DB MESH --out FILE.png` and `distinct icons DB --out DIR`: thumbnails zoomed
// onto each mesh's most distinctive region at the smallest scale (paper Sec. 6.2), and a
// contact sheet of them with class names.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <tuple>

#include "commands.h"
#include "output.h"
#include "distinct/render.h"
#include "gallery.h"
#include "icon.h"

namespace distinct::cli {

Result<std::pair<double, double>> ColourRanges::range(double scale, const std::vector<float>& values) {
  if (mode_ == "unit") return std::pair<double, double>{0.0, 1.0};
  if (mode_ == "mesh") return value_range(values);
  for (const auto& [s, r] : shared_)
    if (s == scale) return r;
  Result<ScoreRange> r = db_.score_range(query(scale), kScoreRangeLower, kScoreRangeUpper);
  if (!r.ok()) return r.status();
  // A run whose scores are all one value would give an empty range: widen it to be drawn.
  const std::pair<double, double> lohi = r->hi > r->lo ? std::pair{r->lo, r->hi} : std::pair{r->lo - 0.05, r->hi + 0.05};
  shared_.emplace_back(scale, lohi);
  return lohi;
}

std::string ColourRanges::caption() const {
  if (mode_ == "unit") return "distinction";
  if (mode_ == "mesh") return "this mesh";
  return "5-95% of all";
}

void add_allow_stale_option(CLI::App* cmd, bool& allow_stale) {
  cmd->add_flag("--allow-stale", allow_stale,
                "Draw the scores of a stale run (the classification or the meshes changed since its recompute); noted "
                "on standard error");
}

void note_stale(const RunInfo& run) {
  static bool noted = false;
  if (run.fresh || noted) return;
  noted = true;
  std::cerr << "distinct: note: drawn from a stale run (" << run.state << ")\n";
}

void add_range_options(CLI::App* cmd, std::string& mode, bool& stretch) {
  cmd->add_option("--range", mode,
                  "Colour range: shared (the 5th-95th percentile of every region score of the classification at "
                  "that scale, the same for every mesh), unit (0 to 1), mesh (the mesh's own lowest to highest)")
      ->capture_default_str()
      ->check(CLI::IsMember({"shared", "unit", "mesh"}));
  cmd->add_flag("--stretch", stretch, "The same as --range mesh");
}

// The icon of `mesh` (icon.h).
Result<IconInfo> make_icon(Database& db, const std::string& mesh, int size, ColourRanges& colours) {
  Result<StoredMesh> m = db.mesh(mesh);
  if (!m.ok()) return m.status();
  Result<StoredRegions> regions = db.regions(mesh);
  if (!regions.ok()) return regions.status();
  if (regions->scales.empty()) return Status(ErrorCode::not_found, mesh + ": no regions");
  const ScoreQuery q = colours.query(*std::min_element(regions->scales.begin(), regions->scales.end()));
  Result<RegionScores> rs = db.region_scores(mesh, q);
  if (!rs.ok()) return rs.status();
  note_stale(rs->run);
  Result<StoredVertexMap> vm = db.vertex_map(mesh, q);
  if (!vm.ok()) return vm.status();
  std::size_t best = SIZE_MAX;
  for (std::size_t i = 0; i < rs->scores.size(); ++i)
    if (rs->scores[i] && (best == SIZE_MAX || *rs->scores[i] > *rs->scores[best])) best = i;
  if (best == SIZE_MAX || best >= regions->normals.size())
    return Status(ErrorCode::not_found, mesh + ": no scored region (its class has no other member?)");
  const Vec3 c = regions->centres[best];
  Vec3 n = regions->normals[best];
  Vec3 out{};
  double on = 0, oo = 0;
  for (int k = 0; k < 3; ++k) {
    out[k] = float(c[k] - m->frame.centre[k]);
    on += double(out[k]) * n[k];
    oo += double(out[k]) * out[k];
  }
  if (on < 0)
    for (float& x : n) x = -x;
  Vec3 dir{};
  const double ol = std::sqrt(oo);
  for (int k = 0; k < 3; ++k) dir[k] = float(n[k] + (ol > 0 ? out[k] / ol : 0.0));
  if (std::abs(dir[0]) + std::abs(dir[1]) + std::abs(dir[2]) < 1e-6) dir = n;
  RenderOptions ro;
  ro.width = ro.height = size;
  ro.focus = c;
  ro.extent = 1.1 * q.scale * m->frame.radius_max;
  ro.view = region_view(m->mesh, vm->values, c, q.scale * m->frame.radius_max, dir);
  Result<std::pair<double, double>> range = colours.range(q.scale, vm->values);
  if (!range.ok()) return range.status();
  std::tie(ro.lo, ro.hi) = *range;
  Result<Image> img = render_mesh(m->mesh, vm->values, ro);
  if (!img.ok()) return img.status();
  return IconInfo{std::move(*img), q.scale, *rs->scores[best]};
}

Result<ClassifiedMeshes> classified_meshes(Database& db, const std::string& classification) {
  ClassifiedMeshes out;
  out.classification = classification;
  if (out.classification.empty()) {
    Result<QueryResult> r = db.query("SELECT DISTINCT classification FROM mesh_classes ORDER BY 1");
    if (!r.ok()) return r.status();
    if (r->rows.size() != 1)
      return Status(ErrorCode::invalid_argument,
                    "give --classification (the database has " + std::to_string(r->rows.size()) + " classifications)");
    out.classification = r->rows[0][0].text;
  }
  Result<QueryResult> members =
      db.query("SELECT mesh, class FROM mesh_classes WHERE classification = ? ORDER BY class, mesh", {}, {out.classification});
  if (!members.ok()) return members.status();
  if (members->rows.empty())
    return Status(ErrorCode::not_found, "no classified meshes in '" + out.classification + "'");
  for (const auto& row : members->rows) out.meshes.emplace_back(row[0].text, row[1].text);
  return out;
}

void add_icons(CLI::App& app, int& exit_code) {
  struct Args {
    std::string db, mesh, out, classification;
    int size = 128;
    int columns = 8;
    bool stretch = false, allow_stale = false;
    std::string range = "shared";
  };
  auto a = std::make_shared<Args>();
  auto* one = app.add_subcommand("icon", "A thumbnail zoomed onto a mesh's most distinctive region (paper Sec. 6.2)");
  one->add_option("db", a->db, "Database file")->required();
  one->add_option("mesh", a->mesh, "Mesh name")->required();
  one->add_option("--out", a->out, "Output PNG file")->required();
  one->add_option("--size", a->size, "Icon size in pixels (square)")->capture_default_str()->check(CLI::Range(16, 4096));
  one->add_option("--classification", a->classification, "Classification (default: the only one)");
  add_range_options(one, a->range, a->stretch);
  add_allow_stale_option(one, a->allow_stale);
  one->callback([a, &exit_code] {
    OpenOptions oo;
    oo.read_only = true;
    auto db = open_or_report(a->db, "icon", oo);
    if (!db) {
      exit_code = 1;
      return;
    }
    ColourRanges colours(*db, a->stretch ? "mesh" : a->range, a->classification, a->allow_stale);
    Result<IconInfo> icon = make_icon(*db, a->mesh, a->size, colours);
    Status s = icon.ok() ? write_png(a->out, icon->image) : icon.status();
    if (!s.ok()) {
      std::cerr << "distinct icon: " << s.message() << "\n";
      exit_code = 1;
      return;
    }
    std::printf("wrote %s: %dx%d, its most distinctive region at scale %g (distinction %.3f)\n", a->out.c_str(), a->size,
                a->size, icon->scale, icon->score);
  });

  auto b = std::make_shared<Args>();
  auto* all = app.add_subcommand("icons", "An icon per classified mesh and a contact sheet of them (paper Sec. 6.2)");
  all->add_option("db", b->db, "Database file")->required();
  all->add_option("--out", b->out, "Output directory (created): MESH.png per mesh and contact_sheet.png")->required();
  all->add_option("--classification", b->classification, "Classification (default: the only one)");
  all->add_option("--size", b->size, "Icon size in pixels")->capture_default_str()->check(CLI::Range(16, 1024));
  all->add_option("--columns", b->columns, "Icons per row of the contact sheet")->capture_default_str()->check(CLI::Range(1, 64));
  add_range_options(all, b->range, b->stretch);
  add_allow_stale_option(all, b->allow_stale);
  all->callback([b, &exit_code] {
    OpenOptions oo;
    oo.read_only = true;
    auto db = open_or_report(b->db, "icons", oo);
    if (!db) {
      exit_code = 1;
      return;
    }
    Result<ClassifiedMeshes> members = classified_meshes(*db, b->classification);
    if (!members.ok()) {
      std::cerr << "distinct icons: " << members.status().message() << "\n";
      exit_code = 1;
      return;
    }
    const std::string& cf = members->classification;
    ColourRanges colours(*db, b->stretch ? "mesh" : b->range, cf, b->allow_stale);
    std::error_code ec;
    std::filesystem::create_directories(b->out, ec);
    if (ec) {
      std::cerr << "distinct icons: cannot create " << b->out << ": " << ec.message() << "\n";
      exit_code = 1;
      return;
    }
    const int n = int(members->meshes.size()), cols = std::min(b->columns, n), rows = (n + cols - 1) / cols;
    const int cell = b->size, caption = 26, pad = 4;
    Image sheet;
    sheet.width = cols * (cell + pad) + pad;
    sheet.height = rows * (cell + caption + pad) + pad;
    sheet.rgb.assign(std::size_t(sheet.width) * sheet.height * 3, 255);
    Progress progress;
    std::size_t failed = 0;
    double icon_scale = 0;
    for (int i = 0; i < n; ++i) {
      const auto& [mesh, cls] = members->meshes[std::size_t(i)];
      progress.update(std::size_t(i), std::size_t(n), mesh);
      Result<IconInfo> icon = make_icon(*db, mesh, cell, colours);
      Status s = icon.ok() ? write_png((std::filesystem::path(b->out) / (file_stem(mesh) + ".png")).string(), icon->image) : icon.status();
      if (!s.ok()) {
        std::cerr << "\ndistinct icons: " << s.message() << "\n";
        ++failed;
        continue;
      }
      icon_scale = icon->scale;
      const int x0 = pad + (i % cols) * (cell + pad), y0 = pad + (i / cols) * (cell + caption + pad);
      for (int y = 0; y < cell; ++y)
        std::copy_n(&icon->image.rgb[std::size_t(y) * cell * 3], cell * 3,
                    &sheet.rgb[(std::size_t(y0 + y) * sheet.width + x0) * 3]);
      const std::size_t chars = std::size_t(cell / 8);
      draw_text(sheet, x0, y0 + cell + 3, cls.substr(0, chars), Rgb{0, 0, 0}, 2);
      draw_text(sheet, x0, y0 + cell + 16, mesh.substr(0, std::size_t(cell / 4)), Rgb{90, 90, 90}, 1);
    }
    progress.finish();
    // One colour bar for the sheet: every icon shares its range unless each has its own.
    if (colours.mode() != "mesh" && icon_scale > 0) {
      Result<std::pair<double, double>> range = colours.range(icon_scale, {});
      if (range.ok()) (void)add_colour_bar(sheet, range->first, range->second, colours.caption());
    }
    const std::string sheet_path = (std::filesystem::path(b->out) / "contact_sheet.png").string();
    if (Status s = write_png(sheet_path, sheet); !s.ok()) {
      std::cerr << "distinct icons: " << s.message() << "\n";
      exit_code = 1;
      return;
    }
    const std::string failures = failed ? ", " + std::to_string(failed) + " failed" : "";
    std::printf("wrote %d icons and %s (%dx%d)%s\n", n - int(failed), sheet_path.c_str(), sheet.width, sheet.height,
                failures.c_str());
    if (failed) exit_code = 1;
  });
}

}  // namespace distinct::cli
