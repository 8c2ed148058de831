// Seeing distinction (paper Figs. 1, 4-9: red where a surface is distinctive, blue where it is
// not): the colour map and coloured-mesh export. engine/render/.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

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

// The lowest and highest non-NaN value (for a colour map stretched to a mesh's own range);
// (0, 1) when there is none.
std::pair<double, double> value_range(std::span<const float> values);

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

// ---- Rendering on the CPU (engine/render/raster.cpp) ----

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, top row first, 3 bytes per pixel
};

// A viewing direction: the camera looks at the mesh from azimuth (degrees, about +z, from +x)
// and elevation (degrees above the xy-plane).
struct View {
  double azimuth = 30, elevation = 20;
};

// A ball drawn into the image (a selected region, paper Fig. 10), coloured by `value`.
struct Ball {
  Vec3 centre{};
  double radius = 0;
  double value = 0;
};

struct RenderOptions {
  int width = 512, height = 512;
  std::optional<View> view;     // empty: auto_view()
  double lo = 0, hi = 1;        // the colour map's range (cool_warm of normalized value)
  std::vector<Ball> balls;
  double zoom = 1;              // > 1 narrows the frame around `focus`
  std::optional<Vec3> focus;    // the frame's centre (default: the mesh's bounding-box centre)
  std::optional<double> extent; // half the shorter side of the frame, in mesh units (icons); overrides zoom
  Rgb background{255, 255, 255};
};

// The direction auto rendering looks from, chosen by the z-buffer: of 24 candidate views
// (azimuth every 45 degrees, elevation -25, 15, 50), each drawn small in the frame of the
// mesh's bounding sphere, the one that shows the most of the distinctive surface (each visible
// pixel worth the square of its triangle's value on the mesh's own range) plus a quarter of
// the pixels the mesh covers (so a long thin mesh is seen from the side, not end on); a view
// from above wins a near tie. The default View without values or triangles.
View auto_view(const Mesh& mesh, std::span<const float> values);

// The direction an icon looks at a region from (paper Sec. 6.2): of `preferred` and 40
// directions spread over the sphere (those within ~100 degrees of `preferred`), the one whose
// picture framed on the region (half-extent 1.1 x radius around `centre`) shows the most of the
// region's own surface, by the z-buffer: visible surface points within 1.5 radii of the
// centre, worth more the higher their value; anything else in front (an occluder) is worth
// nothing.
// Turning away from `preferred` costs up to 20% of the score, and `preferred` is kept unless
// another direction scores at least 10% more.
View region_view(const Mesh& mesh, std::span<const float> values, const Vec3& centre, double radius,
                 const Vec3& preferred);

// What a view shows: per pixel of the picture render_mesh would draw with `options` (not
// supersampled), the index of the triangle in front, or -1 for the background. options.view
// must be set (empty: the default View). Errors as render_mesh.
Result<std::vector<std::int32_t>> visible_triangles(const Mesh& mesh, const RenderOptions& options);

// The view from `direction` (any length > 0), e.g. along a surface normal.
View view_from(const Vec3& direction);

// An orthographic, z-buffered, supersampled (3x3 up to 320 pixels a side, 2x2 above) render of `mesh` coloured per vertex by
// `values` (interpolated across triangles; NaN: grey): smooth shading from per-vertex normals
// (a face turned more than ~70 degrees from its vertex's normal keeps its own, so creases stay
// sharp), two-sided, under a light beside the camera, with an ambient term, a weak highlight
// and a soft dark outline where the depth jumps; `balls` on top in depth. Without focus,
// extent or zoom the frame fits the mesh's projection in the view (4% margin), so the mesh
// fills the picture. Errors: invalid_argument on a size outside 16..8192, a values count that
// is not the vertex count, or a mesh without triangles.
Result<Image> render_mesh(const Mesh& mesh, std::span<const float> values, const RenderOptions& options);

// The 3 x 5 bitmap of a character (rows of 3 bits, most significant left; lower case as upper
// case), or nullptr for one the font lacks (engine/render/text.cpp).
const std::array<std::uint8_t, 5>* glyph(char c);
// Draws `s` with its top-left corner at (x, y), each font pixel `scale` x `scale`, 4 x scale
// pixels per character; clipped to the image.
void draw_text(Image& image, int x, int y, const std::string& s, Rgb colour, int scale = 2);

// Appends a strip below `image`: the colour map from `lo` (blue, left) to `hi` (red, right)
// with both numbers and `caption` between them (truncated to fit). Errors: invalid_argument
// (not an RGB image at least 16 wide, a range that is not finite or low > high).
Status add_colour_bar(Image& image, double lo, double hi, const std::string& caption);

// PNG by libpng (8-bit RGB), written to path + ".part" and renamed. Errors: io_error.
Status write_png(const std::string& path, const Image& image);

}  // namespace distinct
