// libFuzzer target: the mesh readers (OFF, PLY ASCII and binary, OBJ via tinyobjloader) on
// untrusted bytes, then the checks and the frame every ingest computes. Built once per
// format (DISTINCT_FUZZ_FORMAT: off, ply, obj; unknown = sniff the bytes as read_mesh does).
// Limits are small so a malformed count is an error, not an allocation the fuzzer reports.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "distinct/mesh.h"
#include "distinct/sample.h"

#ifndef DISTINCT_FUZZ_FORMAT
#define DISTINCT_FUZZ_FORMAT unknown
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace distinct;
  ReadLimits limits;
  limits.max_vertices = 100'000;
  limits.max_faces = 200'000;
  limits.max_file_bytes = 1 << 20;
  LoadReport report;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  Result<Mesh> mesh = parse_mesh(bytes, "fuzz", MeshFormat::DISTINCT_FUZZ_FORMAT, &report, limits);
  if (!mesh.ok()) return 0;
  if (!check_mesh(*mesh).ok()) return 0;
  Result<SurfaceFrame> frame = surface_frame(*mesh);
  if (!frame.ok()) return 0;
  SamplingOptions o;
  o.count = 8;
  (void)sample_surface(*mesh, o);
  return 0;
}
