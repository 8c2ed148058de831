// OFF reader: OFF and its variants with optional prefixes ST (texture), C (colour), N (normal)
// as in the Princeton Shape Benchmark's format notes (psb-train/format/off_format.html).
// Line-based: a vertex line's first three numbers are its position, anything after
// (normals, colours, texture coordinates) is ignored; a face line is "n i1 .. in [colour]".
#include <string>
#include <vector>

#include "mesh/builder.h"
#include "mesh/readers.h"
#include "util/text.h"
#include "util/failure.h"

namespace distinct::detail {
namespace {

// Is `token` an OFF keyword ([ST][C][N][4][n]OFF)? Sets the flags that change parsing.
bool parse_keyword(std::string_view token, bool& four_d, bool& n_dim) {
  if (token.size() < 3 || token.substr(token.size() - 3) != "OFF") return false;
  std::string_view prefix = token.substr(0, token.size() - 3);
  if (prefix.starts_with("ST")) prefix.remove_prefix(2);
  if (prefix.starts_with("C")) prefix.remove_prefix(1);
  if (prefix.starts_with("N")) prefix.remove_prefix(1);
  four_d = prefix.starts_with("4");
  if (four_d) prefix.remove_prefix(1);
  n_dim = prefix.starts_with("n");
  if (n_dim) prefix.remove_prefix(1);
  return prefix.empty();
}

}  // namespace

bool looks_like_off(std::string_view bytes) {
  LineReader lines(bytes);
  std::string_view line, token;
  while (lines.next(line)) {
    line = strip_comment(line);
    if (!next_token(line, token)) continue;
    bool four_d = false, n_dim = false;
    return parse_keyword(token, four_d, n_dim);
  }
  return false;
}

Mesh read_off(std::string_view bytes, const std::string& name, const ReadLimits& limits, LoadReport& report) {
  MeshBuilder builder(name, limits, report);
  LineReader lines(bytes);
  std::string_view line, token;

  // Next line that is not blank or a comment, with its comment stripped.
  auto content_line = [&](std::string_view& out) {
    while (lines.next(out)) {
      out = strip_comment(out);
      if (!is_blank(out)) return true;
    }
    return false;
  };
  auto here = [&] { return Where{"line", lines.line_number()}; };

  if (!content_line(line)) builder.error(Where{"line", 1}, "empty file");
  std::string_view rest = line;
  next_token(rest, token);
  bool four_d = false, n_dim = false;
  if (parse_keyword(token, four_d, n_dim)) {
    if (four_d || n_dim)
      fail(ErrorCode::not_supported, name + ": " + std::string(token) + " (non-3D OFF) is not supported");
    std::string_view peek = rest;
    if (next_token(peek, token) && token == "BINARY")
      fail(ErrorCode::not_supported, name + ": binary OFF is not supported");
  } else {
    // Headerless OFF: the first line already holds the counts.
    rest = line;
  }
  if (is_blank(rest)) {
    if (!content_line(rest)) builder.error(here(), "file ends before the vertex/face counts");
  }
  std::uint64_t counts[3] = {0, 0, 0};
  for (int k = 0; k < 2; ++k) {
    if (!next_token(rest, token)) builder.error(here(), "expected vertex and face counts");
    if (!parse_u64(token, counts[k])) builder.error(here(), "count " + quoted(token) + " is not a non-negative integer");
  }
  const std::uint64_t remaining = bytes.size() - std::min(bytes.size(), lines.offset());
  // Minimal sizes: "0 0 0\n" per vertex, "3 0 1 2\n" per face.
  builder.check_count("vertices", counts[0], remaining / 6 + 1, limits.max_vertices, here());
  builder.check_count("faces", counts[1], remaining / 8 + 1, limits.max_faces, here());
  const std::size_t nv = counts[0], nf = counts[1];
  builder.reserve(nv, nf);

  for (std::size_t v = 0; v < nv; ++v) {
    if (!content_line(line))
      builder.error(here(), "file ends after " + std::to_string(v) + " of " + std::to_string(nv) + " vertices");
    double xyz[3];
    for (double& c : xyz) {
      if (!next_token(line, token)) builder.error(here(), "vertex " + std::to_string(v) + " has fewer than 3 coordinates");
      if (!parse_double(token, c)) builder.error(here(), "coordinate " + quoted(token) + " is not a number");
    }
    builder.add_vertex(xyz[0], xyz[1], xyz[2], here());
  }

  std::vector<std::uint64_t> corners;
  for (std::size_t f = 0; f < nf; ++f) {
    if (!content_line(line))
      builder.error(here(), "file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    std::uint64_t n = 0;
    next_token(line, token);
    if (!parse_u64(token, n)) builder.error(here(), "face corner count " + quoted(token) + " is not a non-negative integer");
    if (n > line.size() / 2 + 1)  // each index needs at least " 0"
      builder.error(here(), "face claims " + std::to_string(n) + " corners but its line is too short");
    corners.resize(n);
    for (std::uint64_t& c : corners) {
      if (!next_token(line, token))
        builder.error(here(), "face " + std::to_string(f) + " has fewer than " + std::to_string(n) + " indices");
      if (!parse_u64(token, c)) builder.error(here(), "face index " + quoted(token) + " is not a non-negative integer");
    }
    builder.add_polygon(corners, here());
  }
  return builder.finish();
}

}  // namespace distinct::detail
