// Sanity check of the HSD as a shape matcher (issue 2): leave-one-out retrieval with the
// global centroid descriptor alone, printing NN, first tier, second tier, E-measure and DCG
// (../shared/reference/psb-metrics.md). Leaf classes of the .cla are the labels; queries whose
// class has no other member are skipped and counted.
//
//   centroid_retrieval MESH_DIR (FILE.cla | CLASSES.txt) [--bandwidth B] [--threads T]
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <cstring>

#include "bench_util.h"
#include "distinct/descriptor.h"
#include "distinct/retrieval.h"

using namespace distinct;

static int run(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MESH_DIR (FILE.cla | CLASSES.txt) [--bandwidth B] [--threads T]\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  HsdOptions hsd;
  unsigned threads = 2;
  for (int i = 3; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--bandwidth")) hsd.angular_bandwidth = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--threads")) threads = unsigned(std::atoi(argv[i + 1]));
  }
  // A Princeton .cla, or a plain "mesh class" list (what `distinct generate --database` writes).
  const std::string cla_path = argv[2];
  Result<Classification> cla = read_cla(cla_path);
  if (std::filesystem::path(cla_path).extension() != ".cla") {
    std::ifstream in(cla_path);
    std::stringstream text;
    text << in.rdbuf();
    cla = in ? parse_class_list(text.str(), "list") : Result<Classification>(Status(ErrorCode::io_error, cla_path + ": cannot read"));
  }
  if (!cla.ok()) {
    std::fprintf(stderr, "%s\n", cla.status().to_string().c_str());
    return 1;
  }
  auto desc = HarmonicShapeDescriptor::create(hsd);
  if (!desc.ok()) {
    std::fprintf(stderr, "%s\n", desc.status().to_string().c_str());
    return 2;
  }
  const bench::CentroidRun run = bench::centroid_retrieval(dir, *cla, **desc, threads);
  const Result<Evaluation>& ev = run.evaluation;
  if (!ev.ok()) {
    std::fprintf(stderr, "%s\n", ev.status().to_string().c_str());
    return 1;
  }
  const std::size_t n = run.files.size();
  const double secs = run.descriptor_seconds;
  const std::size_t missing = run.missing;
  std::printf("centroid HSD (%s) on %s: %zu meshes (%zu listed but absent), %zu queries, %zu unrankable\n",
              (*desc)->info().parameters.c_str(), argv[2], n, missing, ev->queries, ev->skipped);
  std::printf("NN %.1f  FT %.1f  ST %.1f  E %.1f  DCG %.1f\n", 100 * ev->mean.nearest_neighbor,
              100 * ev->mean.first_tier, 100 * ev->mean.second_tier, 100 * ev->mean.e_measure, 100 * ev->mean.dcg);
  std::printf("descriptor time: %.2f s total, %.4f s per mesh (%u threads)\n", secs, secs / n, threads);
  return 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
