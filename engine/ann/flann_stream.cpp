// Checks a saved FLANN 1.9.2 k-means index stream completely before FLANN reads it (issue 38
// item 3). FLANN trusts its stream: a malformed one throws inside the loader, whose archive
// destructor then throws again (std::terminate), allocates what a damaged count says, or
// builds a tree whose point numbers index past the dataset (a crash at the first search). So
// the stream is decompressed here exactly as FLANN's LoadArchive does it
// (flann/util/serialization.h: an uncompressed IndexHeaderStruct, LZ4 blocks of up to
// BLOCK_BYTES in a double buffer, each later block after its compressed size, a zero size at
// the end; a value never straddles two blocks) and walked field by field as
// NNIndex::serialize and KMeansIndex::serialize read it (flann/algorithms/nn_index.h,
// kmeans_index.h). Accepted is only what a build of ours saves: no dataset in the stream, no
// removed points, every point in exactly one leaf, exactly `branching` children per inner node, a
// bounded depth, and nothing after the end marker. Then FLANN's own load cannot fail.
#include "ann/flann_stream.h"

#include <flann/flann.hpp>
#include <lz4.h>

#include <cstring>
#include <vector>

namespace distinct::detail {

namespace {

constexpr std::size_t kMaxDepth = 2048;  // far deeper than any tree a build makes (log_2 n at worst)

// FLANN's LoadArchive, with every read bounds-checked and every failure a message.
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> raw) : raw_(raw), buffers_(2 * BLOCK_BYTES) {}

  // The header and the first block (LoadArchive::initBlock).
  bool start(std::string& why) {
    const std::size_t head = sizeof(flann::IndexHeaderStruct);
    flann::IndexHeaderStruct h;
    if (raw_.size() < head) return fail(why, "shorter than its header");
    std::memcpy(&h, raw_.data(), head);
    at_ = head;
    LZ4_setStreamDecode(&lz4_, nullptr, 0);
    buffer_ = buffers_.data();
    std::memcpy(buffer_, raw_.data(), head);
    if (!load_block(buffer_ + head, h.first_block_size, why)) return false;
    block_ += head;
    ptr_ = 0;
    return true;
  }

  // `size` bytes of the next value (LoadArchive::load and preparePtr).
  bool read(void* out, std::size_t size, std::string& why) {
    if (ptr_ + size > block_) {
      buffer_ = buffer_ == buffers_.data() ? buffers_.data() + BLOCK_BYTES : buffers_.data();
      std::size_t compressed = 0;
      if (!raw(&compressed, sizeof compressed) || compressed == 0) return fail(why, "ends inside a value");
      if (!load_block(buffer_, compressed, why)) return false;
      ptr_ = 0;
      if (size > block_) return fail(why, "a value is longer than its block");
    }
    std::memcpy(out, buffer_ + ptr_, size);
    ptr_ += size;
    return true;
  }
  template <typename T>
  bool value(T& v, std::string& why) {
    return read(&v, sizeof v, why);
  }
  // A binary object (LoadArchive::load_binary): whole blocks, then the rest.
  bool skip_binary(std::size_t size, std::string& why) {
    std::vector<char> chunk(std::min<std::size_t>(size, BLOCK_BYTES));
    while (size > BLOCK_BYTES) {
      if (!read(chunk.data(), BLOCK_BYTES, why)) return false;
      size -= BLOCK_BYTES;
    }
    return read(chunk.data(), size, why);
  }
  // LoadArchive::endBlock's zero size, and nothing after it.
  bool finish(std::string& why) {
    std::size_t zero = 1;
    if (!raw(&zero, sizeof zero) || zero != 0) return fail(why, "no end marker after the tree");
    if (at_ != raw_.size()) return fail(why, "bytes after the end marker");
    return true;
  }

  static bool fail(std::string& why, const std::string& what) {
    why = what;
    return false;
  }

 private:
  bool raw(void* out, std::size_t size) {
    if (raw_.size() - at_ < size) return false;
    std::memcpy(out, raw_.data() + at_, size);
    at_ += size;
    return true;
  }
  // LoadArchive::loadBlock.
  bool load_block(char* into, std::size_t compressed, std::string& why) {
    if (compressed >= std::size_t(LZ4_COMPRESSBOUND(BLOCK_BYTES))) return fail(why, "a block's size is too large");
    if (raw_.size() - at_ < compressed) return fail(why, "truncated inside a block");
    const int got = LZ4_decompress_safe_continue(&lz4_, reinterpret_cast<const char*>(raw_.data() + at_), into,
                                                 int(compressed), BLOCK_BYTES);
    if (got <= 0) return fail(why, "a block does not decompress");
    at_ += compressed;
    block_ = std::size_t(got);
    return true;
  }

  std::span<const std::uint8_t> raw_;
  std::size_t at_ = 0;            // next byte of raw_
  std::vector<char> buffers_;     // the two block buffers (each block may refer to the previous)
  char* buffer_ = nullptr;        // the current block
  std::size_t block_ = 0;         // bytes in the current block
  std::size_t ptr_ = 0;           // next byte of the current block
  LZ4_streamDecode_t lz4_{};
};

}  // namespace

Status check_kmeans_stream(std::span<const std::uint8_t> saved, std::size_t points, std::size_t dimension) {
  std::string why;
  auto corrupt = [&] { return Status(ErrorCode::corruption, "index: " + why); };
  Reader r(saved);
  if (!r.start(why)) return corrupt();
  // NNIndex::serialize: the header again (the very bytes the caller checked: the block holds
  // a copy of them), then sizes and flags.
  if (!r.skip_binary(sizeof(flann::IndexHeaderStruct), why)) return corrupt();
  std::size_t size = 0, veclen = 0, size_at_build = 0, last_id = 0, ids = 0, removed_count = 0;
  // FLANN's bools, read as the bytes they are (a bool holding another value than 0 or 1 is
  // undefined behaviour to read, here and in FLANN): ours are always 0.
  std::uint8_t save_dataset = 1, removed = 1;
  if (!r.value(size, why) || !r.value(veclen, why) || !r.value(size_at_build, why) || !r.value(save_dataset, why))
    return corrupt();
  if (size != points || veclen != dimension || size_at_build != points)
    return Status(ErrorCode::corruption, "index: its sizes do not match its header");
  if (save_dataset) return Status(ErrorCode::corruption, "index: holds a dataset (ours never do)");
  if (!r.value(last_id, why) || !r.value(ids, why)) return corrupt();
  if (ids > points) return Status(ErrorCode::corruption, "index: more point ids than points");
  for (std::size_t i = 0; i < ids; ++i)
    if (std::size_t id = 0; !r.value(id, why)) return corrupt();
  if (!r.value(removed, why)) return corrupt();
  if (removed) return Status(ErrorCode::corruption, "index: has removed points (ours never do)");
  if (!r.value(removed_count, why)) return corrupt();
  if (removed_count != 0) return Status(ErrorCode::corruption, "index: counts removed points");
  // KMeansIndex::serialize.
  int branching = 0, iterations = 0, memory = 0, centres = 0;
  float cb_index = 0;
  if (!r.value(branching, why) || !r.value(iterations, why) || !r.value(memory, why) || !r.value(cb_index, why) ||
      !r.value(centres, why))
    return corrupt();
  if (branching < 2 || iterations < -1 || centres < flann::FLANN_CENTERS_RANDOM || centres > flann::FLANN_CENTERS_GROUPWISE)
    return Status(ErrorCode::corruption, "index: bad k-means parameters");
  // The tree, depth first (KMeansIndex::Node::serialize): every node's pivot, radius,
  // variance, size and child count; a leaf's point numbers, each point in one leaf only.
  std::vector<char> placed(points, 0);
  std::size_t placed_count = 0;
  std::vector<std::size_t> pending{1};  // children still to read at each open level
  while (!pending.empty()) {
    if (pending.back() == 0) {
      pending.pop_back();
      continue;
    }
    --pending.back();
    if (pending.size() > kMaxDepth) return Status(ErrorCode::corruption, "index: the tree is too deep");
    float radius = 0, variance = 0;
    int node_size = 0;
    std::size_t children = 0;
    if (!r.skip_binary(dimension * sizeof(float), why) || !r.value(radius, why) || !r.value(variance, why) ||
        !r.value(node_size, why) || !r.value(children, why))
      return corrupt();
    // FLANN's search visits `branching` children of every inner node (exploreNodeBranches), and a
    // build makes exactly that many (or a leaf).
    if (children != 0 && children != std::size_t(branching))
      return Status(ErrorCode::corruption, "index: an inner node without exactly `branching` children");
    // A node's size is the points under it (KMeansIndex::computeClustering): a leaf's search
    // loops over `size` of its points, so it must be their count.
    if (node_size < 0 || std::size_t(node_size) > points || (pending.size() == 1 && std::size_t(node_size) != points))
      return Status(ErrorCode::corruption, "index: a node's size is out of range");
    if (children > 0) {
      pending.push_back(children);
      continue;
    }
    std::size_t count = 0;
    if (!r.value(count, why)) return corrupt();
    if (count != std::size_t(node_size)) return Status(ErrorCode::corruption, "index: a leaf's size is not its point count");
    if (count > points - placed_count) return Status(ErrorCode::corruption, "index: its leaves hold more points than it has");
    for (std::size_t i = 0; i < count; ++i) {
      std::size_t id = 0;
      if (!r.value(id, why)) return corrupt();
      if (id >= points || placed[id]) return Status(ErrorCode::corruption, "index: a leaf holds a point number out of range or twice");
      placed[id] = 1;
      ++placed_count;
    }
  }
  if (placed_count != points) return Status(ErrorCode::corruption, "index: its leaves miss points");
  if (!r.finish(why)) return corrupt();
  return Status();
}

}  // namespace distinct::detail
