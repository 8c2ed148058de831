// Test helper: a saved FLANN k-means index stream as its parts (the 80-byte header and the
// decompressed body, for an index small enough to fit one LZ4 block), and back, so that tests
// and the fuzz target can damage what FLANN reads while the stream stays well-formed LZ4
// (flann/util/serialization.h's framing: header, first block, a zero size).
#pragma once

#include <lz4.h>

#include <cstdint>
#include <cstring>
#include <optional>
#include <vector>

namespace distinct::test {

constexpr std::size_t kFlannHeader = 80;  // sizeof(flann::IndexHeaderStruct)
constexpr std::size_t kFirstBlockAt = 72;  // ... its first_block_size field

struct FlannParts {
  std::vector<std::uint8_t> header;  // as saved, first_block_size included
  std::vector<std::uint8_t> body;    // the first block, decompressed
};

// The parts of a one-block stream; nothing when it has more blocks or does not decompress.
inline std::optional<FlannParts> split_flann(const std::vector<std::uint8_t>& saved) {
  if (saved.size() < kFlannHeader + 8) return std::nullopt;
  std::uint64_t first = 0;
  std::memcpy(&first, saved.data() + kFirstBlockAt, 8);
  if (first + kFlannHeader + 8 != saved.size()) return std::nullopt;
  FlannParts p;
  p.header.assign(saved.begin(), saved.begin() + kFlannHeader);
  p.body.resize(64 * 1024);
  const int got = LZ4_decompress_safe(reinterpret_cast<const char*>(saved.data() + kFlannHeader),
                                      reinterpret_cast<char*>(p.body.data()), int(first), int(p.body.size()));
  if (got <= 0) return std::nullopt;
  p.body.resize(std::size_t(got));
  return p;
}

// A one-block stream of the parts (the body compressed again, the header's size updated).
inline std::vector<std::uint8_t> join_flann(const FlannParts& p) {
  std::vector<std::uint8_t> out(p.header);
  std::vector<char> packed(std::size_t(LZ4_compressBound(int(p.body.size()))) + 1);
  const int n = LZ4_compress_default(reinterpret_cast<const char*>(p.body.data()), packed.data(), int(p.body.size()),
                                     int(packed.size()));
  const std::uint64_t first = std::uint64_t(n > 0 ? n : 0);
  std::memcpy(out.data() + kFirstBlockAt, &first, 8);
  out.insert(out.end(), packed.begin(), packed.begin() + (n > 0 ? n : 0));
  out.insert(out.end(), 8, 0);  // the end marker
  return out;
}

}  // namespace distinct::test
