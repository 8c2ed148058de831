// `distinct describe MESH`: samples region centres and prints or writes their Harmonic Shape
// Descriptors (paper Sec. 3.1-3.2) as CSV, JSON or a binary file.
//
// Binary layout (little-endian): "DSTDESC1", u32 points, u32 scales, u32 dimension, u32 0,
// f64 scales[scales], per point f32 position[3] + f32 normal[3], then f32
// values[scales][points][dimension].
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.h"
#include "util/atomic_file.h"
#include "distinct/descriptor.h"
#include "options.h"

namespace distinct::cli {
namespace {

struct DescribeArgs {
  std::string mesh;
  std::string output;
  std::string format = "csv";
  SamplingArgs sampling;
  int bandwidth = HsdOptions{}.angular_bandwidth;
  bool centroid = false;
};

void write_csv(std::ostream& out, const MeshDescriptors& d) {
  out << "scale,point,x,y,z,nx,ny,nz";
  for (std::size_t k = 0; k < d.info.dimension; ++k) out << ",d" << k;
  out << '\n';
  out.precision(7);
  for (std::size_t s = 0; s < d.scales.size(); ++s)
    for (std::size_t p = 0; p < d.points.size(); ++p) {
      const SurfacePoint& pt = d.points[p];
      out << d.scales[s] << ',' << p;
      for (float v : pt.position) out << ',' << v;
      for (float v : pt.normal) out << ',' << v;
      const float* x = d.at(s, p);
      for (std::size_t k = 0; k < d.info.dimension; ++k) out << ',' << x[k];
      out << '\n';
    }
}

void write_json(std::ostream& out, const std::string& mesh, const MeshDescriptors& d) {
  out.precision(7);
  out << "{\"mesh\":\"";
  for (char c : mesh) {
    if (c == '"' || c == '\\') out << '\\';
    out << c;
  }
  out << "\",\"descriptor\":{\"kind\":\"" << d.info.kind << "\",\"version\":" << d.info.version
      << ",\"parameters\":" << d.info.parameters << ",\"dimension\":" << d.info.dimension << "},";
  out << "\"frame\":{\"centre\":[" << d.frame.centre[0] << ',' << d.frame.centre[1] << ',' << d.frame.centre[2]
      << "],\"radius_max\":" << d.frame.radius_max << ",\"radius_rms\":" << d.frame.radius_rms
      << ",\"area\":" << d.frame.area << "},\"scales\":[";
  for (std::size_t s = 0; s < d.scales.size(); ++s) out << (s ? "," : "") << d.scales[s];
  out << "],\"points\":[";
  for (std::size_t p = 0; p < d.points.size(); ++p) {
    const SurfacePoint& pt = d.points[p];
    out << (p ? "," : "") << "{\"position\":[" << pt.position[0] << ',' << pt.position[1] << ',' << pt.position[2]
        << "],\"normal\":[" << pt.normal[0] << ',' << pt.normal[1] << ',' << pt.normal[2] << "]}";
  }
  out << "],\"descriptors\":[";
  for (std::size_t s = 0; s < d.scales.size(); ++s) {
    out << (s ? "," : "") << '[';
    for (std::size_t p = 0; p < d.points.size(); ++p) {
      out << (p ? "," : "") << '[';
      const float* x = d.at(s, p);
      for (std::size_t k = 0; k < d.info.dimension; ++k) out << (k ? "," : "") << x[k];
      out << ']';
    }
    out << ']';
  }
  out << "]}\n";
}

template <class T>
void put(std::ostream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof v);  // the build targets little-endian hosts
}

void write_binary(std::ostream& out, const MeshDescriptors& d) {
  out.write("DSTDESC1", 8);
  put<std::uint32_t>(out, std::uint32_t(d.points.size()));
  put<std::uint32_t>(out, std::uint32_t(d.scales.size()));
  put<std::uint32_t>(out, std::uint32_t(d.info.dimension));
  put<std::uint32_t>(out, 0);
  for (double s : d.scales) put(out, s);
  for (const SurfacePoint& p : d.points) {
    for (float v : p.position) put(out, v);
    for (float v : p.normal) put(out, v);
  }
  out.write(reinterpret_cast<const char*>(d.values.data()), std::streamsize(d.values.size() * sizeof(float)));
}

int run(const DescribeArgs& a) {
  LoadReport report;
  Result<Mesh> mesh = read_mesh(a.mesh, &report);
  if (!mesh.ok()) {
    std::cerr << "distinct describe: " << mesh.status().message() << "\n";
    return 1;
  }
  if (report.degenerate_dropped > 0)
    std::cerr << a.mesh << ": dropped " << report.degenerate_dropped << " zero-area triangles\n";
  HsdOptions hsd;
  hsd.angular_bandwidth = a.bandwidth;
  auto desc = HarmonicShapeDescriptor::create(hsd);
  if (!desc.ok()) {
    std::cerr << "distinct describe: " << desc.status().message() << "\n";
    return 2;
  }
  Result<MeshDescriptors> d = Status(ErrorCode::internal, "not computed");
  if (a.centroid) {
    Result<std::vector<float>> c = centroid_descriptor(*mesh, **desc);
    if (c.ok()) {
      MeshDescriptors m;
      m.frame = surface_frame(*mesh).value();  // the centroid descriptor succeeded: the mesh is valid
      m.info = (*desc)->info();
      m.scales = {2 * m.frame.radius_rms / m.frame.radius_max};
      const Vec3 centre{float(m.frame.centre[0]), float(m.frame.centre[1]), float(m.frame.centre[2])};
      m.points = {SurfacePoint{centre, {0, 0, 0}, 0}};
      m.values = std::move(*c);
      d = std::move(m);
    } else {
      d = c.status();
    }
  } else {
    DescribeOptions opts;
    opts = a.sampling.describe();
    d = describe_mesh(*mesh, **desc, opts);
  }
  if (!d.ok()) {
    std::cerr << "distinct describe: " << a.mesh << ": " << d.status().message() << "\n";
    return 1;
  }
  if (a.output.empty() && a.format == "bin" && isatty(STDOUT_FILENO)) {
    std::cerr << "distinct describe: refusing to write binary to a terminal; use -o FILE or a pipe\n";
    return 2;
  }
  auto fill = [&](std::ostream& out) {
    if (a.format == "csv") write_csv(out, *d);
    else if (a.format == "json") write_json(out, a.mesh, *d);
    else write_binary(out, *d);
  };
  if (a.output.empty()) {
    fill(std::cout);  // a failed write to standard output is reported by main
  } else if (Status st = detail::write_atomically(a.output, fill); !st.ok()) {
    std::cerr << "distinct describe: " << st.message() << "\n";
    return 1;
  }
  if (!a.output.empty())
    std::cerr << a.mesh << ": " << d->points.size() << " regions x " << d->scales.size() << " scales x "
              << d->info.dimension << " floats (" << d->info.kind << " v" << d->info.version << ") -> " << a.output
              << "\n";
  return 0;
}

}  // namespace

void add_describe(CLI::App& app, int& exit_code) {
  auto a = std::make_shared<DescribeArgs>();
  auto* cmd = app.add_subcommand("describe", "Sample a mesh and print its regions' Harmonic Shape Descriptors");
  cmd->add_option("mesh", a->mesh, "Mesh file (OBJ, OFF or PLY)")->required();
  add_sampling_options(*cmd, a->sampling, false);
  cmd->add_option("-f,--format", a->format, "Output format")
      ->capture_default_str()->check(CLI::IsMember({"csv", "json", "bin"}));
  cmd->add_option("-o,--output", a->output, "Write to this file instead of standard output");
  cmd->add_option("--bandwidth", a->bandwidth, "Angular samples per shell are 2B x 2B")
      ->capture_default_str()->check(CLI::Range(16, 128));
  cmd->add_flag("--centroid", a->centroid, "Only the global descriptor centred at the centroid");
  cmd->callback([a, &exit_code] { exit_code = run(*a); });
}

}  // namespace distinct::cli
