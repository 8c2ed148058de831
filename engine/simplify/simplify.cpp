// Quadric-error edge collapse (Garland & Heckbert, SIGGRAPH 1997) weighted per vertex as the
// paper's Sec. 6.1 weights it by distinction: error of collapsing edge (a, b) to v is
// D_a Q_a(v) + D_b Q_b(v); the lowest 65% of D are set to the smallest D; the new vertex takes
// Q_a + Q_b and max(D_a, D_b). Plane quadrics are area-weighted; boundary edges get a
// perpendicular plane (G&H Sec. 6); collapses that would flip a triangle are refused. Written
// here rather than with OpenMesh's decimater (docs/pictures.md "Simplification" says why).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <queue>
#include <unordered_map>

#include "distinct/simplify.h"
#include "util/failure.h"
#include "util/vec3d.h"

namespace distinct {
namespace {

using P3 = detail::V3;
using detail::cross;
using detail::dot;
using detail::norm;

// Symmetric 4x4 quadric: a[0..9] = xx xy xz xw yy yz yw zz zw ww.
struct Quadric {
  std::array<double, 10> a{};
  static Quadric plane(P3 n, double d, double w) {  // w (n.x + d)^2
    Quadric q;
    const double v[4] = {n.x, n.y, n.z, d};
    int k = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) q.a[std::size_t(k++)] = w * v[i] * v[j];
    return q;
  }
  Quadric& operator+=(const Quadric& o) {
    for (std::size_t i = 0; i < 10; ++i) a[i] += o.a[i];
    return *this;
  }
  Quadric scaled(double s) const {
    Quadric q = *this;
    for (double& x : q.a) x *= s;
    return q;
  }
  double eval(P3 p) const {
    const double x = p.x, y = p.y, z = p.z;
    return a[0] * x * x + 2 * a[1] * x * y + 2 * a[2] * x * z + 2 * a[3] * x + a[4] * y * y + 2 * a[5] * y * z +
           2 * a[6] * y + a[7] * z * z + 2 * a[8] * z + a[9];
  }
  // The minimizer, if the 3x3 part is well conditioned.
  bool minimizer(P3& out) const {
    const double m00 = a[0], m01 = a[1], m02 = a[2], m11 = a[4], m12 = a[5], m22 = a[7];
    const double det = m00 * (m11 * m22 - m12 * m12) - m01 * (m01 * m22 - m12 * m02) + m02 * (m01 * m12 - m11 * m02);
    const double scale = std::abs(m00) + std::abs(m11) + std::abs(m22);
    if (!(std::abs(det) > 1e-10 * scale * scale * scale) || scale == 0) return false;
    const double bx = -a[3], by = -a[6], bz = -a[8];
    // Cramer's rule.
    out.x = (bx * (m11 * m22 - m12 * m12) - m01 * (by * m22 - m12 * bz) + m02 * (by * m12 - m11 * bz)) / det;
    out.y = (m00 * (by * m22 - m12 * bz) - bx * (m01 * m22 - m12 * m02) + m02 * (m01 * bz - by * m02)) / det;
    out.z = (m00 * (m11 * bz - by * m12) - m01 * (m01 * bz - by * m02) + bx * (m01 * m12 - m11 * m02)) / det;
    return std::isfinite(out.x) && std::isfinite(out.y) && std::isfinite(out.z);
  }
};

struct Candidate {
  double cost;
  std::uint32_t a, b;
  std::uint32_t va, vb;  // versions of a and b when costed
  P3 at;
  bool operator>(const Candidate& o) const { return cost > o.cost; }
};

class Simplifier {
 public:
  std::vector<P3> pos;
  std::vector<Quadric> q;
  std::vector<double> d;
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<char> face_alive, vertex_alive;
  std::vector<std::vector<std::uint32_t>> vf;
  std::vector<std::uint32_t> version;
  std::size_t alive_faces = 0;
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>> heap;

  void push(std::uint32_t a, std::uint32_t b) {
    if (a == b) return;
    if (a > b) std::swap(a, b);
    const Quadric w = q[a].scaled(d[a]) += q[b].scaled(d[b]);
    P3 best = 0.5 * (pos[a] + pos[b]);
    double cost = w.eval(best);
    P3 m;
    if (w.minimizer(m)) {
      // Keep the minimizer only near the edge (a far one means a nearly flat quadric).
      const double len = norm(pos[a] - pos[b]);
      if (norm(m - best) <= 2 * len + 1e-12) {
        const double c = w.eval(m);
        if (c <= cost) cost = c, best = m;
      }
    }
    for (P3 p : {pos[a], pos[b]})
      if (const double c = w.eval(p); c < cost) cost = c, best = p;
    heap.push({std::max(0.0, cost), a, b, version[a], version[b], best});
  }

  // Would moving a and b to `at` flip (or collapse to nothing) a triangle that survives?
  bool flips(std::uint32_t a, std::uint32_t b, P3 at) const {
    for (std::uint32_t v : {a, b})
      for (std::uint32_t f : vf[v]) {
        if (!face_alive[f]) continue;
        const auto& t = faces[f];
        const bool has_a = t[0] == a || t[1] == a || t[2] == a, has_b = t[0] == b || t[1] == b || t[2] == b;
        if (has_a && has_b) continue;  // removed by the collapse
        P3 p[3], r[3];
        for (int k = 0; k < 3; ++k) {
          p[k] = pos[t[std::size_t(k)]];
          r[k] = t[std::size_t(k)] == v ? at : p[k];
        }
        const P3 n0 = cross(p[1] - p[0], p[2] - p[0]), n1 = cross(r[1] - r[0], r[2] - r[0]);
        if (dot(n0, n1) <= 1e-3 * norm(n0) * norm(n1) || norm(n1) <= 1e-12 * (norm(n0) + 1e-300)) return true;
      }
    return false;
  }

  // Triangles collapsing a-b removes: those holding both.
  std::size_t removed_by(std::uint32_t a, std::uint32_t b) const {
    std::size_t n = 0;
    for (std::uint32_t f : vf[b]) {
      if (!face_alive[f]) continue;
      const auto& t = faces[f];
      if (t[0] == a || t[1] == a || t[2] == a) ++n;
    }
    return n;
  }

  void collapse(const Candidate& c) {
    const std::uint32_t a = c.a, b = c.b;
    pos[a] = c.at;
    q[a] += q[b];
    d[a] = std::max(d[a], d[b]);
    vertex_alive[b] = 0;
    for (std::uint32_t f : vf[b]) {
      if (!face_alive[f]) continue;
      auto& t = faces[f];
      if (t[0] == a || t[1] == a || t[2] == a) {
        face_alive[f] = 0;
        --alive_faces;
        continue;
      }
      for (auto& i : t)
        if (i == b) i = a;
      vf[a].push_back(f);
    }
    vf[b].clear();
    // Compact a's face list and re-cost its edges.
    std::erase_if(vf[a], [&](std::uint32_t f) { return !face_alive[f]; });
    std::sort(vf[a].begin(), vf[a].end());
    vf[a].erase(std::unique(vf[a].begin(), vf[a].end()), vf[a].end());
    ++version[a];
    ++version[b];
    std::vector<std::uint32_t> nb;
    for (std::uint32_t f : vf[a])
      for (std::uint32_t i : faces[f])
        if (i != a) nb.push_back(i);
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    for (std::uint32_t n : nb) push(a, n);
  }
};

}  // namespace

Result<SimplifyResult> simplify(const Mesh& mesh, const SimplifyOptions& o) {
  if (Status s = check_mesh(mesh); !s.ok()) return s;
  if (o.target_faces == 0 || o.target_faces > mesh.triangles.size())
    return Status(ErrorCode::invalid_argument, "target face count must be 1.." + std::to_string(mesh.triangles.size()) +
                                                   " (the mesh's), not " + std::to_string(o.target_faces));
  if (!o.weights.empty() && o.weights.size() != mesh.vertices.size())
    return Status(ErrorCode::invalid_argument, "weights: " + std::to_string(o.weights.size()) + " for " +
                                                   std::to_string(mesh.vertices.size()) + " vertices");
  for (float w : o.weights)
    if (!std::isfinite(w)) return Status(ErrorCode::invalid_argument, "weights must be finite");
  return detail::guarded([&]() -> Result<SimplifyResult> {
    SimplifyResult out;
    Simplifier s;
    // Weld identical positions; a welded vertex keeps the largest weight of its copies.
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> buckets;
    std::vector<std::uint32_t> remap(mesh.vertices.size());
    std::vector<double> w_in;
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      const Vec3& p = mesh.vertices[v];
      std::uint64_t h = 1469598103934665603ull;
      for (float x : p) {
        std::uint32_t bits;
        const float y = x == 0 ? 0.0f : x;  // -0 == 0
        std::memcpy(&bits, &y, 4);
        h = (h ^ bits) * 1099511628211ull;
      }
      std::uint32_t id = std::uint32_t(s.pos.size());
      bool found = false;
      for (std::uint32_t c : buckets[h]) {
        const P3& e = s.pos[c];
        if (e.x == p[0] && e.y == p[1] && e.z == p[2]) {
          id = c;
          found = true;
          break;
        }
      }
      if (!found) {
        buckets[h].push_back(id);
        s.pos.push_back({p[0], p[1], p[2]});
        w_in.push_back(o.weights.empty() ? 1.0 : double(o.weights[v]));
      } else {
        ++out.welded;
        if (!o.weights.empty()) w_in[id] = std::max(w_in[id], double(o.weights[v]));
      }
      remap[v] = id;
    }
    const std::size_t n = s.pos.size();
    // Weights: the lowest `flatten` fraction set to the smallest, then floored.
    s.d = w_in;
    if (!o.weights.empty()) {
      std::vector<double> sorted = s.d;
      std::sort(sorted.begin(), sorted.end());
      const double lo = sorted.front(), hi = sorted.back();
      const double cut = sorted[std::min(n - 1, std::size_t(std::clamp(o.flatten, 0.0, 1.0) * double(n)))];
      const double floor = std::max(1e-3 * hi, 1e-12);
      for (double& x : s.d) {
        if (x < cut) x = lo;
        x = std::max(x, floor);
      }
    }
    s.q.assign(n, Quadric{});
    s.vf.assign(n, {});
    s.version.assign(n, 0);
    s.vertex_alive.assign(n, 1);
    // Faces (degenerate ones dropped) and their area-weighted plane quadrics.
    std::unordered_map<std::uint64_t, int> edge_use;
    auto key = [](std::uint32_t a, std::uint32_t b) { return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a; };
    for (const Triangle& t : mesh.triangles) {
      const std::array<std::uint32_t, 3> f{remap[t[0]], remap[t[1]], remap[t[2]]};
      if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
      const P3 nrm = cross(s.pos[f[1]] - s.pos[f[0]], s.pos[f[2]] - s.pos[f[0]]);
      const double area2 = norm(nrm);
      if (!(area2 > 0)) continue;
      const P3 u = (1 / area2) * nrm;
      const Quadric k = Quadric::plane(u, -dot(u, s.pos[f[0]]), 0.5 * area2);
      for (std::uint32_t v : f) {
        s.q[v] += k;
        s.vf[v].push_back(std::uint32_t(s.faces.size()));
      }
      for (int e = 0; e < 3; ++e) ++edge_use[key(f[std::size_t(e)], f[std::size_t((e + 1) % 3)])];
      s.faces.push_back(f);
    }
    if (s.faces.empty()) return Status(ErrorCode::invalid_argument, "mesh has no non-degenerate triangles");
    // Boundary edges: a plane through the edge, perpendicular to its triangle.
    for (const auto& f : s.faces) {
      const P3 nrm = cross(s.pos[f[1]] - s.pos[f[0]], s.pos[f[2]] - s.pos[f[0]]);
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t a = f[std::size_t(e)], b = f[std::size_t((e + 1) % 3)];
        if (edge_use[key(a, b)] != 1) continue;
        const P3 dir = s.pos[b] - s.pos[a];
        P3 m = cross(dir, nrm);
        const double ml = norm(m);
        if (!(ml > 0)) continue;
        m = (1 / ml) * m;
        const Quadric k = Quadric::plane(m, -dot(m, s.pos[a]), o.boundary_weight * dot(dir, dir));
        s.q[a] += k;
        s.q[b] += k;
      }
    }
    s.face_alive.assign(s.faces.size(), 1);
    s.alive_faces = s.faces.size();
    for (const auto& [k, uses] : edge_use) s.push(std::uint32_t(k >> 32), std::uint32_t(k & 0xffffffffu));
    while (s.alive_faces > o.target_faces && !s.heap.empty()) {
      const Candidate c = s.heap.top();
      s.heap.pop();
      if (!s.vertex_alive[c.a] || !s.vertex_alive[c.b] || s.version[c.a] != c.va || s.version[c.b] != c.vb) continue;
      if (s.flips(c.a, c.b, c.at)) continue;
      // Never below the target: a collapse removes two triangles or more (non-manifold edges).
      if (s.alive_faces - std::min(s.alive_faces, s.removed_by(c.a, c.b)) < o.target_faces) continue;
      s.collapse(c);
      ++out.collapses;
    }
    // Compact.
    std::vector<std::uint32_t> index(n, UINT32_MAX);
    for (std::size_t f = 0; f < s.faces.size(); ++f) {
      if (!s.face_alive[f]) continue;
      Triangle t{};
      for (int k = 0; k < 3; ++k) {
        std::uint32_t& ix = index[s.faces[f][std::size_t(k)]];
        if (ix == UINT32_MAX) {
          ix = std::uint32_t(out.mesh.vertices.size());
          const P3& p = s.pos[s.faces[f][std::size_t(k)]];
          out.mesh.vertices.push_back({float(p.x), float(p.y), float(p.z)});
          if (!o.weights.empty()) out.weights.push_back(float(s.d[s.faces[f][std::size_t(k)]]));
        }
        t[std::size_t(k)] = ix;
      }
      out.mesh.triangles.push_back(t);
    }
    return out;
  });
}

}  // namespace distinct
