// libFuzzer target: a stored FLANN index stream damaged while its LZ4 framing stays sound (as
// one with a matching checksum would be, issue 38 item 3). A small k-means index (64 points,
// branching 4: several levels) is built once; each input is a list of edits, 3 bytes each
// (offset low, offset high, value), applied to the stream's decompressed body (first input
// byte even) or to the compressed stream itself (odd); the result goes to AnnIndex::load, and
// an index that loads is searched. Loading must be ok or corruption; nothing may abort, read
// out of bounds or crash. An input whose first byte has bit 1 set edits an ivfpq index's
// saved arrays instead (200 points: 64 lists of 3-bit codes), which load() checks before faiss
// gets them.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "distinct/ann.h"
#include "flann_framing.h"

namespace {

using namespace distinct;

constexpr std::size_t kPoints = 64, kDim = 8, kIvfPoints = 200;

struct Template {
  std::vector<float> data;
  AnnParams params;
  std::vector<std::uint8_t> saved;
  test::FlannParts parts;
};

const Template& base() {
  static const Template t = [] {
    Template b;
    b.data.resize(kPoints * kDim);
    std::uint32_t x = 12345;
    for (float& v : b.data) {
      x = x * 1664525u + 1013904223u;
      v = float(x >> 8) / float(1 << 24);
    }
    b.params.branching = 4;
    b.saved = AnnIndex::build(b.data, kDim, b.params).value().save().value();
    b.parts = test::split_flann(b.saved).value();
    return b;
  }();
  return t;
}

struct IvfTemplate {
  std::vector<float> data;
  AnnParams params;
  std::vector<std::uint8_t> saved;
};

const IvfTemplate& ivf_base() {
  static const IvfTemplate t = [] {
    IvfTemplate b;
    b.data.resize(kIvfPoints * kDim);
    std::uint32_t x = 54321;
    for (float& v : b.data) {
      x = x * 1664525u + 1013904223u;
      v = float(x >> 8) / float(1 << 24);
    }
    b.params.kind = AnnParams::Kind::ivfpq;
    b.saved = AnnIndex::build(b.data, kDim, b.params).value().save().value();
    return b;
  }();
  return t;
}

// The input's edits (3 bytes each after the first: offset low, offset high, value; offset
// 0xFFFF cuts `value` bytes off the end) applied to `target`.
void apply_edits(const std::uint8_t* bytes, std::size_t size, std::vector<std::uint8_t>& target) {
  for (std::size_t i = 1; i + 3 <= size; i += 3) {
    const std::size_t at = std::size_t(bytes[i]) | std::size_t(bytes[i + 1]) << 8;
    if (at < target.size()) target[at] = bytes[i + 2];
    else if (at == 0xFFFF) target.resize(target.size() - std::min<std::size_t>(target.size(), bytes[i + 2]));
  }
}

// Loading is ok or corruption; a loaded index is searched and returns only its own points.
int load_and_search(const std::vector<std::uint8_t>& stream, const std::vector<float>& data, const AnnParams& params,
                    std::size_t points, int checks) {
  Result<AnnIndex> r = AnnIndex::load(stream, data, kDim, params, points);
  if (!r.ok()) {
    if (r.status().code() != ErrorCode::corruption) std::abort();
    return 0;
  }
  std::vector<std::size_t> ids(4);
  std::vector<float> d(4);
  if (!r->knn(std::span<const float>(data).first(kDim), 4, checks, ids, d).ok()) std::abort();
  for (std::size_t id : ids)
    if (id >= points && id != SIZE_MAX) std::abort();
  return 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  if (size == 0) return 0;
  if (bytes[0] & 2) {
    const IvfTemplate& t = ivf_base();
    std::vector<std::uint8_t> stream = t.saved;
    apply_edits(bytes, size, stream);
    return load_and_search(stream, t.data, t.params, kIvfPoints, 8);
  }
  const Template& t = base();
  const bool raw = bytes[0] & 1;
  std::vector<std::uint8_t> stream;
  test::FlannParts parts = t.parts;
  if (raw) {
    stream = t.saved;
    apply_edits(bytes, size, stream);
  } else {
    apply_edits(bytes, size, parts.body);
    stream = test::join_flann(parts);
  }
  return load_and_search(stream, t.data, t.params, kPoints, 32);
}
