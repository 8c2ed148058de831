// Mesh readers: every format and variant, and every kind of bad input the issue names,
// from fixtures written here. Bad input must give a parse error naming the file and place.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "distinct/mesh.h"
#include "distinct/synth.h"

using namespace distinct;

namespace {

const char* kCubeOff =
    "OFF\n"
    "# a unit cube\n"
    "8 6 12\n"
    "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n"
    "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";

Result<Mesh> parse(const std::string& text, const std::string& name, LoadReport* r = nullptr) {
  return parse_mesh(text, name, MeshFormat::unknown, r);
}

// Expects a parse error whose message contains every one of `parts`.
void expect_error(const Result<Mesh>& m, std::initializer_list<const char*> parts,
                  ErrorCode code = ErrorCode::parse_error) {
  REQUIRE_FALSE(m.ok());
  CHECK(m.status().code() == code);
  for (const char* p : parts) {
    INFO("message: " << m.status().message() << " should contain: " << std::string(p));
    CHECK(m.status().message().find(p) != std::string::npos);
  }
}

double total_area(const Mesh& m) {
  double a = 0;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) a += triangle_area(m, t);
  return a;
}

std::string ply_header(const char* format, std::size_t nv, std::size_t nf, const char* extra_vertex = "") {
  return std::string("ply\nformat ") + format + " 1.0\ncomment test\nelement vertex " + std::to_string(nv) +
         "\nproperty float x\nproperty float y\nproperty float z\n" + extra_vertex + "element face " +
         std::to_string(nf) + "\nproperty list uchar int vertex_indices\nend_header\n";
}

template <class T>
void put(std::string& s, T v, bool big) {
  char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  if (big) std::reverse(raw, raw + sizeof(T));
  s.append(raw, sizeof(T));
}

std::string binary_ply_cube(bool big) {
  std::string s = ply_header(big ? "binary_big_endian" : "binary_little_endian", 8, 6, "property uchar red\n");
  for (int i = 0; i < 8; ++i) {
    put<float>(s, float(i & 1), big);
    put<float>(s, float((i >> 1) & 1), big);
    put<float>(s, float((i >> 2) & 1), big);
    put<std::uint8_t>(s, 200, big);
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    put<std::uint8_t>(s, 4, big);
    for (int v : q) put<std::int32_t>(s, v, big);
  }
  return s;
}

}  // namespace

TEST_CASE("OFF: polygons are fan-triangulated, comments and blank lines skipped") {
  LoadReport r;
  Result<Mesh> m = parse(kCubeOff, "cube.off", &r);
  REQUIRE(m.ok());
  CHECK(m->vertices.size() == 8);
  CHECK(m->triangles.size() == 12);
  CHECK(r.format == MeshFormat::off);
  CHECK(r.faces_read == 6);
  CHECK(r.polygons_split == 6);
  CHECK(total_area(*m) == doctest::Approx(6.0));
}

TEST_CASE("OFF variants: NOFF, COFF, CNOFF, counts on the header line, CRLF, headerless") {
  const std::string tri = "3 0 1 2\n";
  CHECK(parse("NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n" + tri, "n.off").ok());
  CHECK(parse("COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2 1 0 0\n", "c.off").ok());
  CHECK(parse("CNOFF\n3 1 0\n0 0 0 0 0 1 1 0 0\n1 0 0 0 0 1 0 1 0\n0 1 0 0 0 1 0 0 1\n" + tri, "cn.off").ok());
  CHECK(parse("OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n" + tri, "same-line.off").ok());
  CHECK(parse("OFF\r\n3 1 0\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n", "crlf.off").ok());
  CHECK(parse("3 1 0\n0 0 0\n1 0 0\n0 1 0\n" + tri, "headerless.off").ok());
  expect_error(parse("OFF BINARY\n3 1 0\n", "b.off"), {"b.off", "binary"}, ErrorCode::not_supported);
  expect_error(parse("4OFF\n3 1 0\n", "4d.off"), {"4d.off"}, ErrorCode::not_supported);
}

TEST_CASE("format is detected by content, not only by extension") {
  LoadReport r;
  REQUIRE(parse(kCubeOff, "cube.obj", &r).ok());
  CHECK(r.format == MeshFormat::off);
  REQUIRE(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "tri.off", &r).ok());
  CHECK(r.format == MeshFormat::obj);
  REQUIRE(parse(binary_ply_cube(false), "cube.dat", &r).ok());
  CHECK(r.format == MeshFormat::ply);
  expect_error(parse("hello world\n", "notes.txt"), {"notes.txt", "not an OBJ, OFF or PLY"});
}

TEST_CASE("zero-area triangles are dropped and counted, not fatal") {
  LoadReport r;
  Result<Mesh> m = parse("OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n2 0 0\n3 0 1 2\n3 0 0 1\n3 0 1 3\n2 0 1\n", "d.off", &r);
  REQUIRE(m.ok());
  CHECK(m->triangles.size() == 1);
  CHECK(r.degenerate_dropped == 3);  // repeated corner, collinear, two-corner face
}

TEST_CASE("OFF bad input: clear errors with file name and line") {
  expect_error(parse("", "empty.off"), {"empty.off", "empty"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\n1 0 0\n", "trunc.off"), {"trunc.off", "ends after 2 of 3 vertices"});
  expect_error(parse("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "fewfaces.off"), {"ends after 1 of 2 faces"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n", "nan.off"), {"nan.off", "line 4", "'zero'"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", "nan.off"), {"line 4", "non-finite"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n", "inf.off"), {"line 4", "non-finite"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "range.off"), {"line 6", "index 3 out of range"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n", "neg.off"), {"'-2'"});
  expect_error(parse("OFF\n3 1 0\n0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "short.off"), {"fewer than 3 coordinates"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "face.off"), {"fewer than 3 indices"});
  expect_error(parse("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "nofaces.off"), {"nofaces.off", "no faces"});
  expect_error(parse("OFF\nx 1 0\n", "count.off"), {"count 'x'"});
  expect_error(parse("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n", "corners.off"), {"corners"});
}

TEST_CASE("counts that claim billions of elements are refused before allocating") {
  expect_error(parse("OFF\n3000000000 1 0\n0 0 0\n", "huge.off"), {"huge.off", "3000000000 vertices"});
  expect_error(parse("OFF\n3 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n", "huge.off"), {"4000000000 faces"});
  expect_error(parse(ply_header("ascii", 2000000000, 1) + "0 0 0\n", "huge.ply"), {"huge.ply", "2000000000"});
  std::string bin = ply_header("binary_little_endian", 3, 1);
  for (int i = 0; i < 9; ++i) put<float>(bin, float(i == 3 || i == 7), false);
  put<std::uint8_t>(bin, 255, false);  // claims 255 indices, file holds none
  expect_error(parse(bin, "list.ply"), {"list.ply", "byte offset"});
  ReadLimits small;
  small.max_vertices = 2;
  expect_error(parse_mesh(kCubeOff, "limit.off", MeshFormat::unknown, nullptr, small), {"limit.off"},
               ErrorCode::resource_limit);
}

TEST_CASE("PLY: ASCII with polygon faces and extra vertex properties") {
  std::string s = ply_header("ascii", 4, 2, "property float nx\nproperty uchar red\n");
  s += "0 0 0 1 9\n1 0 0 1 9\n1 1 0 1 9\n0 1 0 1 9\n4 0 1 2 3\n3 0 1 3\n";
  LoadReport r;
  Result<Mesh> m = parse(s, "quad.ply", &r);
  REQUIRE(m.ok());
  CHECK(m->triangles.size() == 3);
  CHECK(r.polygons_split == 1);
  CHECK(m->vertices[2] == Vec3{1, 1, 0});
}

TEST_CASE("PLY: binary little and big endian give the same cube") {
  Result<Mesh> le = parse(binary_ply_cube(false), "le.ply");
  Result<Mesh> be = parse(binary_ply_cube(true), "be.ply");
  REQUIRE(le.ok());
  REQUIRE(be.ok());
  CHECK(le->triangles.size() == 12);
  CHECK(le->vertices == be->vertices);
  CHECK(le->triangles == be->triangles);
  CHECK(total_area(*le) == doctest::Approx(6.0));
}

TEST_CASE("PLY: other elements are skipped, vertex_index accepted") {
  std::string s =
      "ply\nformat ascii 1.0\nelement camera 1\nproperty float f\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nelement face 1\nproperty list uint8 uint32 vertex_index\n"
      "element edge 1\nproperty int a\nproperty int b\nend_header\n7\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0 1\n";
  CHECK(parse(s, "cam.ply").ok());
}

TEST_CASE("PLY bad input") {
  expect_error(parse(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n", "t.ply"), {"t.ply", "claims 3 vertex"});
  expect_error(parse(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n", "t.ply"), {"t.ply", "ends after 0 of 1 face"});
  expect_error(parse(ply_header("ascii", 3, 1) + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", "t.ply"), {"line 12", "'x'"});
  expect_error(parse(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "t.ply"), {"index 7 out of range"});
  expect_error(parse(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 1.5\n", "t.ply"), {"'1.5'"});
  expect_error(parse(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 nan\n3 0 1 2\n", "t.ply"), {"non-finite"});
  expect_error(parse("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "h.ply"), {"end_header"});
  expect_error(parse("ply\nformat weird 1.0\nend_header\n", "h.ply"), {"unknown PLY format"});
  expect_error(parse("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                     "element face 1\nproperty list uchar int vertex_indices\nend_header\n",
                     "noz.ply"),
               {"lacks x, y or z"});
  std::string bin = binary_ply_cube(false);
  expect_error(parse(bin.substr(0, bin.size() - 7), "cut.ply"), {"cut.ply", "byte offset", "ends inside"});
  std::string nan_bin = ply_header("binary_little_endian", 3, 1);
  for (int i = 0; i < 9; ++i) put<float>(nan_bin, i == 4 ? NAN : float(i == 3 || i == 7), false);
  put<std::uint8_t>(nan_bin, 3, false);
  for (int v = 0; v < 3; ++v) put<std::int32_t>(nan_bin, v, false);
  expect_error(parse(nan_bin, "nan.ply"), {"nan.ply", "non-finite"});
}

TEST_CASE("OBJ: polygons, negative indices, v/vt/vn forms, groups") {
  LoadReport r;
  Result<Mesh> m = parse(
      "# cube-ish\nmtllib nothing.mtl\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
      "g a\nusemtl x\nf 1/1/1 2/1/1 3/1/1 4/1/1\ng b\nv 0 0 1\nf -5//1 -4//1 -1//1\n",
      "quad.obj", &r);
  REQUIRE(m.ok());
  CHECK(m->vertices.size() == 5);
  CHECK(m->triangles.size() == 3);
  CHECK(r.polygons_split == 1);
  CHECK(r.format == MeshFormat::obj);
}

TEST_CASE("OBJ bad input") {
  expect_error(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "r.obj"), {"r.obj", "line 4", "index 4 out of range"});
  expect_error(parse("v 0 0 0\nv 1 q 0\nv 0 1 0\nf 1 2 3\n", "q.obj"), {"line 2", "'q'"});
  expect_error(parse("v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n", "i.obj"), {"line 2", "non-finite"});
  expect_error(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "x.obj"), {"line 4", "'x'"});
  expect_error(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "z.obj"), {"index 0"});
  expect_error(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -9\n", "n.obj"), {"relative face index -9"});
  expect_error(parse("v 0 0 0\nv 1 0\n", "s.obj"), {"fewer than 3 coordinates"});
  expect_error(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "nf.obj"), {"nf.obj", "no faces"});
  expect_error(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n", "big.obj"), {"is not an integer"});
}

TEST_CASE("read_mesh: files on disk, missing files and directories") {
  const auto dir = std::filesystem::temp_directory_path() / "distinct_mesh_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "cube.off").string();
  { std::ofstream(path) << kCubeOff; }
  LoadReport r;
  Result<Mesh> m = read_mesh(path, &r);
  REQUIRE(m.ok());
  CHECK(m->triangles.size() == 12);
  expect_error(read_mesh((dir / "missing.off").string()), {"missing.off"}, ErrorCode::not_found);
  expect_error(read_mesh(dir.string()), {"directory"}, ErrorCode::invalid_argument);
  REQUIRE(write_off(*m, (dir / "copy.off").string()).ok());
  Result<Mesh> again = read_mesh((dir / "copy.off").string());
  REQUIRE(again.ok());
  CHECK(again->vertices == m->vertices);
  CHECK(again->triangles == m->triangles);
  std::filesystem::remove_all(dir);
}

TEST_CASE("surface frame: centre, RMS and max radius of a sphere and a box") {
  const Mesh s = synth::translated(synth::sphere(2.0, 64), {1, 2, 3});
  const SurfaceFrame f = surface_frame(s).value();
  CHECK(f.centre[0] == doctest::Approx(1).epsilon(1e-3));
  CHECK(f.centre[1] == doctest::Approx(2).epsilon(1e-3));
  CHECK(f.centre[2] == doctest::Approx(3).epsilon(1e-3));
  CHECK(f.radius_max == doctest::Approx(2).epsilon(1e-3));
  CHECK(f.radius_rms == doctest::Approx(2).epsilon(1e-2));  // facets sit inside the sphere
  CHECK(f.area == doctest::Approx(4 * M_PI * 4).epsilon(1e-2));
  // A unit cube: integral of |p|^2 over its surface / area = 1/4 + 2/12 = 5/12.
  const SurfaceFrame b = surface_frame(synth::box(1, 1, 1)).value();
  CHECK(b.radius_rms == doctest::Approx(std::sqrt(5.0 / 12.0)));
  CHECK(b.radius_max == doctest::Approx(std::sqrt(0.75)));
}
