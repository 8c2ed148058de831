// A learned linear map of descriptors: KISSME (Koestinger et al., CVPR 2012) over pairs mined
// by nearest neighbours (distinct/projection.h), the file format, and applying it.
#include "distinct/projection.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "util/atomic_file.h"
#include "util/blas.h"
#include "util/failure.h"
#include "util/parallel.h"
#include "util/sha256.h"

namespace distinct {

namespace {

constexpr const char* kMagic = "distinct-projection";
constexpr std::size_t kMaxDim = 65536;
constexpr std::size_t kMaxTrained = 100000000;  // hashes a file may name (6.5 GB of them)

}  // namespace

std::string Projection::id() const {
  detail::Sha256 h;
  const std::uint64_t dims[2] = {input, output};
  h.update(dims, sizeof dims);
  h.update(matrix.data(), matrix.size() * sizeof(float));
  return h.hex();
}

void Projection::apply(const float* in, float* out) const {
  std::fill(out, out + output, 0.0f);
  for (std::size_t i = 0; i < input; ++i) {
    const float x = in[i];
    const float* row = matrix.data() + i * output;
    for (std::size_t j = 0; j < output; ++j) out[j] += x * row[j];
  }
}

Status validate(const Projection& p) {
  if (p.input < 1 || p.input > kMaxDim || p.output < 1 || p.output > p.input)
    return Status(ErrorCode::invalid_argument, "projection must map 1..65536 dimensions to at most as many, not " +
                                                   std::to_string(p.input) + " -> " + std::to_string(p.output));
  if (p.matrix.size() != p.input * p.output)
    return Status(ErrorCode::invalid_argument, "projection matrix has " + std::to_string(p.matrix.size()) +
                                                   " entries, not " + std::to_string(p.input * p.output));
  for (float v : p.matrix)
    if (!std::isfinite(v)) return Status(ErrorCode::invalid_argument, "projection matrix has a non-finite entry");
  for (std::size_t i = 0; i < p.trained_on.size(); ++i) {
    if (!detail::is_sha256_hex(p.trained_on[i]))
      return Status(ErrorCode::invalid_argument, "projection's training mesh " + std::to_string(i + 1) +
                                                     " is not a 64-digit lowercase hex content hash: '" + p.trained_on[i].substr(0, 80) + "'");
    if (i > 0 && !(p.trained_on[i - 1] < p.trained_on[i]))
      return Status(ErrorCode::invalid_argument, "projection's training meshes are not sorted and unique (at " +
                                                     std::to_string(i + 1) + ")");
  }
  return {};
}

Result<Projection> read_projection(const std::string& path) {
  return detail::guarded([&]() -> Result<Projection> {
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status(ErrorCode::not_found, path + ": cannot open the projection file");
    std::string header;
    if (!std::getline(in, header) || header.size() > 200)
      return Status(ErrorCode::parse_error, path + ": not a projection file (no header line)");
    std::istringstream h(header);
    std::string magic, rest;
    int version = 0;
    long long input = 0, output = 0, trained = 0;
    if (!(h >> magic >> version) || magic != kMagic)
      return Status(ErrorCode::parse_error, path + ": not a projection file (expected '" + std::string(kMagic) +
                                                " 2 INPUT OUTPUT MESHES' on the first line)");
    if (version != 1 && version != 2)
      return Status(ErrorCode::not_supported, path + ": projection format version " + std::to_string(version) +
                                                  " (this build reads 1 and 2)");
    if (!(h >> input >> output) || (version == 2 && !(h >> trained)) || (h >> rest))
      return Status(ErrorCode::parse_error, path + ": bad header line '" + header + "' (expected '" + std::string(kMagic) +
                                                (version == 1 ? " 1 INPUT OUTPUT')" : " 2 INPUT OUTPUT MESHES')"));
    if (input < 1 || output < 1 || std::size_t(input) > kMaxDim || output > input)
      return Status(ErrorCode::parse_error, path + ": bad dimensions " + std::to_string(input) + " x " + std::to_string(output));
    if (trained < 0 || std::size_t(trained) > kMaxTrained)
      return Status(ErrorCode::parse_error, path + ": bad count of training meshes " + std::to_string(trained));
    Projection p;
    p.input = std::size_t(input);
    p.output = std::size_t(output);
    std::string line;
    for (long long i = 0; i < trained; ++i) {
      if (!std::getline(in, line) || !detail::is_sha256_hex(line))
        return Status(ErrorCode::parse_error, path + ": training mesh " + std::to_string(i + 1) + " of " + std::to_string(trained) +
                                                  " is not a line of one 64-digit lowercase hex content hash");
      p.trained_on.push_back(line);
    }
    p.matrix.resize(p.input * p.output);
    in.read(reinterpret_cast<char*>(p.matrix.data()), std::streamsize(p.matrix.size() * sizeof(float)));
    if (std::size_t(in.gcount()) != p.matrix.size() * sizeof(float))
      return Status(ErrorCode::parse_error, path + ": truncated: " + std::to_string(in.gcount()) + " of " +
                                                std::to_string(p.matrix.size() * sizeof(float)) + " matrix bytes");
    if (in.peek() != std::char_traits<char>::eof())
      return Status(ErrorCode::parse_error, path + ": bytes after the matrix");
    if (Status s = validate(p); !s.ok()) return Status(ErrorCode::parse_error, path + ": " + s.message());
    return p;
  });
}

Status write_projection(const Projection& p, const std::string& path) {
  if (Status s = validate(p); !s.ok()) return s;
  return detail::guarded([&]() -> Status {
    return detail::write_atomically(path, [&](std::ostream& out) {
      if (p.trained_on.empty()) {
        out << kMagic << " 1 " << p.input << ' ' << p.output << '\n';
      } else {
        out << kMagic << " 2 " << p.input << ' ' << p.output << ' ' << p.trained_on.size() << '\n';
        for (const std::string& h : p.trained_on) out << h << '\n';
      }
      out.write(reinterpret_cast<const char*>(p.matrix.data()), std::streamsize(p.matrix.size() * sizeof(float)));
    });
  });
}

namespace {

using MatD = Eigen::MatrixXd;

// For each sampled row: the difference to its nearest row in another mesh of its class
// (pos) and to its nearest row of another class (neg), appended as rows of dim doubles.
void mine(const LabelledDescriptors& d, const std::vector<std::size_t>& picked, unsigned threads,
          std::vector<double>& pos, std::vector<double>& neg) {
  const std::size_t n = d.rows, dim = d.dim;
  // Sampled rows per product: 256, fewer where a block's distances would pass 256 MB.
  const std::size_t block = std::clamp<std::size_t>((std::size_t{1} << 26) / std::max<std::size_t>(n, 1), 16, 256);
  std::vector<float> norms(n);
  for (std::size_t r = 0; r < n; ++r) {
    double s = 0;
    for (std::size_t k = 0; k < dim; ++k) s += double(d.values[r * dim + k]) * d.values[r * dim + k];
    norms[r] = float(s);
  }
  std::vector<std::size_t> best_pos(picked.size()), best_neg(picked.size());
  detail::SingleThreadedBlas one_thread;
  detail::parallel_for(picked.size(), threads, block, [&](std::size_t b, std::size_t e, unsigned) {
    const std::size_t m = e - b;
    std::vector<float> q(m * dim), dots(m * n);
    for (std::size_t i = 0; i < m; ++i) std::memcpy(&q[i * dim], d.values + picked[b + i] * dim, dim * sizeof(float));
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(m), int(n), int(dim), 1.0f, q.data(), int(dim),
                d.values, int(dim), 0.0f, dots.data(), int(n));
    for (std::size_t i = 0; i < m; ++i) {
      const std::size_t self = picked[b + i];
      const std::uint32_t own = d.mesh[self];
      const int cls = d.labels[own];
      float bp = std::numeric_limits<float>::infinity(), bn = bp;
      std::size_t ip = n, in = n;
      const float* row = &dots[i * n];
      for (std::size_t r = 0; r < n; ++r) {
        const std::uint32_t mr = d.mesh[r];
        if (mr == own) continue;
        const int c = d.labels[mr];
        if (c < 0) continue;
        const float dist = norms[r] - 2 * row[r];  // + |q|^2, the same for every r
        if (c == cls) {
          if (dist < bp) bp = dist, ip = r;
        } else if (dist < bn) {
          bn = dist, in = r;
        }
      }
      best_pos[b + i] = ip;
      best_neg[b + i] = in;
    }
  });
  for (std::size_t i = 0; i < picked.size(); ++i) {
    if (best_pos[i] == n || best_neg[i] == n) continue;
    const float* x = d.values + picked[i] * dim;
    const float* p = d.values + best_pos[i] * dim;
    const float* q = d.values + best_neg[i] * dim;
    for (std::size_t k = 0; k < dim; ++k) pos.push_back(double(p[k]) - x[k]);
    for (std::size_t k = 0; k < dim; ++k) neg.push_back(double(q[k]) - x[k]);
  }
}

}  // namespace

Result<LearnedProjection> learn_projection(const std::vector<LabelledDescriptors>& scales,
                                           const ProjectionLearning& o) {
  if (scales.empty()) return Status(ErrorCode::invalid_argument, "learn_projection: no descriptors");
  const std::size_t dim = scales.front().dim;
  if (dim < 1 || dim > kMaxDim) return Status(ErrorCode::invalid_argument, "learn_projection: bad dimension");
  for (const LabelledDescriptors& d : scales) {
    if (d.dim != dim) return Status(ErrorCode::invalid_argument, "learn_projection: scales of different dimensions");
    if (d.mesh.size() != d.rows || (d.rows && !d.values))
      return Status(ErrorCode::invalid_argument, "learn_projection: a mesh index is needed per row");
    for (std::uint32_t m : d.mesh)
      if (m >= d.labels.size()) return Status(ErrorCode::invalid_argument, "learn_projection: a row's mesh has no label");
  }
  if (o.samples < 1) return Status(ErrorCode::invalid_argument, "learn_projection: samples must be positive");
  if (!(o.ridge > 0) || !std::isfinite(o.ridge)) return Status(ErrorCode::invalid_argument, "learn_projection: ridge must be positive");
  return detail::guarded([&]() -> Result<LearnedProjection> {
    std::mt19937_64 rng(o.seed);
    std::vector<double> pos, neg;
    for (const LabelledDescriptors& d : scales) {
      std::vector<std::size_t> rows;
      for (std::size_t r = 0; r < d.rows; ++r)
        if (d.labels[d.mesh[r]] >= 0) rows.push_back(r);
      std::shuffle(rows.begin(), rows.end(), rng);
      rows.resize(std::min(rows.size(), o.samples));
      std::sort(rows.begin(), rows.end());
      mine(d, rows, o.threads, pos, neg);
    }
    const std::size_t pairs = pos.size() / dim;
    if (pairs == 0)
      return Status(ErrorCode::invalid_argument,
                    "learn_projection: no region has a class-mate in another mesh and a region of another class");
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> P(
        pos.data(), Eigen::Index(pairs), Eigen::Index(dim)),
        N(neg.data(), Eigen::Index(pairs), Eigen::Index(dim));
    const MatD Sp = P.transpose() * P / double(pairs), Sn = N.transpose() * N / double(pairs);
    const double tau = o.ridge * Sp.trace() / double(dim);
    const MatD I = MatD::Identity(Eigen::Index(dim), Eigen::Index(dim));
    MatD M = (Sp + tau * I).inverse() - (Sn + tau * I).inverse();
    M = (M + M.transpose()) / 2;
    Eigen::SelfAdjointEigenSolver<MatD> eig(M);
    if (eig.info() != Eigen::Success) detail::fail(ErrorCode::internal, "learn_projection: eigendecomposition failed");
    // Eigenvalues ascending: keep the largest positive ones.
    std::size_t keep = 0;
    for (Eigen::Index k = Eigen::Index(dim) - 1; k >= 0 && eig.eigenvalues()[k] > 0; --k) ++keep;
    if (o.rank) keep = std::min(keep, o.rank);
    if (keep == 0) return Status(ErrorCode::invalid_argument, "learn_projection: the classes' pairs give no positive direction");
    MatD L = MatD::Zero(Eigen::Index(dim), Eigen::Index(keep));
    for (std::size_t c = 0; c < keep; ++c) {
      const Eigen::Index k = Eigen::Index(dim - 1 - c);
      L.col(Eigen::Index(c)) = eig.eigenvectors().col(k) * std::sqrt(eig.eigenvalues()[k]);
    }
    // Keep descriptor units: random pairs of rows of one scale have the same median distance
    // after the map as before it (the matcher adds geometric terms in those units).
    std::vector<double> before, after;
    std::uniform_int_distribution<std::size_t> pick_scale(0, scales.size() - 1);
    for (int t = 0; t < 20000; ++t) {
      const LabelledDescriptors& d = scales[pick_scale(rng)];
      if (d.rows < 2) continue;
      std::uniform_int_distribution<std::size_t> pick(0, d.rows - 1);
      const std::size_t a = pick(rng), b = pick(rng);
      Eigen::VectorXd diff = Eigen::VectorXd::Zero(Eigen::Index(dim));
      for (std::size_t k = 0; k < dim; ++k) diff[Eigen::Index(k)] = double(d.values[a * dim + k]) - d.values[b * dim + k];
      before.push_back(diff.norm());
      after.push_back((L.transpose() * diff).norm());
    }
    double scale = 1;
    if (!before.empty()) {
      auto median = [](std::vector<double>& v) {
        std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
        return v[v.size() / 2];
      };
      const double b = median(before), a = median(after);
      if (a > 0 && b > 0) scale = b / a;
    }
    LearnedProjection out;
    out.pairs = pairs;
    out.scale = scale;
    out.projection.input = dim;
    out.projection.output = keep;
    out.projection.matrix.resize(dim * keep);
    for (std::size_t i = 0; i < dim; ++i)
      for (std::size_t j = 0; j < keep; ++j)
        out.projection.matrix[i * keep + j] = float(L(Eigen::Index(i), Eigen::Index(j)) * scale);
    return out;
  });
}

}  // namespace distinct
