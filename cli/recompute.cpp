// `distinct recompute DB`: brings distance profiles, distinctions and vertex maps up to date,
// computing only what is stale; interruptible (work commits in chunks) and resumable.
#include <algorithm>

#include "commands.h"
#include "options.h"
#include "output.h"

namespace distinct::cli {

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
  };
  auto a = std::make_shared<Args>();
  a->measure = measure_name(defaults.measure);
  a->sigma = defaults.sigma;
  a->threads = defaults.threads;
  a->chunk = defaults.chunk_meshes;
  a->neighbors = defaults.neighbors;
  a->checks = defaults.checks;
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
  cmd->add_option("--chunk-meshes", a->chunk, "Meshes of profile work per committed chunk")->capture_default_str()
      ->check(CLI::Range(std::size_t(1), std::size_t(1) << 20));
  cmd->add_flag("--approx", a->approx,
                "Rank meshes by each descriptor's nearest descriptors from a FLANN index (kept in the database) "
                "instead of exact all-pairs profiles: for databases too large for those");
  cmd->add_option("--neighbors", a->neighbors, "--approx: nearest descriptors per query")->capture_default_str()
      ->check(CLI::Range(std::size_t(1), std::size_t(1) << 16));
  cmd->add_option("--checks", a->checks, "--approx: FLANN leaves visited per query (more: better recall, slower)")
      ->capture_default_str()->check(CLI::Range(1, 1 << 24));
  cmd->add_flag("--mmap", a->mmap,
                "Read the database through mmap instead of read() (slower where page faults cost, as on the machines "
                "measured: docs/measurements.md)");
  add_threads_option(*cmd, a->threads, "Threads");
  cmd->add_flag("--json", a->json, "Print the report as JSON");
  cmd->add_flag("--no-check", a->no_check,
                "Skip the damage check of what recompute writes (PRAGMA quick_check of the schema, freelist, the run's tables and, "
                "when pairs are stored, the profiles)");
  cmd->callback([a, &exit_code, runner] {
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
    o.approximate = a->approx;
    o.memory_map = a->mmap;
    o.check_integrity = !a->no_check;
    o.neighbors = a->neighbors;
    o.checks = a->checks;
    o.runner = runner;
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
                << ",\"score_seconds\":" << r->score_seconds;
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
      std::cout << r->meshes << " meshes, approximate (" << a->neighbors << " neighbours, " << a->checks << " checks)";
      if (!r->scores_were_fresh) {
        std::cout << ": FLANN indexes " << r->ann_built << " built, +" << r->ann_added << " / -" << r->ann_removed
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
      std::cout << r->meshes << " meshes: " << r->pairs_computed << " profile pairs computed, " << r->pairs_reused
                << " reused (" << r->profile_seconds << " s); ";
    }
    if (r->scores_were_fresh) std::cout << "distinctions already fresh\n";
    else
      std::cout << r->scores << " distinctions (" << r->unrankable << " unrankable: class without another member; "
                << r->scores_written << " changed), " << r->vertex_maps_written << " vertex maps (" << r->score_seconds
                << " s)\n";
  });
}

}  // namespace distinct::cli
