// The built-in database's ground truth: on every mesh with a planted part (a mug's handle, a
// chair's back, a hammer's head) distinction is higher on that part than on the parts its
// class shares with its pair's other class, and clearly so on average at the small scales.
#include <doctest/doctest.h>

#include <array>
#include <map>

#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/synth.h"

using namespace distinct;

TEST_CASE("planted parts are where distinction is highest") {
  const std::vector<synth::DemoMesh> db = synth::demo_database(1, 8);
  REQUIRE(db.size() == 48);
  const HarmonicShapeDescriptor hsd;
  DescribeOptions opt;
  opt.sampling.count = 128;
  opt.scales = {0.25, 0.5};
  std::vector<MeshDescriptors> d(db.size());
  for (std::size_t i = 0; i < db.size(); ++i) d[i] = describe_mesh(db[i].mesh, hsd, opt).value();
  std::map<std::string, int> class_id;
  std::vector<int> labels;
  for (const auto& m : db) labels.push_back(class_id.emplace(m.cls, int(class_id.size())).first->second);
  const std::size_t n = opt.sampling.count, m = db.size(), dim = 512;
  std::vector<std::uint32_t> row_mesh(m * n);
  for (std::size_t i = 0; i < row_mesh.size(); ++i) row_mesh[i] = std::uint32_t(i / n);
  std::vector<std::vector<double>> score(opt.scales.size());
  for (std::size_t s = 0; s < opt.scales.size(); ++s) {
    std::vector<float> x(m * n * dim);
    DescriptorSet set;
    set.dimension = dim;
    set.mesh_offsets = {0};
    for (std::size_t l = 0; l < m; ++l) {
      std::copy(d[l].at(s, 0), d[l].at(s, 0) + n * dim, x.begin() + std::ptrdiff_t(l * n * dim));
      set.mesh_offsets.push_back((l + 1) * n);
    }
    set.data = x;
    std::vector<float> prof(m * n * m);
    REQUIRE(self_distance_profiles(set, prof).ok());
    score[s] = distinctions(prof, m, row_mesh, labels, Measure::dcg).value();
  }
  // For each mesh: is distinction higher on the planted part than elsewhere? (Regions share
  // their centres across scales: a centre's score is its mean over the scales. Many regions
  // tie at 1.0 on such clean classes, so "the top region" is ill-defined; the part means are not.)
  std::map<std::string, std::pair<int, int>> hits;  // class -> (meshes where the planted part wins, meshes)
  for (std::size_t l = 0; l < m; ++l) {
    if (db[l].planted.empty()) continue;
    double on = 0, off = 0;
    int n_on = 0, n_off = 0;
    for (std::size_t p = 0; p < n; ++p) {
      double mean = 0;
      for (std::size_t s = 0; s < score.size(); ++s) mean += score[s][l * n + p] / double(score.size());
      if (db[l].part_of(d[l].points[p].triangle) == db[l].planted) {
        on += mean;
        ++n_on;
      } else {
        off += mean;
        ++n_off;
      }
    }
    auto& h = hits[db[l].cls];
    h.first += n_on > 0 && on / n_on > off / std::max(1, n_off);
    h.second += 1;
  }
  std::map<std::string, std::array<double, 4>> means;  // class -> sum on planted, n, sum off, n (scale 0)
  for (std::size_t s = 0; s < score.size(); ++s)
    for (std::size_t l = 0; l < m; ++l) {
      if (db[l].planted.empty()) continue;
      for (std::size_t p = 0; p < n; ++p) {
        const bool on = db[l].part_of(d[l].points[p].triangle) == db[l].planted;
        auto& a = means[db[l].cls + (s ? "@0.5" : "@0.25")];
        a[on ? 0 : 2] += score[s][l * n + p];
        a[on ? 1 : 3] += 1;
      }
    }
  for (const auto& [k, a] : means)
    MESSAGE(k << ": mean distinction on the planted part " << a[0] / a[1] << " (" << a[1] << " regions), elsewhere "
              << a[2] / a[3]);
  for (const auto& [cls, h] : hits) {
    MESSAGE(cls << ": distinction higher on the planted part than elsewhere in " << h.first << " of " << h.second);
    CHECK(h.first == h.second);  // every mesh
  }
  CHECK(hits.size() == 3);
  // The contrast of the class means at each small scale (chair and hammer ~0.2, mug ~0.11 at
  // 0.25 and ~0.15 at 0.5: its shared body's regions near the handle see the handle).
  for (const auto& [k, a] : means) CHECK(a[0] / a[1] - a[2] / a[3] >= 0.1);
}
