// Seeing distinction: the cool-to-warm colour map and the coloured PLY / CSV export
// (engine/render/export.cpp).
#include <doctest/doctest.h>

#include <cmath>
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
