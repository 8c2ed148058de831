// Options several subcommands share, with one definition each: the defaults come from the
// engine's option structs (never repeated here) and the limits from its constants.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <vector>

#include "distinct/descriptor.h"
#include "distinct/store.h"

namespace distinct::cli {

// -n/--points, -s/--scales, --seed: region sampling. Values start at the engine defaults;
// given() says whether the user typed each one (ingest then overrides the database's
// parameter set with exactly those).
struct SamplingArgs {
  std::uint32_t points = SamplingOptions{}.count;
  std::uint64_t seed = SamplingOptions{}.seed;
  std::vector<double> scales = DescribeOptions{}.scales;
  CLI::Option* points_option = nullptr;
  CLI::Option* seed_option = nullptr;
  CLI::Option* scales_option = nullptr;
  // The options the user gave, as IngestOptions fields (unset ones stay unset).
  void apply(IngestOptions& o) const;
  DescribeOptions describe() const;
};

// `remembered`: the defaults are the database's (ingest), said so in the help.
void add_sampling_options(CLI::App& cmd, SamplingArgs& a, bool remembered);
// -n/--points alone (the demo).
CLI::Option* add_points_option(CLI::App& cmd, std::uint32_t& points);
// -j/--threads.
CLI::Option* add_threads_option(CLI::App& cmd, unsigned& threads, const std::string& what);

}  // namespace distinct::cli
