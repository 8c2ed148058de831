// `distinct eval --budgets` (a research setting; docs/retrieval.md "Where the selection earns
// its place"): the leave-one-out evaluation of paper Sec. 5 at each budget of regions kept
// per target, distinction paired against each other selection per budget, and the figure.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include "output.h"
#include "plot.h"
#include "retrieval_options.h"

namespace distinct::cli {

// `eval --budgets`: the evaluation at each budget of regions per target (0: no cap), a row
// per method; distinction against each other method paired over the queries per budget;
// budget.csv and budget.png (NN solid, DCG dashed, against the budget) in `out`.
int eval_budgets(Database& db, EvaluationOptions o, const std::vector<std::size_t>& budgets, std::size_t resamples,
                 const std::string& out) {
  struct At {
    std::size_t budget;
    EvaluationRow row;
  };
  std::vector<At> rows;
  std::string classification;
  std::size_t queries = 0;
  Progress progress;
  for (std::size_t b : budgets) {
    o.settings.max_regions = b;
    const std::string at = "regions " + (b == 0 ? std::string("all") : std::to_string(b)) + ": ";
    o.progress = [&](const std::string& stage, std::size_t done, std::size_t total) { progress.update(done, total, at + stage); };
    Result<EvaluationReport> r = db.evaluate(o);
    if (!r.ok()) {
      progress.finish();
      std::cerr << "distinct eval: " << r.status().message() << "\n";
      return 1;
    }
    classification = r->classification;
    queries = r->queries;
    for (EvaluationRow& row : r->rows) rows.push_back({b, std::move(row)});
  }
  progress.finish();
  auto label = [](std::size_t b) { return b == 0 ? std::string("all") : std::to_string(b); };
  Table t;
  t.columns = {"regions", "method", "K", "protocol", "NN", "DCG", "NN: distinction -", "DCG: distinction -"};
  t.numeric = {true, false, true, false, true, true, false, false};
  std::ostringstream csv;
  csv << "regions,method,K,protocol,NN,FT,ST,E,DCG,NN_sd,DCG_sd,d_NN,d_NN_low,d_NN_high,d_DCG,d_DCG_low,d_DCG_high\n";
  auto interval = [](const PairedStatistic& x) {
    std::ostringstream text;
    text << std::showpos << std::fixed << std::setprecision(1) << 100 * x.mean << " [" << 100 * x.low << ", " << 100 * x.high << "]";
    return text.str();
  };
  for (const At& a : rows) {
    const EvaluationRow& r = a.row;
    const EvaluationRow* d = nullptr;
    for (const At& b : rows)
      if (b.budget == a.budget && b.row.method == Selection::distinction && b.row.k == r.k && b.row.protocol == r.protocol) d = &b.row;
    std::optional<PairedComparison> c;
    if (d && d != &r) {
      Result<PairedComparison> pc = paired_comparison(d->per_query, r.per_query, resamples, 1);
      if (pc.ok()) c = *pc;
    }
    auto cell = [&](double RetrievalScores::*f) { return r.seeds > 1 ? pct(r.mean.*f) + " ±" + pct(r.seed_sd.*f) : pct(r.mean.*f); };
    t.rows.push_back({label(a.budget), selection_name(r.method) + std::string(r.seeds > 1 ? " (" + std::to_string(r.seeds) + " seeds)" : ""),
                      std::to_string(r.k), protocol_name(r.protocol), cell(&RetrievalScores::nearest_neighbor),
                      cell(&RetrievalScores::dcg), c ? interval(c->nearest_neighbor) : "", c ? interval(c->dcg) : ""});
    csv << label(a.budget) << "," << selection_name(r.method) << "," << r.k << "," << protocol_name(r.protocol) << ","
        << pct(r.mean.nearest_neighbor) << "," << pct(r.mean.first_tier) << "," << pct(r.mean.second_tier) << ","
        << pct(r.mean.e_measure) << "," << pct(r.mean.dcg) << "," << pct(r.seed_sd.nearest_neighbor) << "," << pct(r.seed_sd.dcg);
    if (c)
      csv << "," << pct(c->nearest_neighbor.mean) << "," << pct(c->nearest_neighbor.low) << "," << pct(c->nearest_neighbor.high) << ","
          << pct(c->dcg.mean) << "," << pct(c->dcg.low) << "," << pct(c->dcg.high);
    else
      csv << ",,,,,,";
    csv << "\n";
  }
  std::cout << "classification " << classification << ", " << queries << " queries; statistics in percent; paired: mean "
            << "difference [95% bootstrap interval, " << resamples << " resamplings]\n";
  print_table(std::cout, t, "table");
  // One curve per (method, K, protocol) and statistic, over the budgets in the order given.
  std::vector<PlotCurve> curves;
  double lo = 1, hi = 0;
  const std::size_t B = budgets.size();
  auto x_of = [&](std::size_t b) {
    for (std::size_t i = 0; i < B; ++i)
      if (budgets[i] == b) return B > 1 ? double(i) / double(B - 1) : 0.5;
    return 0.0;
  };
  for (bool dcg : {false, true})
    for (const At& a : rows) {
      if (a.budget != budgets.front()) continue;
      PlotCurve c;
      c.label = std::string(selection_name(a.row.method)) + (dcg ? " DCG" : " NN");
      c.colour = int(a.row.method);
      c.dashed = dcg;
      for (const At& b : rows)
        if (b.row.method == a.row.method && b.row.k == a.row.k && b.row.protocol == a.row.protocol) {
          const double v = dcg ? b.row.mean.dcg : b.row.mean.nearest_neighbor;
          lo = std::min(lo, v);
          hi = std::max(hi, v);
          c.points.push_back({x_of(b.budget), v});
        }
      curves.push_back(std::move(c));
    }
  PlotAxes axes;
  // Ten grid steps of a round size (0.01, 0.02, 0.05 or 0.1) covering the values, inside [0, 1].
  double step = 0.1;
  for (double c : {0.01, 0.02, 0.05})
    if (std::floor(lo / c) * c + 10 * c >= hi + c / 2) {
      step = c;
      break;
    }
  axes.y_low = std::floor(lo / step) * step;
  if (axes.y_low + 10 * step > 1.0) axes.y_low = std::max(0.0, 1.0 - 10 * step);
  axes.y_high = axes.y_low + 10 * step;
  for (std::size_t b : budgets) axes.x_ticks.push_back({x_of(b), label(b)});
  const std::string title = "NN (solid) and DCG (dashed) by regions kept per target, " + classification + " (" +
                            std::to_string(queries) + " queries)";
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    std::cerr << "distinct eval: cannot create " << out << ": " << ec.message() << "\n";
    return 1;
  }
  if (!write_file(out + "/budget.csv", csv.str()) ||
      !write_plot(out + "/budget.png", curves, title, "regions kept per target mesh", "NN, DCG", axes))
    return 1;
  return 0;
}

}  // namespace distinct::cli
