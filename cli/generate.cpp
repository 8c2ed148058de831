// `distinct generate SHAPE OUT.off`: writes one of the built-in example meshes.
#include <iostream>

#include "commands.h"
#include "distinct/synth.h"

namespace distinct::cli {

void add_generate(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("generate", "Write a built-in example mesh (sphere, torus, box, cup, mug) as OFF");
  auto shape = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("shape", *shape, "Example shape name")->required();
  cmd->add_option("output", *out, "Output .off file")->required();
  cmd->callback([shape, out, &exit_code] {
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
