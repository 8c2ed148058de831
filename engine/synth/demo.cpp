// The built-in demo database: six classes of part-built shapes in three pairs; the two classes
// of a pair are drawn from the same distributions of the shared parts' proportions, and one
// of them has one more part (the planted part: a mug's handle, a chair's back, a hammer's
// head), small and inside the others' bounding sphere so that the shared parts stay the same
// relative to the mesh radius. The ground truth of distinction is then known: the planted part
// should score highest, the shared parts low. Random proportions, vertex noise and pose per mesh.
#include <cmath>
#include <cstdio>
#include <numbers>

#include "distinct/synth.h"
#include "util/random.h"

namespace distinct::synth {
namespace {

constexpr double kPi = std::numbers::pi;

class Builder {
 public:
  void add(const std::string& part, const Mesh& m) {
    parts.emplace_back(part, mesh.triangles.size());
    mesh = merged({mesh, m});
  }
  Mesh mesh;
  std::vector<std::pair<std::string, std::size_t>> parts;
};

Mesh jitter(Mesh m, detail::SplitMix64& rng, double amount) {
  for (Vec3& v : m.vertices)
    for (float& c : v) c = float(c + amount * (rng.uniform() - 0.5));
  return m;
}

Mesh random_pose(Mesh m, detail::SplitMix64& rng) {
  const double a = 2 * kPi * rng.uniform();
  const Vec3d axis{rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5 + 1e-3};
  return rotated(std::move(m), axis, a);
}

}  // namespace

const std::string& DemoMesh::part_of(std::size_t triangle) const {
  std::size_t k = 0;
  while (k + 1 < parts.size() && parts[k + 1].second <= triangle) ++k;
  return parts[k].first;
}

std::vector<DemoMesh> demo_database(std::uint64_t seed, int per_class) {
  detail::SplitMix64 rng(seed);
  auto in = [&](double lo, double hi) { return lo + (hi - lo) * rng.uniform(); };
  std::vector<DemoMesh> out;
  const char* classes[] = {"cup", "mug", "stool", "chair", "screwdriver", "hammer"};
  for (const char* cls_name : classes) {
    const std::string cls = cls_name;
    for (int i = 0; i < per_class; ++i) {
      Builder b;
      std::string planted;
      if (cls == "cup" || cls == "mug") {
        // Tall bodies and a handle within the body's radius from the centre, so that the handle
        // is the only difference (it barely changes the mesh radius the scales are relative to).
        const double r = in(0.3, 0.38), h = in(1.6, 2.0);
        b.add("body", cylinder(r, h, 48, true, false));
        if (cls == "mug") {
          const double R = in(0.2, 0.26), t = in(0.05, 0.07);
          b.add("handle", translated(rotated(scaled(torus(R, t, 40, 12), {1, 1, 2.5}), {1, 0, 0}, kPi / 2), {r + 0.85 * R, 0, h * in(0.7, 0.75)}));
          planted = "handle";
        }
      } else if (cls == "stool" || cls == "chair") {
        const double w = in(0.7, 0.9), d = in(0.7, 0.9), leg = in(0.6, 0.8), t = in(0.06, 0.1);
        b.add("seat", translated(box(w, d, t), {0, 0, leg + t / 2}));
        for (int k = 0; k < 4; ++k) {
          const double x = (k & 1 ? 0.5 : -0.5) * (w - 0.08), y = (k & 2 ? 0.5 : -0.5) * (d - 0.08);
          b.add("legs", translated(box(0.06, 0.06, leg), {x, y, leg / 2}));
        }
        if (cls == "chair") {
          // A ladder back of thin posts and one rail: little area and inside the stool's
          // bounding sphere, so that it hardly moves the centroid or the radius the region
          // scales are relative to, and seat and legs stay the same relative to it.
          const double bh = in(0.3, 0.4), y = -(d / 2 - 0.03), top = leg + t + bh;
          for (double x : {-0.5 * (w - 0.08), 0.5 * (w - 0.08)})
            b.add("back", translated(box(0.04, 0.04, bh), {x, y, leg + t + bh / 2}));
          b.add("back", translated(box(w - 0.04, 0.04, 0.06), {0, y, top - 0.03}));
          planted = "back";
        }
      } else {
        // A handle and a metal shaft of the same proportions in both; the hammer's head is a
        // thin crossbar at the shaft's end, inside the length that sets the radius.
        const double len = in(0.45, 0.6), r = in(0.05, 0.07), shaft = in(0.4, 0.55);
        b.add("handle", cylinder(r, len, 32));
        b.add("shaft", translated(cylinder(0.015, shaft, 16), {0, 0, len}));
        if (cls == "hammer") {
          b.add("head", translated(box(in(0.22, 0.28), 0.05, 0.05), {0, 0, len + shaft - 0.025}));
          planted = "head";
        }
      }
      DemoMesh m;
      char name[64];
      std::snprintf(name, sizeof name, "%s_%02d", cls_name, i);
      m.name = name;
      m.cls = cls;
      const double s = in(0.8, 1.25);
      m.mesh = random_pose(jitter(scaled(b.mesh, {s, s, s}), rng, 0.004), rng);
      m.parts = b.parts;
      m.planted = planted;
      out.push_back(std::move(m));
    }
  }
  return out;
}

}  // namespace distinct::synth
