// Distinction pictures (paper Figs. 1, 4-10): a mesh drawn with per-vertex values through the
// colour map, smooth two-sided shading, a soft outline, supersampling and region balls; the
// colour bar; PNG output by libpng's simplified API.
#include <png.h>

#include <cstdio>
#include <cstring>
#include <filesystem>

#include "util/atomic_file.h"
#include "render/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace distinct {

using namespace detail;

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
