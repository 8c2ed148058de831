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

// Samples per pixel a side: 3 x 3 for small pictures (icons, thumbnails), where a pixel is a
// large share of a part; 2 x 2 above 320 pixels, where it is not and the cost would double.
int supersample(int w, int h) { return std::max(w, h) <= 320 ? 3 : 2; }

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

namespace {

// Where a triangle lands in an image, with the depth test shared by the views searched and
// the pictures drawn: per pixel the nearest triangle and its barycentric weights.
struct Raster {
  int w = 0, h = 0;
  std::vector<float> z;             // toward the camera is larger; -inf: nothing
  std::vector<std::int32_t> tri;    // triangle index, -1 background, -2 a ball
  std::vector<float> b0, b1;        // barycentric weights of the triangle's first two corners
};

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

// The half-extent that fits the mesh's projection in the view, and the centre of that
// projection: the picture is filled whatever the mesh's shape.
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

// Unit directions spread evenly over the sphere (a Fibonacci lattice).
std::vector<V3> sphere_directions(int n) {
  std::vector<V3> d;
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(std::max(0.0, 1 - z * z)), a = golden * i;
    d.push_back({r * std::cos(a), r * std::sin(a), z});
  }
  return d;
}

// Per triangle, how much a visible pixel of it is worth: the square of its mean value on the
// mesh's own range (so the most distinctive part counts most); 0 for NaN.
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

constexpr int kSearchSize = 48;

// What every entry point checks of its mesh: triangles, each naming existing vertices.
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

// The camera of a picture of w x h samples, framed as render_mesh documents: around `focus`
// with `extent` (icons), or the bounding sphere narrowed by `zoom`, or, with none of them,
// fitted to the mesh's projection. `reach` is the bounding radius about the frame's centre.
Camera picture_camera(const Mesh& mesh, const RenderOptions& o, const View& view, int w, int h, double& reach) {
  const V3 centre = o.focus ? v3(*o.focus) : bbox_centre(mesh);
  reach = bounding_radius(mesh, centre);
  const double half = o.extent && *o.extent > 0 ? *o.extent : 1.05 * reach / std::max(1e-6, o.zoom);
  Camera cam = make_camera(view, centre, half, w, h);
  if (!o.extent && !o.focus && o.zoom == 1) fit_projection(mesh, cam, 1.04);
  return cam;
}  // pixels a side of the images the view searches render

}  // namespace

View auto_view(const Mesh& mesh, std::span<const float> values) {
  View fallback;
  if (values.size() != mesh.vertices.size() || !check_geometry(mesh).ok()) return fallback;
  const std::vector<float> weight = triangle_weights(mesh, values);
  const V3 centre = bbox_centre(mesh);
  const double reach = bounding_radius(mesh, centre);
  View best = fallback;
  double best_score = -1;
  for (double el : {-25.0, 15.0, 50.0})
    for (double az = 0; az < 360; az += 45) {
      const View v{az, el};
      // Framed by the bounding sphere, so that the mesh's own extent counts: a view down a
      // hammer's handle covers a few pixels, one from the side most of the frame.
      const Camera cam = make_camera(v, centre, 1.05 * reach, kSearchSize, kSearchSize);
      const Raster r = rasterize(mesh, cam, false);
      double shown = 0, covered = 0;
      for (std::int32_t t : r.tri)
        if (t >= 0) {
          shown += weight[std::size_t(t)];
          covered += 1;
        }
      // The distinctive part seen, plus the mesh's fill; a view from above wins a tie.
      const double score = (shown + 0.25 * covered) * (el > 0 ? 1.03 : 1.0);
      if (score > best_score + 1e-9) {
        best_score = score;
        best = v;
      }
    }
  return best;
}

View region_view(const Mesh& mesh, std::span<const float> values, const Vec3& centre, double radius,
                 const Vec3& preferred) {
  const V3 pref = unit(v3(preferred));
  View best = view_from(preferred);
  if (values.size() != mesh.vertices.size() || !check_geometry(mesh).ok() || !(radius > 0)) return best;
  const auto [lo, hi] = value_range(values);
  // Only the region's own surface counts, pixel by pixel: a visible point farther than 1.5
  // radii from its centre (an occluder in front, the far side of the mesh) is worth nothing;
  // a nearer one a quarter plus the square of its value on the mesh's range.
  const V3 c = v3(centre);
  const double reach2 = 2.25 * radius * radius;
  double best_score = -1;
  std::vector<V3> candidates = sphere_directions(40);
  candidates.insert(candidates.begin(), pref);
  for (std::size_t c_index = 0; c_index < candidates.size(); ++c_index) {
    const V3& d = candidates[c_index];
    const double along = dot(d, pref);
    if (along < -0.2) continue;  // the half of the sphere the preferred direction faces
    const View v = view_from(Vec3{float(d.x), float(d.y), float(d.z)});
    const Camera cam = make_camera(v, c, 1.1 * radius, kSearchSize, kSearchSize);
    const Raster r = rasterize(mesh, cam, true);
    double shown = 0;
    for (std::size_t i = 0; i < r.tri.size(); ++i) {
      if (r.tri[i] < 0) continue;
      const Triangle& t = mesh.triangles[std::size_t(r.tri[i])];
      const double w[3] = {r.b0[i], r.b1[i], 1.0 - r.b0[i] - r.b1[i]};
      V3 p{};
      double value = 0;
      for (int k = 0; k < 3; ++k) {
        p = p + w[k] * v3(mesh.vertices[t[k]]);
        value += w[k] * values[t[k]];
      }
      if (dot(p - c, p - c) > reach2) continue;
      const double u = std::isnan(value) ? 0.0 : std::clamp(normalized(value, lo, hi), 0.0, 1.0);
      shown += 0.25 + u * u;
    }
    // Turning away costs up to 20%, and the preferred direction (the first) is kept unless
    // another shows at least 10% more: a clear view is not traded for a marginal one.
    const double score = shown * (0.8 + 0.2 * along) * (c_index == 0 ? 1.1 : 1.0);
    if (score > best_score + 1e-9) {
      best_score = score;
      best = v;
    }
  }
  return best;
}

Result<std::vector<std::int32_t>> visible_triangles(const Mesh& mesh, const RenderOptions& o) {
  if (Status s = check_size(o); !s.ok()) return s;
  if (Status s = check_geometry(mesh); !s.ok()) return s;
  double reach = 0;
  return rasterize(mesh, picture_camera(mesh, o, o.view ? *o.view : View{}, o.width, o.height, reach), false).tri;
}

View view_from(const Vec3& direction) {
  const V3 u = unit(v3(direction));
  View v;
  v.azimuth = std::atan2(u.y, u.x) * 180 / std::numbers::pi;
  v.elevation = std::asin(std::clamp(u.z, -1.0, 1.0)) * 180 / std::numbers::pi;
  return v;
}

Result<Image> render_mesh(const Mesh& mesh, std::span<const float> values, const RenderOptions& o) {
  if (Status s = check_size(o); !s.ok()) return s;
  if (values.size() != mesh.vertices.size())
    return Status(ErrorCode::invalid_argument, "render: " + std::to_string(values.size()) + " values for " +
                                                   std::to_string(mesh.vertices.size()) + " vertices");
  if (Status s = check_geometry(mesh); !s.ok()) return s;
  const int S = supersample(o.width, o.height), W = o.width * S, H = o.height * S;
  double reach = 0;
  const Camera cam = picture_camera(mesh, o, o.view ? *o.view : auto_view(mesh, values), W, H, reach);
  // Light from beside the camera (up and to the left of it), both faces lit.
  const V3 light = unit(cam.toward + 0.45 * cam.up + (-0.35) * cam.right);

  // Smooth shading: per-vertex normals (area-weighted face normals); a corner whose face
  // turns more than ~70 degrees from its vertex's normal (a crease, or a polygon soup's
  // flipped face) keeps the face's own normal, so edges stay sharp and soups do not go dark.
  std::vector<V3> face(mesh.triangles.size()), vnormal(mesh.vertices.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Triangle& tr = mesh.triangles[t];
    const V3 a = v3(mesh.vertices[tr[0]]), b = v3(mesh.vertices[tr[1]]), c = v3(mesh.vertices[tr[2]]);
    face[t] = cross(b - a, c - a);
    for (std::uint32_t i : tr) vnormal[i] = vnormal[i] + face[t];
  }
  for (V3& n : vnormal) n = unit(n);
  for (V3& n : face) n = unit(n);

  Raster r = rasterize(mesh, cam, true);
  std::vector<Rgb> px(std::size_t(W) * H, o.background);
  // Balls: exact spheres under the orthographic camera, in the same depth buffer.
  const double ppu = cam.pixels_per_unit();
  for (const Ball& b : o.balls) {
    const V3 c = v3(b.centre);
    const double bx = cam.sx(c), by = cam.sy(c), bz = cam.depth(c), rad = b.radius * ppu;
    if (!(rad > 0)) continue;
    const Rgb base = cool_warm(normalized(b.value, o.lo, o.hi));
    for (int yy = std::max(0, int(by - rad)); yy <= std::min(H - 1, int(by + rad) + 1); ++yy)
      for (int xx = std::max(0, int(bx - rad)); xx <= std::min(W - 1, int(bx + rad) + 1); ++xx) {
        const double dx = (xx + 0.5 - bx) / rad, dy = -(yy + 0.5 - by) / rad, q = 1 - dx * dx - dy * dy;
        if (q < 0) continue;
        const double dz = std::sqrt(q);
        const float d = float(bz + dz * b.radius);
        const std::size_t i = std::size_t(yy) * W + xx;
        if (d <= r.z[i]) continue;
        r.z[i] = d;
        r.tri[i] = -2;
        const V3 normal = dx * cam.right + dy * cam.up + dz * cam.toward;
        px[i] = shade(base, 0.3 + 0.7 * std::max(0.0, dot(normal, light)));
      }
  }
  const Rgb none{170, 170, 170};
  const V3 half_vector = unit(light + cam.toward);
  // The colour map sampled once (1024 steps: finer than 8-bit colour can show).
  constexpr int kSteps = 1024;
  std::array<Rgb, kSteps + 1> lut;
  for (int k = 0; k <= kSteps; ++k) lut[std::size_t(k)] = cool_warm(double(k) / kSteps);
  const double scale_lo = o.lo, scale_inv = o.hi > o.lo ? 1 / (o.hi - o.lo) : 0.0;
  const float jump = float(0.04 * reach);
  for (std::size_t i = 0; i < px.size(); ++i) {
    const std::int32_t t = r.tri[i];
    if (t < 0) continue;
    const Triangle& tr = mesh.triangles[std::size_t(t)];
    const double w[3] = {r.b0[i], r.b1[i], 1.0 - r.b0[i] - r.b1[i]};
    const V3 fn = face[std::size_t(t)];
    V3 n{};
    double v = 0;
    for (int k = 0; k < 3; ++k) {
      const V3 vn = vnormal[tr[k]];
      n = n + w[k] * (dot(vn, fn) > 0.35 ? vn : fn);
      v += w[k] * values[tr[k]];
    }
    n = unit(n);
    if (dot(n, cam.toward) < 0) n = -1.0 * n;  // two-sided
    const double diffuse = std::max(0.0, dot(n, light));
    // A half-vector highlight, weak, so that curvature reads without washing out the colour.
    double spec = std::max(0.0, dot(n, half_vector));  // ^40 by squaring: x^32 * x^8
    const double s2 = spec * spec, s4 = s2 * s2, s8 = s4 * s4, s16 = s8 * s8;
    spec = s16 * s16 * s8;
    Rgb base = none;
    if (!std::isnan(v)) {
      const double u = scale_inv > 0 ? std::clamp((v - scale_lo) * scale_inv, 0.0, 1.0) : 0.5;
      base = lut[std::size_t(std::lround(u * kSteps))];
    }
    // A soft outline: where the depth jumps (the silhouette and folds) the sample is darker,
    // so the shape reads against white and against itself.
    const int xx = int(i % std::size_t(W)), yy = int(i / std::size_t(W));
    bool edge = false;
    if (xx == 0 || yy == 0 || xx == W - 1 || yy == H - 1) {
      edge = true;
    } else {
      for (std::size_t j : {i - 1, i + 1, i - std::size_t(W), i + std::size_t(W)})
        if (r.tri[j] == -1 || r.z[j] - r.z[i] > jump) edge = true;
    }
    const double lit = (0.32 + 0.68 * diffuse) * (edge ? 0.55 : 1.0), gloss = edge ? 0 : 60 * spec;
    const auto f = [&](std::uint8_t x) { return std::uint8_t(std::min(255.0, x * lit + gloss + 0.5)); };
    px[i] = {f(base.r), f(base.g), f(base.b)};
  }
  const std::vector<Rgb>& out = px;
  Image img;
  img.width = o.width;
  img.height = o.height;
  img.rgb.resize(std::size_t(o.width) * o.height * 3);
  for (int yy = 0; yy < o.height; ++yy)
    for (int xx = 0; xx < o.width; ++xx) {
      int acc[3] = {0, 0, 0};
      for (int a = 0; a < S; ++a)
        for (int b = 0; b < S; ++b) {
          const Rgb& c = out[std::size_t(yy * S + a) * W + xx * S + b];
          acc[0] += c.r;
          acc[1] += c.g;
          acc[2] += c.b;
        }
      for (int k = 0; k < 3; ++k)
        img.rgb[(std::size_t(yy) * o.width + xx) * 3 + k] = std::uint8_t((acc[k] + S * S / 2) / (S * S));
    }
  return img;
}

Status add_colour_bar(Image& image, double lo, double hi, const std::string& caption) {
  if (image.width < 16 || image.rgb.size() != std::size_t(image.width) * image.height * 3)
    return Status(ErrorCode::invalid_argument, "colour bar: not an RGB image");
  if (!(hi >= lo) || !std::isfinite(lo) || !std::isfinite(hi))
    return Status(ErrorCode::invalid_argument, "colour bar: the range must be finite, low <= high");
  // Font pixels 2 x 2 from 200 pixels wide, 1 x 1 below; the strip is the bar and a line of text.
  const int scale = image.width >= 200 ? 2 : 1, text_h = 5 * scale, pad = 2 * scale + 1;
  const int bar_h = std::max(6, image.width / 40), strip = pad + bar_h + pad + text_h + pad;
  const int margin = std::max(4, image.width / 16), x0 = margin, x1 = image.width - margin;
  const int old_h = image.height;
  image.height += strip;
  image.rgb.resize(std::size_t(image.width) * image.height * 3, 255);
  auto put = [&](int x, int y, Rgb c) {
    std::uint8_t* p = &image.rgb[(std::size_t(y) * image.width + x) * 3];
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
  };
  for (int y = old_h + pad; y < old_h + pad + bar_h; ++y)
    for (int x = x0; x < x1; ++x) put(x, y, cool_warm(double(x - x0) / std::max(1, x1 - x0 - 1)));
  for (int x = x0 - 1; x <= x1; ++x) {
    put(x, old_h + pad - 1, Rgb{80, 80, 80});
    put(x, old_h + pad + bar_h, Rgb{80, 80, 80});
  }
  for (int y = old_h + pad - 1; y <= old_h + pad + bar_h; ++y) {
    put(x0 - 1, y, Rgb{80, 80, 80});
    put(x1, y, Rgb{80, 80, 80});
  }
  char a[32], b[32];
  std::snprintf(a, sizeof a, "%.2f", lo);
  std::snprintf(b, sizeof b, "%.2f", hi);
  const int ty = old_h + pad + bar_h + pad, cw = 4 * scale;
  draw_text(image, x0, ty, a, Rgb{0, 0, 0}, scale);
  draw_text(image, x1 - cw * int(std::strlen(b)) + scale, ty, b, Rgb{0, 0, 0}, scale);
  const int room = (x1 - x0) / cw - int(std::strlen(a)) - int(std::strlen(b)) - 2;
  if (room > 0 && !caption.empty()) {
    const std::string c = caption.substr(0, std::size_t(room));
    draw_text(image, (image.width - cw * int(c.size())) / 2, ty, c, Rgb{70, 70, 70}, scale);
  }
  return Status();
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
