// `distinct`: command-line front end of the distinct engine (thin glue over the library API).
// Exit codes: 0 ok, 1 failed (or some input failed), 2 bad usage (CLI11's own codes are
// mapped to 2). A failed write to standard output (a full disk, a closed pipe) is a failure.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>

#include "blas_pool.h"
#include "commands.h"

namespace {

// Flushes standard output and reports whether everything written to it arrived.
bool output_ok() {
  errno = 0;
  std::cout.flush();
  const bool flushed = std::fflush(stdout) == 0;
  if (flushed && std::cout.good() && !std::ferror(stdout)) return true;
  const int err = errno;
  std::cerr << "distinct: cannot write the output: " << (err ? std::strerror(err) : "write error") << "\n";
  return false;
}

// Unsigned options (CLI11 type "UINT") would take "-1" as 2^64 - 1: refused, everywhere.
void refuse_negative_unsigned(CLI::App& app) {
  for (CLI::Option* opt : app.get_options())
    if (opt->get_type_name().rfind("UINT", 0) == 0)
      opt->check(CLI::Validator(
          [](std::string& v) {
            return v.find_first_not_of(" \t") != std::string::npos && v[v.find_first_not_of(" \t")] == '-'
                       ? std::string("must be 0 or more")
                       : std::string();
          },
          "", "non-negative"));
  for (CLI::App* sub : app.get_subcommands({})) refuse_negative_unsigned(*sub);
}

int run(int argc, char** argv) {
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
  distinct::cli::add_learn(app, exit_code);
  distinct::cli::add_export(app, exit_code);
  distinct::cli::add_render(app, exit_code);
  distinct::cli::add_icons(app, exit_code);
  distinct::cli::add_simplify(app, exit_code);
  distinct::cli::add_gallery(app, exit_code);
  distinct::cli::add_describe(app, exit_code);
  distinct::cli::add_generate(app, exit_code);
  refuse_negative_unsigned(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help, the version, or the usage error
    if (!output_ok()) return 1;
    return rc == 0 ? 0 : 2;
  }
  if (!output_ok()) return 1;
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  distinct::cli::stop_blas_pool();
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {  // the library returns Status; this is a bug or no memory
    std::cerr << "distinct: internal error: " << e.what() << "\n";
  } catch (...) {
    std::cerr << "distinct: internal error\n";
  }
  return 1;
}
