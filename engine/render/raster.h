// The renderer's shared parts (internal to render/): the orthographic camera, the z-buffer
// rasterizer with barycentric weights, framing, and the checks every entry point makes. Used by
// raster.cpp (their definitions), views.cpp (the view search) and picture.cpp (the pictures).
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "distinct/render.h"
#include "util/vec3d.h"

namespace distinct::detail {

V3 v3(const Vec3& p);

// Samples per pixel a side: 3 x 3 for small pictures (icons, thumbnails), where a pixel is a
// large share of a part; 2 x 2 above 320 pixels, where it is not and the cost would double.
int supersample(int w, int h);

V3 bbox_centre(const Mesh& m);

struct Camera {
  V3 centre, right, up, toward;  // toward: from the centre to the camera
  double half = 1;               // world half-extent of the shorter image side
  int w = 0, h = 0;
  double sx(V3 p) const { return 0.5 * w + dot(p - centre, right) / half * 0.5 * std::min(w, h); }
  double sy(V3 p) const { return 0.5 * h - dot(p - centre, up) / half * 0.5 * std::min(w, h); }
  double depth(V3 p) const { return dot(p - centre, toward); }
  double pixels_per_unit() const { return 0.5 * std::min(w, h) / half; }
};

Camera make_camera(const View& v, V3 centre, double half, int w, int h);

Rgb shade(Rgb c, double s);

// Where a triangle lands in an image, with the depth test shared by the views searched and
// the pictures drawn: per pixel the nearest triangle and its barycentric weights.
struct Raster {
  int w = 0, h = 0;
  std::vector<float> z;             // toward the camera is larger; -inf: nothing
  std::vector<std::int32_t> tri;    // triangle index, -1 background, -2 a ball
  std::vector<float> b0, b1;        // barycentric weights of the triangle's first two corners
};

Raster rasterize(const Mesh& mesh, const Camera& cam, bool weights);

// The half-extent that fits the mesh's projection in the view, and the centre of that
// projection: the picture is filled whatever the mesh's shape.
void fit_projection(const Mesh& mesh, Camera& cam, double margin);

double bounding_radius(const Mesh& mesh, V3 centre);

// Unit directions spread evenly over the sphere (a Fibonacci lattice).
std::vector<V3> sphere_directions(int n);

// Per triangle, how much a visible pixel of it is worth: the square of its mean value on the
// mesh's own range (so the most distinctive part counts most); 0 for NaN.
std::vector<float> triangle_weights(const Mesh& mesh, std::span<const float> values);

inline constexpr int kSearchSize = 48;  // pixels a side of the images the view search renders

// What every entry point checks of its mesh: triangles, each naming existing vertices.
Status check_geometry(const Mesh& mesh);

Status check_size(const RenderOptions& o);

// The camera of a picture of w x h samples, framed as render_mesh documents: around `focus`
// with `extent` (icons), or the bounding sphere narrowed by `zoom`, or, with none of them,
// fitted to the mesh's projection. `reach` is the bounding radius about the frame's centre.
Camera picture_camera(const Mesh& mesh, const RenderOptions& o, const View& view, int w, int h, double& reach);

}  // namespace distinct::detail
