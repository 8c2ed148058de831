// Links the installed distinct package: builds a shape, describes it, prints a summary.
#include <cstdio>

#include <distinct/descriptor.h>
#include <distinct/synth.h>

int main() {
  distinct::Result<distinct::Mesh> mesh = distinct::synth::example("mug");
  if (!mesh.ok()) return 1;
  distinct::HarmonicShapeDescriptor hsd;
  distinct::DescribeOptions options;
  options.sampling.count = 4;
  distinct::Result<distinct::MeshDescriptors> d = distinct::describe_mesh(*mesh, hsd, options);
  if (!d.ok()) {
    std::fprintf(stderr, "%s\n", d.status().to_string().c_str());
    return 1;
  }
  std::printf("consumer: %zu descriptors of %zu floats\n", d->values.size() / d->info.dimension, d->info.dimension);
  return 0;
}
