// read_mesh()/parse_mesh(): format detection and dispatch, OFF writing, triangle areas.
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "distinct/mesh.h"
#include "util/atomic_file.h"
#include "mesh/readers.h"
#include "util/failure.h"

namespace distinct {

const char* mesh_format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::obj: return "obj";
    case MeshFormat::off: return "off";
    case MeshFormat::ply: return "ply";
    case MeshFormat::unknown: break;
  }
  return "unknown";
}

namespace {

MeshFormat from_extension(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".obj") return MeshFormat::obj;
  if (ext == ".off") return MeshFormat::off;
  if (ext == ".ply") return MeshFormat::ply;
  return MeshFormat::unknown;
}

MeshFormat detect(std::string_view bytes, const std::string& name) {
  if (detail::looks_like_ply(bytes)) return MeshFormat::ply;
  if (detail::looks_like_off(bytes)) return MeshFormat::off;
  if (detail::looks_like_obj(bytes)) return MeshFormat::obj;
  return from_extension(name);  // e.g. headerless OFF, or an OBJ starting with odd statements
}

}  // namespace

Result<Mesh> parse_mesh(std::string_view bytes, const std::string& name, MeshFormat format, LoadReport* report,
                        const ReadLimits& limits) {
  return detail::guarded([&]() -> Result<Mesh> {
    LoadReport local;
    LoadReport& r = report ? *report : local;
    r = LoadReport{};
    if (bytes.size() > limits.max_file_bytes)
      return Status(ErrorCode::resource_limit, name + ": file of " + std::to_string(bytes.size()) + " bytes exceeds the limit");
    if (format == MeshFormat::unknown) format = detect(bytes, name);
    r.format = format;
    switch (format) {
      case MeshFormat::off: return detail::read_off(bytes, name, limits, r);
      case MeshFormat::ply: return detail::read_ply(bytes, name, limits, r);
      case MeshFormat::obj: return detail::read_obj(bytes, name, limits, r);
      case MeshFormat::unknown: break;
    }
    if (bytes.empty()) return Status(ErrorCode::parse_error, name + ": empty file");
    return Status(ErrorCode::parse_error, name + ": not an OBJ, OFF or PLY mesh (unrecognised content)");
  });
}

Result<Mesh> read_mesh(const std::string& path, LoadReport* report, const ReadLimits& limits) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status(ErrorCode::not_found, path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) return Status(ErrorCode::invalid_argument, path + ": is a directory");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Status(ErrorCode::io_error, path + ": " + ec.message());
  if (size > limits.max_file_bytes)
    return Status(ErrorCode::resource_limit, path + ": file of " + std::to_string(size) + " bytes exceeds the limit");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(ErrorCode::io_error, path + ": cannot open: " + std::strerror(errno));
  std::string bytes(size, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) return Status(ErrorCode::io_error, path + ": read failed");
  return parse_mesh(bytes, path, MeshFormat::unknown, report, limits);
}

Status write_off(const Mesh& mesh, const std::string& path) {
  return detail::write_atomically(path, [&](std::ostream& out) {
    out << "OFF\n" << mesh.vertices.size() << ' ' << mesh.triangles.size() << " 0\n";
    out.precision(9);
    for (const Vec3& v : mesh.vertices) out << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
    for (const Triangle& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  });
}

Status check_mesh(const Mesh& mesh) {
  if (mesh.triangles.empty()) return Status(ErrorCode::invalid_argument, "mesh has no triangles");
  const std::size_t n = mesh.vertices.size();
  for (std::size_t v = 0; v < n; ++v)
    for (float x : mesh.vertices[v])
      if (!std::isfinite(x)) return Status(ErrorCode::invalid_argument, "mesh vertex " + std::to_string(v) + " is not finite");
  double area = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (std::uint32_t i : mesh.triangles[t])
      if (i >= n)
        return Status(ErrorCode::invalid_argument, "mesh triangle " + std::to_string(t) + " refers to vertex " + std::to_string(i) +
                                                       " of " + std::to_string(n));
    area += triangle_area(mesh, t);
  }
  if (!(area > 0)) return Status(ErrorCode::invalid_argument, "mesh has zero surface area");
  return {};
}

double triangle_area(const Mesh& mesh, std::size_t t) {
  if (t >= mesh.triangles.size()) return 0;
  const Triangle& tri = mesh.triangles[t];
  const std::size_t n = mesh.vertices.size();
  if (tri[0] >= n || tri[1] >= n || tri[2] >= n) return 0;
  const Vec3& a = mesh.vertices[tri[0]];
  const Vec3& b = mesh.vertices[tri[1]];
  const Vec3& c = mesh.vertices[tri[2]];
  const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
  const double x = u[1] * v[2] - u[2] * v[1], y = u[2] * v[0] - u[0] * v[2], z = u[0] * v[1] - u[1] * v[0];
  return 0.5 * std::sqrt(x * x + y * y + z * z);
}

}  // namespace distinct
