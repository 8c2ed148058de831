// Views for distinction pictures (paper Figs. 1, 4-10): the camera direction that shows most of
// a mesh's distinctive surface, or one region, chosen by what the z-buffer shows from each of a
// set of candidate directions (render/raster.h).
#include "render/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace distinct {

using namespace detail;

View auto_view(const Mesh& mesh, std::span<const float> values) {
  View fallback;
  if (values.size() != mesh.vertices.size() || !check_geometry(mesh).ok()) return fallback;
  const std::vector<float> weight = triangle_weights(mesh, values);
  const V3 centre = bbox_centre(mesh);
  const double reach = bounding_radius(mesh, centre);
  View best = fallback;
  double best_score = -1;
  for (double el : {-25.0, 15.0, 50.0})
    for (double az = 0; az < 360; az += 45) {
      const View v{az, el};
      // Framed by the bounding sphere, so that the mesh's own extent counts: a view down a
      // hammer's handle covers a few pixels, one from the side most of the frame.
      const Camera cam = make_camera(v, centre, 1.05 * reach, kSearchSize, kSearchSize);
      const Raster r = rasterize(mesh, cam, false);
      double shown = 0, covered = 0;
      for (std::int32_t t : r.tri)
        if (t >= 0) {
          shown += weight[std::size_t(t)];
          covered += 1;
        }
      // The distinctive part seen, plus the mesh's fill; a view from above wins a tie.
      const double score = (shown + 0.25 * covered) * (el > 0 ? 1.03 : 1.0);
      if (score > best_score + 1e-9) {
        best_score = score;
        best = v;
      }
    }
  return best;
}

View region_view(const Mesh& mesh, std::span<const float> values, const Vec3& centre, double radius,
                 const Vec3& preferred) {
  const V3 pref = unit(v3(preferred));
  View best = view_from(preferred);
  if (values.size() != mesh.vertices.size() || !check_geometry(mesh).ok() || !(radius > 0)) return best;
  const auto [lo, hi] = value_range(values);
  // Only the region's own surface counts, pixel by pixel: a visible point farther than 1.5
  // radii from its centre (an occluder in front, the far side of the mesh) is worth nothing;
  // a nearer one a quarter plus the square of its value on the mesh's range.
  const V3 c = v3(centre);
  const double reach2 = 2.25 * radius * radius;
  double best_score = -1;
  std::vector<V3> candidates = sphere_directions(40);
  candidates.insert(candidates.begin(), pref);
  for (std::size_t c_index = 0; c_index < candidates.size(); ++c_index) {
    const V3& d = candidates[c_index];
    const double along = dot(d, pref);
    if (along < -0.2) continue;  // the half of the sphere the preferred direction faces
    const View v = view_from(Vec3{float(d.x), float(d.y), float(d.z)});
    const Camera cam = make_camera(v, c, 1.1 * radius, kSearchSize, kSearchSize);
    const Raster r = rasterize(mesh, cam, true);
    double shown = 0;
    for (std::size_t i = 0; i < r.tri.size(); ++i) {
      if (r.tri[i] < 0) continue;
      const Triangle& t = mesh.triangles[std::size_t(r.tri[i])];
      const double w[3] = {r.b0[i], r.b1[i], 1.0 - r.b0[i] - r.b1[i]};
      V3 p{};
      double value = 0;
      for (int k = 0; k < 3; ++k) {
        p = p + w[k] * v3(mesh.vertices[t[k]]);
        value += w[k] * values[t[k]];
      }
      if (dot(p - c, p - c) > reach2) continue;
      const double u = std::isnan(value) ? 0.0 : std::clamp(normalized(value, lo, hi), 0.0, 1.0);
      shown += 0.25 + u * u;
    }
    // Turning away costs up to 20%, and the preferred direction (the first) is kept unless
    // another shows at least 10% more: a clear view is not traded for a marginal one.
    const double score = shown * (0.8 + 0.2 * along) * (c_index == 0 ? 1.1 : 1.0);
    if (score > best_score + 1e-9) {
      best_score = score;
      best = v;
    }
  }
  return best;
}

Result<std::vector<std::int32_t>> visible_triangles(const Mesh& mesh, const RenderOptions& o) {
  if (Status s = check_size(o); !s.ok()) return s;
  if (Status s = check_geometry(mesh); !s.ok()) return s;
  double reach = 0;
  return rasterize(mesh, picture_camera(mesh, o, o.view ? *o.view : View{}, o.width, o.height, reach), false).tri;
}

View view_from(const Vec3& direction) {
  const V3 u = unit(v3(direction));
  View v;
  v.azimuth = std::atan2(u.y, u.x) * 180 / std::numbers::pi;
  v.elevation = std::asin(std::clamp(u.z, -1.0, 1.0)) * 180 / std::numbers::pi;
  return v;
}

}  // namespace distinct
