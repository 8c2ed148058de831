// `distinct classify DB --cla FILE | --list FILE [--name NAME]` imports a classification;
// `distinct relabel DB MESH CLASS [--classification NAME]` moves one mesh.
#include <filesystem>
#include <fstream>
#include <sstream>

#include "commands.h"
#include "output.h"

namespace distinct::cli {
namespace {

struct ClassifyArgs {
  std::string db, cla, list, name;
  bool json = false;
};

int run_classify(const ClassifyArgs& a) {
  if (a.cla.empty() == a.list.empty()) {
    std::cerr << "distinct classify: give exactly one of --cla FILE or --list FILE\n";
    return 2;
  }
  const std::string file = a.cla.empty() ? a.list : a.cla;
  Result<Classification> c = Status(ErrorCode::internal, "");
  if (!a.cla.empty()) {
    c = read_cla(a.cla);
  } else {
    std::ifstream in(a.list);
    std::stringstream ss;
    ss << in.rdbuf();
    c = in ? parse_class_list(ss.str(), a.list) : Result<Classification>(Status(ErrorCode::not_found, a.list + ": cannot open"));
  }
  if (!c.ok()) {
    std::cerr << "distinct classify: " << c.status().message() << "\n";
    return 1;
  }
  auto db = open_or_report(a.db, "classify");
  if (!db) return 1;
  const std::string name = a.name.empty() ? std::filesystem::path(file).stem().string() : a.name;
  Result<ClassifyReport> r = db->classify(name, *c, file);
  if (!r.ok()) {
    std::cerr << "distinct classify: " << r.status().message() << "\n";
    return 1;
  }
  if (a.json) {
    std::cout << "{\"classification\":" << json_string(name) << ",\"version\":" << r->version
              << ",\"classes\":" << r->classes << ",\"assigned\":" << r->assigned << ",\"absent\":" << r->absent
              << ",\"unchanged\":" << (r->unchanged ? "true" : "false") << "}\n";
  } else {
    std::cout << "classification " << name << " (version " << r->version << "): " << r->classes << " classes, "
              << r->assigned << " meshes assigned";
    if (r->absent) {
      std::cout << ", " << r->absent << " named models not in the database (kept pending; e.g.";
      for (const std::string& m : r->absent_examples) std::cout << " " << m;
      std::cout << ")";
    }
    if (r->unchanged) std::cout << "; identical to the stored classification, nothing changed";
    std::cout << "\n";
  }
  return 0;
}

}  // namespace

void add_classify(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<ClassifyArgs>();
  auto* cmd = app.add_subcommand("classify", "Import a classification: Princeton .cla or a plain 'mesh class' list");
  cmd->add_option("db", a->db, "Database file")->required();
  cmd->add_option("--cla", a->cla, "Princeton Shape Benchmark .cla file")->check(CLI::ExistingFile);
  cmd->add_option("--list", a->list, "Plain text: one 'MESH CLASS' per line")->check(CLI::ExistingFile);
  cmd->add_option("--name", a->name, "Classification name (default: the file's stem); an existing one is replaced");
  cmd->add_flag("--json", a->json, "Print the report as JSON");
  cmd->callback([a, &exit_code] { exit_code = run_classify(*a); });

  struct RelabelArgs {
    std::string db, mesh, cls, classification;
    bool create = false;
  };
  auto r = std::make_shared<RelabelArgs>();
  auto* rel = app.add_subcommand("relabel", "Move a mesh into another class of a classification");
  rel->add_option("db", r->db, "Database file")->required();
  rel->add_option("mesh", r->mesh, "Mesh name")->required();
  rel->add_option("class", r->cls, "Class name (created at the root if new)")->required();
  rel->add_option("--classification", r->classification,
                  "Classification (default: the only one; with --create in a database without any: 'default')");
  rel->add_flag("--create", r->create, "Create the classification if it does not exist (else: an error)");
  rel->callback([r, &exit_code] {
    auto db = open_or_report(r->db, "relabel");
    if (!db) {
      exit_code = 1;
      return;
    }
    Status s = db->relabel(r->classification, r->mesh, r->cls, r->create);
    if (!s.ok()) {
      std::cerr << "distinct relabel: " << s.message() << "\n";
      exit_code = 1;
      return;
    }
    std::cout << r->mesh << " is now in class " << r->cls << (r->classification.empty() ? "" : " of " + r->classification)
              << "\n";
  });
}

}  // namespace distinct::cli
