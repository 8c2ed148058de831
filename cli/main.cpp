// `distinct`: command-line front end of the distinct engine (thin glue over the library API).
#include <cstdio>

#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"distinct: distinctive regions of 3D surfaces (Shilane & Funkhouser 2007)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "distinct 0.1.0");
  int exit_code = 0;
  distinct::cli::add_demo(app, exit_code);
  distinct::cli::add_init(app, exit_code);
  distinct::cli::add_ingest(app, exit_code);
  distinct::cli::add_classify(app, exit_code);
  distinct::cli::add_inspect(app, exit_code);
  distinct::cli::add_remove(app, exit_code);
  distinct::cli::add_sql(app, exit_code);
  distinct::cli::add_recompute(app, exit_code);
  distinct::cli::add_retrieval(app, exit_code);
  distinct::cli::add_export(app, exit_code);
  distinct::cli::add_render(app, exit_code);
  distinct::cli::add_icons(app, exit_code);
  distinct::cli::add_simplify(app, exit_code);
  distinct::cli::add_gallery(app, exit_code);
  distinct::cli::add_describe(app, exit_code);
  distinct::cli::add_generate(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
