// Local shape descriptors of spherical regions: the Harmonic Shape Descriptor (HSD) of a
// Gaussian Euclidean Distance Transform (GEDT), paper Sec. 3.2, computed as in
// ../shared/reference/hsd.md (Kazhdan, Funkhouser, Rusinkiewicz 2003; Kazhdan 2004).
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "distinct/mesh.h"
#include "distinct/projection.h"
#include "distinct/sample.h"
#include "distinct/status.h"

namespace distinct {

// What produced a descriptor: stored beside results so they know their origin.
struct DescriptorInfo {
  std::string kind;        // e.g. "hsd"
  int version = 0;         // bumped whenever the same parameters would give different numbers
  std::string parameters;  // canonical JSON of every parameter that affects the values
  std::size_t dimension = 0;  // floats per region
};

// Seconds spent in each stage of describing (summed over calls when reused).
struct DescribeTimings {
  double rasterize = 0;           // triangles -> voxel grid
  double distance_transform = 0;  // squared EDT + Gaussian
  double spherical_sampling = 0;  // shells x angular grid, trilinear interpolation
  double transform = 0;           // spherical-harmonic transform + amplitudes
  double total() const { return rasterize + distance_transform + spherical_sampling + transform; }
};

// A descriptor of spherical regions of a mesh. Implementations are immutable after
// construction and safe to use from several threads at once.
class RegionDescriptor {
 public:
  virtual ~RegionDescriptor() = default;
  virtual DescriptorInfo info() const = 0;
  // Describes the balls of radius `radius` (mesh units) around each of `centres`, writing
  // centres.size() x info().dimension floats to `out` (region-major).
  // Errors: invalid_argument (radius not positive and finite), resource_limit (grid too big).
  virtual Status describe(const Mesh& mesh, std::span<const Vec3> centres, double radius,
                          float* out, DescribeTimings* timings = nullptr) const = 0;
};

// Parameters of the HSD. Defaults follow the paper (32 shells x 16 frequencies) and the
// reference code (GEDT sigma sqrt(8) voxels where the region radius is `shells` voxels,
// 2B x 2B angular samples per shell with B = 32).
struct HsdOptions {
  int shells = 32;             // concentric shells; the region radius is this many voxels
  int frequencies = 16;        // harmonic orders l = 0 .. frequencies-1 kept per shell
  int angular_bandwidth = 32;  // B: each shell is sampled on 2B x 2B (theta, phi); B >= frequencies
  double sigma = 2.8284271247461903;  // GEDT Gaussian width, voxels: exp(-d^2 / (2 sigma^2))
  int truncation = 12;         // distances beyond this many voxels count as infinite (GEDT ~ 0)
  bool normalize = true;       // scale each descriptor to unit L2 norm (as the reference code)
  std::size_t max_voxels = std::size_t{1} << 27;  // refuse grids larger than this (memory bound)
  // 0: a grid per region radius, voxel = radius / shells (the default). > 0: the paper's one
  // fine grid, voxel = grid_scale x the mesh's radius_max / shells at every region radius (the
  // paper: grid_scale = the smallest scale, 0.25), shells at radius x (i + 0.5) / shells.
  double grid_scale = 0;
  // A learned map applied after normalizing (distinct/projection.h): the descriptor is then
  // x L, projection->output floats, and its parameters name the map by its id.
  std::shared_ptr<const Projection> projection;
};

// Validates options; invalid_argument names the offending field.
Status validate(const HsdOptions& options);

// The Harmonic Shape Descriptor of spherical regions (kind "hsd").
class HarmonicShapeDescriptor final : public RegionDescriptor {
 public:
  // With options that fail validate(), every describe() returns that error; create() reports
  // it at once.
  explicit HarmonicShapeDescriptor(const HsdOptions& options = {});
  static Result<std::shared_ptr<HarmonicShapeDescriptor>> create(const HsdOptions& options);
  ~HarmonicShapeDescriptor() override;

  DescriptorInfo info() const override;
  Status describe(const Mesh& mesh, std::span<const Vec3> centres, double radius, float* out,
                  DescribeTimings* timings = nullptr) const override;
  const HsdOptions& options() const { return options_; }

 private:
  struct Tables;
  HsdOptions options_;
  std::string projection_id_;             // options_.projection->id(), computed once
  std::unique_ptr<const Tables> tables_;  // sampling directions and Legendre weights
};

// What describe_mesh() computes for one mesh.
struct DescribeOptions {
  SamplingOptions sampling;                         // region centres
  std::vector<double> scales{0.25, 0.5, 1.0, 2.0};  // region radius / SurfaceFrame::radius_max
  // Scales described at once (the same values as one at a time); 1 when timings are asked.
  unsigned threads = 1;
};

struct MeshDescriptors {
  SurfaceFrame frame;                // normalization of the mesh
  std::vector<SurfacePoint> points;  // region centres with normals
  std::vector<double> scales;        // as requested
  DescriptorInfo info;               // what computed `values`
  std::vector<float> values;         // [scale][point][dimension], row-major
  const float* at(std::size_t scale, std::size_t point) const {
    return values.data() + (scale * points.size() + point) * info.dimension;
  }
};

// Samples region centres on `mesh` and describes every region at every scale.
// Errors: as RegionDescriptor::describe, invalid_argument for bad scales or a zero-size mesh.
Result<MeshDescriptors> describe_mesh(const Mesh& mesh, const RegionDescriptor& descriptor,
                                      const DescribeOptions& options = {},
                                      DescribeTimings* timings = nullptr);

// The global "centroid" descriptor: one region centred at the area-weighted centroid with
// radius 2 x radius_rms, i.e. the whole-shape descriptor of the reference code and the
// paper's Centroid baseline (Table I).
Result<std::vector<float>> centroid_descriptor(const Mesh& mesh,
                                               const RegionDescriptor& descriptor,
                                               DescribeTimings* timings = nullptr);

}  // namespace distinct
