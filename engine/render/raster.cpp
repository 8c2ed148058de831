// A small CPU renderer for distinction pictures (paper Figs. 1, 4-10): orthographic camera,
// z-buffered triangle rasterization with barycentric interpolation of per-vertex values and
// normals (smooth two-sided shading with an ambient term and a weak highlight), a soft outline
// where the depth jumps, 3x3 supersampling, balls for selected regions (Fig. 10), a colour bar;
// views chosen by what the z-buffer shows from each of a set of candidate directions. No
// display, no GPU: a z-buffer is all these pictures need (no shadows, reflections or
// transparency), so it is ~200 lines of our own instead of a ray tracer or OpenGL stack
// (docs/pictures.md "Seeing distinction" says why). PNG output by libpng's simplified API.
#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numbers>

#include "render/raster.h"
#include "util/atomic_file.h"
#include "util/vec3d.h"

namespace distinct::detail {

V3 v3(const Vec3& p) { return {p[0], p[1], p[2]}; }

int supersample(int w, int h) { return std::max(w, h) <= 320 ? 3 : 2; }

V3 bbox_centre(const Mesh& m) {
  V3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const Vec3& p : m.vertices) {
    lo = {std::min(lo.x, double(p[0])), std::min(lo.y, double(p[1])), std::min(lo.z, double(p[2]))};
    hi = {std::max(hi.x, double(p[0])), std::max(hi.y, double(p[1])), std::max(hi.z, double(p[2]))};
  }
  return 0.5 * (lo + hi);
}

Camera make_camera(const View& v, V3 centre, double half, int w, int h) {
  const double az = v.azimuth * std::numbers::pi / 180, el = v.elevation * std::numbers::pi / 180;
  Camera c;
  c.centre = centre;
  c.toward = {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
  const V3 world_up = std::abs(c.toward.z) > 0.99 ? V3{0, 1, 0} : V3{0, 0, 1};
  c.right = unit(cross(world_up, c.toward));
  c.up = cross(c.toward, c.right);
  c.half = half;
  c.w = w;
  c.h = h;
  return c;
}

Rgb shade(Rgb c, double s) {
  auto f = [&](std::uint8_t x) { return std::uint8_t(std::clamp(std::lround(x * s), 0l, 255l)); };
  return {f(c.r), f(c.g), f(c.b)};
}

Raster rasterize(const Mesh& mesh, const Camera& cam, bool weights) {
  Raster r;
  r.w = cam.w;
  r.h = cam.h;
  const std::size_t n = std::size_t(r.w) * r.h;
  r.z.assign(n, -std::numeric_limits<float>::infinity());
  r.tri.assign(n, -1);
  if (weights) {
    r.b0.assign(n, 0);
    r.b1.assign(n, 0);
  }
  // Each vertex projected once (a vertex is shared by ~6 triangles).
  std::vector<double> px(mesh.vertices.size()), py(mesh.vertices.size()), pz(mesh.vertices.size());
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const V3 p = v3(mesh.vertices[v]);
    px[v] = cam.sx(p);
    py[v] = cam.sy(p);
    pz[v] = cam.depth(p);
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Triangle& tr = mesh.triangles[t];
    const double x[3] = {px[tr[0]], px[tr[1]], px[tr[2]]}, y[3] = {py[tr[0]], py[tr[1]], py[tr[2]]},
                 z[3] = {pz[tr[0]], pz[tr[1]], pz[tr[2]]};
    const double area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
    if (std::abs(area) < 1e-12) continue;
    const double lx = std::min({x[0], x[1], x[2]}), hx = std::max({x[0], x[1], x[2]}), ly = std::min({y[0], y[1], y[2]}),
                 hy = std::max({y[0], y[1], y[2]});
    if (!weights && hx - lx < 1 && hy - ly < 1) {
      // The views searched only ask which surface is in front: a triangle smaller than a
      // pixel counts as its centroid's sample (dense meshes cost a write per triangle).
      const int xx = int(std::floor((x[0] + x[1] + x[2]) / 3)), yy = int(std::floor((y[0] + y[1] + y[2]) / 3));
      if (xx < 0 || yy < 0 || xx >= r.w || yy >= r.h) continue;
      const float d = float((z[0] + z[1] + z[2]) / 3);
      const std::size_t i = std::size_t(yy) * r.w + xx;
      if (d > r.z[i]) {
        r.z[i] = d;
        r.tri[i] = std::int32_t(t);
      }
      continue;
    }
    const int x0 = std::max(0, int(std::floor(lx))), x1 = std::min(r.w - 1, int(std::ceil(hx))),
              y0 = std::max(0, int(std::floor(ly))), y1 = std::min(r.h - 1, int(std::ceil(hy)));
    const double inv = 1 / area;
    // The barycentric weights are linear along a row: w = a + b * cx. Each row's span of
    // pixel centres inside the triangle is solved for first, so a long thin triangle costs
    // its pixels, not its bounding box.
    const double b0 = -(y[2] - y[1]) * inv, b1 = -(y[0] - y[2]) * inv;
    for (int yy = y0; yy <= y1; ++yy) {
      const double cy = yy + 0.5;
      const double a0 = (x[1] * y[2] - x[2] * y[1] - cy * (x[1] - x[2])) * inv;
      const double a1 = (x[2] * y[0] - x[0] * y[2] - cy * (x[2] - x[0])) * inv;
      // w2 = 1 - w0 - w1 = (1 - a0 - a1) + (-b0 - b1) * cx.
      double lo = x0 + 0.5, hi = x1 + 0.5;
      bool empty = false;
      for (const auto& [a, b] : {std::pair{a0, b0}, std::pair{a1, b1}, std::pair{1 - a0 - a1, -b0 - b1}}) {
        if (b > 1e-300) lo = std::max(lo, -a / b);
        else if (b < -1e-300) hi = std::min(hi, -a / b);
        else if (a < 0) empty = true;
      }
      if (empty || lo > hi) continue;
      const int xs = std::max(x0, int(std::floor(lo - 0.5)) - 1), xe = std::min(x1, int(std::ceil(hi - 0.5)) + 1);
      for (int xx = xs; xx <= xe; ++xx) {
        const double cx = xx + 0.5;
        const double w0 = a0 + b0 * cx;
        const double w1 = a1 + b1 * cx;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float d = float(w0 * z[0] + w1 * z[1] + w2 * z[2]);
        const std::size_t i = std::size_t(yy) * r.w + xx;
        if (d <= r.z[i]) continue;
        r.z[i] = d;
        r.tri[i] = std::int32_t(t);
        if (weights) {
          r.b0[i] = float(w0);
          r.b1[i] = float(w1);
        }
      }
    }
  }
  return r;
}

void fit_projection(const Mesh& mesh, Camera& cam, double margin) {
  double lx = 1e300, hx = -1e300, ly = 1e300, hy = -1e300;
  for (const Vec3& p : mesh.vertices) {
    const V3 d = v3(p) - cam.centre;
    const double a = dot(d, cam.right), b = dot(d, cam.up);
    lx = std::min(lx, a);
    hx = std::max(hx, a);
    ly = std::min(ly, b);
    hy = std::max(hy, b);
  }
  if (!(hx >= lx) || !(hy >= ly)) return;
  cam.centre = cam.centre + (0.5 * (lx + hx)) * cam.right + (0.5 * (ly + hy)) * cam.up;
  const double s = std::min(cam.w, cam.h);
  const double half = std::max(0.5 * (hx - lx) * s / cam.w, 0.5 * (hy - ly) * s / cam.h);
  if (half > 0) cam.half = margin * half;
}

double bounding_radius(const Mesh& mesh, V3 centre) {
  double reach = 0;
  for (const Vec3& p : mesh.vertices) reach = std::max(reach, norm(v3(p) - centre));
  return reach > 0 ? reach : 1;
}

std::vector<V3> sphere_directions(int n) {
  std::vector<V3> d;
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(std::max(0.0, 1 - z * z)), a = golden * i;
    d.push_back({r * std::cos(a), r * std::sin(a), z});
  }
  return d;
}

std::vector<float> triangle_weights(const Mesh& mesh, std::span<const float> values) {
  const auto [lo, hi] = value_range(values);
  std::vector<float> w(mesh.triangles.size(), 0.f);
  for (std::size_t t = 0; t < w.size(); ++t) {
    double s = 0;
    for (std::uint32_t i : mesh.triangles[t]) s += values[i];
    if (std::isnan(s)) continue;
    const double u = std::clamp(normalized(s / 3, lo, hi), 0.0, 1.0);
    w[t] = float(u * u);
  }
  return w;
}

Status check_geometry(const Mesh& mesh) {
  if (mesh.triangles.empty()) return Status(ErrorCode::invalid_argument, "render: the mesh has no triangles");
  for (const Triangle& t : mesh.triangles)
    for (std::uint32_t i : t)
      if (i >= mesh.vertices.size()) return Status(ErrorCode::invalid_argument, "render: a triangle refers to a missing vertex");
  return {};
}

Status check_size(const RenderOptions& o) {
  if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192)
    return Status(ErrorCode::invalid_argument, "image size must be 16..8192 pixels a side");
  return {};
}

Camera picture_camera(const Mesh& mesh, const RenderOptions& o, const View& view, int w, int h, double& reach) {
  const V3 centre = o.focus ? v3(*o.focus) : bbox_centre(mesh);
  reach = bounding_radius(mesh, centre);
  const double half = o.extent && *o.extent > 0 ? *o.extent : 1.05 * reach / std::max(1e-6, o.zoom);
  Camera cam = make_camera(view, centre, half, w, h);
  if (!o.extent && !o.focus && o.zoom == 1) fit_projection(mesh, cam, 1.04);
  return cam;
}

}  // namespace distinct::detail
