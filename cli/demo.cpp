// `distinct demo [DIR]`: builds the built-in classified database with planted distinctive
// parts, ingests it, recomputes distinction, and prints for each class where its most
// distinctive regions lie (per part, per scale), so the result can be checked against the
// planted ground truth. Needs no external data.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "commands.h"
#include "distinct/synth.h"
#include "options.h"
#include "gallery.h"
#include "output.h"

namespace distinct::cli {
namespace {


int run(const std::string& dir, std::uint32_t points) {
  namespace fs = std::filesystem;
  const std::vector<synth::DemoMesh> demo = synth::demo_database();
  Result<std::string> written = write_demo_files(dir, demo);
  if (!written.ok()) {
    std::cerr << "distinct demo: " << written.status().message() << "\n";
    return 1;
  }
  const std::string& classes = *written;
  std::map<std::string, const synth::DemoMesh*> by_name;
  for (const synth::DemoMesh& m : demo) by_name[m.name] = &m;
  std::error_code ec;
  const std::string db_path = (fs::path(dir) / "demo.db").string();
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db_path + ext, ec);
  OpenOptions create;
  create.create = true;
  auto db = open_or_report(db_path, "demo", create);
  if (!db) return 1;
  std::cout << "built " << demo.size() << " meshes in 6 classes under " << dir << "/meshes\n";
  Progress progress;
  IngestOptions io;
  io.points = points;
  io.progress = [&](const IngestProgress& p) { progress.update(p.done, p.total, "describing " + p.current); };
  Result<IngestReport> ing = db->ingest({(fs::path(dir) / "meshes").string()}, io);
  progress.finish();
  if (!ing.ok() || !ing->failures.empty()) {
    std::cerr << "distinct demo: ingest failed: " << (ing.ok() ? ing->failures[0].status.message() : ing.status().message()) << "\n";
    return 1;
  }
  Result<ClassifyReport> cr = db->classify("demo", parse_class_list(classes, "classes.txt").value());
  if (!cr.ok()) {
    std::cerr << "distinct demo: " << cr.status().message() << "\n";
    return 1;
  }
  RecomputeOptions ro;
  ro.progress = [&](const RecomputeProgress& p) { progress.update(p.done, p.total, p.stage); };
  Result<RecomputeReport> rr = db->recompute(ro);
  progress.finish();
  if (!rr.ok()) {
    std::cerr << "distinct demo: " << rr.status().message() << "\n";
    return 1;
  }
  std::cout << "ingested in " << ing->seconds << " s; distinction of " << rr->scores << " regions in "
            << rr->profile_seconds + rr->score_seconds << " s -> " << db_path << "\n\n";
  Result<QueryResult> q = db->query(
      "SELECT m.name, r.x, r.y, r.z, d.scale_index, d.value FROM distinctions d JOIN regions r ON r.id = d.region_id "
      "JOIN meshes m ON m.id = r.mesh_id WHERE d.value IS NOT NULL");
  if (!q.ok()) {
    std::cerr << "distinct demo: " << q.status().message() << "\n";
    return 1;
  }
  // class -> part -> scale -> (sum, count)
  std::map<std::string, std::map<std::string, std::map<int, std::pair<double, int>>>> stats;
  std::map<std::string, std::string> planted;
  for (const auto& row : q->rows) {
    const synth::DemoMesh& m = *by_name.at(row[0].text);
    const Vec3 p{std::stof(row[1].text), std::stof(row[2].text), std::stof(row[3].text)};
    std::size_t best = 0;
    double best_d2 = HUGE_VAL;
    for (std::size_t t = 0; t < m.mesh.triangles.size(); ++t)
      if (const double d2 = point_triangle_d2(m.mesh, t, p); d2 < best_d2) {
        best_d2 = d2;
        best = t;
      }
    auto& s = stats[m.cls][m.part_of(best)][std::stoi(row[4].text)];
    s.first += std::stod(row[5].text);
    s.second += 1;
    planted[m.cls] = m.planted;
  }
  std::cout << "Mean distinction (DCG) of the regions on each part, per scale; * = the planted part\n";
  for (const auto& [cls, parts] : stats) {
    std::cout << "\n" << cls << "\n";
    Table t{{"part", "regions", "0.25", "0.5", "1", "2"}, {}, {false, true, true, true, true, true}};
    std::string best_part;
    double best_mean = -1;
    for (const auto& [part, scales] : parts) {
      std::vector<std::string> row{part + (part == planted[cls] ? " *" : ""), std::to_string(scales.begin()->second.second)};
      for (int s = 0; s < 4; ++s) {
        auto it = scales.find(s);
        char buf[16];
        std::snprintf(buf, sizeof buf, "%.3f", it == scales.end() ? NAN : it->second.first / it->second.second);
        row.push_back(buf);
        if (s < 2 && it != scales.end() && it->second.first / it->second.second > best_mean && parts.size() > 1) {
          best_mean = it->second.first / it->second.second;
          best_part = part;
        }
      }
      t.rows.push_back(row);
    }
    print_table(std::cout, t, "table");
    if (planted[cls].empty())
      std::cout << "no planted part: " << cls << " is its pair's other class without the extra part, so every part it has is shared"
                << (parts.size() > 1 ? " (highest at scales 0.25-0.5: " + best_part + ")" : "") << "\n";
    else
      std::cout << "most distinctive part (scales 0.25-0.5): " << best_part << (best_part == planted[cls] ? " (the planted one)" : " (NOT the planted one)") << "\n";
  }
  // A small gallery of it: every mesh rendered by distinction, with its icon.
  GalleryOptions g;
  g.label = "the built-in demo database";
  g.out = (fs::path(dir) / "gallery").string();
  g.classification = "demo";
  g.size = 384;
  g.icon = 96;
  std::cout << "\n";
  if (write_gallery(*db, g) != 0) return 1;
  std::cout << "open " << (fs::path(g.out) / "index.html").string() << " in a browser to see where distinction lies\n";
  return 0;
}

}  // namespace

void add_demo(CLI::App& app, int& exit_code) {
  auto dir = std::make_shared<std::string>("distinct-demo");
  auto points = std::make_shared<std::uint32_t>(SamplingOptions{}.count);
  auto* cmd = app.add_subcommand("demo", "Build the built-in database with planted distinctive parts and show where distinction lies");
  cmd->add_option("dir", *dir, "Directory for the meshes and demo.db")->capture_default_str();
  add_points_option(*cmd, *points)->capture_default_str();
  cmd->callback([dir, points, &exit_code] { exit_code = run(*dir, *points); });
}

}  // namespace distinct::cli
