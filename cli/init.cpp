// `distinct init DB`: creates a database (or upgrades an existing one to this build's schema).
#include <filesystem>

#include "commands.h"
#include "output.h"

namespace distinct::cli {

void add_init(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("init", "Create a database file (or upgrade an existing one)");
  auto db = std::make_shared<std::string>();
  cmd->add_option("db", *db, "Database file")->required();
  cmd->callback([db, &exit_code] {
    const bool existed = std::filesystem::exists(*db);
    OpenOptions o;
    o.create = true;
    auto d = open_or_report(*db, "init", o);
    if (!d) {
      exit_code = 1;
      return;
    }
    std::cout << (existed ? "opened " : "created ") << *db << " (schema version " << d->schema_version() << ")\n";
  });
}

}  // namespace distinct::cli
