// `distinct eval`'s output from an EvaluationReport: see eval_output.h.
#include "eval_output.h"

#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "plot.h"
#include "retrieval_options.h"

namespace distinct::cli {
namespace {

std::string row_label(const EvaluationRow& r) {
  return std::string(selection_name(r.method)) + " K=" + std::to_string(r.k) + " " + protocol_name(r.protocol);
}

std::vector<std::string> stat_cells(const EvaluationRow& x) {
  return {pct(x.mean.nearest_neighbor), pct(x.mean.first_tier), pct(x.mean.second_tier), pct(x.mean.e_measure), pct(x.mean.dcg)};
}

}  // namespace

// A map learned on this database's classes shaped the descriptors its own queries are ranked
// by, so leave-one-out no longer leaves them out.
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



Table eval_table(const EvaluationReport& r) {
  Table t;
  t.columns = {"method", "K", "protocol", "NN", "FT", "ST", "E", "DCG", "unmatched", "fallback", "seconds"};
  t.numeric = {false, true, false, true, true, true, true, true, true, true, true};
  for (const EvaluationRow& row : r.rows) {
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
  // The plain rows at the end, in the order of the distinction rows they pair with.
  for (const EvaluationRow& d : r.rows) {
    if (d.method != Selection::distinction) continue;
    for (const EvaluationRow& x : r.plain_rows) {
      if (x.k != d.k || x.protocol != d.protocol) continue;
      std::vector<std::string> row{"distinction (--plain)", std::to_string(x.k), protocol_name(x.protocol)};
      for (std::string& c : stat_cells(x)) row.push_back(std::move(c));
      row.insert(row.end(), {std::to_string(x.unmatched), std::to_string(x.fallback), ""});
      t.rows.push_back(std::move(row));
    }
  }
  return t;
}

Table paired_table(const EvaluationReport& r) {
  Table pt;
  pt.columns = {"comparison", "NN", "FT", "ST", "E", "DCG"};
  pt.numeric = {false, true, true, true, true, true};
  auto cell = [](const PairedStatistic& s) {
    std::ostringstream text;
    text << std::showpos << std::fixed << std::setprecision(1) << 100 * s.mean << " [" << 100 * s.low << ", " << 100 * s.high << "]";
    return text.str();
  };
  for (const EvaluationComparison& p : r.comparisons)
    pt.rows.push_back({p.label, cell(p.paired.nearest_neighbor), cell(p.paired.first_tier), cell(p.paired.second_tier),
                       cell(p.paired.e_measure), cell(p.paired.dcg)});
  return pt;
}

void print_eval_json(std::ostream& out, const EvaluationReport& r) {
  out << "[";
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const EvaluationRow& row = r.rows[i];
    out << (i ? "," : "") << "{\"method\":" << json_string(selection_name(row.method)) << ",\"K\":" << row.k
        << ",\"protocol\":" << json_string(protocol_name(row.protocol)) << ",\"NN\":" << pct(row.mean.nearest_neighbor)
        << ",\"FT\":" << pct(row.mean.first_tier) << ",\"ST\":" << pct(row.mean.second_tier) << ",\"E\":" << pct(row.mean.e_measure)
        << ",\"DCG\":" << pct(row.mean.dcg) << ",\"seeds\":" << row.seeds << ",\"unmatched\":" << row.unmatched
        << ",\"fallback\":" << row.fallback << "}";
  }
  out << "]\n";
}

void print_eval_text(std::ostream& out, const EvaluationReport& r, const Table& t, std::size_t resamples) {
  out << "classification " << r.classification << ": " << r.meshes << " meshes, " << r.queries << " queries (" << r.skipped
      << " in classes without another member, not averaged); statistics in percent\n";
  print_table(out, t, "table");
  const Table pt = paired_table(r);
  if (!pt.rows.empty()) {
    out << "paired over the queries: mean difference in points [95% bootstrap interval, " << resamples << " resamplings]\n";
    print_table(out, pt, "table");
  }
  out << "oracle scale (Table II):";
  for (std::size_t s = 0; s < r.scales.size(); ++s)
    out << "  " << r.scales[s] << ": " << pct(double(r.oracle_scale_counts[s]) / double(std::max<std::size_t>(1, r.queries))) << "%";
  out << "\n";
}

bool write_eval_out(const std::string& dir, const EvaluationReport& r, const std::vector<Protocol>& protocols, const Table& t) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::cerr << "distinct eval: cannot create " << dir << ": " << ec.message() << "\n";
    return false;
  }
  std::ostringstream pr, tab, orc;
  pr << "recall";
  for (const EvaluationRow& row : r.rows) pr << "," << row_label(row);
  pr << "\n";
  for (std::size_t k = 0; k < kRecallLevels; ++k) {
    pr << double(k + 1) / double(kRecallLevels);
    for (const EvaluationRow& row : r.rows) pr << "," << row.precision[k];
    pr << "\n";
  }
  print_table(tab, t, "csv");
  orc << "scale,queries,percent\n";
  for (std::size_t s = 0; s < r.scales.size(); ++s)
    orc << r.scales[s] << "," << r.oracle_scale_counts[s] << ","
        << pct(double(r.oracle_scale_counts[s]) / double(std::max<std::size_t>(1, r.queries))) << "\n";
  // One curve per (method, K): a method other than distinction is the same under both
  // protocols, so it is drawn once. A colour per method (distinction's paper protocol its
  // own), K = 1 dashed.
  std::vector<PlotCurve> curves;
  const bool both = protocols.size() > 1;
  for (const EvaluationRow& row : r.rows) {
    if (row.method != Selection::distinction && row.protocol != protocols.front()) continue;
    PlotCurve c;
    c.label = std::string(selection_name(row.method)) + " K=" + std::to_string(row.k) +
              (row.method == Selection::distinction && both ? std::string(" ") + protocol_name(row.protocol) : "");
    c.colour = row.method == Selection::distinction && row.protocol == Protocol::paper ? 10 : int(row.method);
    c.dashed = row.k == 1;
    for (std::size_t k = 0; k < kRecallLevels; ++k) c.points.push_back({double(k + 1) / kRecallLevels, row.precision[k]});
    curves.push_back(std::move(c));
  }
  const std::string title = "Precision-recall, " + r.classification + " (" + std::to_string(r.queries) + " queries)";
  return write_file(dir + "/pr.csv", pr.str()) && write_file(dir + "/table.csv", tab.str()) &&
         write_file(dir + "/oracle_scales.csv", orc.str()) && write_plot(dir + "/pr.png", curves, title, "recall", "precision");
}

bool write_eval_matrices(const std::string& prefix, const EvaluationReport& r) {
  std::ostringstream names;
  for (const std::string& n : r.names) names << n << "\n";
  if (!write_file(prefix + ".names.txt", names.str())) return false;
  for (const EvaluationRow& row : r.rows) {
    const std::string f =
        prefix + "." + selection_name(row.method) + ".K" + std::to_string(row.k) + "." + protocol_name(row.protocol) + ".f32";
    if (!write_file(f, std::string(reinterpret_cast<const char*>(row.distances.data()), row.distances.size() * sizeof(float))))
      return false;
  }
  return true;
}

}  // namespace distinct::cli
