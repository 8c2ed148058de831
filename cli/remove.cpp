// `distinct remove DB MESH...`: deletes meshes and everything derived from them.
#include "commands.h"
#include "output.h"

namespace distinct::cli {

void add_remove(CLI::App& app, int& exit_code) {
  auto db_path = std::make_shared<std::string>();
  auto names = std::make_shared<std::vector<std::string>>();
  auto* cmd = app.add_subcommand("remove", "Remove meshes (all or none) with their regions and descriptors");
  cmd->add_option("db", *db_path, "Database file")->required();
  cmd->add_option("meshes", *names, "Mesh names")->required();
  cmd->callback([db_path, names, &exit_code] {
    auto db = open_or_report(*db_path, "remove");
    if (!db) {
      exit_code = 1;
      return;
    }
    Result<std::size_t> n = db->remove(*names);
    if (!n.ok()) {
      std::cerr << "distinct remove: " << n.status().message() << "\n";
      exit_code = 1;
      return;
    }
    std::cout << "removed " << *n << " meshes\n";
  });
}

}  // namespace distinct::cli
