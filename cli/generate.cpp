// `distinct generate SHAPE OUT.off`: writes one of the built-in example meshes.
// `distinct generate --database DIR [--per-class N] [--seed S]`: writes the built-in
// classified database (engine/synth/demo.cpp) at any size, as DIR/meshes/*.off and the class
// list DIR/classes.txt, for `distinct ingest` + `classify --list` (benchmarks at sizes the real
// databases do not reach).
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "distinct/synth.h"
#include "util/atomic_file.h"

namespace distinct::cli {

Result<std::string> write_demo_files(const std::string& dir, const std::vector<synth::DemoMesh>& meshes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path to = fs::path(dir) / "meshes";
  fs::create_directories(to, ec);
  if (ec) return Status(ErrorCode::io_error, "cannot create " + to.string() + ": " + ec.message());
  std::string classes;
  for (const synth::DemoMesh& m : meshes) {
    if (Status s = write_off(m.mesh, (to / (m.name + ".off")).string()); !s.ok()) return s;
    classes += m.name + " " + m.cls + "\n";
  }
  if (Status s = detail::write_atomically((fs::path(dir) / "classes.txt").string(), [&](std::ostream& f) { f << classes; });
      !s.ok())
    return s;
  return classes;
}

namespace {

int write_database(const std::string& dir, int per_class, std::uint64_t seed) {
  const std::vector<synth::DemoMesh> demo = synth::demo_database(seed, per_class);
  if (Result<std::string> written = write_demo_files(dir, demo); !written.ok()) {
    std::cerr << "distinct generate: " << written.status().message() << "\n";
    return 1;
  }
  std::cerr << "wrote " << demo.size() << " meshes (" << per_class << " per class, seed " << seed << ") under " << dir
            << "/meshes and their classes in " << dir << "/classes.txt\n";
  return 0;
}

}  // namespace

void add_generate(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("generate",
                                 "Write a built-in example mesh (sphere, torus, box, cup, mug) as OFF, or with --database "
                                 "the built-in classified database at any size");
  auto shape = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto database = std::make_shared<std::string>();
  auto per_class = std::make_shared<int>(8);
  auto seed = std::make_shared<std::uint64_t>(1);
  cmd->add_option("shape", *shape, "Example shape name");
  cmd->add_option("output", *out, "Output .off file");
  cmd->add_option("--database", *database,
                  "Write the built-in database (6 classes from parts, as `distinct demo` builds) under this directory: "
                  "meshes/*.off and classes.txt");
  cmd->add_option("--per-class", *per_class, "--database: meshes per class")->capture_default_str()->check(CLI::Range(1, 100000));
  cmd->add_option("--seed", *seed, "--database: random seed (proportions, noise, pose)")->capture_default_str();
  cmd->callback([=, &exit_code] {
    if (!database->empty()) {
      if (!shape->empty()) {
        std::cerr << "distinct generate: give either SHAPE OUTPUT or --database DIR, not both\n";
        exit_code = 2;
        return;
      }
      exit_code = write_database(*database, *per_class, *seed);
      return;
    }
    if (shape->empty() || out->empty()) {
      std::cerr << "distinct generate: give SHAPE and OUTPUT (or --database DIR); see --help\n";
      exit_code = 2;
      return;
    }
    Result<Mesh> mesh = synth::example(*shape);
    Status st = mesh.ok() ? write_off(*mesh, *out) : mesh.status();
    if (!st.ok()) {
      std::cerr << "distinct generate: " << st.message() << "\n";
      exit_code = 1;
      return;
    }
    std::cerr << "wrote " << *out << " (" << mesh->vertices.size() << " vertices, " << mesh->triangles.size()
              << " triangles)\n";
  });
}

}  // namespace distinct::cli
