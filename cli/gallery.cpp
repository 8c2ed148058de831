// `distinct gallery DB --out DIR`: a static HTML page (no server, no network) with, per class,
// each mesh's render and icon (paper Figs. 1, 4-9, Sec. 6.2) and its mean distinction, plus
// the precision-recall plot of `distinct eval --out` if given. The page checks on load that
// every image decoded and says so in an element with id "gallery-status" (what the
// headless-browser test reads).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "commands.h"
#include "output.h"
#include "distinct/render.h"
#include "gallery.h"
#include "icon.h"

namespace distinct::cli {
namespace {

std::string html(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}


// A file name for a mesh name (the page refers to it; names may hold any character).
std::string file_stem(const std::string& name) {
  std::string o;
  for (char c : name) o += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  return o;
}

}  // namespace

int write_gallery(Database& db, const GalleryOptions& o) {
  auto fail = [&](const std::string& m) {
    std::cerr << "distinct gallery: " << m << "\n";
    return 1;
  };
  Result<ClassifiedMeshes> members = classified_meshes(db, o.classification);
  if (!members.ok()) return fail(members.status().message());
  const std::string& cf = members->classification;
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(o.out) / "img", ec);
  if (ec) return fail("cannot create " + o.out + ": " + ec.message());
  std::ostringstream page;
  page << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>distinct: " << html(cf)
       << "</title>\n<style>body{font-family:sans-serif;margin:1.5em;color:#222}h2{margin-top:1.6em;border-bottom:1px solid #ccc}"
          ".m{display:inline-block;margin:0 1em 1em 0;vertical-align:top;font-size:0.85em}.m img{display:block;border:1px solid #ddd}"
          ".bar{display:inline-block;height:0.7em;background:linear-gradient(90deg,#3b4cc0,#dddddd,#b40426)}"
          "#gallery-status{font-weight:bold}</style></head>\n<body>\n<h1>Distinction of " << html(o.label) << ", classification "
       << html(cf) << "</h1>\n<p>Each mesh coloured by its distinction at scale " << o.scale
       << " (blue 0, red 1: Moreland's cool-to-warm map) and its icon, the view onto its most distinctive region. "
          "<span id=\"gallery-status\">checking images...</span></p>\n";
  if (!o.eval_dir.empty()) {
    const fs::path pr = fs::path(o.eval_dir) / "pr.png";
    if (!fs::exists(pr)) return fail(pr.string() + ": not found (make it with `distinct eval DB --out " + o.eval_dir + "`)");
    fs::copy_file(pr, fs::path(o.out) / "img" / "pr.png", fs::copy_options::overwrite_existing, ec);
    if (ec) return fail("cannot copy " + pr.string() + ": " + ec.message());
    page << "<h2>Retrieval</h2>\n<img src=\"img/pr.png\" alt=\"precision-recall\" width=\"720\">\n";
  }
  Progress progress;
  std::string current;
  std::size_t done = 0, failed = 0;
  const std::size_t n = members->meshes.size();
  for (const auto& [mesh, cls] : members->meshes) {
    progress.update(done++, n, mesh);
    if (cls != current) {
      page << (current.empty() ? "" : "</div>\n") << "<h2>" << html(cls) << "</h2>\n<div>\n";
      current = cls;
    }
    Result<StoredMesh> m = db.mesh(mesh);
    ScoreQuery q;
    q.classification = cf;
    q.scale = o.scale;
    Result<StoredVertexMap> vm = m.ok() ? db.vertex_map(mesh, q) : Result<StoredVertexMap>(m.status());
    Result<RegionScores> rs = vm.ok() ? db.region_scores(mesh, q) : Result<RegionScores>(vm.status());
    if (!rs.ok()) {
      std::cerr << "\ndistinct gallery: " << mesh << ": " << rs.status().message() << "\n";
      ++failed;
      continue;
    }
    double sum = 0, best = 0;
    std::size_t k = 0;
    for (const auto& s : rs->scores)
      if (s) sum += *s, best = std::max(best, *s), ++k;
    const std::string stem = file_stem(mesh);
    RenderOptions ro;
    ro.width = ro.height = o.size;
    Result<Image> img = render_mesh(m->mesh, vm->values, ro);
    Status st = img.ok() ? write_png((fs::path(o.out) / "img" / (stem + ".png")).string(), *img) : img.status();
    if (st.ok()) {
      Result<IconInfo> icon = make_icon(db, mesh, o.icon, cf, false);
      st = icon.ok() ? write_png((fs::path(o.out) / "img" / (stem + "-icon.png")).string(), icon->image) : icon.status();
    }
    if (!st.ok()) {
      std::cerr << "\ndistinct gallery: " << mesh << ": " << st.message() << "\n";
      ++failed;
      continue;
    }
    char scores[96];
    std::snprintf(scores, sizeof scores, "mean %.3f, best %.3f", k ? sum / double(k) : 0.0, best);
    page << "<div class=\"m\"><img src=\"img/" << stem << ".png\" width=\"" << o.size << "\" height=\"" << o.size
         << "\" alt=\"" << html(mesh) << "\"><img src=\"img/" << stem << "-icon.png\" width=\"" << o.icon << "\" height=\""
         << o.icon << "\" alt=\"" << html(mesh) << " icon\"><b>" << html(mesh) << "</b><br>" << scores
         << " <span class=\"bar\" style=\"width:" << int(std::lround(60 * (k ? sum / double(k) : 0))) << "px\"></span></div>\n";
  }
  progress.finish();
  page << (current.empty() ? "" : "</div>\n")
       << "<script>\n"
          "window.addEventListener('load', function () {\n"
          "  var imgs = document.images, bad = [];\n"
          "  for (var i = 0; i < imgs.length; ++i) if (!imgs[i].complete || imgs[i].naturalWidth === 0) bad.push(imgs[i].getAttribute('src'));\n"
          "  document.getElementById('gallery-status').textContent = bad.length ? 'gallery-status: missing ' + bad.join(' ')\n"
          "                                                                       : 'gallery-status: ok ' + imgs.length + ' images';\n"
          "});\n</script>\n</body></html>\n";
  const std::string index = (fs::path(o.out) / "index.html").string();
  {
    std::ofstream f(index + ".part", std::ios::binary | std::ios::trunc);
    f << page.str();
    f.close();
    if (!f) return fail("cannot write " + index);
  }
  fs::rename(index + ".part", index, ec);
  if (ec) return fail("cannot write " + index + ": " + ec.message());
  std::printf("wrote %s: %zu meshes%s\n", index.c_str(), n - failed, failed ? (", " + std::to_string(failed) + " failed").c_str() : "");
  return failed ? 1 : 0;
}

void add_gallery(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<GalleryOptions>();
  auto db_path = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("gallery", "A static HTML gallery: per class, each mesh rendered by distinction, its icon and scores");
  cmd->add_option("db", *db_path, "Database file")->required();
  cmd->add_option("--out", a->out, "Output directory (created): index.html and img/")->required();
  cmd->add_option("--classification", a->classification, "Classification (default: the only one)");
  cmd->add_option("--eval", a->eval_dir, "A `distinct eval --out` directory whose pr.png to include");
  cmd->add_option("--size", a->size, "Render size in pixels")->capture_default_str()->check(CLI::Range(32, 2048));
  cmd->add_option("--icon-size", a->icon, "Icon size in pixels")->capture_default_str()->check(CLI::Range(16, 1024));
  cmd->add_option("--scale", a->scale, "Which scale's distinction the renders show")->capture_default_str();
  cmd->callback([a, db_path, &exit_code] {
    OpenOptions oo;
    oo.read_only = true;
    auto db = open_or_report(*db_path, "gallery", oo);
    if (!db) {
      exit_code = 1;
      return;
    }
    GalleryOptions o = *a;
    o.label = *db_path;
    exit_code = write_gallery(*db, o);
  });
}

}  // namespace distinct::cli
