// The `distinct` command line: one file per subcommand (or per close group), each adding its
// subcommands to the app. A callback runs the command and sets the process exit code:
// 0 ok, 1 failed (or some input failed), 2 bad usage.
#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "distinct/profile_runner.h"
#include "distinct/synth.h"

namespace distinct::cli {

void add_describe(CLI::App& app, int& exit_code);
void add_generate(CLI::App& app, int& exit_code);
void add_init(CLI::App& app, int& exit_code);
void add_ingest(CLI::App& app, int& exit_code);
void add_classify(CLI::App& app, int& exit_code);   // classify, relabel
void add_inspect(CLI::App& app, int& exit_code);    // ls, classes, status
void add_remove(CLI::App& app, int& exit_code);
void add_sql(CLI::App& app, int& exit_code);
// `runner`: who computes the exact profiles' chunks (distinct-mpi passes its MPI runner).
void add_recompute(CLI::App& app, int& exit_code, ProfileRunner* runner = nullptr);
void add_demo(CLI::App& app, int& exit_code);
void add_retrieval(CLI::App& app, int& exit_code);  // eval, query
void add_export(CLI::App& app, int& exit_code);
void add_render(CLI::App& app, int& exit_code);
void add_icons(CLI::App& app, int& exit_code);   // icon, icons
void add_simplify(CLI::App& app, int& exit_code);
void add_gallery(CLI::App& app, int& exit_code);
void add_learn(CLI::App& app, int& exit_code);  // learn-projection

// Writes built-in database meshes as DIR/meshes/NAME.off and their classes as DIR/classes.txt
// ('MESH CLASS' lines, for classify --list), creating the directories (generate.cpp; `demo`
// and `generate --database` both write them). Returns the class list's text. Errors name the path.
Result<std::string> write_demo_files(const std::string& dir, const std::vector<synth::DemoMesh>& meshes);

}  // namespace distinct::cli
