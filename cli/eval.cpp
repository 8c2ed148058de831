// `distinct eval DB`: leave-one-out retrieval laid out like the paper's Table I (Sec. 5), with
// the paired comparisons over the queries (EvaluationReport::comparisons), PR curves and
// Table II; the output writers are in eval_output.cpp, `--budgets` in eval_budgets.cpp.
#include <iostream>

#include "commands.h"
#include "eval_output.h"
#include "options.h"
#include "output.h"
#include "retrieval_options.h"

namespace distinct::cli {

void add_eval(CLI::App& app, int& exit_code) {
  struct Args {
    std::string db, classification, out, matrix;
    std::int64_t parameter_set = 0;
    std::vector<std::string> methods{"distinction", "random", "likelihood", "saliency", "centroid", "oracle"};
    std::vector<std::size_t> ks{1, 3};
    std::string protocol = "both";
    bool json = false, against_plain = false;
    EvaluationOptions options;
    std::size_t resamples = 2000;
    std::vector<std::size_t> budgets;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("eval", "Leave-one-out retrieval by selected regions, laid out like the paper's Table I");
  cmd->add_option("db", a->db, "Database file (exact distinction computed: `distinct recompute`)")->required();
  cmd->add_option("--classification", a->classification, "Classification (default: the only one)");
  cmd->add_option("--parameter-set", a->parameter_set, "Parameter set id (default: the only one)");
  cmd->add_option("--methods", a->methods,
                  "Selections: distinction, random, likelihood, saliency (computed once per mesh and kept in the database), "
                  "centroid (one global descriptor), oracle (the query's own best descriptor: an upper bound), predicted (the query's "
                  "own descriptors of highest predicted distinction, K = 1)")
      ->delimiter(',')->capture_default_str()
      ->check(CLI::IsMember({"distinction", "random", "likelihood", "saliency", "centroid", "oracle", "predicted"}));
  cmd->add_option("--k", a->ks, "Correspondences per match, one row each (1: single descriptor; 3: multi-point)")
      ->delimiter(',')->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(64)));
  cmd->add_option("--protocol", a->protocol,
                  "strict: target distinction computed without the query; paper: the stored scores (query included); both")
      ->capture_default_str()->check(CLI::IsMember({"strict", "paper", "both"}));
  cmd->add_option("--out", a->out, "Write pr.csv, pr.png (precision-recall), table.csv and oracle_scales.csv here (created if absent)");
  cmd->add_option("--matrix", a->matrix,
                  "Write each row's query x target distances as PREFIX.<method>.K<k>.<protocol>.f32 (float32, row-major, "
                  "rows and columns in PREFIX.names.txt order)");
  cmd->add_flag("--json", a->json, "Print the rows as JSON");
  cmd->add_option("--seeds", a->options.seeds, "Random selection: average over this many seeds from --seed (with their spread)")
      ->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(100)));
  cmd->add_option("--resamples", a->resamples, "Bootstrap resamplings of the queries for the paired comparisons")
      ->capture_default_str()->check(CLI::Range(std::size_t(100), std::size_t(1000000)));
  cmd->add_flag("--against-plain", a->against_plain,
                "Also evaluate distinction with --plain settings and compare the two, paired over the queries");
  add_settings(*cmd, a->options.settings);
  auto* budgets = cmd->add_option("--budgets", a->budgets,
                                  "Research: evaluate at each of these numbers of regions kept per target (0: all) instead of "
                                  "--regions; distinction paired against each other method per budget; writes budget.csv and "
                                  "budget.png to --out (docs/retrieval.md \"Where the selection earns its place\")")
                      ->delimiter(',')->check(CLI::Range(std::size_t(0), std::size_t(1) << 16));
  add_research(*cmd, a->options.settings.research, {budgets});
  add_removed_settings(*cmd);
  add_removed(*cmd, {{"--K", "spelled --k now, as in distinct query"}}, false);
  cmd->callback([a, &exit_code] {
    auto db = open_or_report(a->db, "eval");  // writable: saliency is kept once computed
    if (!db) {
      exit_code = 1;
      return;
    }
    EvaluationOptions o = a->options;
    o.classification = a->classification;
    o.parameter_set = a->parameter_set;
    o.methods.clear();
    for (const std::string& m : a->methods) {
      Selection s;
      parse_selection(m, s);
      o.methods.push_back(s);
    }
    o.ks = a->ks;
    parse_protocols(a->protocol, o.protocols);  // (checked by the option)
    o.keep_distances = !a->matrix.empty();
    if (!a->budgets.empty()) {
      if (a->out.empty()) {
        std::cerr << "distinct eval: --budgets needs --out DIR (where budget.csv and budget.png go)\n";
        exit_code = 2;
        return;
      }
      exit_code = eval_budgets(*db, o, a->budgets, a->resamples, a->out);
      return;
    }
    Progress progress;
    o.progress = [&](const std::string& stage, std::size_t done, std::size_t total) { progress.update(done, total, stage); };
    o.against_plain = a->against_plain;
    o.resamples = a->resamples;
    Result<EvaluationReport> r = db->evaluate(o);
    progress.finish();
    if (!r.ok()) {
      std::cerr << "distinct eval: " << r.status().message() << "\n";
      exit_code = 1;
      return;
    }
    note_projection(*db, a->classification, a->parameter_set);
    const Table t = eval_table(*r);
    if (a->json) print_eval_json(std::cout, *r);
    else print_eval_text(std::cout, *r, t, a->resamples);
    if ((!a->out.empty() && !write_eval_out(a->out, *r, o.protocols, t)) ||
        (!a->matrix.empty() && !write_eval_matrices(a->matrix, *r)))
      exit_code = 1;
  });
}


}  // namespace distinct::cli
