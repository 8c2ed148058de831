// IVF-PQ candidates for AnnIndex (Jegou, Douze & Schmid, TPAMI 2011, "Product Quantization
// for Nearest Neighbor Search"; faiss 1.7.3, Johnson, Douze & Jegou 2019). A coarse k-means
// quantizer splits the points into lists; each point's residual to its list's centre is coded
// by a product quantizer; a query probes its nearest lists and ranks their points by code.
// AnnIndex re-ranks the candidates exactly (flann_index.cpp), so codes decide only which
// points are candidates, never a distance. docs/scale.md "Which index library" measures it
// against FLANN's k-means tree.
//
// Stored as our own plain arrays, not faiss's stream: faiss reads an index with few checks
// (a damaged count allocates or reads out of bounds), so load() checks everything and builds
// the faiss objects from the checked arrays. Layout (little-endian, as the machine's):
//   "DIVFPQ1\0", u64 dimension, points, lists, subquantizers, bits;
//   f32 coarse centres [lists x dimension]; f32 PQ centres [subquantizers x 2^bits x dimension/subquantizers];
//   per list: u64 count, then u32 point numbers [count], then the codes [count x code bytes].
#include "ann/ivfpq.h"

#include <faiss/IndexFlat.h>
#include <faiss/IndexIVFPQ.h>
#include <faiss/impl/FaissException.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>

#include "util/blas.h"
#include "util/failure.h"

namespace distinct::detail {

namespace {

constexpr char kMagic[8] = {'D', 'I', 'V', 'F', 'P', 'Q', '1', '\0'};
constexpr std::size_t kMinPoints = 78;  // 39 training points for each of 2 codes (faiss's minimum)

struct Sizes {
  std::size_t lists = 0, subquantizers = 0, bits = 0;
};

// ~4 sqrt(n) lists (at least 64), each trained from at least 39 points; the largest
// subquantizer count up to 64 dividing the dimension; 8-bit codes where the training sample
// holds 39 points for each of their 256 centres, fewer bits below.
Sizes choose(std::size_t n, std::size_t d, const AnnParams& p) {
  Sizes s;
  s.lists = p.lists > 0 ? std::size_t(p.lists)
                        : std::max<std::size_t>(1, std::min(std::max<std::size_t>(64, std::size_t(4 * std::sqrt(double(n)))), n / 39));
  if (p.subquantizers > 0) {
    s.subquantizers = std::size_t(p.subquantizers);
  } else {
    for (std::size_t m = std::min<std::size_t>(64, d); m >= 1; --m)
      if (d % m == 0) {
        s.subquantizers = m;
        break;
      }
  }
  const std::size_t train = std::min(n, s.lists * 64);
  s.bits = p.bits > 0 ? std::size_t(p.bits) : 1;
  if (p.bits <= 0)
    while (s.bits < 8 && 39 * (std::size_t(1) << (s.bits + 1)) <= train) ++s.bits;
  return s;
}

// Reads little pieces of a byte span, failing (not reading) past its end.
struct Reader {
  std::span<const std::uint8_t> in;
  std::size_t at = 0;
  bool take(void* out, std::size_t bytes) {
    if (bytes == 0) return true;  // an empty list's arrays may be null: memcpy must not see them
    if (bytes > in.size() - at) return false;
    std::memcpy(out, in.data() + at, bytes);
    at += bytes;
    return true;
  }
};

template <typename T>
void put(std::vector<std::uint8_t>& out, const T* v, std::size_t count) {
  const std::size_t at = out.size(), bytes = count * sizeof(T);
  if (bytes == 0) return;
  out.resize(at + bytes);
  std::memcpy(out.data() + at, v, bytes);
}

}  // namespace

struct IvfPq::Impl {
  std::size_t d = 0, n = 0;
  std::unique_ptr<faiss::IndexFlatL2> quantizer;  // declared first: destroyed after the index using it
  std::unique_ptr<faiss::IndexIVFPQ> ivf;
};

IvfPq::IvfPq() : impl_(std::make_unique<Impl>()) {}

// An untrained index of n points of dimension d (faiss may throw).
std::unique_ptr<IvfPq> IvfPq::make(std::size_t n, std::size_t d, std::size_t lists, std::size_t sub, std::size_t bits,
                                   const float* centres) {
  std::unique_ptr<IvfPq> out(new IvfPq());
  Impl& m = *out->impl_;
  m.d = d;
  m.n = n;
  m.quantizer = std::make_unique<faiss::IndexFlatL2>(int(d));
  if (centres != nullptr) m.quantizer->add(faiss::Index::idx_t(lists), centres);
  m.ivf = std::make_unique<faiss::IndexIVFPQ>(m.quantizer.get(), d, lists, sub, bits);
  return out;
}
IvfPq::~IvfPq() = default;

Result<std::unique_ptr<IvfPq>> IvfPq::build(const float* points, std::size_t n, std::size_t d, const AnnParams& params) {
  if (n < kMinPoints)
    return Status(ErrorCode::invalid_argument, "ivfpq index: needs at least " + std::to_string(kMinPoints) + " points, has " +
                                                   std::to_string(n) + " (use the kmeans index)");
  const Sizes s = choose(n, d, params);
  if (s.subquantizers == 0 || d % s.subquantizers != 0 || s.bits > 8 || s.lists > n)
    return Status(ErrorCode::invalid_argument, "ivfpq index: " + std::to_string(s.subquantizers) +
                                                   " subquantizers must divide the dimension " + std::to_string(d) +
                                                   ", bits be 1..8 and lists at most the points");
  try {
    std::unique_ptr<IvfPq> out = make(n, d, s.lists, s.subquantizers, s.bits, nullptr);
    Impl& m = *out->impl_;
    m.ivf->cp.seed = 20071;  // faiss's k-means samples and initializes from this seed
    m.ivf->pq.cp.seed = 20071;
    const std::size_t train = std::min(n, s.lists * 64);
    std::vector<float> sample(train * d);
    for (std::size_t i = 0; i < train; ++i) std::memcpy(&sample[i * d], points + (i * (n / train)) * d, d * sizeof(float));
    // One build at a time, with one-threaded OpenBLAS: its products then do not depend on
    // how many cores the machine has, and faiss's OpenMP splits leave no sum order to chance
    // (each centre's sum is one thread's): the same points give the same bytes.
    static std::mutex one_build;
    const std::lock_guard<std::mutex> lock(one_build);
    const SingleThreadedBlas single;
    m.ivf->train(faiss::Index::idx_t(train), sample.data());
    m.ivf->add(faiss::Index::idx_t(n), points);
    return out;
  } catch (const std::exception& e) {  // faiss::FaissException, bad_alloc
    return Status(ErrorCode::internal, std::string("faiss could not build the ivfpq index: ") + e.what());
  }
}

std::vector<std::uint8_t> IvfPq::save() const {
  const faiss::IndexIVFPQ& ivf = *impl_->ivf;
  std::vector<std::uint8_t> out;
  put(out, kMagic, sizeof kMagic);
  const std::uint64_t head[5] = {impl_->d, impl_->n, ivf.nlist, ivf.pq.M, ivf.pq.nbits};
  put(out, head, 5);
  std::vector<float> centres(ivf.nlist * impl_->d);
  impl_->quantizer->reconstruct_n(0, faiss::Index::idx_t(ivf.nlist), centres.data());
  put(out, centres.data(), centres.size());
  put(out, ivf.pq.centroids.data(), ivf.pq.centroids.size());
  std::vector<std::uint32_t> ids;
  for (std::size_t l = 0; l < ivf.nlist; ++l) {
    const std::uint64_t count = ivf.invlists->list_size(l);
    put(out, &count, 1);
    const faiss::Index::idx_t* list_ids = ivf.invlists->get_ids(l);
    ids.assign(list_ids, list_ids + count);
    ivf.invlists->release_ids(l, list_ids);
    put(out, ids.data(), ids.size());
    const std::uint8_t* codes = ivf.invlists->get_codes(l);
    put(out, codes, count * ivf.code_size);
    ivf.invlists->release_codes(l, codes);
  }
  return out;
}

Result<std::unique_ptr<IvfPq>> IvfPq::load(std::span<const std::uint8_t> saved, std::size_t n, std::size_t d,
                                           const AnnParams& params) {
  Reader r{saved};
  char magic[8];
  if (!r.take(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof magic) != 0)
    return Status(ErrorCode::corruption, "index: not an ivfpq index (bad signature)");
  std::uint64_t head[5];
  if (!r.take(head, sizeof head)) return Status(ErrorCode::corruption, "index: ivfpq header truncated");
  const auto [hd, hn, lists, sub, bits] = head;
  if (hd != d || hn != n)
    return Status(ErrorCode::corruption, "index: ivfpq of " + std::to_string(hn) + " points of dimension " + std::to_string(hd) +
                                             ", expected " + std::to_string(n) + " of " + std::to_string(d));
  if (lists == 0 || lists > n || sub == 0 || d % sub != 0 || bits == 0 || bits > 8)
    return Status(ErrorCode::corruption, "index: ivfpq sizes out of range");
  if ((params.lists > 0 && std::uint64_t(params.lists) != lists) || (params.subquantizers > 0 && std::uint64_t(params.subquantizers) != sub) ||
      (params.bits > 0 && std::uint64_t(params.bits) != bits))
    return Status(ErrorCode::corruption, "index: ivfpq built with other sizes than " + params.describe());
  const std::size_t ksub = std::size_t(1) << bits, code_size = (sub * bits + 7) / 8;
  std::vector<float> centres(lists * d), pq_centres(ksub * d);
  if (!r.take(centres.data(), centres.size() * sizeof(float)) || !r.take(pq_centres.data(), pq_centres.size() * sizeof(float)))
    return Status(ErrorCode::corruption, "index: ivfpq centres truncated");
  for (const std::vector<float>* v : {&centres, &pq_centres})
    if (!std::all_of(v->begin(), v->end(), [](float x) { return std::isfinite(x); }))
      return Status(ErrorCode::corruption, "index: ivfpq centre not finite");
  std::vector<std::vector<std::uint32_t>> ids(lists);
  std::vector<std::vector<std::uint8_t>> codes(lists);
  std::vector<char> seen(n, 0);
  for (std::size_t l = 0; l < lists; ++l) {
    std::uint64_t count = 0;
    if (!r.take(&count, sizeof count) || count > n) return Status(ErrorCode::corruption, "index: ivfpq list size out of range");
    ids[l].resize(count);
    codes[l].resize(count * code_size);
    if (!r.take(ids[l].data(), count * sizeof(std::uint32_t)) || !r.take(codes[l].data(), codes[l].size()))
      return Status(ErrorCode::corruption, "index: ivfpq list truncated");
    for (std::uint32_t id : ids[l]) {
      if (id >= n || seen[id]) return Status(ErrorCode::corruption, "index: ivfpq point " + std::to_string(id) + " out of range or listed twice");
      seen[id] = 1;
    }
  }
  if (r.at != saved.size()) return Status(ErrorCode::corruption, "index: ivfpq has bytes past its lists");
  if (!std::all_of(seen.begin(), seen.end(), [](char c) { return c != 0; }))
    return Status(ErrorCode::corruption, "index: ivfpq lists miss a point");
  try {
    std::unique_ptr<IvfPq> out = make(n, d, lists, sub, bits, centres.data());
    Impl& m = *out->impl_;
    m.ivf->pq.centroids = std::move(pq_centres);
    m.ivf->is_trained = true;
    m.ivf->precompute_table();
    std::vector<faiss::Index::idx_t> wide;
    for (std::size_t l = 0; l < lists; ++l) {
      wide.assign(ids[l].begin(), ids[l].end());
      if (!wide.empty()) m.ivf->invlists->add_entries(l, wide.size(), wide.data(), codes[l].data());
    }
    m.ivf->ntotal = faiss::Index::idx_t(n);
    return out;
  } catch (const std::exception& e) {
    return Status(ErrorCode::corruption, std::string("index: faiss could not take the ivfpq arrays: ") + e.what());
  }
}

void IvfPq::search(const float* queries, std::size_t rows, std::size_t candidates, int probes, std::size_t* ids) const {
  // One query a call, on this thread alone: faiss's coarse search takes a BLAS product for
  // batches of 20 queries or more and a direct loop below, and the two can round apart, so a
  // list would depend on its batch (and so on the MPI split); single queries always loop.
  // The caller's OpenMP setting (the calling thread may build an index next) is restored.
  struct OneOmpThread {
    int saved = omp_get_max_threads();
    OneOmpThread() { omp_set_num_threads(1); }
    ~OneOmpThread() { omp_set_num_threads(saved); }
  } one;
  faiss::SearchParametersIVF sp;
  sp.nprobe = std::size_t(std::max(1, probes));
  std::vector<float> dist(candidates);
  std::vector<faiss::Index::idx_t> got(candidates);
  for (std::size_t q = 0; q < rows; ++q) {
    impl_->ivf->search(1, queries + q * impl_->d, faiss::Index::idx_t(candidates), dist.data(), got.data(), &sp);
    for (std::size_t j = 0; j < candidates; ++j) ids[q * candidates + j] = got[j] < 0 ? SIZE_MAX : std::size_t(got[j]);
  }
}

}  // namespace distinct::detail
