// Procedural meshes from simple parametric parts (see distinct/synth.h).
#include <cmath>
#include <numbers>

#include "distinct/synth.h"

namespace distinct::synth {
namespace {

constexpr double kPi = std::numbers::pi;

// Grid of (u, v) samples of a parametric surface, u periodic; v periodic if `wrap_v`.
template <class F>
Mesh param_surface(int nu, int nv, bool wrap_v, F f) {
  Mesh m;
  const int rows = wrap_v ? nv : nv + 1;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < nu; ++i) {
      const Vec3d p = f(double(i) / nu, double(j) / nv);
      m.vertices.push_back({float(p[0]), float(p[1]), float(p[2])});
    }
  auto id = [&](int i, int j) { return std::uint32_t((j % rows) * nu + (i % nu)); };
  for (int j = 0; j < nv; ++j) {
    if (!wrap_v && j + 1 >= rows) break;
    for (int i = 0; i < nu; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

// Removes triangles of zero area (sphere poles).
Mesh drop_degenerate(Mesh m) {
  std::size_t kept = 0;
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    if (triangle_area(m, t) > 1e-12) m.triangles[kept++] = m.triangles[t];
  m.triangles.resize(kept);
  return m;
}

Mesh disk(double radius, double z, int segments, bool up) {
  Mesh m;
  m.vertices.push_back({0, 0, float(z)});
  for (int i = 0; i < segments; ++i) {
    const double a = 2 * kPi * i / segments;
    m.vertices.push_back({float(radius * std::cos(a)), float(radius * std::sin(a)), float(z)});
  }
  for (int i = 0; i < segments; ++i) {
    std::uint32_t a = 1 + i, b = 1 + (i + 1) % segments;
    m.triangles.push_back(up ? Triangle{0, a, b} : Triangle{0, b, a});
  }
  return m;
}

}  // namespace

Mesh sphere(double radius, int segments) {
  return drop_degenerate(param_surface(segments, segments / 2, false, [&](double u, double v) {
    const double th = kPi * v, ph = 2 * kPi * u;
    return Vec3d{radius * std::sin(th) * std::cos(ph), radius * std::sin(th) * std::sin(ph), radius * std::cos(th)};
  }));
}

Mesh torus(double major_radius, double minor_radius, int segments, int sides) {
  return param_surface(segments, sides, true, [&](double u, double v) {
    const double a = 2 * kPi * u, b = 2 * kPi * v;
    const double r = major_radius + minor_radius * std::cos(b);
    return Vec3d{r * std::cos(a), r * std::sin(a), minor_radius * std::sin(b)};
  });
}

Mesh cylinder(double radius, double height, int segments, bool bottom_cap, bool top_cap) {
  std::vector<Mesh> parts;
  parts.push_back(param_surface(segments, 1, false, [&](double u, double v) {
    const double a = 2 * kPi * u;
    return Vec3d{radius * std::cos(a), radius * std::sin(a), height * v};
  }));
  if (bottom_cap) parts.push_back(disk(radius, 0, segments, false));
  if (top_cap) parts.push_back(disk(radius, height, segments, true));
  return merged(parts);
}

Mesh box(double sx, double sy, double sz) {
  Mesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back({float((i & 1 ? 0.5 : -0.5) * sx), float((i & 2 ? 0.5 : -0.5) * sy),
                          float((i & 4 ? 0.5 : -0.5) * sz)});
  const std::uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.push_back({q[0], q[1], q[2]});
    m.triangles.push_back({q[0], q[2], q[3]});
  }
  return m;
}

Mesh rotated(Mesh m, Vec3d axis, double angle) {
  const double len = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
  const double x = axis[0] / len, y = axis[1] / len, z = axis[2] / len;
  const double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
  const double r[3][3] = {{t * x * x + c, t * x * y - s * z, t * x * z + s * y},
                          {t * x * y + s * z, t * y * y + c, t * y * z - s * x},
                          {t * x * z - s * y, t * y * z + s * x, t * z * z + c}};
  for (Vec3& v : m.vertices) {
    const double p[3] = {v[0], v[1], v[2]};
    for (int i = 0; i < 3; ++i) v[i] = float(r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2]);
  }
  return m;
}

Mesh translated(Mesh m, Vec3d offset) {
  for (Vec3& v : m.vertices)
    for (int i = 0; i < 3; ++i) v[i] = float(v[i] + offset[i]);
  return m;
}

Mesh scaled(Mesh m, Vec3d factors) {
  for (Vec3& v : m.vertices)
    for (int i = 0; i < 3; ++i) v[i] = float(v[i] * factors[i]);
  return m;
}

Mesh merged(const std::vector<Mesh>& parts) {
  Mesh out;
  for (const Mesh& p : parts) {
    const std::uint32_t base = std::uint32_t(out.vertices.size());
    out.vertices.insert(out.vertices.end(), p.vertices.begin(), p.vertices.end());
    for (const Triangle& t : p.triangles) out.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  return out;
}

std::vector<std::string> example_names() { return {"sphere", "torus", "box", "cup", "mug"}; }

Result<Mesh> example(const std::string& name) {
  if (name == "sphere") return sphere(1.0);
  if (name == "torus") return torus(1.0, 0.3);
  if (name == "box") return box(1.0, 0.6, 0.3);
  if (name == "cup") return cylinder(0.4, 1.0, 48, true, false);
  if (name == "mug") {
    Mesh handle = translated(rotated(torus(0.25, 0.05), {1, 0, 0}, kPi / 2), {0.45, 0, 0.5});
    return merged({cylinder(0.4, 1.0, 48, true, false), handle});
  }
  std::string known;
  for (const std::string& n : example_names()) known += (known.empty() ? "" : ", ") + n;
  return Status(ErrorCode::invalid_argument, "unknown example shape '" + name + "' (known: " + known + ")");
}

}  // namespace distinct::synth
