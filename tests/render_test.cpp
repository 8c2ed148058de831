// Seeing distinction: the cool-to-warm colour map and the coloured PLY / CSV export
// (engine/render/export.cpp).
#include <doctest/doctest.h>

#include <cmath>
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
