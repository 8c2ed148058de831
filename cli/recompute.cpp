// `distinct recompute DB`: brings distance profiles, distinctions and vertex maps up to date,
// computing only what is stale; interruptible (work commits in chunks) and resumable.
#include <algorithm>

#include "commands.h"
#include "options.h"
#include "output.h"

namespace distinct::cli {
namespace {

// "0", "512M", "4G", "1.5T" (powers of 1024; a plain number is bytes) or "unlimited".
bool parse_budget(const std::string& text, std::uint64_t& out) {
  if (text == "unlimited") {
    out = UINT64_MAX;
    return true;
  }
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (...) {
    return false;
  }
  double unit = 1;
  const std::string rest = text.substr(used);
  if (rest == "K") unit = 1024.0;
  else if (rest == "M") unit = 1024.0 * 1024;
  else if (rest == "G") unit = 1024.0 * 1024 * 1024;
  else if (rest == "T") unit = 1024.0 * 1024 * 1024 * 1024;
  else if (!rest.empty()) return false;
  if (!(v >= 0) || v * unit >= 1.8e19) return false;
  out = std::uint64_t(v * unit);
  return true;
}

std::string budget_text(std::uint64_t b) {
  if (b == UINT64_MAX) return "unlimited";
  if (b % (std::uint64_t(1) << 30) == 0) return std::to_string(b >> 30) + "G";
  if (b % (std::uint64_t(1) << 20) == 0) return std::to_string(b >> 20) + "M";
  return std::to_string(b);
}

}  // namespace

void add_recompute(CLI::App& app, int& exit_code, ProfileRunner* runner) {
  const RecomputeOptions defaults;
  struct Args {
    std::string db, classification, measure;
    std::int64_t parameter_set = 0;
    std::vector<double> scales;
    double sigma = 0;
    bool store_vertex_maps = false, no_vertex_maps = false, json = false;
    unsigned threads = 0;
    std::size_t chunk = 0;
    bool approx = false, mmap = false, no_check = false;
    std::size_t neighbors = 0;
    int checks = 0;
    std::string index = "kmeans";
    std::string budget;
  };
  auto a = std::make_shared<Args>();
  a->measure = measure_name(defaults.measure);
  a->sigma = defaults.sigma;
  a->threads = defaults.threads;
  a->chunk = defaults.chunk_meshes;
  a->neighbors = defaults.neighbors;
  a->checks = defaults.checks;
  a->budget = budget_text(defaults.profile_budget);
  auto* cmd = app.add_subcommand("recompute", "Compute what is stale: distance profiles, distinctions (and, if asked, stored vertex maps)");
  cmd->add_option("db", a->db, "Database file")->required();
  cmd->add_option("--classification", a->classification, "Classification (default: the only one)");
  cmd->add_option("--parameter-set", a->parameter_set, "Parameter set id (default: the only one)");
  cmd->add_option("-s,--scales", a->scales, "Only these scales")->delimiter(',');
  cmd->add_option("--measure", a->measure, "Distinction measure: dcg (the paper's), nn, ft or e")
      ->capture_default_str()->check(CLI::IsMember({"dcg", "nn", "ft", "e"}));
  cmd->add_option("--sigma", a->sigma, "Vertex-map Gaussian sigma / mesh radius")->capture_default_str()
      ->check(CLI::Range(1e-6, 10.0));
  auto* store_maps = cmd->add_flag("--store-vertex-maps", a->store_vertex_maps,
                                   "Also store the vertex maps in the vertex_maps table, for SQL readers (by default they "
                                   "are computed when read: export, icons, viewer, the library's vertex_map)");
  cmd->add_flag("--no-vertex-maps", a->no_vertex_maps, "Store no vertex maps (the default; they are computed when read)")
      ->excludes(store_maps);
  auto* chunk = cmd->add_option("--chunk-meshes", a->chunk,
                                 "Meshes of profile work per committed chunk (without profiles, if given: meshes per "
                                 "counted tile; by default ~16,384 descriptors)")
                    ->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(1) << 20));
  cmd->add_option("--profile-budget", a->budget,
                  "Store the exact run's distance profiles (read by eval, the strict protocol, cheap relabels and "
                  "removals) while they fit this size (0, 512M, 4G, unlimited); above it only each region's "
                  "class-mate distances and ranks are kept: the same scores (docs/scale.md)")
      ->capture_default_str();
  cmd->add_flag("--approx", a->approx,
                "Rank meshes by each descriptor's nearest descriptors from an index (kept in the database; --index) "
                "instead of exact all-pairs profiles: for databases too large for those");
  cmd->add_option("--neighbors", a->neighbors, "--approx: nearest descriptors per query")->capture_default_str()
      ->check(CLI::Range(std::size_t(1), std::size_t(1) << 16));
  cmd->add_option("--index", a->index,
                  "--approx: the index, kmeans (FLANN's k-means tree) or ivfpq (faiss's IVF-PQ, exactly re-ranked: "
                  "at equal agreement with exact several times faster from ~2,000 meshes, docs/scale.md)")
      ->capture_default_str()->check(CLI::IsMember({"kmeans", "ivfpq"}));
  cmd->add_option("--checks", a->checks,
                  "--approx: search effort per query, FLANN leaves visited or faiss lists probed (more: better recall, "
                  "slower; 0: the index's default, 1024 leaves or 16 lists)")
      ->capture_default_str()->check(CLI::Range(0, 1 << 24));
  cmd->add_flag("--mmap", a->mmap,
                "Read the database through mmap instead of read() (slower where page faults cost, as on the machines "
                "measured: docs/measurements.md)");
  add_threads_option(*cmd, a->threads, "Threads");
  cmd->add_flag("--json", a->json, "Print the report as JSON");
  cmd->add_flag("--no-check", a->no_check,
                "Skip the damage check of what recompute writes (PRAGMA quick_check of the schema, freelist, the run's tables and, "
                "when pairs are stored, the profiles)");
  cmd->callback([a, &exit_code, runner, chunk] {
    std::uint64_t budget = 0;
    if (!parse_budget(a->budget, budget)) {
      std::cerr << "distinct recompute: --profile-budget '" << a->budget
                << "' is not a size (a number of bytes, or with K, M, G or T, or unlimited)\n";
      exit_code = 2;
      return;
    }
    auto db = open_or_report(a->db, "recompute");
    if (!db) {
      exit_code = 1;
      return;
    }
    RecomputeOptions o;
    o.classification = a->classification;
    o.parameter_set = a->parameter_set;
    o.scales = a->scales;
    parse_measure(a->measure, o.measure);
    o.sigma = a->sigma;
    o.store_vertex_maps = a->store_vertex_maps;
    o.threads = a->threads;
    o.chunk_meshes = a->chunk;
    if (chunk->count() > 0) o.tile_meshes = a->chunk;
    o.approximate = a->approx;
    o.memory_map = a->mmap;
    o.check_integrity = !a->no_check;
    o.neighbors = a->neighbors;
    o.checks = a->checks;
    if (a->index == "ivfpq") o.ann.kind = AnnParams::Kind::ivfpq;
    o.runner = runner;
    o.profile_budget = budget;
    Progress progress;
    o.progress = [&](const RecomputeProgress& p) { progress.update(p.done, p.total, p.stage); };
    Result<RecomputeReport> r = db->recompute(o);
    progress.finish();
    if (!r.ok()) {
      std::cerr << "distinct recompute: " << r.status().message() << "\n";
      exit_code = 1;
      return;
    }
    if (a->json) {
      std::cout << "{\"meshes\":" << r->meshes << ",\"pairs_computed\":" << r->pairs_computed
                << ",\"pairs_reused\":" << r->pairs_reused << ",\"scores\":" << r->scores
                << ",\"unrankable\":" << r->unrankable << ",\"scores_written\":" << r->scores_written << ",\"rows_ranked\":" << r->rows_ranked
                << ",\"rows_rescored\":" << r->rows_rescored
                << ",\"vertex_maps_written\":" << r->vertex_maps_written << ",\"scores_were_fresh\":" << (r->scores_were_fresh ? "true" : "false")
                << ",\"profile_seconds\":" << r->profile_seconds << ",\"profile_read_seconds\":" << r->profile_read_seconds
                << ",\"descriptor_read_seconds\":" << r->descriptor_read_seconds
                << ",\"kernel_seconds\":" << r->kernel_seconds << ",\"profile_write_seconds\":" << r->profile_write_seconds
                << ",\"profile_write_wait_seconds\":" << r->profile_write_wait_seconds << ",\"vertex_map_seconds\":" << r->vertex_map_seconds
                << ",\"score_seconds\":" << r->score_seconds << ",\"profiles_stored\":" << (r->profiles_stored ? "true" : "false");
      if (a->approx)
        std::cout << ",\"ann_built\":" << r->ann_built << ",\"ann_added\":" << r->ann_added << ",\"ann_removed\":" << r->ann_removed
                  << ",\"ann_lists_searched\":" << r->ann_lists_searched << ",\"ann_lists_merged\":" << r->ann_lists_merged
                  << ",\"ann_lists_kept\":" << r->ann_lists_kept << ",\"ann_index_seconds\":" << r->ann_index_seconds << ",\"ann_search_seconds\":" << r->ann_search_seconds;
      std::cout << "}\n";
      return;
    }
    for (const std::string& what : r->restored)
      std::cout << "made again: " << what << " (it was missing from the file; what it held is recomputed)\n";
    if (a->approx) {
      std::cout << r->meshes << " meshes, approximate (" << a->neighbors << " neighbours, " << r->ann_checks << " checks)";
      if (!r->scores_were_fresh) {
        std::cout << (a->index == "ivfpq" ? ": faiss" : ": FLANN") << " indexes " << r->ann_built << " built, +" << r->ann_added << " / -" << r->ann_removed
                  << " points in stored ones (" << r->ann_index_seconds << " s); neighbour lists " << r->ann_lists_searched
                  << " searched, " << r->ann_lists_merged << " merged with added points, " << r->ann_lists_kept << " kept ("
                  << r->ann_search_seconds << " s)";
        // Reasons for building, each once.
        std::vector<std::string> why;
        for (const std::string& w : r->ann_build_reasons)
          if (std::find(why.begin(), why.end(), w) == why.end()) why.push_back(w);
        for (std::size_t i = 0; i < why.size(); ++i) std::cout << (i ? ", " : " (built: ") << why[i];
        if (!why.empty()) std::cout << ")";
      }
      std::cout << "; ";
    } else {
      if (r->profiles_stored || r->scores_were_fresh)
        std::cout << r->meshes << " meshes: " << r->pairs_computed << " profile pairs computed, " << r->pairs_reused
                  << " reused (" << r->profile_seconds << " s); ";
      else
        std::cout << r->meshes << " meshes, exact without stored profiles (over --profile-budget " << a->budget << "): "
                  << r->pairs_computed << " pairs computed (" << r->profile_seconds << " s); ";
    }
    if (r->scores_were_fresh) std::cout << "distinctions already fresh\n";
    else
      std::cout << r->scores << " distinctions (" << r->unrankable << " unrankable: class without another member; "
                << r->scores_written << " changed), " << r->vertex_maps_written << " vertex maps (" << r->score_seconds
                << " s)\n";
  });
}

}  // namespace distinct::cli
