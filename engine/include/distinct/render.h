// Seeing distinction (paper Figs. 1, 4-9: red where a surface is distinctive, blue where it is
// not): the colour map and coloured-mesh export. engine/render/.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "distinct/mesh.h"
#include "distinct/status.h"

namespace distinct {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

// Moreland's diverging "cool to warm" map (K. Moreland, "Diverging Color Maps for Scientific
// Visualization", ISVC 2009): blue (0) through a neutral grey (0.5) to red (1), perceptually
// even in CIELAB, readable by the colour-blind; t is clamped to [0, 1], NaN maps to mid grey
// with a green cast (no value). Interpolated linearly between the map's 9 control points as
// matplotlib's "coolwarm" samples it.
Rgb cool_warm(double t);

// The value shown at `t` of a colour map normalized to [lo, hi] (t outside clamps).
inline double normalized(double v, double lo, double hi) { return hi > lo ? (v - lo) / (hi - lo) : 0.5; }

// Writes `mesh` as binary little-endian PLY with per-vertex colours (cool_warm of each value
// normalized to [lo, hi]) and the raw values as a float vertex property named `property`
// (MeshLab shows both). Written to a temporary file beside `path` and renamed, so a failed
// write leaves no half file. Errors: invalid_argument when values.size() != vertices, io_error.
Status write_colored_ply(const std::string& path, const Mesh& mesh, std::span<const float> values, double lo, double hi,
                         const std::string& property = "distinction");

// The same values as CSV: "vertex,x,y,z,<property>" (NaN as an empty field); same guarantees.
Status write_vertex_csv(const std::string& path, const Mesh& mesh, std::span<const float> values,
                        const std::string& property = "distinction");

}  // namespace distinct
