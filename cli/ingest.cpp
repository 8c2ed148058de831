// `distinct ingest DB PATH...`: reads meshes (files or directories, recursively), computes
// their regions and descriptors on all cores and stores them; optionally classifies them.
#include <filesystem>

#include "commands.h"
#include "options.h"
#include "output.h"

namespace distinct::cli {
namespace {

struct IngestArgs {
  std::string db;
  std::vector<std::string> paths;
  std::string class_name, classification, cla;
  bool replace = false, keep_duplicates = false, json = false, no_check = false;
  // Sampling: set only when given on the command line (else the database's parameter set).
  std::int64_t parameter_set = 0;
  SamplingArgs sampling;
  HsdOptions hsd;  // --sigma, --no-normalize
  bool no_normalize = false;
  std::string projection;  // --projection FILE
  unsigned threads = IngestOptions{}.threads;
};

int run(const IngestArgs& a) {
  auto db = open_or_report(a.db, "ingest");
  if (!db) return 1;
  IngestOptions o;
  o.parameter_set = a.parameter_set;
  a.sampling.apply(o);
  o.hsd = a.hsd;
  o.hsd.normalize = !a.no_normalize;
  if (!a.projection.empty()) {
    Result<Projection> p = read_projection(a.projection);
    if (!p.ok()) {
      std::cerr << "distinct ingest: " << p.status().message() << "\n";
      return 1;
    }
    o.hsd.projection = std::make_shared<const Projection>(std::move(*p));
  }
  o.replace = a.replace;
  o.check_integrity = !a.no_check;
  o.keep_duplicates = a.keep_duplicates;
  o.threads = a.threads;
  o.class_name = a.class_name;
  o.classification = a.class_name.empty() ? "" : (a.classification.empty() ? "default" : a.classification);
  Progress progress;
  o.progress = [&](const IngestProgress& p) { progress.update(p.done, p.total, p.current); };
  Result<IngestReport> r = db->ingest(a.paths, o);
  progress.finish();
  if (!r.ok()) {
    std::cerr << "distinct ingest: " << r.status().message() << "\n";
    return 1;
  }
  int code = r->failures.empty() ? 0 : 1;
  Result<ClassifyReport> cr = Status(ErrorCode::not_found, "");
  std::string cla_name;
  if (!a.cla.empty()) {
    cla_name = a.classification.empty() ? std::filesystem::path(a.cla).stem().string() : a.classification;
    Result<Classification> c = read_cla(a.cla);
    cr = c.ok() ? db->classify(cla_name, *c, a.cla) : Result<ClassifyReport>(c.status());
    if (!cr.ok()) {
      std::cerr << "distinct ingest: " << cr.status().message() << "\n";
      code = 1;
    }
  }
  if (a.json) {
    std::cout << "{\"files\":" << r->files << ",\"added\":" << r->added << ",\"replaced\":" << r->replaced
              << ",\"described\":" << r->described << ",\"duplicates\":" << r->duplicates
              << ",\"failed\":" << r->failures.size() << ",\"seconds\":" << r->seconds << ",\"failures\":[";
    for (std::size_t i = 0; i < r->failures.size(); ++i)
      std::cout << (i ? "," : "") << "{\"path\":" << json_string(r->failures[i].path)
                << ",\"error\":" << json_string(r->failures[i].status.to_string()) << "}";
    std::cout << "]}\n";
  } else {
    for (const IngestFailure& f : r->failures) std::cerr << "FAILED " << f.status.message() << "\n";
    for (const std::string& n : r->notes) std::cerr << "skipped " << n << "\n";
    if (r->parameter_set_created && r->parameter_sets_before > 0)
      std::cout << "created parameter set " << r->parameter_set_id << " (the options given differ from the database's; it now has "
                << r->parameter_sets_before + 1 << " parameter sets: recompute and queries choose one with --parameter-set)\n";
    std::cout << "ingested " << r->files << " files into " << a.db << ": " << r->added << " added, " << r->replaced
              << " replaced, " << r->described << " stored meshes described with new parameters, " << r->duplicates << " duplicates skipped, "
              << r->failures.size() << " failed (" << r->seconds << " s)\n";
    if (cr.ok())
      std::cout << "classification " << cla_name << " (version " << cr->version << "): " << cr->classes
                << " classes, " << cr->assigned << " meshes assigned, " << cr->absent << " named models absent\n";
  }
  return code;
}

}  // namespace

void add_ingest(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<IngestArgs>();
  auto* cmd = app.add_subcommand("ingest", "Add mesh files or directories (recursively) with their descriptors");
  cmd->add_option("db", a->db, "Database file (create it with `distinct init`)")->required();
  cmd->add_option("paths", a->paths, "Mesh files (OBJ, OFF, PLY) or directories")->required();
  cmd->add_option("--class", a->class_name, "Put every ingested mesh into this class");
  cmd->add_option("--classification", a->classification,
                  "Classification for --class (default: \"default\") or name for --cla (default: file stem)");
  cmd->add_option("--cla", a->cla, "Then import this Princeton .cla classification")->check(CLI::ExistingFile);
  cmd->add_flag("--replace", a->replace, "A different mesh under an existing name replaces it");
  cmd->add_flag("--keep-duplicates", a->keep_duplicates,
                "Also store files whose content equals a stored mesh's (benchmarks contain exact copies)");
  add_sampling_options(*cmd, a->sampling, true);
  cmd->add_option("--parameter-set", a->parameter_set,
                  "Describe with this stored parameter set (`distinct status` lists them); needed when there are several");
  const std::string unremembered = " (not remembered: other values are another parameter set, so give the same on every ingest into it)";
  cmd->add_option("--sigma", a->hsd.sigma, "Descriptor: width of the GEDT's Gaussian, in voxels (a region's radius is 32)" + unremembered)
      ->capture_default_str()
      ->check(CLI::Range(0.1, 32.0));
  cmd->add_option("--grid-scale", a->hsd.grid_scale,
                  "Descriptor: 0 = a GEDT grid per region radius; S > 0 = the paper's one fine grid, voxel S x mesh radius / 32 at every scale" +
                      unremembered)
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-normalize", a->no_normalize, "Descriptor: keep each descriptor's own L2 norm instead of scaling it to 1" + unremembered);
  cmd->add_option("--projection", a->projection,
                  "Descriptor: map every descriptor by this learned projection (`distinct learn-projection` on another "
                  "classified database; docs/learned-metric.md)" + unremembered)
      ->check(CLI::ExistingFile);
  add_threads_option(*cmd, a->threads, "Descriptor threads");
  cmd->add_flag("--json", a->json, "Print the report as JSON");
  cmd->add_flag("--no-check", a->no_check,
                "Skip the damage check before writing (PRAGMA quick_check of every table but the profiles, ~1 s per GB cached)");
  cmd->callback([a, &exit_code] { exit_code = run(*a); });
}

}  // namespace distinct::cli
