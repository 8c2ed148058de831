// Exact distance profiles (paper Sec. 3.3: dist(x, M_l) = min_b |x - x_b|) by blocked matrix
// products: for a block of query rows and a block of whole target meshes, G = Q T^T by
// OpenBLAS sgemm, then |q|^2 + |t|^2 - 2 G reduced to the minimum per target mesh inside the
// block. Only one block of G per thread is ever held. For a set against itself each pair of
// blocks is computed once and reduced both ways (rows per target mesh, columns per query
// mesh), since distances are symmetric. The product only narrows down each nearest
// descriptor: the value is the smallest directly computed distance (exact_distance) among the
// candidates the product cannot tell apart from the nearest (see candidate_tolerance), so it
// does not depend on how rows were blocked, nor on the path (from scratch, incremental,
// other MPI ranks) that computed it. Threads take block pairs from a shared counter and
// run single-threaded sgemm each, so that the reductions run in parallel too.
#include <cblas.h>

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <mutex>

#include "distinct/distinction.h"
#include "util/failure.h"
#include "util/blas.h"
#include "util/parallel.h"

namespace distinct {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Block k covers meshes [starts[k], starts[k+1]); each block holds whole meshes, at most
// `block_rows` rows unless a single mesh is larger.
// A block also starts at mesh `cut1` and at `cut2`.
std::vector<std::size_t> make_blocks(const DescriptorSet& s, std::size_t block_rows, std::size_t cut1 = 0,
                                     std::size_t cut2 = 0) {
  std::vector<std::size_t> starts{0};
  std::size_t rows = 0;
  for (std::size_t l = 0; l < s.meshes(); ++l) {
    const std::size_t n = s.mesh_offsets[l + 1] - s.mesh_offsets[l];
    if ((rows > 0 && rows + n > block_rows) || (l > 0 && (l == cut1 || l == cut2))) {
      starts.push_back(l);
      rows = 0;
    }
    rows += n;
  }
  if (s.meshes() > 0) starts.push_back(s.meshes());
  return starts;
}

std::vector<float> squared_norms(const DescriptorSet& s) {
  std::vector<float> n(s.rows());
  for (std::size_t i = 0; i < s.rows(); ++i) {
    const float* x = s.data.data() + i * s.dimension;
    double acc = 0;
    for (std::size_t k = 0; k < s.dimension; ++k) acc += double(x[k]) * x[k];
    n[i] = float(acc);
  }
  return n;
}

Status check(const DescriptorSet& s, const char* what) {
  if (s.dimension == 0 || s.mesh_offsets.empty() || s.mesh_offsets.front() != 0)
    return Status(ErrorCode::invalid_argument, std::string(what) + ": empty or malformed descriptor set");
  for (std::size_t l = 0; l + 1 < s.mesh_offsets.size(); ++l)
    if (s.mesh_offsets[l + 1] < s.mesh_offsets[l])
      return Status(ErrorCode::invalid_argument, std::string(what) + ": mesh offsets decrease");
  if (s.data.size() != s.rows() * s.dimension)
    return Status(ErrorCode::invalid_argument, std::string(what) + ": data size does not match rows x dimension");
  return {};
}

// Index of the minimum of v[j] - 2 g[j] over j < n, with independent lanes so the loop
// vectorizes without fast-math (ties: the lowest index); `second` gets the second smallest
// value (a tie with the minimum counts), +inf when n < 2.
inline std::size_t lane_argmin(const float* v, const float* g, std::size_t n, float& second) {
  constexpr int W = 16;
  float acc[W], sec[W];
  std::uint32_t arg[W];
  for (int k = 0; k < W; ++k) {
    acc[k] = sec[k] = kInf;
    arg[k] = std::uint32_t(k);
  }
  std::size_t j = 0;
  for (; j + W <= n; j += W)
    for (int k = 0; k < W; ++k) {
      const float x = v[j + k] - 2.0f * g[j + k];
      const bool better = x < acc[k];
      sec[k] = std::min(sec[k], better ? acc[k] : x);
      acc[k] = better ? x : acc[k];
      arg[k] = better ? std::uint32_t(j + k) : arg[k];
    }
  float best = kInf;
  std::size_t where = 0;
  int lane = -1;
  for (int k = 0; k < W; ++k)
    if (acc[k] < best || (acc[k] == best && arg[k] < where)) {
      best = acc[k];
      where = arg[k];
      lane = k;
    }
  second = kInf;
  for (int k = 0; k < W; ++k) second = std::min(second, k == lane ? sec[k] : std::min(sec[k], acc[k]));
  for (; j < n; ++j) {
    const float x = v[j] - 2.0f * g[j];
    if (x < best) {
      second = best;
      best = x;
      where = j;
    } else {
      second = std::min(second, x);
    }
  }
  return where;
}

// |a - b| computed directly: the product formula locates the nearest descriptor, this gives
// its distance without the cancellation of |a|^2 + |b|^2 - 2 a.b (which is ~1e-3 absolute for
// near-identical descriptors), and makes the value independent of how rows were blocked.
inline float exact_distance(const float* a, const float* b, std::size_t d) {
  constexpr int W = 16;
  float acc[W] = {};
  std::size_t k = 0;
  for (; k + W <= d; k += W)
    for (int w = 0; w < W; ++w) {
      const float t = a[k + w] - b[k + w];
      acc[w] += t * t;
    }
  double s = 0;
  for (float x : acc) s += x;
  for (; k < d; ++k) s += double(a[k] - b[k]) * (a[k] - b[k]);
  return float(std::sqrt(s));
}

// How far apart two candidates' product-formula values |t|^2 - 2 q.t may be and still be in
// either order in truth: twice the worst-case rounding of the value (sgemm's dot product of
// length d errs by at most about d u |q| |t| <= d u (|q|^2 + |t|^2) / 2, u = 2^-24; the
// subtraction and the float norms add a few u), plus that of exact_distance itself. Every
// candidate within it of the product's best gets its distance computed directly, so the
// smallest direct distance is found whatever the product's rounding (which differs with the
// block shapes sgemm is called on). `norms` bounds |q|^2 + |t|^2 over the candidates.
inline float candidate_tolerance(std::size_t d, float norms) {
  return float(4 * d + 8) * 0x1p-24f * norms;
}

std::vector<float> max_per_mesh(const DescriptorSet& s, const std::vector<float>& norms) {
  std::vector<float> out(s.meshes(), 0.0f);
  for (std::size_t l = 0; l < s.meshes(); ++l)
    for (std::size_t r = s.mesh_offsets[l]; r < s.mesh_offsets[l + 1]; ++r) out[l] = std::max(out[l], norms[r]);
  return out;
}

struct Job {
  const DescriptorSet& q;
  const DescriptorSet& t;
  const std::vector<float>& qn;
  const std::vector<float>& tn;
  const std::vector<float>& qmax;      // largest squared norm per query mesh
  const std::vector<float>& tmax;      // ... per target mesh
  const std::vector<std::size_t>& qb;  // query blocks (mesh starts)
  const std::vector<std::size_t>& tb;  // target blocks
  float* out;                          // q.rows() x t.meshes()
  float* col_out;                      // columns reduced too: t.rows() x col_stride, or null
  std::size_t col_stride;
  bool symmetric;                      // q and t are the same set (diagonal blocks: rows only)
};

// One block pair: query block a, target block b.
void run_pair(const Job& job, std::size_t a, std::size_t b, std::vector<float>& g, std::vector<float>& colbest,
              std::vector<std::uint32_t>& colarg, std::vector<float>& colsecond) {
  const DescriptorSet& q = job.q;
  const DescriptorSet& t = job.t;
  const std::size_t qm0 = job.qb[a], qm1 = job.qb[a + 1], tm0 = job.tb[b], tm1 = job.tb[b + 1];
  const std::size_t r0 = q.mesh_offsets[qm0], r1 = q.mesh_offsets[qm1];
  const std::size_t c0 = t.mesh_offsets[tm0], c1 = t.mesh_offsets[tm1];
  const std::size_t rq = r1 - r0, rc = c1 - c0, d = q.dimension;
  if (rq == 0 || rc == 0) return;
  g.resize(rq * rc);
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(rq), int(rc), int(d), 1.0f, q.data.data() + r0 * d, int(d),
              t.data.data() + c0 * d, int(d), 0.0f, g.data(), int(rc));
  const std::size_t tmeshes = t.meshes();
  const float* qx = q.data.data();
  const float* tx = t.data.data();
  // Rows: for each query row, its nearest row of each target mesh.
  for (std::size_t i = 0; i < rq; ++i) {
    const float* gi = g.data() + i * rc;
    float* o = job.out + (r0 + i) * tmeshes;
    for (std::size_t l = tm0; l < tm1; ++l) {
      const std::size_t j0 = t.mesh_offsets[l] - c0, j1 = t.mesh_offsets[l + 1] - c0;
      if (j0 == j1) {
        o[l] = kInf;
        continue;
      }
      const float* tn = job.tn.data() + c0;
      float second;
      const std::size_t j = j0 + lane_argmin(tn + j0, gi + j0, j1 - j0, second);
      const float* qi = qx + (r0 + i) * d;
      float best = exact_distance(qi, tx + (c0 + j) * d, d);
      const float limit = (tn[j] - 2.0f * gi[j]) + candidate_tolerance(d, job.qn[r0 + i] + job.tmax[l]);
      if (second <= limit)  // another candidate the product cannot tell from the nearest (rare)
        for (std::size_t k = j0; k < j1; ++k)
          if (k != j && tn[k] - 2.0f * gi[k] <= limit) best = std::min(best, exact_distance(qi, tx + (c0 + k) * d, d));
      o[l] = best;
    }
  }
  if (job.col_out == nullptr || (job.symmetric && a == b)) return;
  // Columns: for each target row, its nearest row of each query mesh (the transposed pairs).
  colbest.resize(rc);
  colsecond.resize(rc);
  colarg.resize(rc);
  for (std::size_t k = qm0; k < qm1; ++k) {
    const std::size_t i0 = q.mesh_offsets[k] - r0, i1 = q.mesh_offsets[k + 1] - r0;
    std::fill(colbest.begin(), colbest.end(), kInf);
    std::fill(colsecond.begin(), colsecond.end(), kInf);
    std::fill(colarg.begin(), colarg.end(), std::uint32_t(i0));
    for (std::size_t i = i0; i < i1; ++i) {
      const float* gi = g.data() + i * rc;
      const float ni = job.qn[r0 + i];
      for (std::size_t j = 0; j < rc; ++j) {
        const float x = ni - 2.0f * gi[j];
        const bool better = x < colbest[j];
        colsecond[j] = std::min(colsecond[j], better ? colbest[j] : x);
        colbest[j] = better ? x : colbest[j];
        colarg[j] = better ? std::uint32_t(i) : colarg[j];
      }
    }
    if (i0 == i1) {
      for (std::size_t j = 0; j < rc; ++j) job.col_out[(c0 + j) * job.col_stride + k] = kInf;
      continue;
    }
    // The candidates within the tolerance of each column's best, by their direct distances.
    for (std::size_t j = 0; j < rc; ++j) {
      const float* tj = tx + (c0 + j) * d;
      float best = exact_distance(tj, qx + (r0 + colarg[j]) * d, d);
      const float limit = colbest[j] + candidate_tolerance(d, job.qmax[k] + job.tn[c0 + j]);
      if (colsecond[j] <= limit)  // rare: walk the column
        for (std::size_t i = i0; i < i1; ++i)
          if (i != colarg[j] && job.qn[r0 + i] - 2.0f * g[i * rc + j] <= limit)
            best = std::min(best, exact_distance(tj, qx + (r0 + i) * d, d));
      job.col_out[(c0 + j) * job.col_stride + k] = best;
    }
  }
}

Status run(const DescriptorSet& q, const DescriptorSet& t, std::span<float> out, std::span<float> reverse,
           const ProfileOptions& o, bool symmetric, bool cross) {
  if (Status s = check(q, "queries"); !s.ok()) return s;
  if (Status s = check(t, "targets"); !s.ok()) return s;
  if (q.dimension != t.dimension) return Status(ErrorCode::invalid_argument, "queries and targets differ in dimension");
  if (out.size() != q.rows() * t.meshes())
    return Status(ErrorCode::invalid_argument, "output must hold query rows x target meshes floats");
  if (cross && reverse.size() != t.rows() * q.meshes())
    return Status(ErrorCode::invalid_argument, "reverse output must hold target rows x query meshes floats");
  if (o.block_rows == 0) return Status(ErrorCode::invalid_argument, "block_rows must be positive");
  if (symmetric && o.chunk_begin > q.meshes()) return Status(ErrorCode::invalid_argument, "chunk begins past the last mesh");
  return detail::guarded([&]() -> Status {
    const std::vector<float> qn = squared_norms(q);
    const std::vector<float> tn = symmetric ? qn : squared_norms(t);
    const std::vector<float> qmax = max_per_mesh(q, qn);
    const std::vector<float> tmax = symmetric ? qmax : max_per_mesh(t, tn);
    const std::size_t chunk_end = std::min(o.chunk_end, q.meshes());
    const std::vector<std::size_t> qb = make_blocks(q, o.block_rows, o.chunk_begin, chunk_end);
    const std::vector<std::size_t> tb = symmetric ? qb : make_blocks(t, o.block_rows);
    std::vector<std::pair<std::size_t, std::size_t>> pairs;
    for (std::size_t a = 0; a + 1 < qb.size(); ++a) {
      if (symmetric && (qb[a] < o.chunk_begin || qb[a] >= chunk_end)) continue;
      for (std::size_t b = symmetric ? a : 0; b + 1 < tb.size(); ++b) pairs.emplace_back(a, b);
    }
    const Job job{q, t, qn, tn, qmax, tmax, qb, tb, out.data(),
                  symmetric ? out.data() : cross ? reverse.data() : nullptr,
                  symmetric ? t.meshes() : q.meshes(), symmetric};
    const detail::SingleThreadedBlas single_threaded_blas;
    struct alignas(64) Scratch {  // per worker, on its own cache line
      std::vector<float> g, colbest, colsecond;
      std::vector<std::uint32_t> colarg;
    };
    std::vector<Scratch> scratch(std::max(1u, o.threads));
    detail::parallel_for(pairs.size(), o.threads, 1, [&](std::size_t p, std::size_t, unsigned w) {
      run_pair(job, pairs[p].first, pairs[p].second, scratch[w].g, scratch[w].colbest, scratch[w].colarg, scratch[w].colsecond);
    });
    return Status();
  });
}

}  // namespace

Status distance_profiles(const DescriptorSet& queries, const DescriptorSet& targets, std::span<float> out,
                         const ProfileOptions& options) {
  return run(queries, targets, out, {}, options, false, false);
}

Status cross_distance_profiles(const DescriptorSet& queries, const DescriptorSet& targets, std::span<float> out,
                               std::span<float> reverse, const ProfileOptions& options) {
  return run(queries, targets, out, reverse, options, false, true);
}

Status self_distance_profiles(const DescriptorSet& set, std::span<float> out, const ProfileOptions& options) {
  return run(set, set, out, {}, options, true, false);
}

}  // namespace distinct
