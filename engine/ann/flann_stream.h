// A saved FLANN k-means index stream checked whole before FLANN reads it (flann_stream.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "distinct/status.h"

namespace distinct::detail {

// OK when FLANN 1.9.2 can load `saved` as a k-means index of `points` points of `dimension`
// floats, as AnnIndex::save() writes one (no dataset, no removed points), with every point in
// exactly one leaf; corruption naming what is wrong otherwise. Reads nothing past `saved`.
// REQUIRES: the uncompressed header checked (AnnIndex::load does: the exact FLANN signature
// and version, float data, a k-means index, `points` rows of `dimension`, first block size).
Status check_kmeans_stream(std::span<const std::uint8_t> saved, std::size_t points, std::size_t dimension);

}  // namespace distinct::detail
