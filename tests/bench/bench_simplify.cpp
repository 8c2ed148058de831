// What the paper's Sec. 6.1 shows only in pictures, measured: at equal face counts, how far the
// simplified surface lies from the original inside the mesh's most distinctive region (the
// sphere of its top-scoring region at scale 0.25) and elsewhere, for distinction, saliency and
// no weighting. Dense sampling: `--samples` points on the original surface (stratified, seeded),
// each one's distance to the simplified mesh (one-sided; Hausdorff = the largest), in percent
// of the mesh radius. Meshes: the first of each class, up to `--count`.
//
//   bench_simplify DB [--count 10] [--fraction 0.05] [--samples 16000] [--render DIR] [--no-speed]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>

#include "bench_util.h"
#include "distinct/render.h"
#include "distinct/retrieval.h"
#include "distinct/sample.h"
#include "distinct/simplify.h"
#include "distinct/store.h"
#include "distinct/synth.h"

using namespace distinct;

static int run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DB [--count 10] [--fraction 0.05] [--samples 16000] [--render DIR] [--no-speed]\n", argv[0]);
    return 2;
  }
  std::size_t count = 10, samples = 16000;
  double fraction = 0.05;
  std::string render_dir;
  bool speed = true;
  for (int i = 2; i < argc; ++i)
    if (!std::strcmp(argv[i], "--no-speed")) speed = false;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--no-speed")) {
      --i;
      continue;
    }
    if (!std::strcmp(argv[i], "--count")) count = std::size_t(std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--fraction")) fraction = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--samples")) samples = std::size_t(std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--render")) render_dir = argv[i + 1];
  }
  if (samples < 1 || samples > kMaxRegionPoints) {
    std::fprintf(stderr, "bench_simplify: --samples must be 1 to %u (the sampler's limit)\n", unsigned(kMaxRegionPoints));
    return 2;
  }
  if (speed) {
    // Speed: a built-in 100,000-triangle torus to 2,000, with and without weights (3 runs each).
    const Mesh big = synth::torus(1.0, 0.3, 500, 100);
    std::vector<float> w(big.vertices.size());
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = 0.5f + 0.5f * big.vertices[i][2] / 0.3f;
    for (int weighted = 0; weighted < 2; ++weighted) {
      std::vector<double> t;
      for (int r = 0; r < 3; ++r) {
        SimplifyOptions o;
        o.target_faces = 2000;
        if (weighted) o.weights = w;
        const auto t0 = std::chrono::steady_clock::now();
        const SimplifyResult res = simplify(big, o).value();
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (res.mesh.triangles.size() > 2000) return 1;
      }
      std::printf("built-in torus, %zu -> 2000 triangles%s: median %.2f s of 3\n", big.triangles.size(),
                  weighted ? " (weighted)" : "", bench::median(t));
    }
  }
  auto db = bench::open_read_only(argv[1]);
  if (!db) return 1;
  QueryResult firsts = db->query("SELECT class, min(mesh) FROM mesh_classes GROUP BY class ORDER BY class").value();
  const char* names[] = {"distinction", "saliency", "none"};
  std::map<std::string, std::vector<double>> inside_mean, outside_mean, inside_max;
  std::size_t wins_over_none = 0, meshes = 0;
  std::printf("%-12s %-10s %7s %7s | %-28s | %-28s | %-28s\n", "class", "mesh", "faces", "inside", "distinction in max/mean, out mean",
              "saliency", "none");
  for (const auto& row : firsts.rows) {
    if (meshes == count) break;
    const std::string cls = row[0].text, name = row[1].text;
    StoredMesh m = db->mesh(name).value();
    ScoreQuery q;
    q.scale = 0.25;
    Result<StoredVertexMap> vm = db->vertex_map(name, q);
    Result<RegionScores> rs = db->region_scores(name, q);
    if (!vm.ok() || !rs.ok()) continue;
    std::size_t best = SIZE_MAX;
    for (std::size_t i = 0; i < rs->scores.size(); ++i)
      if (rs->scores[i] && (best == SIZE_MAX || *rs->scores[i] > *rs->scores[best])) best = i;
    if (best == SIZE_MAX) continue;
    const Vec3 c = rs->centres[best];
    const double R = m.frame.radius_max, r = 0.25 * R;
    SamplingOptions so;
    so.count = std::uint32_t(samples);
    so.seed = 7;
    std::vector<Vec3> pts;
    const std::vector<SurfacePoint> surface = sample_surface(m.mesh, so).value();
    for (const SurfacePoint& p : surface) pts.push_back(p.position);
    std::vector<char> in(pts.size());
    std::size_t n_in = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) d2 += std::pow(double(pts[i][k]) - c[k], 2);
      n_in += in[i] = d2 <= r * r;
    }
    const std::size_t faces = std::max<std::size_t>(200, std::size_t(fraction * double(m.mesh.triangles.size())));
    std::printf("%-12s %-10s %7zu %6.1f%% |", cls.substr(0, 12).c_str(), name.substr(0, 10).c_str(), faces,
                100.0 * double(n_in) / double(pts.size()));
    std::map<std::string, double> in_mean;
    for (const char* w : names) {
      SimplifyOptions o;
      o.target_faces = std::min(faces, m.mesh.triangles.size());
      if (!std::strcmp(w, "distinction")) {
        o.weights = vm->values;
        for (float& x : o.weights)
          if (std::isnan(x)) x = 0;
      } else if (!std::strcmp(w, "saliency")) {
        o.weights = mesh_saliency(m.mesh).value();
      }
      SimplifyResult s = simplify(m.mesh, o).value();
      const std::vector<double> d = distances_to_surface(pts, s.mesh, 2);
      double imax = 0, isum = 0, osum = 0;
      std::size_t ni = 0, no = 0;
      for (std::size_t i = 0; i < d.size(); ++i) {
        if (in[i]) imax = std::max(imax, d[i]), isum += d[i], ++ni;
        else osum += d[i], ++no;
      }
      const double im = ni ? 100 * isum / double(ni) / R : 0, om = no ? 100 * osum / double(no) / R : 0;
      inside_mean[w].push_back(im);
      outside_mean[w].push_back(om);
      inside_max[w].push_back(100 * imax / R);
      in_mean[w] = im;
      std::printf(" %7.3f %7.3f %7.3f      |", 100 * imax / R, im, om);
      if (!render_dir.empty()) {
        std::filesystem::create_directories(render_dir);
        RenderOptions ro;
        ro.width = ro.height = 256;
        std::vector<float> shade(s.mesh.vertices.size(), 0.5f);
        if (!s.weights.empty()) {
          const auto [lo, hi] = std::minmax_element(s.weights.begin(), s.weights.end());
          for (std::size_t i = 0; i < shade.size(); ++i) shade[i] = float(normalized(s.weights[i], *lo, *hi));
        }
        ro.view = auto_view(m.mesh, vm->values);
        const Image img = render_mesh(s.mesh, shade, ro).value();
        (void)write_png(render_dir + "/" + name + "-" + w + ".png", img);
      }
    }
    std::printf("\n");
    wins_over_none += in_mean["distinction"] < in_mean["none"];
    ++meshes;
  }
  std::printf("\n%zu meshes; medians over them, %% of the mesh radius:\n", meshes);
  for (const char* w : names)
    std::printf("  %-12s inside the distinctive region: Hausdorff %.3f, mean %.3f; elsewhere mean %.3f\n", w,
                bench::median(inside_max[w]), bench::median(inside_mean[w]), bench::median(outside_mean[w]));
  std::printf("distinction's inside mean below plain Garland-Heckbert's on %zu of %zu meshes\n", wins_over_none, meshes);
  return 0;
}

int main(int argc, char** argv) {
  return bench::guarded_main(argv[0], [&] { return run(argc, argv); });
}
