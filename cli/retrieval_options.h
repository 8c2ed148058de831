// The retrieval commands' shared parts (`distinct eval`, `distinct query`; paper Sec. 5):
// the options a user chooses, the research settings apart from them (shown by
// --help-research), the removed options' errors, and eval's output helpers.
#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <utility>
#include <vector>

#include "distinct/store.h"

namespace distinct::cli {

// What a user chooses, both commands (defaults from RetrievalSettings, the one default).
void add_settings(CLI::App& cmd, RetrievalSettings& s);
// The research settings (RetrievalResearch, and `extra` options of the command's own): a
// named group the help leaves out unless --help-research is given.
void add_research(CLI::App& cmd, RetrievalResearch& s, std::vector<CLI::Option*> extra = {});
// Options that were removed or renamed: each an error (exit 2) saying where it went.
void add_removed(CLI::App& cmd, const std::vector<std::pair<std::string, std::string>>& gone, bool flags);
void add_removed_settings(CLI::App& cmd);

// A fraction in percent, one decimal.
std::string pct(double v);
// Writes `data` to `path` atomically; false (said on stderr) on failure.
bool write_file(const std::string& path, const std::string& data);

// `distinct eval` (eval.cpp).
void add_eval(CLI::App& app, int& exit_code);

// `eval --budgets`: the evaluation at each budget of regions per target (eval_budgets.cpp).
int eval_budgets(Database& db, EvaluationOptions o, const std::vector<std::size_t>& budgets, std::size_t resamples,
                 const std::string& out);

}  // namespace distinct::cli
