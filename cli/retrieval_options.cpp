// The retrieval commands' options (retrieval_options.h): the product's, the research
// settings apart from them, and the removed ones' errors (docs/retrieval.md "The commands").
#include "retrieval_options.h"

#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "options.h"
#include "util/atomic_file.h"

namespace distinct::cli {
namespace {
constexpr const char* kResearchGroup = "Research settings (experiments: research/README.md; the defaults are the product's)";
}  // namespace

namespace {

class ResearchFormatter : public CLI::Formatter {
 public:
  explicit ResearchFormatter(std::shared_ptr<bool> show) : show_(std::move(show)) {}
  std::string make_group(std::string group, bool is_positional, std::vector<const CLI::Option*> opts) const override {
    if (group == kResearchGroup && !*show_) return "";
    return CLI::Formatter::make_group(std::move(group), is_positional, std::move(opts));
  }

 private:
  std::shared_ptr<bool> show_;
};

}  // namespace

// What a user chooses, both commands (defaults from RetrievalSettings, the one default).
void add_settings(CLI::App& cmd, RetrievalSettings& s) {
  cmd.add_option("--spacing", s.spacing, "Selection: minimum distance between selected region centres, x mesh radius")
      ->capture_default_str()->check(CLI::Range(0.0, 100.0));
  cmd.add_option("--regions", s.max_regions, "Selection: most regions kept per target mesh (0: no cap)")
      ->capture_default_str()->check(CLI::Range(std::size_t(0), std::size_t(1) << 16));
  cmd.add_option_function<std::string>(
         "--search", [&s](const std::string& v) { parse_candidate_search(v, s.search); },
         "Candidate correspondences: exhaustive (every pair by matrix products, exact) or flann (a FLANN index over the "
         "selected target regions, approximate); default exhaustive")
      ->check(CLI::IsMember({"exhaustive", "flann"}));
  cmd.add_option("--seed", s.seed, "Random selection seed")->capture_default_str();
  cmd.add_flag_function(
      "--plain", [&s](std::int64_t) { s = s.as_plain(); },
      "The paper's matching alone (Sec. 5), for comparisons: no calibration, no fallback, no fusion with the centroid "
      "or the query's predicted descriptors");
  add_threads_option(cmd, s.threads, "Threads");
}

// The research settings (RetrievalResearch): accepted, but out of --help; --help-research
// lists them. Their defaults are the product's; they reproduce experiments (research/).
// They are a named option group (hidden options have no name in CLI11's error messages),
// which this formatter leaves out of the help unless --help-research asked for it.


void add_research(CLI::App& cmd, RetrievalResearch& s, std::vector<CLI::Option*> all) {
  for (CLI::Option* o : all) o->group(kResearchGroup);
  auto add = [&](CLI::Option* o) { all.push_back(o->group(kResearchGroup)); };
  add(cmd.add_option("--k1-scale", s.k1_scale, "K = 1: the scale matched (x mesh radius; one of the parameter set's)")
          ->capture_default_str());
  add(cmd.add_option("--candidates", s.candidates, "K >= 2: query points kept per selected target region")
          ->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(1) << 10)));
  add(cmd.add_option("--neighbors", s.neighbors, "--search flann: target regions looked up per query region")
          ->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(1) << 16)));
  add(cmd.add_option("--checks", s.checks, "--search flann: leaves FLANN visits per lookup")
          ->capture_default_str()->check(CLI::Range(1, 1 << 24)));
  add(cmd.add_option_function<std::string>(
             "--index",
             [&s](const std::string& v) { s.index.kind = v == "kdtree" ? AnnParams::Kind::kdtree : AnnParams::Kind::kmeans; },
             "--search flann: kdtree (8 randomized trees, default) or kmeans (branching 64)")
          ->check(CLI::IsMember({"kmeans", "kdtree"})));
  add(cmd.add_option("--distance-weight", s.cost.distance_weight, "K >= 2: weight of inter-feature distance agreement")
          ->capture_default_str()->check(CLI::NonNegativeNumber));
  add(cmd.add_option("--normal-weight", s.cost.normal_weight, "K >= 2: weight of normal agreement")
          ->capture_default_str()->check(CLI::NonNegativeNumber));
  add(cmd.add_option("--max-distance-ratio", s.cost.max_distance_ratio,
                     "K >= 2: pairs whose inter-feature distances differ by more than this fraction are rejected")
          ->capture_default_str()->check(CLI::Range(0.0, 1.0)));
  add(cmd.add_flag("--sqrt", s.sqrt_descriptors, "Compare element-wise square roots of the descriptors"));
  add(cmd.add_flag("--max-over-scales", s.max_over_scales, "K >= 2: score a point by its best scale instead of the mean over scales"));
  add(cmd.add_flag_function("--no-calibrate", [&s](std::int64_t) { s.calibrate = false; },
                            "Compare target regions by plain descriptor distances (default: divided by each region's distance "
                            "to the nearest mesh of another class, x the scale's median of those)"));
  add(cmd.add_option("--centroid-weight", s.centroid_weight, "Fusion with the global shape: cost / median + W x centroid distance / median (0: off)")
          ->capture_default_str()->check(CLI::Range(0.0, 100.0)));
  add(cmd.add_option("--predicted-weight", s.predicted_weight,
                     "Fusion with the query side: + W x the distance by the query's own descriptors of highest predicted "
                     "distinction / its median (0: off)")
          ->capture_default_str()->check(CLI::Range(0.0, 100.0)));
  add(cmd.add_option("--predicted-regions", s.predicted_regions, "Query side: how many of the query's own descriptors (over all scales) the predicted part uses")
          ->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(1) << 16)));
  add(cmd.add_option_function<std::string>(
             "--predicted-by", [&s](const std::string& v) { parse_query_prediction(v, s.predicted_kind); },
             "Query side: the prediction ranking the query's descriptors: class-margin (default), dcg-z or excess-dcg")
          ->check(CLI::IsMember({"excess-dcg", "dcg-z", "class-margin"})));
  add(cmd.add_option("--reverse-weight", s.reverse_weight,
                     "eval: distance / (1 + W x reverse evidence / its median): how high the query ranks in the target "
                     "regions' own ranked lists, weighted by their distinction (0: off)")
          ->capture_default_str()->check(CLI::Range(0.0, 100.0)));
  add(cmd.add_option("--reverse-gamma", s.reverse_gamma, "eval: reverse evidence weighs a target region by its distinction to this power")
          ->capture_default_str()->check(CLI::Range(0.0, 64.0)));
  auto show = std::make_shared<bool>(false);
  cmd.formatter(std::make_shared<ResearchFormatter>(show));
  cmd.add_flag_callback(
      "--help-research",
      [&cmd, show] {
        *show = true;
        std::cout << cmd.help();
        throw CLI::Success();
      },
      "List the research settings: what the default was chosen with, for reproducing experiments");
}

// Options that were removed or renamed: an error saying where each went.
void add_removed(CLI::App& cmd, const std::vector<std::pair<std::string, std::string>>& gone, bool flags) {
  for (const auto& [name, why] : gone) {
    const std::string n = name, w = why;
    if (flags)
      cmd.add_flag_function(n, [n, w](std::int64_t) { throw CLI::ValidationError(n, w); })->group("");
    else
      cmd.add_option_function<std::string>(n, [n, w](const std::string&) { throw CLI::ValidationError(n, w); })->group("");
  }
}

void add_removed_settings(CLI::App& cmd) {
  const std::string focus =
      "removed: the query focus measured 6 NN below the default (research/HISTORY.md); the default's predicted part "
      "uses the query's predicted descriptors instead";
  add_removed(cmd,
              {{"--target-weight", "removed: measured 6.7 NN below the default (research/HISTORY.md)"},
               {"--query-predict", focus},
               {"--query-weight", focus},
               {"--query-regions", focus},
               {"--query-spacing", focus}},
              false);
  add_removed(cmd,
              {{"--no-fallback", "removed: it changed no ranking of the default (research/HISTORY.md); --plain ranks "
                                 "targets without a valid match last, as the paper does"},
               {"--calibrate", "calibration is the default (--plain turns it off; --no-calibrate is a research setting)"}},
              true);
}

std::string pct(double v) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(1) << 100 * v;
  return o.str();
}

bool write_file(const std::string& path, const std::string& data) {
  const Status st = detail::write_atomically(path, [&](std::ostream& f) { f << data; });
  if (!st.ok()) std::cerr << "distinct eval: " << st.message() << "\n";
  return st.ok();
}

}  // namespace distinct::cli
