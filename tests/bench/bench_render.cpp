// Speed of `distinct render` (engine/render/raster.cpp) on a mesh of about 10,000 triangles
// (issue: well under a second), built in: a torus of 10,000 triangles coloured by height, and,
// if given, a stored mesh of a database with its vertex map. Prints the median and the 95th
// percentile of render_mesh over R runs at 256 and 512 pixels, and of writing the PNG.
//
//   bench_render [DB MESH] [--runs R]
#include <chrono>
#include <cstdio>
#include <cstring>

#include "bench_util.h"
#include "distinct/render.h"
#include "distinct/store.h"
#include "distinct/synth.h"

using namespace distinct;

namespace {
double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
double p95(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(0.95 * double(v.size())))];
}
void time_it(const char* what, const Mesh& m, const std::vector<float>& v, int runs) {
  for (int size : {256, 512}) {
    RenderOptions o;
    o.width = o.height = size;
    std::vector<double> render, png;
    for (int r = 0; r < runs; ++r) {
      auto t0 = std::chrono::steady_clock::now();
      Result<Image> img = render_mesh(m, v, o);
      render.push_back(since(t0));
      if (!img.ok()) {
        std::fprintf(stderr, "%s\n", img.status().to_string().c_str());
        std::exit(1);
      }
      t0 = std::chrono::steady_clock::now();
      if (!write_png("/tmp/bench_render.png", *img).ok()) std::exit(1);
      png.push_back(since(t0));
    }
    std::printf("%s, %zu triangles, %dx%d: render median %.1f ms, p95 %.1f ms; PNG median %.1f ms\n", what,
                m.triangles.size(), size, size, 1000 * bench::median(render), 1000 * p95(render), 1000 * bench::median(png));
  }
}
}  // namespace

static int run(int argc, char** argv) {
  int runs = 21;
  std::vector<std::string> pos;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::atoi(argv[++i]);
    else pos.push_back(argv[i]);
  }
  const Mesh torus = synth::torus(1.0, 0.35, 100, 50);  // 100 x 50 x 2 = 10,000 triangles
  std::vector<float> v(torus.vertices.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = 0.5f + torus.vertices[i][2];
  time_it("built-in torus", torus, v, runs);
  if (pos.size() >= 2) {
    auto db = bench::open_read_only(pos[0]);
    if (!db) return 1;
    StoredMesh m = db->mesh(pos[1]).value();
    ScoreQuery q;
    q.scale = 0.25;
    StoredVertexMap vm = db->vertex_map(pos[1], q).value();
    time_it(pos[1].c_str(), m.mesh, vm.values, runs);
  }
  return 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
