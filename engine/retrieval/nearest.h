// The query side's nearest-descriptor kernels (paper Sec. 3.2: the distance of a descriptor to
// a mesh is to that mesh's closest descriptor of the same scale), for a query matched against
// targets whose descriptors stream in from the store, and the centroid part's distances.
// Pure arithmetic over arrays; store/query.cpp feeds them. Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace distinct::detail {

// For P query descriptors Q (P x dim, row-major), the distance of each to the closest
// descriptor of each of `owners` targets: out[i * owners + t]. Target descriptors are added
// one at a time with their owner and multiplied against Q in blocks (one sgemm per block of
// kBlock), so memory stays a block whatever the number of targets; finish() takes the square
// roots. Targets never given a descriptor stay +infinity.
class NearestPerOwner {
 public:
  static constexpr std::size_t kBlock = 4096;  // descriptors per product (8 MB at 512 floats)
  NearestPerOwner(const float* Q, std::size_t P, std::size_t dim, std::size_t owners, std::span<float> out,
                  unsigned threads);
  // Adds one target descriptor (dim float32 values; any alignment) of target `owner`.
  void add(const void* descriptor, std::uint32_t owner);
  // Flushes the last block and turns squared distances into distances.
  void finish();

 private:
  void flush();
  const float* Q_;
  std::size_t P_, dim_, owners_;
  std::span<float> out_;
  unsigned threads_;
  std::vector<float> block_, bn_, qn_, g_;
  std::vector<std::uint32_t> owner_;
  std::size_t m_ = 0;
};

// L2 distances, accumulated in double, of descriptor q (dim values) to each of the n rows of
// `rows` (n x dim): out[t].
void l2_distances(const float* q, const float* rows, std::size_t n, std::size_t dim, float* out);

}  // namespace distinct::detail
