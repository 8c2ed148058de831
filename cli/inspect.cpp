// `distinct ls DB`, `distinct classes DB`, `distinct status DB`: what the database holds.
#include <iomanip>

#include "commands.h"
#include "output.h"

namespace distinct::cli {
namespace {

struct InspectArgs {
  std::string db, classification, format = "table";
  bool json = false, no_check = false, deep = false;
};

std::string fmt(const InspectArgs& a) { return a.json ? "json" : a.format; }

void add_format_flags(CLI::App* cmd, InspectArgs& a) {
  cmd->add_flag("--json", a.json, "Print JSON");
  cmd->add_option("-f,--format", a.format, "table, csv or json")->capture_default_str()
      ->check(CLI::IsMember({"table", "csv", "json"}));
}

int run_ls(const InspectArgs& a) {
  OpenOptions ro;
  ro.read_only = true;
  auto db = open_or_report(a.db, "ls", ro);
  if (!db) return 1;
  Result<std::vector<MeshRow>> rows = db->meshes();
  if (!rows.ok()) {
    std::cerr << "distinct ls: " << rows.status().message() << "\n";
    return 1;
  }
  Table t{{"name", "format", "vertices", "triangles", "dropped", "regions", "radius", "source"}, {},
          {false, false, true, true, true, true, true, false}};
  for (const MeshRow& m : *rows)
    t.rows.push_back({m.name, m.format, std::to_string(m.vertices), std::to_string(m.triangles),
                      std::to_string(m.dropped_triangles), std::to_string(m.regions), std::to_string(m.radius_max),
                      m.source_path});
  print_table(std::cout, t, fmt(a));
  return 0;
}

int run_classes(const InspectArgs& a) {
  OpenOptions ro;
  ro.read_only = true;
  auto db = open_or_report(a.db, "classes", ro);
  if (!db) return 1;
  Result<std::vector<ClassRow>> rows = db->classes(a.classification);
  if (!rows.ok()) {
    std::cerr << "distinct classes: " << rows.status().message() << "\n";
    return 1;
  }
  Table t{{"classification", "class", "parent", "members"}, {}, {false, false, false, true}};
  for (const ClassRow& c : *rows) t.rows.push_back({c.classification, c.name, c.parent, std::to_string(c.members)});
  print_table(std::cout, t, fmt(a));
  return 0;
}

int run_status(const InspectArgs& a) {
  OpenOptions ro;
  ro.read_only = true;
  auto db = open_or_report(a.db, "status", ro);
  if (!db) return 1;
  Result<StoreStatus> st = db->status(10, !a.no_check, a.deep);
  if (!st.ok()) {
    std::cerr << "distinct status: " << st.status().message() << "\n";
    return 1;
  }
  const StoreStatus& s = *st;
  // Tables dropped by hand: the rest of the status cannot be read; recompute makes them again.
  if (s.incomplete && fmt(a) != "json") {
    std::cout << s.path << ": schema version " << s.schema_version << "\n  file: INCOMPLETE:\n";
    for (const std::string& d : s.damage) std::cout << "    " << d << "\n";
    std::cerr << "distinct status: " << s.path << " lacks part of its schema; run `distinct recompute " << s.path
              << "` to make it again and recompute what it held\n";
    return 1;
  }
  if (fmt(a) == "json") {
    std::cout << "{\"path\":" << json_string(s.path) << ",\"schema_version\":" << s.schema_version
              << ",\"meshes\":" << s.meshes << ",\"regions\":" << s.regions << ",\"descriptors\":" << s.descriptors
              << ",\"dropped_triangles\":" << s.dropped_triangles << ",\"parameter_sets\":[";
    for (std::size_t i = 0; i < s.parameter_sets.size(); ++i) {
      const ParameterSetRow& p = s.parameter_sets[i];
      std::cout << (i ? "," : "") << "{\"id\":" << p.id << ",\"kind\":" << json_string(p.kind)
                << ",\"version\":" << p.version << ",\"parameters\":" << p.parameters << ",\"points\":" << p.points
                << ",\"seed\":" << p.seed << ",\"scales\":" << p.scales << ",\"meshes\":" << p.meshes << "}";
    }
    std::cout << "],\"classifications\":[";
    for (std::size_t i = 0; i < s.classification_rows.size(); ++i) {
      const ClassificationRow& c = s.classification_rows[i];
      std::cout << (i ? "," : "") << "{\"name\":" << json_string(c.name) << ",\"version\":" << c.version
                << ",\"classes\":" << c.classes << ",\"members\":" << c.members << ",\"pending\":" << c.pending << "}";
    }
    std::cout << "],\"distinction_runs\":[";
    for (std::size_t i = 0; i < s.distinction_runs.size(); ++i) {
      const DistinctionRunRow& d = s.distinction_runs[i];
      std::cout << (i ? "," : "") << "{\"classification\":" << json_string(d.classification)
                << ",\"parameter_set\":" << d.parameter_set_id << ",\"measure\":" << json_string(d.measure)
                << ",\"method\":" << json_string(d.method) << ",\"neighbors\":" << d.neighbors
                << ",\"computed_at\":" << json_string(d.computed_at) << ",\"state\":" << json_string(d.state) << "}";
    }
    std::cout << "],\"selections\":[";
    for (std::size_t i = 0; i < s.selections.size(); ++i) {
      const SelectionRow& r = s.selections[i];
      std::cout << (i ? "," : "") << "{\"classification\":" << json_string(r.classification) << ",\"method\":" << json_string(r.method)
                << ",\"scope\":" << json_string(r.scope) << ",\"settings\":" << r.settings << ",\"meshes\":" << r.meshes
                << ",\"regions\":" << r.regions << ",\"state\":" << json_string(r.state) << "}";
    }
    std::cout << "],\"target_sets\":[";
    for (std::size_t i = 0; i < s.target_sets.size(); ++i) {
      const TargetSetRow& t = s.target_sets[i];
      std::cout << (i ? "," : "") << "{\"classification\":" << json_string(t.classification)
                << ",\"selection\":" << json_string(t.selection) << ",\"meshes\":" << t.meshes << ",\"bytes\":" << t.bytes
                << ",\"created_at\":" << json_string(t.created_at) << "}";
    }
    std::cout << "],\"stale\":" << s.stale_total << ",\"stale_examples\":[";
    for (std::size_t i = 0; i < s.stale.size(); ++i)
      std::cout << (i ? "," : "") << "{\"mesh\":" << json_string(s.stale[i].mesh)
                << ",\"parameter_set\":" << s.stale[i].parameter_set_id << ",\"reason\":" << json_string(s.stale[i].reason)
                << "}";
    std::cout << "],\"checked\":" << (s.checked ? "true" : "false") << ",\"damage\":[";
    for (std::size_t i = 0; i < s.damage.size(); ++i) std::cout << (i ? "," : "") << json_string(s.damage[i]);
    std::cout << "]}\n";
    return s.damage.empty() ? 0 : 1;
  }
  std::cout << s.path << ": schema version " << s.schema_version << "\n"
            << "  " << s.meshes << " meshes (" << s.dropped_triangles << " zero-area triangles dropped on reading), "
            << s.regions << " regions, " << s.descriptors << " descriptors\n";
  for (const ParameterSetRow& p : s.parameter_sets)
    std::cout << "  parameter set " << p.id << ": " << p.kind << " v" << p.version << " " << p.parameters << ", "
              << p.points << " points, seed " << p.seed << ", scales " << p.scales << ": " << p.meshes << " meshes\n";
  for (const ClassificationRow& c : s.classification_rows)
    std::cout << "  classification " << c.name << " (version " << c.version << "): " << c.classes << " classes, "
              << c.members << " members" << (c.pending ? ", " + std::to_string(c.pending) + " absent models pending" : "")
              << "\n";
  for (const DistinctionRunRow& d : s.distinction_runs)
    std::cout << "  distinction (" << d.measure << ", " << d.method
              << (d.neighbors ? ", " + std::to_string(d.neighbors) + " neighbours" : std::string()) << ") for "
              << d.classification << ", parameter set " << d.parameter_set_id << ", computed " << d.computed_at << ": " << d.state << (d.state == "fresh" ? "" : " (run `distinct recompute`)")
              << "\n";
  for (const SelectionRow& r : s.selections)
    std::cout << "  retrieval selection " << r.method << " (" << r.scope << ", " << r.settings << ") for " << r.classification
              << ": " << r.regions << " regions of " << r.meshes << " meshes: " << r.state
              << (r.state == "fresh" ? "" : " (run `distinct eval` again)") << "\n";
  for (const TargetSetRow& t : s.target_sets)
    std::cout << "  query target set (" << t.selection << ") for " << t.classification << ": " << t.meshes << " meshes, "
              << std::fixed << std::setprecision(1) << double(t.bytes) / 1e6 << std::defaultfloat << " MB, made " << t.created_at
              << " (used while its targets and distinction are unchanged)\n";
  if (s.stale_total == 0) {
    std::cout << "  descriptors: nothing is stale\n";
  } else {
    std::cout << "  stale: " << s.stale_total << " (mesh, parameter set) pairs need descriptors, e.g.\n";
    for (const StaleRow& r : s.stale)
      std::cout << "    " << r.mesh << " / parameter set " << r.parameter_set_id << ": " << r.reason << "\n";
  }
  if (!s.checked) {
    std::cout << "  file: not checked (--no-check)\n";
  } else if (s.damage.empty()) {
    std::cout << "  file: sound (PRAGMA quick_check" << (s.deep ? ", every blob's size" : "") << ")\n";
  } else {
    std::cout << "  file: DAMAGED (PRAGMA quick_check" << (s.deep ? ", every blob's size" : "") << "):\n";
    for (const std::string& d : s.damage) std::cout << "    " << d << "\n";
    std::cerr << "distinct status: " << s.path << " is damaged; do not write to it. Recover what is readable with `sqlite3 "
              << s.path << " .recover`, or restore a copy\n";
    return 1;
  }
  return 0;
}

}  // namespace

void add_inspect(CLI::App& app, int& exit_code) {
  auto ls = std::make_shared<InspectArgs>();
  auto* c1 = app.add_subcommand("ls", "List the meshes of a database");
  c1->add_option("db", ls->db, "Database file")->required();
  add_format_flags(c1, *ls);
  c1->callback([ls, &exit_code] { exit_code = run_ls(*ls); });

  auto cl = std::make_shared<InspectArgs>();
  auto* c2 = app.add_subcommand("classes", "List the classes of the classifications");
  c2->add_option("db", cl->db, "Database file")->required();
  c2->add_option("--classification", cl->classification, "Only this classification");
  add_format_flags(c2, *cl);
  c2->callback([cl, &exit_code] { exit_code = run_classes(*cl); });

  auto st = std::make_shared<InspectArgs>();
  auto* c3 = app.add_subcommand("status", "Counts, parameter sets, classifications, and what is stale and why");
  c3->add_option("db", st->db, "Database file")->required();
  c3->add_flag("--json", st->json, "Print JSON");
  auto* no_check = c3->add_flag("--no-check", st->no_check, "Skip reading every page for damage (PRAGMA quick_check, ~1 s per GB)");
  c3->add_flag("--deep", st->deep,
               "Also check every stored blob's size against its row (geometry, descriptors, profiles, vertex maps, "
               "index slots): damage that SQLite's page check cannot see")
      ->excludes(no_check);
  c3->callback([st, &exit_code] { exit_code = run_status(*st); });
}

}  // namespace distinct::cli
