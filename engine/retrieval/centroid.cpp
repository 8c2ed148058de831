// The Centroid baseline (paper Sec. 5, Table I: "a single shape descriptor centered at the
// centroid of each shape with a region size large enough to include the entire shape"):
// leave-one-out distances between the global descriptors of a set of meshes.
#include <string>

#include "distinct/distinction.h"
#include "distinct/retrieval.h"
#include "util/parallel.h"

namespace distinct {

Result<std::vector<float>> centroid_descriptors(std::size_t n, const std::function<Result<Mesh>(std::size_t)>& mesh,
                                                const RegionDescriptor& descriptor, unsigned threads) {
  const std::size_t dim = descriptor.info().dimension;
  std::vector<float> x(n * dim, 0.0f);
  std::vector<Status> errors(n);
  detail::parallel_for(n, threads, 1, [&](std::size_t b, std::size_t e, unsigned) {
    for (std::size_t i = b; i < e; ++i) {
      Result<Mesh> m = mesh(i);
      if (!m.ok()) {
        errors[i] = m.status();
        continue;
      }
      Result<std::vector<float>> v = centroid_descriptor(*m, descriptor);
      if (!v.ok()) errors[i] = Status(v.status().code(), "mesh " + std::to_string(i) + ": " + v.status().message());
      else std::copy(v->begin(), v->end(), x.begin() + std::ptrdiff_t(i * dim));
    }
  });
  for (const Status& s : errors)
    if (!s.ok()) return s;
  return x;
}

Result<std::vector<float>> centroid_distance_matrix(std::size_t n, const std::function<Result<Mesh>(std::size_t)>& mesh,
                                                    const RegionDescriptor& descriptor, unsigned threads) {
  Result<std::vector<float>> x = centroid_descriptors(n, mesh, descriptor, threads);
  if (!x.ok()) return x.status();
  return centroid_distance_matrix(std::move(*x), descriptor.info().dimension, threads);
}

Result<std::vector<float>> centroid_distance_matrix(std::vector<float> descriptors, std::size_t dimension, unsigned threads) {
  if (dimension == 0 || descriptors.size() % dimension != 0)
    return Status(ErrorCode::invalid_argument, "centroid distances: descriptors are not n x dimension");
  const std::size_t n = descriptors.size() / dimension;
  // One descriptor per "mesh": the distance profiles are the n x n distance matrix.
  DescriptorSet set;
  set.data = std::move(descriptors);
  set.dimension = dimension;
  for (std::size_t i = 0; i <= n; ++i) set.mesh_offsets.push_back(i);
  std::vector<float> dist(n * n);
  ProfileOptions po;
  po.threads = threads;
  if (Status s = self_distance_profiles(set, dist, po); !s.ok()) return s;
  return dist;
}

}  // namespace distinct
