// Strict leave-one-out distinction (issue "Retrieval", docs/retrieval.md "How it ranks"): the DCG
// distinction (paper Sec. 3.3) of a region as if one mesh q were not in the database,
// from the stored distance profile. Taking q out of a ranked list moves every relevant mesh
// behind it up one rank, and if q is relevant the class shrinks by one; nothing else
// changes. Each region keeps its relevant meshes' keys (distance, mesh index: the order
// the distinction ranker uses) and ranks, so one strict score costs O(class size) and
// equals distinction() with q unlabelled, bit for bit (retrieval_test). Internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace distinct::detail {

// For one scale: region rows r = mesh * P + point of a profile matrix prof[r * n + l]
// (distance of region r to mesh l), every mesh labelled (labels dense, class_size per label).
struct StrictScale {
  std::vector<std::size_t> offset;   // rows + 1
  std::vector<std::uint64_t> keys;   // per row: the relevant meshes' keys, ascending
  std::vector<std::uint32_t> ranks;  // ... and their 0-based ranks in the full list (own mesh left out)
};

StrictScale build_strict(std::span<const float> prof, std::size_t n, std::size_t P, std::span<const int> labels,
                         std::span<const std::size_t> class_size, unsigned threads);

// strict_dcg's tables for n meshes: gain[j] = dcg_gain(j) for j < n, ideal[k] = gain[0] + ...
// + gain[k-1] summed in that order (n + 1 entries). Left as they are when already made for n.
void dcg_tables(std::size_t n, std::vector<double>& gain, std::vector<double>& ideal);

// DCG distinction of region row r with mesh q (!= r's mesh) taken out, from dcg_tables(n);
// NaN when r's class then has no other member. Equal to distinction() with q unlabelled, bit
// for bit (the tables sum the gains in the order the ranker's score does).
double strict_dcg(const StrictScale& st, std::span<const float> prof, std::size_t n, std::size_t P,
                  std::span<const int> labels, std::size_t r, std::size_t q, std::span<const double> gain,
                  std::span<const double> ideal);

// The ranker's key: distance bits above the mesh index, so integer order is "by distance,
// ties by mesh index" (non-negative floats order as their bits; -0 and negatives as 0).
std::uint64_t rank_key(float d, std::size_t mesh);

}  // namespace distinct::detail
