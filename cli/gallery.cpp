// `distinct gallery DB --out DIR`: a static HTML page (no server, no network) with, per class,
// each mesh's render and icon (paper Figs. 1, 4-9, Sec. 6.2) and its mean distinction, plus
// the precision-recall plot of `distinct eval --out` if given. The page checks on load that
// every image decoded and records it in the body's data-gallery-status attribute (what the
// headless-browser test reads; out of sight), telling the reader only of images that failed.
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
#include "util/atomic_file.h"
#include "viewer.h"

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


// A mesh name in a URL's fragment.
std::string url_encode(const std::string& s) {
  std::string o;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.') o += char(c);
    else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      o += buf;
    }
  }
  return o;
}

}  // namespace

std::string file_stem(const std::string& name) {
  constexpr std::size_t kPlain = 80;  // a plain name longer than this is shortened, and hashed
  bool plain = !name.empty() && name.size() <= kPlain;
  std::string o;
  for (char c : name) {
    const bool safe = std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
    plain = plain && safe;
    if (o.size() < 40) o += safe ? c : '_';
  }
  if (plain) return o;
  // FNV-1a 64 of the whole name after a '.', which no plain stem holds: two names never share
  // a stem (but by a 64-bit hash collision), whatever their characters.
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001b3ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return o + "." + hex;
}

namespace {

// Halves an image by 2 x 2 box filtering (the gallery's thumbnails of its renders).
Image half_size(const Image& a) {
  Image b;
  b.width = a.width / 2;
  b.height = a.height / 2;
  b.rgb.resize(std::size_t(b.width) * b.height * 3);
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x)
      for (int k = 0; k < 3; ++k) {
        int s = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) s += a.rgb[(std::size_t(2 * y + dy) * a.width + 2 * x + dx) * 3 + k];
        b.rgb[(std::size_t(y) * b.width + x) * 3 + k] = std::uint8_t((s + 2) / 4);
      }
  return b;
}

// The colour map as a CSS gradient through its own control points (what the PNGs use).
std::string css_gradient() {
  std::string g = "linear-gradient(90deg";
  for (int i = 0; i <= 8; ++i) {
    const Rgb c = cool_warm(i / 8.0);
    char buf[40];
    std::snprintf(buf, sizeof buf, ",rgb(%d,%d,%d) %d%%", c.r, c.g, c.b, i * 100 / 8);
    g += buf;
  }
  return g + ")";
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
  ColourRanges colours(db, o.range, cf, o.allow_stale);
  double lo = 0, hi = 1;
  if (o.range != "mesh") {
    Result<std::pair<double, double>> r = colours.range(o.scale, {});
    if (!r.ok()) return fail(r.status().message());
    std::tie(lo, hi) = *r;
  }
  std::map<std::string, std::size_t> class_sizes;
  for (const auto& [mesh, cls] : members->meshes) ++class_sizes[cls];
  const int thumb = o.size / 2;
  std::ostringstream page;
  page << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>distinct: " << html(o.label) << " ("
       << html(cf) << ")</title>\n<style>body{font-family:sans-serif;margin:1.5em;color:#222}"
          "h2{margin-top:1.6em;border-bottom:1px solid #ccc}nav a{margin-right:0.8em;white-space:nowrap}"
          ".m{display:inline-block;margin:0 1em 1em 0;vertical-align:top;font-size:0.85em}"
          ".m img{display:inline-block;vertical-align:top;border:1px solid #ddd;margin:0 2px 2px 0}"
          ".bar{display:inline-block;height:0.7em;background:#b40426}"
          ".cbar{display:inline-block;width:16em;height:1em;vertical-align:middle;border:1px solid #555;background:"
       << css_gradient() << "}#gallery-missing{font-weight:bold;color:#a00}</style></head>\n<body>\n<h1>Distinction of " << html(o.label)
       << "</h1>\n<p>Classification " << html(cf) << ", " << members->meshes.size() << " meshes in " << class_sizes.size()
       << " classes. Each mesh coloured by its distinction at scale " << o.scale
       << " (Moreland's cool-to-warm map), with its icon, the view onto its most distinctive region; click a picture "
          "for it at full size.</p>\n<p id=\"gallery-missing\" hidden></p>\n<p>Colours: ";
  if (o.range == "mesh") {
    page << "<span class=\"cbar\"></span> each mesh from its own lowest (blue) to highest (red) value.";
  } else {
    char a[32], b[32];
    std::snprintf(a, sizeof a, "%.2f", lo);
    std::snprintf(b, sizeof b, "%.2f", hi);
    page << a << " <span class=\"cbar\"></span> " << b << " ("
         << (o.range == "unit" ? "the fixed range 0 to 1"
                               : "the 5th to 95th percentile of every region score at this scale, the same for every mesh")
         << "; below and above it the colours stay blue and red).";
  }
  page << "</p>\n<nav>Classes: ";
  for (const auto& [cls, count] : class_sizes)
    page << "<a href=\"#class-" << file_stem(cls) << "\">" << html(cls) << " (" << count << ")</a> ";
  page << "</nav>\n";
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
      page << (current.empty() ? "" : "</div>\n") << "<h2 id=\"class-" << file_stem(cls) << "\">" << html(cls)
           << "</h2>\n<div>\n";
      current = cls;
    }
    Result<StoredMesh> m = db.mesh(mesh);
    const ScoreQuery q = colours.query(o.scale);
    Result<StoredVertexMap> vm = m.ok() ? db.vertex_map(mesh, q) : Result<StoredVertexMap>(m.status());
    Result<RegionScores> rs = vm.ok() ? db.region_scores(mesh, q) : Result<RegionScores>(vm.status());
    if (rs.ok()) note_stale(rs->run);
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
    if (o.range == "mesh") std::tie(ro.lo, ro.hi) = value_range(vm->values);
    else ro.lo = lo, ro.hi = hi;
    Result<Image> img = render_mesh(m->mesh, vm->values, ro);
    Status st = img.ok() ? write_png((fs::path(o.out) / "img" / (stem + "-thumb.png")).string(), half_size(*img)) : img.status();
    if (st.ok()) st = add_colour_bar(*img, ro.lo, ro.hi, colours.caption());
    if (st.ok()) st = write_png((fs::path(o.out) / "img" / (stem + ".png")).string(), *img);
    if (st.ok()) {
      Result<IconInfo> icon = make_icon(db, mesh, o.icon, colours);
      st = icon.ok() ? write_png((fs::path(o.out) / "img" / (stem + "-icon.png")).string(), icon->image) : icon.status();
    }
    if (!st.ok()) {
      std::cerr << "\ndistinct gallery: " << mesh << ": " << st.message() << "\n";
      ++failed;
      continue;
    }
    char scores[96];
    std::snprintf(scores, sizeof scores, "mean %.3f, best %.3f", k ? sum / double(k) : 0.0, best);
    page << "<div class=\"m\"><a href=\"img/" << stem << ".png\"><img src=\"img/" << stem << "-thumb.png\" loading=\"lazy\" width=\""
         << thumb << "\" height=\"" << thumb << "\" alt=\"" << html(mesh) << "\"></a><img src=\"img/" << stem
         << "-icon.png\" loading=\"lazy\" width=\"" << o.icon << "\" height=\"" << o.icon << "\" alt=\"" << html(mesh)
         << " icon\"><b>" << html(mesh) << "</b>";
    if (o.viewer) page << " <a href=\"viewer/index.html#mesh=" << url_encode(mesh) << "\">3D</a>";
    page << "<br>" << scores << " <span class=\"bar\" style=\"width:" << int(std::lround(60 * (k ? sum / double(k) : 0)))
         << "px\"></span></div>\n";
  }
  progress.finish();
  std::string viewer_note;
  if (o.viewer) {
    ViewerOptions vo;
    vo.label = o.label;
    Result<ViewerSummary> v = write_viewer(db, *members, o.out, colours, vo);
    if (!v.ok()) return fail("viewer: " + v.status().message());
    failed += v->failed;
    char buf[160];
    std::snprintf(buf, sizeof buf, "; viewer/index.html: %zu meshes, %zu regions with their nearest, %.1f MB", v->meshes,
                  v->regions, v->bytes / 1e6);
    viewer_note = buf;
  }
  // The check the browser test reads: every image the page shows or links (thumbnails and
  // icons load lazily, so each is fetched here on its own), decoded or reported missing.
  page << (current.empty() ? "" : "</div>\n")
       << "<script>\n"
          "window.addEventListener('load', function () {\n"
          "  var srcs = [], i;\n"
          "  for (i = 0; i < document.images.length; ++i) srcs.push(document.images[i].getAttribute('src'));\n"
          "  var links = document.querySelectorAll('a[href$=\".png\"]');\n"
          "  for (i = 0; i < links.length; ++i) srcs.push(links[i].getAttribute('href'));\n"
          "  var left = srcs.length, bad = [];\n"
          "  function done() {\n"
          "    if (--left > 0) return;\n"
          "    document.body.setAttribute('data-gallery-status', bad.length ? 'missing ' + bad.join(' ') : 'ok ' + srcs.length + ' images');\n"
          "    if (bad.length) {\n"
          "      var note = document.getElementById('gallery-missing');\n"
          "      note.textContent = bad.length + ' image(s) could not be loaded: ' + bad.join(', ');\n"
          "      note.hidden = false;\n"
          "    }\n"
          "  }\n"
          "  srcs.forEach(function (src) {\n"
          "    var im = new Image();\n"
          "    im.onload = function () { if (im.naturalWidth === 0) bad.push(src); done(); };\n"
          "    im.onerror = function () { bad.push(src); done(); };\n"
          "    im.src = src;\n"
          "  });\n"
          "  if (!srcs.length) { left = 1; done(); }\n"
          "});\n</script>\n</body></html>\n";
  const std::string index = (fs::path(o.out) / "index.html").string();
  if (Status s = detail::write_atomically(index, [&](std::ostream& out) { out << page.str(); }); !s.ok())
    return fail(s.message());
  std::printf("wrote %s: %zu meshes%s%s\n", index.c_str(), n - std::min(n, failed), viewer_note.c_str(),
              failed ? (", " + std::to_string(failed) + " failed").c_str() : "");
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
  cmd->add_option("--size", a->size, "Render size in pixels (the page shows them at half size, linked)")->capture_default_str()->check(CLI::Range(32, 2048));
  cmd->add_option("--icon-size", a->icon, "Icon size in pixels")->capture_default_str()->check(CLI::Range(16, 1024));
  cmd->add_option("--scale", a->scale, "Which scale's distinction the renders show")->capture_default_str();
  auto stretch = std::make_shared<bool>(false);
  add_range_options(cmd, a->range, *stretch);
  auto no_viewer = std::make_shared<bool>(false);
  cmd->add_flag("--no-viewer", *no_viewer, "Leave out the interactive 3D viewer (DIR/viewer/)");
  add_allow_stale_option(cmd, a->allow_stale);
  cmd->callback([a, db_path, stretch, no_viewer, &exit_code] {
    OpenOptions oo;
    oo.read_only = true;
    auto db = open_or_report(*db_path, "gallery", oo);
    if (!db) {
      exit_code = 1;
      return;
    }
    GalleryOptions o = *a;
    if (*stretch) o.range = "mesh";
    if (*no_viewer) o.viewer = false;
    o.label = std::filesystem::path(*db_path).filename().string();
    exit_code = write_gallery(*db, o);
  });
}

}  // namespace distinct::cli
