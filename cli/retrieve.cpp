// `distinct query DB (MESHFILE | --mesh NAME)`: the database ranked for one query mesh (paper
// Sec. 5) through the fused default (docs/retrieval.md). `distinct eval` is in eval.cpp.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>

#include "commands.h"
#include "options.h"
#include "output.h"
#include "distinct/mesh.h"
#include "retrieval_options.h"

namespace distinct::cli {
namespace {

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
