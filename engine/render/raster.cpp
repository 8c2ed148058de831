// A small CPU renderer for distinction pictures (paper Figs. 1, 4-10): orthographic camera,
// z-buffered triangle rasterization with barycentric interpolation of per-vertex values,
// two-sided Lambert shading, 2x2 supersampling, balls for selected regions (Fig. 10). No
// display, no GPU: a z-buffer is all these pictures need (no shadows, reflections or
// transparency), so it is ~200 lines of our own instead of a ray tracer or OpenGL stack
// (docs/pictures.md "Seeing distinction" says why). PNG output by libpng's simplified API.
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numbers>

#include "distinct/render.h"
#include "util/atomic_file.h"
#include "util/vec3d.h"

namespace distinct {
namespace {

using detail::cross;
using detail::dot;
using detail::norm;
using detail::unit;
using detail::V3;

V3 v3(const Vec3& p) { return {p[0], p[1], p[2]}; }

V3 bbox_centre(const Mesh& m) {
  V3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const Vec3& p : m.vertices) {
    lo = {std::min(lo.x, double(p[0])), std::min(lo.y, double(p[1])), std::min(lo.z, double(p[2]))};
    hi = {std::max(hi.x, double(p[0])), std::max(hi.y, double(p[1])), std::max(hi.z, double(p[2]))};
  }
  return 0.5 * (lo + hi);
}

struct Camera {
  V3 centre, right, up, toward;  // toward: from the centre to the camera
  double half = 1;               // world half-extent of the shorter image side
  int w = 0, h = 0;
  double sx(V3 p) const { return 0.5 * w + dot(p - centre, right) / half * 0.5 * std::min(w, h); }
  double sy(V3 p) const { return 0.5 * h - dot(p - centre, up) / half * 0.5 * std::min(w, h); }
  double depth(V3 p) const { return dot(p - centre, toward); }
  double pixels_per_unit() const { return 0.5 * std::min(w, h) / half; }
};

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

}  // namespace

View auto_view(const Mesh& mesh, std::span<const float> values) {
  View fallback;
  if (values.size() != mesh.vertices.size() || mesh.triangles.empty()) return fallback;
  std::vector<std::pair<double, std::size_t>> tv;  // (mean vertex value, triangle)
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    double s = 0;
    for (std::uint32_t i : mesh.triangles[t]) s += values[i];
    if (!std::isnan(s)) tv.emplace_back(s / 3, t);
  }
  if (tv.empty()) return fallback;
  std::sort(tv.begin(), tv.end(), [](auto& a, auto& b) { return a.first > b.first; });
  V3 top{}, all{};
  double top_area = 0, all_area = 0;
  const std::size_t cut = std::max<std::size_t>(1, tv.size() / 10);
  for (std::size_t k = 0; k < tv.size(); ++k) {
    const Triangle& t = mesh.triangles[tv[k].second];
    const V3 a = v3(mesh.vertices[t[0]]), b = v3(mesh.vertices[t[1]]), c = v3(mesh.vertices[t[2]]);
    const double area = 0.5 * norm(cross(b - a, c - a));
    const V3 mid = (1.0 / 3) * (a + b + c);
    all = all + area * mid;
    all_area += area;
    if (k < cut) {
      top = top + area * mid;
      top_area += area;
    }
  }
  if (!(top_area > 0) || !(all_area > 0)) return fallback;
  const V3 d = (1 / top_area) * top - (1 / all_area) * all;
  double size = 0;
  const V3 centre = (1 / all_area) * all;
  for (const Vec3& p : mesh.vertices) size = std::max(size, norm(v3(p) - centre));
  if (norm(d) < 0.01 * size) return fallback;
  const V3 u = unit(d);
  View v;
  // Straight above or below shows the region but flattens the rest: elevation is kept to
  // -40..50 degrees, and a vertical offset keeps the default azimuth.
  const double horizontal = std::hypot(u.x, u.y);
  v.azimuth = horizontal > 0.2 ? std::atan2(u.y, u.x) * 180 / std::numbers::pi : fallback.azimuth;
  v.elevation = std::clamp(std::asin(std::clamp(u.z, -1.0, 1.0)) * 180 / std::numbers::pi, -40.0, 50.0);
  return v;
}

View view_from(const Vec3& direction) {
  const V3 u = unit(v3(direction));
  View v;
  v.azimuth = std::atan2(u.y, u.x) * 180 / std::numbers::pi;
  v.elevation = std::asin(std::clamp(u.z, -1.0, 1.0)) * 180 / std::numbers::pi;
  return v;
}

Result<Image> render_mesh(const Mesh& mesh, std::span<const float> values, const RenderOptions& o) {
  if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192)
    return Status(ErrorCode::invalid_argument, "image size must be 16..8192 pixels a side");
  if (values.size() != mesh.vertices.size())
    return Status(ErrorCode::invalid_argument, "render: " + std::to_string(values.size()) + " values for " +
                                                   std::to_string(mesh.vertices.size()) + " vertices");
  if (mesh.triangles.empty()) return Status(ErrorCode::invalid_argument, "render: the mesh has no triangles");
  for (const Triangle& t : mesh.triangles)
    for (std::uint32_t i : t)
      if (i >= mesh.vertices.size()) return Status(ErrorCode::invalid_argument, "render: a triangle refers to a missing vertex");
  const int S = 2, W = o.width * S, H = o.height * S;
  const V3 centre = o.focus ? v3(*o.focus) : bbox_centre(mesh);
  double reach = 0;
  for (const Vec3& p : mesh.vertices) reach = std::max(reach, norm(v3(p) - centre));
  if (!(reach > 0)) reach = 1;
  const View view = o.view ? *o.view : auto_view(mesh, values);
  const double half = o.extent && *o.extent > 0 ? *o.extent : 1.05 * reach / std::max(1e-6, o.zoom);
  const Camera cam = make_camera(view, centre, half, W, H);
  // Light from beside the camera (up and to the left of it), both faces lit.
  const V3 light = unit(cam.toward + 0.45 * cam.up + (-0.35) * cam.right);
  std::vector<float> zbuf(std::size_t(W) * H, -std::numeric_limits<float>::infinity());
  std::vector<Rgb> px(std::size_t(W) * H, o.background);
  const Rgb none{170, 170, 170};
  for (const Triangle& t : mesh.triangles) {
    const V3 p[3] = {v3(mesh.vertices[t[0]]), v3(mesh.vertices[t[1]]), v3(mesh.vertices[t[2]])};
    const V3 n = cross(p[1] - p[0], p[2] - p[0]);
    const double nn = norm(n);
    if (!(nn > 0)) continue;
    const double lit = 0.28 + 0.72 * std::abs(dot((1 / nn) * n, light));
    double x[3], y[3], z[3];
    for (int k = 0; k < 3; ++k) {
      x[k] = cam.sx(p[k]);
      y[k] = cam.sy(p[k]);
      z[k] = cam.depth(p[k]);
    }
    const double area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, int(std::floor(std::min({x[0], x[1], x[2]})))),
              x1 = std::min(W - 1, int(std::ceil(std::max({x[0], x[1], x[2]})))),
              y0 = std::max(0, int(std::floor(std::min({y[0], y[1], y[2]})))),
              y1 = std::min(H - 1, int(std::ceil(std::max({y[0], y[1], y[2]}))));
    const float val[3] = {values[t[0]], values[t[1]], values[t[2]]};
    for (int yy = y0; yy <= y1; ++yy)
      for (int xx = x0; xx <= x1; ++xx) {
        const double cx = xx + 0.5, cy = yy + 0.5;
        const double w0 = ((x[1] - cx) * (y[2] - cy) - (x[2] - cx) * (y[1] - cy)) / area;
        const double w1 = ((x[2] - cx) * (y[0] - cy) - (x[0] - cx) * (y[2] - cy)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float d = float(w0 * z[0] + w1 * z[1] + w2 * z[2]);
        float& zb = zbuf[std::size_t(yy) * W + xx];
        if (d <= zb) continue;
        zb = d;
        const double v = w0 * val[0] + w1 * val[1] + w2 * val[2];
        px[std::size_t(yy) * W + xx] = shade(std::isnan(v) ? none : cool_warm(normalized(v, o.lo, o.hi)), lit);
      }
  }
  // Balls: exact spheres under the orthographic camera.
  const double ppu = cam.pixels_per_unit();
  for (const Ball& b : o.balls) {
    const V3 c = v3(b.centre);
    const double bx = cam.sx(c), by = cam.sy(c), bz = cam.depth(c), r = b.radius * ppu;
    if (!(r > 0)) continue;
    const Rgb base = cool_warm(normalized(b.value, o.lo, o.hi));
    for (int yy = std::max(0, int(by - r)); yy <= std::min(H - 1, int(by + r) + 1); ++yy)
      for (int xx = std::max(0, int(bx - r)); xx <= std::min(W - 1, int(bx + r) + 1); ++xx) {
        const double dx = (xx + 0.5 - bx) / r, dy = -(yy + 0.5 - by) / r, q = 1 - dx * dx - dy * dy;
        if (q < 0) continue;
        const double dz = std::sqrt(q);
        const float d = float(bz + dz * b.radius);
        float& zb = zbuf[std::size_t(yy) * W + xx];
        if (d <= zb) continue;
        zb = d;
        const V3 normal = dx * cam.right + dy * cam.up + dz * cam.toward;
        px[std::size_t(yy) * W + xx] = shade(base, 0.3 + 0.7 * std::max(0.0, dot(normal, light)));
      }
  }
  Image img;
  img.width = o.width;
  img.height = o.height;
  img.rgb.resize(std::size_t(o.width) * o.height * 3);
  for (int yy = 0; yy < o.height; ++yy)
    for (int xx = 0; xx < o.width; ++xx) {
      int acc[3] = {0, 0, 0};
      for (int a = 0; a < S; ++a)
        for (int b = 0; b < S; ++b) {
          const Rgb& c = px[std::size_t(yy * S + a) * W + xx * S + b];
          acc[0] += c.r;
          acc[1] += c.g;
          acc[2] += c.b;
        }
      for (int k = 0; k < 3; ++k) img.rgb[(std::size_t(yy) * o.width + xx) * 3 + k] = std::uint8_t(acc[k] / (S * S));
    }
  return img;
}

Status write_png(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != std::size_t(image.width) * image.height * 3)
    return Status(ErrorCode::invalid_argument, path + ": not an RGB image");
  const std::string tmp = detail::part_path(path);
  png_image p;
  std::memset(&p, 0, sizeof p);
  p.version = PNG_IMAGE_VERSION;
  p.width = png_uint_32(image.width);
  p.height = png_uint_32(image.height);
  p.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&p, tmp.c_str(), 0, image.rgb.data(), 0, nullptr)) {
    const std::string why = p.message;
    png_image_free(&p);
    std::remove(tmp.c_str());
    return Status(ErrorCode::io_error, path + ": cannot write: " + why);
  }
  return detail::commit_part(path);
}

}  // namespace distinct
