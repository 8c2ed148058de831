// Sanity check of the HSD as a shape matcher (issue 2): leave-one-out retrieval with the
// global centroid descriptor alone, printing NN, first tier, second tier, E-measure and DCG
// (../shared/reference/psb-metrics.md). Leaf classes of the .cla are the labels; queries whose
// class has no other member are skipped and counted.
//
//   centroid_retrieval MESH_DIR FILE.cla [--bandwidth B] [--threads T]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>

#include "bench_util.h"
#include "distinct/descriptor.h"
#include "distinct/retrieval.h"

using namespace distinct;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MESH_DIR FILE.cla [--bandwidth B] [--threads T]\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  HsdOptions hsd;
  unsigned threads = 2;
  for (int i = 3; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--bandwidth")) hsd.angular_bandwidth = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--threads")) threads = unsigned(std::atoi(argv[i + 1]));
  }
  Result<Classification> cla = read_cla(argv[2]);
  if (!cla.ok()) {
    std::fprintf(stderr, "%s\n", cla.status().to_string().c_str());
    return 1;
  }
  std::vector<std::string> files;
  std::vector<int> labels;
  std::size_t missing = 0;
  for (std::size_t c = 0; c < cla->classes.size(); ++c)
    for (const std::string& id : cla->classes[c].models) {
      std::string f = bench::find_model_file(dir, id);
      if (f.empty()) {
        ++missing;
        continue;
      }
      files.push_back(f);
      labels.push_back(int(c));
    }
  const std::size_t n = files.size();
  auto desc = HarmonicShapeDescriptor::create(hsd);
  if (!desc.ok()) {
    std::fprintf(stderr, "%s\n", desc.status().to_string().c_str());
    return 2;
  }
  const std::size_t dim = (*desc)->info().dimension;
  std::vector<float> x(n * dim, 0.0f);
  std::vector<std::string> errors(n);
  auto t0 = std::chrono::steady_clock::now();
  bench::parallel_for(n, threads, [&](std::size_t i) {
    Result<Mesh> mesh = read_mesh(files[i]);
    Result<std::vector<float>> d = mesh.ok() ? centroid_descriptor(*mesh, **desc) : Result<std::vector<float>>(mesh.status());
    if (!d.ok()) errors[i] = d.status().to_string();
    else std::copy(d->begin(), d->end(), x.begin() + i * dim);
  });
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const std::string& e : errors)
    if (!e.empty()) {
      std::fprintf(stderr, "%s\n", e.c_str());
      return 1;
    }
  std::vector<float> dist(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      double s = 0;
      for (std::size_t k = 0; k < dim; ++k) {
        const double d = double(x[i * dim + k]) - x[j * dim + k];
        s += d * d;
      }
      dist[i * n + j] = float(std::sqrt(s));
    }
  Result<Evaluation> ev = evaluate_leave_one_out(dist, labels);
  if (!ev.ok()) {
    std::fprintf(stderr, "%s\n", ev.status().to_string().c_str());
    return 1;
  }
  std::printf("centroid HSD (%s) on %s: %zu meshes (%zu listed but absent), %zu queries, %zu unrankable\n",
              (*desc)->info().parameters.c_str(), argv[2], n, missing, ev->queries, ev->skipped);
  std::printf("NN %.1f  FT %.1f  ST %.1f  E %.1f  DCG %.1f\n", 100 * ev->mean.nearest_neighbor,
              100 * ev->mean.first_tier, 100 * ev->mean.second_tier, 100 * ev->mean.e_measure, 100 * ev->mean.dcg);
  std::printf("descriptor time: %.2f s total, %.4f s per mesh (%u threads)\n", secs, secs / n, threads);
  return 0;
}
