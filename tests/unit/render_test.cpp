// Seeing distinction: the cool-to-warm colour map and the coloured PLY / CSV export
// (engine/render/export.cpp).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "distinct/render.h"
#include "distinct/synth.h"
#include "scratch_dir.h"

using namespace distinct;

TEST_CASE("the cool-to-warm map runs from blue through grey to red") {
  auto eq = [](Rgb a, int r, int g, int b) { return a.r == r && a.g == g && a.b == b; };
  CHECK(eq(cool_warm(0.0), 59, 76, 192));
  CHECK(eq(cool_warm(0.5), 221, 221, 221));
  CHECK(eq(cool_warm(1.0), 180, 4, 38));
  CHECK(eq(cool_warm(-3.0), 59, 76, 192));  // clamped
  CHECK(eq(cool_warm(7.0), 180, 4, 38));
  CHECK(eq(cool_warm(std::nan("")), 150, 170, 150));
  // Blue dominates below the middle, red above it: "not distinctive" reads blue, "distinctive" red.
  for (int i = 0; i <= 100; ++i) {
    const Rgb c = cool_warm(i / 100.0);
    if (i < 50) CHECK(c.b > c.r);
    if (i > 50) CHECK(c.r > c.b);
  }
  CHECK(normalized(0.75, 0.5, 1.0) == doctest::Approx(0.5));
  CHECK(normalized(3.0, 1.0, 1.0) == 0.5);
}

TEST_CASE("coloured PLY and CSV exports hold the mesh, the colours and the values") {
  ScratchDir dir("distinct_render_test");
  const Mesh m = synth::torus(1.0, 0.3, 12, 6);
  std::vector<float> v(m.vertices.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = float(i) / float(v.size() - 1);
  v[3] = std::nanf("");
  const std::string ply = dir / "t.ply";
  REQUIRE(write_colored_ply(ply, m, v, 0.0, 1.0).ok());
  // Our own PLY reader reads the geometry back (extra vertex properties are skipped).
  const Mesh back = read_mesh(ply).value();
  CHECK(back.vertices == m.vertices);
  CHECK(back.triangles == m.triangles);
  // The binary body: x y z (float) r g b (uchar) value (float) per vertex.
  std::ifstream in(ply, std::ios::binary);
  std::string line, header;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  CHECK(header.find("property float distinction") != std::string::npos);
  CHECK(header.find("element vertex " + std::to_string(m.vertices.size())) != std::string::npos);
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    float xyz[3], value;
    std::uint8_t rgb[3];
    in.read(reinterpret_cast<char*>(xyz), sizeof xyz);
    in.read(reinterpret_cast<char*>(rgb), sizeof rgb);
    in.read(reinterpret_cast<char*>(&value), sizeof value);
    REQUIRE(in);
    const Rgb want = cool_warm(v[i]);
    CHECK(rgb[0] == want.r);
    CHECK(rgb[2] == want.b);
    if (i == 3) CHECK(std::isnan(value));
    else CHECK(value == v[i]);
  }
  // CSV: one row per vertex, NaN as an empty field.
  const std::string csv = dir / "t.csv";
  REQUIRE(write_vertex_csv(csv, m, v).ok());
  std::ifstream c(csv);
  std::getline(c, line);
  CHECK(line == "vertex,x,y,z,distinction");
  std::size_t rows = 0;
  while (std::getline(c, line)) {
    if (rows == 3) CHECK(line.back() == ',');
    ++rows;
  }
  CHECK(rows == m.vertices.size());
  // Errors: a wrong count, an unwritable place; nothing is left behind.
  CHECK(write_colored_ply(dir / "bad.ply", m, std::vector<float>(2), 0, 1).code() == ErrorCode::invalid_argument);
  const Status s = write_colored_ply(dir / "no/such/x.ply", m, v, 0, 1);
  CHECK(s.code() == ErrorCode::io_error);
  CHECK(s.message().find("x.ply") != std::string::npos);
  CHECK(!std::filesystem::exists(dir.path / "bad.ply"));
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path)) files += e.is_regular_file();
  CHECK(files == 2);  // t.ply, t.csv: no .part left over
}

TEST_CASE("the renderer draws the mesh in its colours, lit, with balls in front, and writes a PNG") {
  const Mesh m = synth::sphere(1.0, 48);
  std::vector<float> v(m.vertices.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = 0.5f * (m.vertices[i][2] + 1.0f);  // 0 at the bottom, 1 on top
  RenderOptions o;
  o.width = o.height = 64;
  o.view = View{0, 0};  // from +x, z up
  Image img = render_mesh(m, v, o).value();
  REQUIRE(img.rgb.size() == 64 * 64 * 3);
  auto at = [&](int x, int y) {
    const std::uint8_t* p = &img.rgb[(std::size_t(y) * 64 + x) * 3];
    return Rgb{p[0], p[1], p[2]};
  };
  const Rgb corner = at(0, 0), top = at(32, 8), bottom = at(32, 56);
  CHECK((corner.r == 255 && corner.g == 255 && corner.b == 255));  // background
  CHECK(top.r > top.b);        // distinctive on top: red
  CHECK(bottom.b > bottom.r);  // not at the bottom: blue
  // A ball in front of the sphere's centre, coloured by its value.
  o.balls.push_back({Vec3{1.2f, 0, 0}, 0.2, 1.0});
  const Image with_ball = render_mesh(m, v, o).value();
  const std::uint8_t* c = &with_ball.rgb[(std::size_t(32) * 64 + 32) * 3];
  CHECK(c[0] > 2 * c[2]);  // red ball where the sphere's middle (grey-ish) was
  // auto_view looks toward the high values: from above here.
  CHECK(auto_view(m, v).elevation == 50);  // clamped
  // Errors.
  RenderOptions bad = o;
  bad.width = 4;
  CHECK(render_mesh(m, v, bad).status().code() == ErrorCode::invalid_argument);
  CHECK(render_mesh(m, std::vector<float>(3), o).status().code() == ErrorCode::invalid_argument);
  // The PNG: signature and size in the IHDR chunk.
  ScratchDir dir("distinct_render_png");
  const std::string png = dir / "s.png";
  REQUIRE(write_png(png, img).ok());
  std::ifstream in(png, std::ios::binary);
  unsigned char head[24];
  in.read(reinterpret_cast<char*>(head), 24);
  REQUIRE(in);
  CHECK(std::memcmp(head, "\x89PNG\r\n\x1a\n", 8) == 0);
  CHECK(((head[16] << 24) | (head[17] << 16) | (head[18] << 8) | head[19]) == 64);
  CHECK(write_png(dir / "no/such/s.png", img).code() == ErrorCode::io_error);
  CHECK(!std::filesystem::exists(dir.path / "no"));
}

namespace {

// Pixels of a view that show one of `wanted` triangles (by the z-buffer).
std::size_t pixels_showing(const Mesh& m, const RenderOptions& o, std::size_t first, std::size_t last) {
  const std::vector<std::int32_t> tri = visible_triangles(m, o).value();
  std::size_t n = 0;
  for (std::int32_t t : tri) n += t >= std::int32_t(first) && t < std::int32_t(last);
  return n;
}

}  // namespace

TEST_CASE("auto_view sees a long thin mesh from the side, with its distinctive end in view") {
  // A hammer lying along x: a thin handle and a head at +x, the head's values high.
  const Mesh handle = synth::rotated(synth::cylinder(0.05, 3.0, 16), Vec3d{0, 1, 0}, std::numbers::pi / 2);
  const Mesh head = synth::translated(synth::box(0.3, 0.8, 0.3), Vec3d{1.6, 0, 0});
  const Mesh m = synth::merged({handle, head});
  std::vector<float> v(m.vertices.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = m.vertices[i][0] > 1.3f ? 1.0f : 0.2f;
  const View view = auto_view(m, v);
  const double az = view.azimuth * std::numbers::pi / 180, el = view.elevation * std::numbers::pi / 180;
  const double along_x = std::abs(std::cos(el) * std::cos(az));
  CHECK(along_x < 0.9);  // not end on (the old rule looked straight down the handle: 1.0)
  RenderOptions o;
  o.width = o.height = 64;
  o.view = view;
  const std::size_t head_first = handle.triangles.size(), all = m.triangles.size();
  CHECK(pixels_showing(m, o, head_first, all) > 40);     // the head is seen
  CHECK(pixels_showing(m, o, 0, head_first) > 20);       // and the handle beside it
  // The picture is filled: the mesh's projection spans most of the frame's width or height.
  const std::vector<std::int32_t> tri = visible_triangles(m, o).value();
  int lx = 64, hx = -1, ly = 64, hy = -1;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      if (tri[std::size_t(y) * 64 + x] >= 0) lx = std::min(lx, x), hx = std::max(hx, x), ly = std::min(ly, y), hy = std::max(hy, y);
  CHECK(std::max(hx - lx, hy - ly) >= 56);
}

TEST_CASE("region_view turns away from an occluder to a side where the region shows") {
  // A unit cube whose top face holds the region, under a wider plate floating above it: from
  // straight above (the region's normal) only the plate is seen.
  const Mesh body = synth::box(1, 1, 1);
  const Mesh plate = synth::translated(synth::box(1.6, 1.6, 0.05), Vec3d{0, 0, 1.0});
  const Mesh m = synth::merged({body, plate});
  std::vector<float> v(m.vertices.size(), 1.0f);  // the plate as "distinctive" as the region: only distance tells
  for (std::size_t i = 0; i < body.vertices.size(); ++i) v[i] = body.vertices[i][2] > 0.4f ? 1.0f : 0.3f;
  std::size_t top_first = SIZE_MAX, top_last = 0;  // the body's top-face triangles
  for (std::size_t t = 0; t < body.triangles.size(); ++t) {
    bool top = true;
    for (std::uint32_t i : body.triangles[t]) top = top && body.vertices[i][2] > 0.49f;
    if (top) top_first = std::min(top_first, t), top_last = std::max(top_last, t + 1);
  }
  REQUIRE(top_last > top_first);
  const Vec3 centre{0, 0, 0.5f}, up{0, 0, 1};
  const double radius = 0.3;
  RenderOptions o;
  o.width = o.height = 64;
  o.focus = centre;
  o.extent = 1.1 * radius;
  o.view = view_from(up);
  CHECK(pixels_showing(m, o, top_first, top_last) == 0);  // occluded from the preferred side
  const View chosen = region_view(m, v, centre, radius, up);
  o.view = chosen;
  CHECK(pixels_showing(m, o, top_first, top_last) > 100);
  CHECK(chosen.elevation < 31);  // low enough to see under the plate
  // Unoccluded, the preferred direction is kept.
  const View free_view = region_view(body, std::vector<float>(v.begin(), v.begin() + std::ptrdiff_t(body.vertices.size())),
                                     centre, radius, up);
  CHECK(free_view.elevation > 80);
}

TEST_CASE("a colour bar is drawn below the picture with its range, and bad ranges are refused") {
  Image img;
  img.width = 200;
  img.height = 100;
  img.rgb.assign(200 * 100 * 3, 255);
  REQUIRE(add_colour_bar(img, 0.4, 0.9, "shared").ok());
  CHECK(img.height > 100);
  CHECK(img.rgb.size() == std::size_t(img.width) * img.height * 3);
  // The bar's left end is the map's blue, its right end its red (a row inside the bar).
  int bar_row = -1;
  for (int y = 100; y < img.height && bar_row < 0; ++y) {
    const std::uint8_t* p = &img.rgb[(std::size_t(y) * 200 + 100) * 3];
    if (!(p[0] == 255 && p[1] == 255 && p[2] == 255) && !(p[0] == 80 && p[1] == 80)) bar_row = y;
  }
  REQUIRE(bar_row > 0);
  const std::uint8_t* left = &img.rgb[(std::size_t(bar_row) * 200 + 15) * 3];
  const std::uint8_t* right = &img.rgb[(std::size_t(bar_row) * 200 + 183) * 3];
  CHECK(left[2] > left[0]);
  CHECK(right[0] > right[2]);
  // Numbers below it: some dark pixels under the bar.
  std::size_t dark = 0;
  for (std::size_t i = std::size_t(bar_row + 8) * 200 * 3; i < img.rgb.size(); i += 3) dark += img.rgb[i] < 60;
  CHECK(dark > 20);
  Image copy = img;
  CHECK(add_colour_bar(copy, 0.9, 0.4, "").code() == ErrorCode::invalid_argument);
  CHECK(add_colour_bar(copy, std::nan(""), 1, "").code() == ErrorCode::invalid_argument);
  Image tiny;
  CHECK(add_colour_bar(tiny, 0, 1, "").code() == ErrorCode::invalid_argument);
}
