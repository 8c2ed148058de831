// `distinct learn-projection DB --out FILE`: a descriptor map learned from DB's classified
// meshes (KISSME over mined nearest-neighbour pairs, distinct/projection.h), for describing
// a database with (`ingest --projection FILE`): another one, or the same meshes again for
// queries from outside. docs/learned-metric.md and research/HISTORY.md "The metric learned on the
// database itself".
#include "commands.h"
#include "options.h"
#include "output.h"

namespace distinct::cli {
namespace {

struct LearnArgs {
  std::string db, out, classification;
  std::int64_t parameter_set = 0;
  ProjectionLearning learning;
  bool json = false;
};

int run(const LearnArgs& a) {
  OpenOptions ro;
  ro.read_only = true;
  auto db = open_or_report(a.db, "learn-projection", ro);
  if (!db) return 1;
  std::cerr << "learning from " << a.db << " (" << a.learning.samples << " regions per scale mined)...\n";
  Result<LearnedProjection> r = db->learn_projection(a.classification, a.parameter_set, a.learning);
  if (!r.ok()) {
    std::cerr << "distinct learn-projection: " << r.status().message() << "\n";
    return 1;
  }
  if (Status s = write_projection(r->projection, a.out); !s.ok()) {
    std::cerr << "distinct learn-projection: " << s.message() << "\n";
    return 1;
  }
  if (a.json) {
    std::cout << "{\"out\":" << json_string(a.out) << ",\"id\":" << json_string(r->projection.id())
              << ",\"input\":" << r->projection.input << ",\"output\":" << r->projection.output << ",\"pairs\":" << r->pairs
              << ",\"scale\":" << r->scale << ",\"trained_on\":" << r->projection.trained_on.size() << "}\n";
  } else {
    std::cout << "wrote " << a.out << ": " << r->projection.input << " -> " << r->projection.output << " dimensions from "
              << r->pairs << " pairs of each kind, learned on the labels of " << r->projection.trained_on.size()
              << " meshes (named in the file; id " << r->projection.id().substr(0, 12) << "); describe a database with it: `distinct ingest NEW.db MESHES --projection " << a.out << "`\n";
  }
  return 0;
}

}  // namespace

void add_learn(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<LearnArgs>();
  auto* cmd = app.add_subcommand(
      "learn-projection",
      "Learn a descriptor metric from a classified database, to describe a database with (ingest --projection): another one, or these meshes again for new queries");
  cmd->add_option("db", a->db, "Database file: its classified meshes are the training data")->required();
  cmd->add_option("--out", a->out, "Projection file to write")->required();
  cmd->add_option("--classification", a->classification, "Classification (default: the only one)");
  cmd->add_option("--parameter-set", a->parameter_set, "Parameter set id (default: the only one)");
  cmd->add_option("--samples", a->learning.samples, "Regions sampled per scale, each mined for its nearest class-mate and other-class region")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{1}, std::size_t{1} << 24));
  cmd->add_option("--ridge", a->learning.ridge, "Ridge added to both covariances, x the mean variance of the class-mate differences")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 1e6));
  cmd->add_option("--rank", a->learning.rank, "Keep at most this many dimensions, those of the largest eigenvalues (0: every positive one)")
      ->capture_default_str();
  cmd->add_option("--seed", a->learning.seed, "Sampling seed")->capture_default_str();
  add_threads_option(*cmd, a->learning.threads, "Threads");
  cmd->add_flag("--json", a->json, "Print the report as JSON");
  cmd->callback([a, &exit_code] { exit_code = run(*a); });
}

}  // namespace distinct::cli
