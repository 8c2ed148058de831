// The `distinct` command line: one file per subcommand, each registering itself on the app.
#pragma once

#include <CLI/CLI.hpp>

namespace distinct::cli {

// Each adds its subcommand to `app`; the callback runs it and sets the process exit code.
void add_describe(CLI::App& app, int& exit_code);
void add_generate(CLI::App& app, int& exit_code);

}  // namespace distinct::cli
