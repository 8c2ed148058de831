// faiss's inverted file with product-quantized residuals (IVF-PQ; Jegou, Douze & Schmid,
// "Product Quantization for Nearest Neighbor Search", TPAMI 2011; faiss 1.7.3 as Debian ships
// it) behind AnnIndex (ivfpq.cpp). Used only by the AnnIndex facade (flann_index.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "distinct/ann.h"
#include "distinct/status.h"

namespace distinct::detail {

class IvfPq {
 public:
  // Trains the coarse lists and the product quantizer on an even sample of `n` points and
  // encodes them all; the same points give the same index bytes whatever the thread counts
  // (tests/unit/ann_ivfpq_test.cpp). Sizes chosen from `n` where `params` says 0 (auto).
  static Result<std::unique_ptr<IvfPq>> build(const float* points, std::size_t n, std::size_t dimension,
                                              const AnnParams& params);
  // Reads what save() wrote, for `n` points of `dimension`, after checking all of it (sizes,
  // finite centroids, every point in exactly one list): faiss never parses a stream, it is
  // handed checked arrays. Errors: corruption naming what is wrong.
  static Result<std::unique_ptr<IvfPq>> load(std::span<const std::uint8_t> saved, std::size_t n, std::size_t dimension,
                                             const AnnParams& params);
  ~IvfPq();

  std::vector<std::uint8_t> save() const;
  // The `candidates` nearest points by their codes (ids[q * candidates + j], SIZE_MAX where
  // fewer were found), probing `probes` lists. Each query is searched alone, so a list
  // depends on its query only, not on the others searched with it. Single-threaded.
  void search(const float* queries, std::size_t rows, std::size_t candidates, int probes, std::size_t* ids) const;

 private:
  IvfPq();
  static std::unique_ptr<IvfPq> make(std::size_t n, std::size_t d, std::size_t lists, std::size_t sub, std::size_t bits,
                                     const float* centres);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace distinct::detail
