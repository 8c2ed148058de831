// `distinct eval DB` (leave-one-out retrieval laid out like the paper's Table I, with PR
// curves and Table II) and `distinct query DB (MESHFILE | --mesh NAME)`: paper Sec. 5.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>

#include "commands.h"
#include "util/atomic_file.h"
#include "options.h"
#include "output.h"
#include "distinct/mesh.h"
#include "plot.h"
#include "retrieval_options.h"

namespace distinct::cli {
namespace {

// A map learned on this database's classes shaped the descriptors its own queries are ranked
// by, so leave-one-out no longer leaves them out. Says on stderr when the descriptors are
// mapped by a learned projection, and how many of the queries it was learned on
// (docs/learned-metric.md).
void note_projection(Database& db, const std::string& classification, std::int64_t parameter_set) {
  Result<ProjectionUse> u = db.projection_use(classification, parameter_set);
  if (!u.ok() || u->id.empty()) return;  // (evaluate reports the error itself)
  const std::string map = "note: the descriptors are mapped by learned projection " + u->id.substr(0, 12);
  const char* nested = " (research/nested_metric.sh measures it nested: docs/learned-metric.md)\n";
  if (!u->provenance)
    std::cerr << map << ", whose file named no training meshes; if it was learned on this database's classes, the "
                        "queries' own labels shaped it and these figures are optimistic" << nested;
  else if (u->members_trained == 0)
    std::cerr << map << ", learned on " << u->trained_meshes << " meshes, none of them among these " << u->members
              << " queries\n";
  else
    std::cerr << map << ", learned on the labels of " << u->members_trained << " of these " << u->members << " queries ("
              << u->trained_meshes << " meshes in all): they are ranked by a metric that knew their class, so these "
                 "figures are optimistic" << nested;
}

std::string row_label(const EvaluationRow& r) {
  return std::string(selection_name(r.method)) + " K=" + std::to_string(r.k) + " " + protocol_name(r.protocol);
}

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
    o.protocols.clear();
    if (a->protocol != "paper") o.protocols.push_back(Protocol::strict);
    if (a->protocol != "strict") o.protocols.push_back(Protocol::paper);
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
    Result<EvaluationReport> r = db->evaluate(o);
    std::vector<EvaluationRow> plain_rows;
    if (r.ok() && a->against_plain) {
      EvaluationOptions p = o;
      p.settings = o.settings.as_plain();  // every other setting as given (--sqrt, --search, ...)
      p.methods = {Selection::distinction};
      p.keep_distances = false;
      Result<EvaluationReport> pr = db->evaluate(p);
      if (!pr.ok()) r = pr.status();
      else plain_rows = std::move(pr->rows);
    }
    progress.finish();
    if (!r.ok()) {
      std::cerr << "distinct eval: " << r.status().message() << "\n";
      exit_code = 1;
      return;
    }
    note_projection(*db, a->classification, a->parameter_set);
    Table t;
    t.columns = {"method", "K", "protocol", "NN", "FT", "ST", "E", "DCG", "unmatched", "fallback", "seconds"};
    t.numeric = {false, true, false, true, true, true, true, true, true, true, true};
    for (const EvaluationRow& row : r->rows) {
      std::ostringstream secs;
      secs << std::fixed << std::setprecision(1) << row.seconds;
      auto cell = [&](double RetrievalScores::*f) {
        return row.seeds > 1 ? pct(row.mean.*f) + " ±" + pct(row.seed_sd.*f) : pct(row.mean.*f);
      };
      t.rows.push_back({selection_name(row.method) + std::string(row.seeds > 1 ? " (" + std::to_string(row.seeds) + " seeds)" : ""),
                        std::to_string(row.k), protocol_name(row.protocol), cell(&RetrievalScores::nearest_neighbor),
                        cell(&RetrievalScores::first_tier), cell(&RetrievalScores::second_tier), cell(&RetrievalScores::e_measure),
                        cell(&RetrievalScores::dcg), std::to_string(row.unmatched), std::to_string(row.fallback), secs.str()});
    }
    // Paired comparisons over the queries: distinction against each other row of its K and
    // protocol (the baselines of K = 1 against distinction K = 1).
    struct Pair {
      std::string label;
      PairedComparison c;
    };
    std::vector<Pair> paired;
    for (const EvaluationRow& d : r->rows) {
      if (d.method != Selection::distinction) continue;
      for (const EvaluationRow& x : plain_rows) {
        if (x.k != d.k || x.protocol != d.protocol) continue;
        Result<PairedComparison> c = paired_comparison(d.per_query, x.per_query, a->resamples, 1);
        if (c.ok()) paired.push_back({"distinction - distinction --plain K=" + std::to_string(d.k) + " " + protocol_name(d.protocol), *c});
        t.rows.push_back({"distinction (--plain)", std::to_string(x.k), protocol_name(x.protocol), pct(x.mean.nearest_neighbor),
                          pct(x.mean.first_tier), pct(x.mean.second_tier), pct(x.mean.e_measure), pct(x.mean.dcg),
                          std::to_string(x.unmatched), std::to_string(x.fallback), ""});
      }
      for (const EvaluationRow& x : r->rows) {
        if (x.method == Selection::distinction || x.k != d.k || x.protocol != d.protocol) continue;
        Result<PairedComparison> c = paired_comparison(d.per_query, x.per_query, a->resamples, 1);
        if (c.ok()) paired.push_back({"distinction - " + std::string(selection_name(x.method)) + " K=" + std::to_string(d.k) + " " +
                                          protocol_name(d.protocol), *c});
      }
    }
    Table pt;
    pt.columns = {"comparison", "NN", "FT", "ST", "E", "DCG"};
    pt.numeric = {false, true, true, true, true, true};
    for (const Pair& p : paired) {
      auto cell = [](const PairedStatistic& s) {
        std::ostringstream text;
        text << std::showpos << std::fixed << std::setprecision(1) << 100 * s.mean << " [" << 100 * s.low << ", " << 100 * s.high << "]";
        return text.str();
      };
      pt.rows.push_back({p.label, cell(p.c.nearest_neighbor), cell(p.c.first_tier), cell(p.c.second_tier), cell(p.c.e_measure),
                         cell(p.c.dcg)});
    }
    if (a->json) {
      std::cout << "[";
      for (std::size_t i = 0; i < r->rows.size(); ++i) {
        const EvaluationRow& row = r->rows[i];
        std::cout << (i ? "," : "") << "{\"method\":" << json_string(selection_name(row.method)) << ",\"K\":" << row.k
                  << ",\"protocol\":" << json_string(protocol_name(row.protocol)) << ",\"NN\":" << pct(row.mean.nearest_neighbor)
                  << ",\"FT\":" << pct(row.mean.first_tier) << ",\"ST\":" << pct(row.mean.second_tier)
                  << ",\"E\":" << pct(row.mean.e_measure) << ",\"DCG\":" << pct(row.mean.dcg) << ",\"seeds\":" << row.seeds
                  << ",\"unmatched\":" << row.unmatched << ",\"fallback\":" << row.fallback << "}";
      }
      std::cout << "]\n";
    } else {
      std::cout << "classification " << r->classification << ": " << r->meshes << " meshes, " << r->queries << " queries ("
                << r->skipped << " in classes without another member, not averaged); statistics in percent\n";
      print_table(std::cout, t, "table");
      if (!pt.rows.empty()) {
        std::cout << "paired over the queries: mean difference in points [95% bootstrap interval, " << a->resamples
                  << " resamplings]\n";
        print_table(std::cout, pt, "table");
      }
      std::cout << "oracle scale (Table II):";
      for (std::size_t s = 0; s < r->scales.size(); ++s)
        std::cout << "  " << r->scales[s] << ": " << pct(double(r->oracle_scale_counts[s]) / double(std::max<std::size_t>(1, r->queries))) << "%";
      std::cout << "\n";
    }
    if (!a->out.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(a->out, ec);
      if (ec) {
        std::cerr << "distinct eval: cannot create " << a->out << ": " << ec.message() << "\n";
        exit_code = 1;
        return;
      }
      std::ostringstream pr, tab, orc;
      pr << "recall";
      for (const EvaluationRow& row : r->rows) pr << "," << row_label(row);
      pr << "\n";
      for (std::size_t k = 0; k < kRecallLevels; ++k) {
        pr << double(k + 1) / double(kRecallLevels);
        for (const EvaluationRow& row : r->rows) pr << "," << row.precision[k];
        pr << "\n";
      }
      print_table(tab, t, "csv");
      orc << "scale,queries,percent\n";
      for (std::size_t s = 0; s < r->scales.size(); ++s)
        orc << r->scales[s] << "," << r->oracle_scale_counts[s] << ","
            << pct(double(r->oracle_scale_counts[s]) / double(std::max<std::size_t>(1, r->queries))) << "\n";
      // One curve per (method, K): a method other than distinction is the same under both
      // protocols, so it is drawn once. A colour per method (distinction's paper protocol its
      // own), K = 1 dashed.
      std::vector<PlotCurve> curves;
      const bool both = o.protocols.size() > 1;
      for (const EvaluationRow& row : r->rows) {
        if (row.method != Selection::distinction && row.protocol != o.protocols.front()) continue;
        PlotCurve c;
        c.label = std::string(selection_name(row.method)) + " K=" + std::to_string(row.k) +
                  (row.method == Selection::distinction && both ? std::string(" ") + protocol_name(row.protocol) : "");
        c.colour = row.method == Selection::distinction && row.protocol == Protocol::paper ? 10 : int(row.method);
        c.dashed = row.k == 1;
        for (std::size_t k = 0; k < kRecallLevels; ++k) c.points.push_back({double(k + 1) / kRecallLevels, row.precision[k]});
        curves.push_back(std::move(c));
      }
      const std::string title = "Precision-recall, " + r->classification + " (" + std::to_string(r->queries) + " queries)";
      if (!write_file(a->out + "/pr.csv", pr.str()) || !write_file(a->out + "/table.csv", tab.str()) ||
          !write_file(a->out + "/oracle_scales.csv", orc.str()) ||
          !write_plot(a->out + "/pr.png", curves, title, "recall", "precision")) {
        exit_code = 1;
        return;
      }
    }
    if (!a->matrix.empty()) {
      std::ostringstream names;
      for (const std::string& n : r->names) names << n << "\n";
      if (!write_file(a->matrix + ".names.txt", names.str())) {
        exit_code = 1;
        return;
      }
      for (const EvaluationRow& row : r->rows) {
        const std::string f = a->matrix + "." + selection_name(row.method) + ".K" + std::to_string(row.k) + "." + protocol_name(row.protocol) + ".f32";
        if (!write_file(f, std::string(reinterpret_cast<const char*>(row.distances.data()), row.distances.size() * sizeof(float)))) {
          exit_code = 1;
          return;
        }
      }
    }
  });
}

void add_query(CLI::App& app, int& exit_code) {
  struct Args {
    std::string db, file, mesh, classification, method = "distinction";
    std::int64_t parameter_set = 0;
    bool json = false;
    RetrievalQuery q;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("query", "Rank the database's meshes for a query mesh by matching selected regions");
  cmd->add_option("db", a->db, "Database file")->required();
  auto* file = cmd->add_option("meshfile", a->file, "Query mesh file (OBJ, OFF, PLY); described on the fly");
  auto* mesh = cmd->add_option("--mesh", a->mesh, "Query with a stored mesh (left out of the results)");
  file->excludes(mesh);
  cmd->add_option("--classification", a->classification, "Classification whose distinction selects regions (default: the only one)");
  cmd->add_option("--parameter-set", a->parameter_set, "Parameter set id (default: the only one)");
  cmd->add_option("--method", a->method, "Target region selection: distinction, random, likelihood or saliency")
      ->capture_default_str()->check(CLI::IsMember({"distinction", "random", "likelihood", "saliency"}));
  cmd->add_option("--k", a->q.k, "Correspondences per match (1: single descriptor; 3: multi-point)")->capture_default_str()
      ->check(CLI::Range(std::size_t(1), std::size_t(64)));
  cmd->add_option("--top", a->q.top, "Results shown (0: all)")->capture_default_str();
  cmd->add_flag("--json", a->json, "Print the results as JSON");
  cmd->add_flag("--allow-stale", a->q.allow_stale,
                "Serve from the newest distinction run even when stale (scores as last computed; meshes added since "
                "unscored); default: a stale run is an error naming `distinct recompute`");
  add_settings(*cmd, a->q.settings);
  add_research(*cmd, a->q.settings.research);
  add_removed_settings(*cmd);
  add_removed(*cmd, {{"--fused", "the fused ranking is the default now (--plain: the paper's matching)"}}, true);
  cmd->callback([a, &exit_code] {
    if (a->file.empty() == a->mesh.empty()) {
      std::cerr << "distinct query: give a mesh file or --mesh NAME\n";
      exit_code = 2;
      return;
    }
    auto db = open_or_report(a->db, "query");
    if (!db) {
      exit_code = 1;
      return;
    }
    RetrievalQuery q = a->q;
    q.classification = a->classification;
    q.parameter_set = a->parameter_set;
    parse_selection(a->method, q.method);
    Result<RetrievalReport> r = Status();
    if (!a->mesh.empty()) {
      r = db->retrieve(a->mesh, q);
    } else {
      Result<Mesh> m = read_mesh(a->file);
      if (!m.ok()) {
        std::cerr << "distinct query: " << m.status().message() << "\n";
        exit_code = 1;
        return;
      }
      r = db->retrieve(*m, a->file, q);
    }
    if (!r.ok()) {
      std::cerr << "distinct query: " << r.status().message() << "\n";
      exit_code = 1;
      return;
    }
    auto pairs_text = [](const RetrievalResult& res) {
      std::ostringstream o;
      for (std::size_t i = 0; i < res.pairs.size(); ++i)
        o << (i ? " " : "") << res.pairs[i].query_point << "->" << res.pairs[i].target_point;
      return o.str();
    };
    if (a->json) {
      std::cout << "{\"query\":" << json_string(r->query) << ",\"targets\":" << r->targets << ",\"seconds\":" << r->seconds
                << ",\"results\":[";
      for (std::size_t i = 0; i < r->results.size(); ++i) {
        const RetrievalResult& res = r->results[i];
        std::cout << (i ? "," : "") << "{\"rank\":" << i + 1 << ",\"mesh\":" << json_string(res.mesh)
                  << ",\"class\":" << json_string(res.class_name) << ",\"cost\":";
        if (std::isfinite(res.cost)) std::cout << res.cost;
        else std::cout << "null";
        std::cout << ",\"pairs\":[";
        for (std::size_t j = 0; j < res.pairs.size(); ++j)
          std::cout << (j ? "," : "") << "{\"query_point\":" << res.pairs[j].query_point << ",\"target_point\":"
                    << res.pairs[j].target_point << ",\"cost\":" << res.pairs[j].cost << "}";
        std::cout << "]}";
      }
      std::cout << "]}\n";
      return;
    }
    Table t;
    t.columns = {"rank", "mesh", "class", "cost", "query->target points"};
    t.numeric = {true, false, false, true, false};
    for (std::size_t i = 0; i < r->results.size(); ++i) {
      const RetrievalResult& res = r->results[i];
      std::ostringstream c;
      if (std::isfinite(res.cost)) c << std::setprecision(4) << res.cost;
      else c << "no match";
      t.rows.push_back({std::to_string(i + 1), res.mesh, res.class_name, c.str(), pairs_text(res)});
    }
    std::cout << r->query << ": " << r->targets << " meshes ranked by " << a->method << " K=" << q.k << " (" << r->seconds * 1000
              << " ms)\n";
    print_table(std::cout, t, "table");
  });
}

}  // namespace

void add_retrieval(CLI::App& app, int& exit_code) {
  add_eval(app, exit_code);
  add_query(app, exit_code);
}

}  // namespace distinct::cli
