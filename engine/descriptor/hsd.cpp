// Harmonic Shape Descriptors of spherical regions, paper Sec. 3.2 and reference/hsd.md.
// For a region of radius rho the GEDT grid has voxel h = rho / shells, so every region, at
// every scale, sees the same shells-voxel radius and the same Gaussian width relative to its
// size as the reference's global descriptor (a per-scale grid: the paper's single fine grid
// aliases badly at the 2.0 scale, see reference/hsd.md; HsdOptions::grid_scale builds that
// grid instead, measured in research/HISTORY.md "The K = 1 gap to the paper"). The grid covers only the mesh and
// the regions' balls, plus margins. Shell i has radius (i + 0.5) voxels; its samples are
// trilinear GEDT values times sqrt(4 pi) r_i, so that descriptor L2 approximates volume L2.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "descriptor/gedt.h"
#include "descriptor/parameters.h"
#include "descriptor/spherical_harmonics.h"
#include "distinct/descriptor.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct {

struct HarmonicShapeDescriptor::Tables {
  detail::ShellTransform transform;
  explicit Tables(const HsdOptions& o) : transform(o.angular_bandwidth, o.frequencies) {}
};

Status validate(const HsdOptions& o) {
  auto bad = [](const std::string& what) { return Status(ErrorCode::invalid_argument, "HSD option " + what); };
  if (o.shells < 1 || o.shells > 256) return bad("shells must be in 1..256");
  if (o.frequencies < 1 || o.frequencies > 64) return bad("frequencies must be in 1..64");
  if (o.angular_bandwidth < o.frequencies || o.angular_bandwidth > 128)
    return bad("angular_bandwidth must be in frequencies..128");
  if (!(o.sigma > 0) || !std::isfinite(o.sigma)) return bad("sigma must be positive");
  if (o.truncation < 1 || o.truncation > 100) return bad("truncation must be in 1..100");
  if (o.max_voxels < 1) return bad("max_voxels must be positive");
  if (!(o.grid_scale >= 0) || !std::isfinite(o.grid_scale)) return bad("grid_scale must be 0 or positive");
  if (o.projection) {
    if (Status s = validate(*o.projection); !s.ok()) return bad(s.message());
    if (o.projection->input != std::size_t(o.shells) * o.frequencies)
      return bad("projection maps " + std::to_string(o.projection->input) + " dimensions, the descriptor has " +
                 std::to_string(o.shells * o.frequencies));
  }
  return {};
}

HarmonicShapeDescriptor::HarmonicShapeDescriptor(const HsdOptions& options)
    : options_(options),
      projection_id_(options.projection && validate(options).ok() ? options.projection->id() : std::string()),
      tables_(validate(options).ok() ? std::make_unique<Tables>(options) : nullptr) {}

HarmonicShapeDescriptor::~HarmonicShapeDescriptor() = default;

Result<std::shared_ptr<HarmonicShapeDescriptor>> HarmonicShapeDescriptor::create(const HsdOptions& options) {
  if (Status s = validate(options); !s.ok()) return s;
  return detail::guarded([&]() -> Result<std::shared_ptr<HarmonicShapeDescriptor>> {
    return std::make_shared<HarmonicShapeDescriptor>(options);
  });
}

DescriptorInfo HarmonicShapeDescriptor::info() const {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "{\"shells\":%d,\"frequencies\":%d,\"angular_bandwidth\":%d,\"sigma\":%.6g,\"truncation\":%d,"
                "\"normalize\":%s",
                options_.shells, options_.frequencies, options_.angular_bandwidth, options_.sigma,
                options_.truncation, options_.normalize ? "true" : "false");
  std::string parameters = buf;
  if (options_.grid_scale > 0) {
    std::snprintf(buf, sizeof buf, ",\"grid_scale\":%.6g", options_.grid_scale);
    parameters += buf;
  }
  std::size_t dimension = std::size_t(options_.shells) * options_.frequencies;
  if (!projection_id_.empty()) {
    parameters += "," + std::string(detail::kProjectionKey) + projection_id_ + "\"";
    dimension = options_.projection->output;
  }
  return DescriptorInfo{"hsd", 1, parameters + "}", dimension};
}

Status HarmonicShapeDescriptor::describe(const Mesh& mesh, std::span<const Vec3> centres, double radius, float* out,
                                         DescribeTimings* timings) const {
  if (!(radius > 0) || !std::isfinite(radius))
    return Status(ErrorCode::invalid_argument, "region radius must be positive and finite");
  if (!tables_) return validate(options_);
  if (centres.empty()) return {};
  if (Status s = check_mesh(mesh); !s.ok()) return s;
  return detail::guarded([&]() -> Status {
    using Clock = std::chrono::steady_clock;
    const HsdOptions& o = options_;
    double h = radius / o.shells;
    if (o.grid_scale > 0) {
      Result<SurfaceFrame> f = surface_frame(mesh);
      if (!f.ok()) return f.status();
      h = o.grid_scale * f->radius_max / o.shells;
    }
    const float shell_step = static_cast<float>(radius / o.shells / h);  // voxels between shells
    // Grid box: the mesh's bounding box grown by the truncation margin, clipped to the
    // regions' balls grown by two voxels.
    detail::Box box;
    for (int k = 0; k < 3; ++k) {
      box.lo[k] = HUGE_VAL;
      box.hi[k] = -HUGE_VAL;
    }
    for (const Triangle& t : mesh.triangles)
      for (std::uint32_t v : t)
        for (int k = 0; k < 3; ++k) {
          box.lo[k] = std::min<double>(box.lo[k], mesh.vertices[v][k]);
          box.hi[k] = std::max<double>(box.hi[k], mesh.vertices[v][k]);
        }
    double clo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, chi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (const Vec3& c : centres)
      for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(c[k])) return Status(ErrorCode::invalid_argument, "region centre is not finite");
        clo[k] = std::min<double>(clo[k], c[k]);
        chi[k] = std::max<double>(chi[k], c[k]);
      }
    const double margin = (o.truncation + 2) * h, reach = radius + 2 * h;
    for (int k = 0; k < 3; ++k) {
      box.lo[k] = std::max(box.lo[k] - margin, clo[k] - reach);
      box.hi[k] = std::min(box.hi[k] + margin, chi[k] + reach);
      if (box.hi[k] < box.lo[k]) box.hi[k] = box.lo[k];  // regions far from the mesh: tiny empty grid
    }
    const detail::VoxelGrid grid = detail::build_gedt(mesh, box, h, o.sigma, o.truncation, o.max_voxels, timings);

    const detail::ShellTransform& tf = tables_->transform;
    const int per_shell = tf.samples_per_shell();
    const std::size_t dim = std::size_t(o.shells) * o.frequencies;
    // 64-byte aligned so that the vectorized transform takes the same path, and rounds the
    // same way, on every call: results are bitwise reproducible.
    struct FreeDeleter {
      void operator()(float* p) const { std::free(p); }
    };
    const std::size_t sample_bytes = (std::size_t(o.shells) * per_shell * sizeof(float) + 63) / 64 * 64;
    std::unique_ptr<float[], FreeDeleter> samples(static_cast<float*>(std::aligned_alloc(64, sample_bytes)));
    if (!samples) throw std::bad_alloc();
    const Projection* projection = o.projection.get();
    std::vector<float> raw(projection ? dim : 0);
    double t_sample = 0, t_transform = 0;
    for (std::size_t r = 0; r < centres.size(); ++r) {
      auto t0 = Clock::now();
      float c[3];
      for (int k = 0; k < 3; ++k) c[k] = static_cast<float>((centres[r][k] - grid.origin[k]) / h);
      for (int i = 0; i < o.shells; ++i) {
        const float ri = static_cast<float>(i + 0.5) * shell_step;
        const float weight = static_cast<float>(std::sqrt(4 * std::numbers::pi) * ri);
        grid.sample_shell(c, ri, tf.direction_x(), tf.direction_y(), tf.direction_z(), per_shell, weight,
                          samples.get() + std::size_t(i) * per_shell);
      }
      auto t1 = Clock::now();
      float* desc = projection ? raw.data() : out + r * dim;
      tf.amplitudes(samples.get(), o.shells, desc);
      if (o.normalize) {
        double norm2 = 0;
        for (std::size_t k = 0; k < dim; ++k) norm2 += double(desc[k]) * desc[k];
        if (norm2 > 0) {
          const float inv = static_cast<float>(1 / std::sqrt(norm2));
          for (std::size_t k = 0; k < dim; ++k) desc[k] *= inv;
        }
      }
      if (projection) projection->apply(desc, out + r * projection->output);
      t_sample += std::chrono::duration<double>(t1 - t0).count();
      t_transform += std::chrono::duration<double>(Clock::now() - t1).count();
    }
    if (timings) {
      timings->spherical_sampling += t_sample;
      timings->transform += t_transform;
    }
    return Status();
  });
}

Result<MeshDescriptors> describe_mesh(const Mesh& mesh, const RegionDescriptor& descriptor,
                                      const DescribeOptions& options, DescribeTimings* timings) {
  if (Status s = check_mesh(mesh); !s.ok()) return s;
  if (options.scales.empty()) return Status(ErrorCode::invalid_argument, "no scales given");
  for (double s : options.scales)
    if (!(s > 0) || !std::isfinite(s)) return Status(ErrorCode::invalid_argument, "scales must be positive");
  return detail::guarded([&]() -> Result<MeshDescriptors> {
    MeshDescriptors d;
    Result<SurfaceFrame> frame = surface_frame(mesh);
    if (!frame.ok()) return frame.status();
    d.frame = *frame;
    if (!(d.frame.radius_max > 0)) return Status(ErrorCode::invalid_argument, "mesh has zero extent");
    Result<std::vector<SurfacePoint>> points = sample_surface(mesh, options.sampling);
    if (!points.ok()) return points.status();
    d.points = std::move(*points);
    d.scales = options.scales;
    d.info = descriptor.info();
    std::vector<Vec3> centres(d.points.size());
    for (std::size_t i = 0; i < centres.size(); ++i) centres[i] = d.points[i].position;
    d.values.resize(d.scales.size() * centres.size() * d.info.dimension);
    std::vector<Status> status(d.scales.size());
    detail::parallel_for(d.scales.size(), timings ? 1u : options.threads, 1, [&](std::size_t begin, std::size_t end, unsigned) {
      for (std::size_t s = begin; s < end; ++s)
        status[s] = descriptor.describe(mesh, centres, d.scales[s] * d.frame.radius_max,
                                        d.values.data() + s * centres.size() * d.info.dimension, timings);
    });
    for (const Status& st : status)
      if (!st.ok()) return st;
    return d;
  });
}

Result<std::vector<float>> centroid_descriptor(const Mesh& mesh, const RegionDescriptor& descriptor,
                                               DescribeTimings* timings) {
  return detail::guarded([&]() -> Result<std::vector<float>> {
    Result<SurfaceFrame> frame = surface_frame(mesh);
    if (!frame.ok()) return frame.status();
    const SurfaceFrame f = *frame;
    if (!(f.radius_rms > 0)) return Status(ErrorCode::invalid_argument, "mesh has zero extent");
    const Vec3 c{static_cast<float>(f.centre[0]), static_cast<float>(f.centre[1]), static_cast<float>(f.centre[2])};
    std::vector<float> out(descriptor.info().dimension);
    Status st = descriptor.describe(mesh, std::span<const Vec3>(&c, 1), 2 * f.radius_rms, out.data(), timings);
    if (!st.ok()) return st;
    return out;
  });
}

}  // namespace distinct
