// Shared subcommand options (options.h).
#include "options.h"

#include <string>

namespace distinct::cli {

namespace {

std::string scales_text(const std::vector<double>& scales) {
  std::string s;
  for (double v : scales) {
    std::string t = std::to_string(v);
    t.erase(t.find_last_not_of('0') + 1);
    if (t.back() == '.') t.pop_back();
    s += (s.empty() ? "" : ",") + t;
  }
  return s;
}

}  // namespace

void SamplingArgs::apply(IngestOptions& o) const {
  if (points_option && points_option->count()) o.points = points;
  if (seed_option && seed_option->count()) o.seed = seed;
  if (scales_option && scales_option->count()) o.scales = scales;
}

DescribeOptions SamplingArgs::describe() const {
  DescribeOptions d;
  d.sampling.count = points;
  d.sampling.seed = seed;
  d.scales = scales;
  return d;
}

CLI::Option* add_points_option(CLI::App& cmd, std::uint32_t& points) {
  return cmd.add_option("-n,--points", points, "Regions per mesh, 1 to " + std::to_string(kMaxRegionPoints))
      ->check(CLI::Range(1u, kMaxRegionPoints));
}

void add_sampling_options(CLI::App& cmd, SamplingArgs& a, bool remembered) {
  const std::string from = remembered ? "default: as the database's parameter set; for a new database " : "default ";
  a.points_option = cmd.add_option("-n,--points", a.points,
                                   "Regions per mesh, 1 to " + std::to_string(kMaxRegionPoints) + " (" + from +
                                       std::to_string(SamplingOptions{}.count) + ")")
                        ->check(CLI::Range(1u, kMaxRegionPoints));
  a.scales_option = cmd.add_option("-s,--scales", a.scales,
                                   "Region radii as multiples of the mesh radius (" + from + scales_text(DescribeOptions{}.scales) + ")")
                        ->delimiter(',')
                        ->check(CLI::Range(1e-6, 100.0));
  a.seed_option = cmd.add_option("--seed", a.seed,
                                 "Sampling seed: the same seed gives the same points (" + from +
                                     std::to_string(SamplingOptions{}.seed) + ")");
}

CLI::Option* add_threads_option(CLI::App& cmd, unsigned& threads, const std::string& what) {
  return cmd.add_option("-j,--threads", threads, what)->capture_default_str()->check(CLI::Range(1u, 256u));
}

}  // namespace distinct::cli
