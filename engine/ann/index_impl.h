// What an AnnIndex holds (flann_index.cpp builds, loads and searches it; merge.cpp merges
// lists with the points added since the build). Private to the ann stage.
#pragma once

#include <flann/flann.hpp>

#include <cstddef>
#include <memory>
#include <vector>

#include "ann/ivfpq.h"
#include "distinct/ann.h"

namespace distinct {

using Distance = flann::L2<float>;
using Base = flann::NNIndex<Distance>;

struct AnnIndex::Impl {
  std::size_t dim = 0;
  AnnParams params;
  std::vector<float> base;         // the tree's vectors: FLANN points into them, never moved
  std::unique_ptr<Base> index;     // FLANN's, or
  std::unique_ptr<detail::IvfPq> ivf;  // faiss's
  std::size_t base_n = 0;
  // Tree points removed: marked here, never in FLANN (see remove()).
  std::vector<char> base_removed;
  std::size_t base_removed_count = 0;
  std::vector<float> extra;        // points added since the build, searched exhaustively
  std::vector<char> extra_removed;
  std::size_t extra_live = 0;
  bool built() const { return index != nullptr || ivf != nullptr; }
};

}  // namespace distinct
