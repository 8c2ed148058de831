// Descriptor benchmark (issue 2): wall time per mesh for N points x 4 scales of HSDs over every
// mesh of one or more directories, against the time of one global centroid descriptor of the
// same mesh measured in the same run, with the split between rasterization, distance transform,
// spherical sampling and the harmonic transform. Meshes are processed two at a time (one per
// core); "per mesh" is the single-threaded time of one mesh, "throughput" the wall time of
// the whole set (including the baseline) divided by its size. Also reports what loading dropped.
//
//   bench_describe DIR... [--points N] [--bandwidth B] [--threads T] [--limit K]
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>

#include "bench_util.h"
#include "distinct/descriptor.h"

using namespace distinct;
using Clock = std::chrono::steady_clock;

static int run(int argc, char** argv) {
  std::vector<std::string> dirs;
  DescribeOptions opts;
  HsdOptions hsd;
  unsigned threads = 2;
  std::size_t limit = SIZE_MAX;
  for (int i = 1; i < argc; ++i) {
    if (i + 1 < argc && !std::strcmp(argv[i], "--points")) opts.sampling.count = std::uint32_t(std::atoi(argv[++i]));
    else if (i + 1 < argc && !std::strcmp(argv[i], "--bandwidth")) hsd.angular_bandwidth = std::atoi(argv[++i]);
    else if (i + 1 < argc && !std::strcmp(argv[i], "--threads")) threads = unsigned(std::atoi(argv[++i]));
    else if (i + 1 < argc && !std::strcmp(argv[i], "--limit")) limit = std::size_t(std::atol(argv[++i]));
    else dirs.push_back(argv[i]);
  }
  if (dirs.empty()) {
    std::fprintf(stderr, "usage: %s DIR... [--points N] [--bandwidth B] [--threads T] [--limit K]\n", argv[0]);
    return 2;
  }
  auto desc = HarmonicShapeDescriptor::create(hsd);
  if (!desc.ok()) {
    std::fprintf(stderr, "%s\n", desc.status().to_string().c_str());
    return 2;
  }
  std::printf("descriptor %s %s, %u points x %zu scales, %u threads\n", (*desc)->info().kind.c_str(),
              (*desc)->info().parameters.c_str(), opts.sampling.count, opts.scales.size(), threads);
  std::atomic<int> failures{0};
  for (const std::string& dir : dirs) {
    std::vector<std::string> files = bench::mesh_files(dir);
    if (files.size() > limit) files.resize(limit);
    const std::size_t n = files.size();
    std::vector<double> per_mesh(n, 0), load_time(n, 0), centroid_time(n, 0);
    std::vector<DescribeTimings> split(n);
    std::vector<LoadReport> reports(n);
    std::mutex mu;
    auto t0 = Clock::now();
    bench::parallel_for(n, threads, [&](std::size_t i) {
      auto a = Clock::now();
      Result<Mesh> mesh = read_mesh(files[i], &reports[i]);
      auto b = Clock::now();
      load_time[i] = std::chrono::duration<double>(b - a).count();
      Result<MeshDescriptors> d = mesh.ok() ? describe_mesh(*mesh, **desc, opts, &split[i])
                                            : Result<MeshDescriptors>(mesh.status());
      auto c = Clock::now();
      per_mesh[i] = std::chrono::duration<double>(c - b).count();
      // Baseline in the same run: the one global descriptor (64^3-voxel grid, as the reference).
      if (mesh.ok() && !centroid_descriptor(*mesh, **desc).ok()) ++failures;
      centroid_time[i] = std::chrono::duration<double>(Clock::now() - c).count();
      if (!d.ok()) {
        std::lock_guard lock(mu);
        std::fprintf(stderr, "FAILED %s\n", d.status().to_string().c_str());
        ++failures;
      }
    });
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    DescribeTimings sum;
    std::size_t dropped = 0, meshes_with_drops = 0, split_polys = 0, triangles_read = 0;
    for (std::size_t i = 0; i < n; ++i) {
      sum.rasterize += split[i].rasterize;
      sum.distance_transform += split[i].distance_transform;
      sum.spherical_sampling += split[i].spherical_sampling;
      sum.transform += split[i].transform;
      dropped += reports[i].degenerate_dropped;
      meshes_with_drops += reports[i].degenerate_dropped > 0;
      split_polys += reports[i].polygons_split;
      triangles_read += reports[i].faces_read;
    }
    const double total = sum.total();
    std::printf("\n%s: %zu meshes, %d failed\n", dir.c_str(), n, failures.load());
    std::printf("  per mesh (1 core): median %.3f s, mean %.3f s, max %.3f s; load median %.4f s\n",
                bench::median(per_mesh), total / std::max<std::size_t>(n, 1),
                n ? *std::max_element(per_mesh.begin(), per_mesh.end()) : 0.0, bench::median(load_time));
    const double per_desc = bench::median(per_mesh) / (opts.sampling.count * opts.scales.size());
    std::printf("  baseline, one global centroid descriptor: median %.4f s per mesh; a local descriptor costs %.2fx that\n",
                bench::median(centroid_time), per_desc / bench::median(centroid_time));
    std::printf("  wall %.1f s for the set = %.3f s per mesh throughput on %u threads\n", wall, wall / std::max<std::size_t>(n, 1), threads);
    std::printf("  split: rasterize %.1f%%, distance transform %.1f%%, spherical sampling %.1f%%, transform %.1f%%\n",
                100 * sum.rasterize / total, 100 * sum.distance_transform / total,
                100 * sum.spherical_sampling / total, 100 * sum.transform / total);
    std::printf("  loading: %zu faces read, %zu polygons split, %zu zero-area triangles dropped in %zu meshes\n",
                triangles_read, split_polys, dropped, meshes_with_drops);
  }
  return failures ? 1 : 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
