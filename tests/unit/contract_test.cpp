// Public functions have no undefined behaviour on caller input: bad meshes, options and sizes
// give a Status; a failed Result's value() throws; worker exceptions reach the caller; the
// OpenBLAS thread count is restored. Also the pieces recompute is built from (pair cover).
#include <cblas.h>
#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/sample.h"
#include "distinct/synth.h"
#include "distinction/pair_cover.h"
#include "util/failure.h"
#include "util/parallel.h"
#include "../cli/blas_pool.h"

using namespace distinct;

TEST_CASE("hand-built meshes are checked: a Status, never undefined behaviour") {
  const Mesh good = synth::box(1, 1, 1);
  CHECK(check_mesh(good).ok());
  Mesh empty;
  Mesh out_of_range = good;
  out_of_range.triangles[3][1] = std::uint32_t(good.vertices.size());
  Mesh not_finite = good;
  not_finite.vertices[2][0] = std::numeric_limits<float>::quiet_NaN();
  Mesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}};
  for (const Mesh* bad : {&empty, &out_of_range, &not_finite, &flat}) {
    CAPTURE(bad->vertices.size());
    CHECK(check_mesh(*bad).code() == ErrorCode::invalid_argument);
    CHECK(sample_surface(*bad).status().code() == ErrorCode::invalid_argument);
    CHECK(surface_frame(*bad).status().code() == ErrorCode::invalid_argument);
    CHECK(describe_mesh(*bad, HarmonicShapeDescriptor()).status().code() == ErrorCode::invalid_argument);
    CHECK(centroid_descriptor(*bad, HarmonicShapeDescriptor()).status().code() == ErrorCode::invalid_argument);
    const Vec3 c{0, 0, 0};
    std::vector<float> out(512);
    CHECK(HarmonicShapeDescriptor().describe(*bad, std::span(&c, 1), 1.0, out.data()).code() == ErrorCode::invalid_argument);
  }
  CHECK(check_mesh(out_of_range).message().find("triangle 3") != std::string::npos);
  CHECK(triangle_area(out_of_range, 3) == 0);
  CHECK(triangle_area(good, good.triangles.size()) == 0);
  CHECK(triangle_area(good, 0) > 0);
}

TEST_CASE("sampling counts outside 1..kMaxRegionPoints and invalid descriptor options are errors") {
  const Mesh m = synth::box(1, 1, 1);
  SamplingOptions o;
  o.count = 0;
  CHECK(sample_surface(m, o).status().code() == ErrorCode::invalid_argument);
  o.count = kMaxRegionPoints + 1;
  CHECK(sample_surface(m, o).status().code() == ErrorCode::invalid_argument);
  o.count = 3;
  CHECK(sample_surface(m, o).value().size() == 3);
  DescribeOptions d;
  d.sampling.count = 0;
  CHECK(describe_mesh(m, HarmonicShapeDescriptor(), d).status().code() == ErrorCode::invalid_argument);
  // A descriptor constructed with bad options refuses to describe instead of misbehaving.
  HsdOptions bad;
  bad.shells = 0;
  const HarmonicShapeDescriptor hsd(bad);
  const Vec3 c{0, 0, 0};
  std::vector<float> out(512);
  CHECK(hsd.describe(m, std::span(&c, 1), 1.0, out.data()).code() == ErrorCode::invalid_argument);
  CHECK(HarmonicShapeDescriptor::create(bad).status().code() == ErrorCode::invalid_argument);
}

TEST_CASE("value() of a failed Result throws BadResultAccess carrying the status") {
  Result<int> r = Status(ErrorCode::not_found, "no such thing");
  CHECK_FALSE(r.ok());
  CHECK_THROWS_AS(r.value(), BadResultAccess);
  CHECK_THROWS_AS(*r, BadResultAccess);
  try {
    (void)std::move(r).value();
    FAIL("no exception");
  } catch (const BadResultAccess& e) {
    CHECK(e.status().code() == ErrorCode::not_found);
    CHECK(std::string(e.what()).find("no such thing") != std::string::npos);
  }
  Result<int> ok = 3;
  CHECK(ok.value() == 3);
  CHECK(std::string(error_code_name(ErrorCode::stale)) == "stale");
}

TEST_CASE("distinctions, neighbour distinctions, vertex maps and approximate distinction check their sizes") {
  const std::vector<float> prof(2 * 3, 1.0f);
  const std::vector<std::uint32_t> rm{0, 1};
  const std::vector<int> lab{0, 0, 1};
  CHECK(distinctions(prof, 3, rm, lab, Measure::dcg).ok());
  CHECK(distinctions(prof, 2, rm, lab, Measure::dcg).status().code() == ErrorCode::invalid_argument);
  const std::vector<std::uint32_t> rm_bad{0, 3};
  CHECK(distinctions(prof, 3, rm_bad, lab, Measure::dcg).status().code() == ErrorCode::invalid_argument);
  CHECK(std::isnan(distinction(std::span(prof).first(2), 0, lab, Measure::dcg)));
  CHECK(std::isnan(distinction(std::span(prof).first(3), 5, lab, Measure::dcg)));
  const std::vector<std::uint32_t> nb{1, 2, 0, 2};
  CHECK(neighbor_distinctions(nb, 2, rm, lab, Measure::dcg).ok());
  CHECK(neighbor_distinctions(nb, 3, rm, lab, Measure::dcg).status().code() == ErrorCode::invalid_argument);
  CHECK(neighbor_distinctions(nb, 0, rm, lab, Measure::dcg).status().code() == ErrorCode::invalid_argument);
  CHECK(neighbor_distinctions(nb, 2, rm_bad, lab, Measure::dcg).status().code() == ErrorCode::invalid_argument);

  const Mesh m = synth::box(1, 1, 1);
  const std::vector<Vec3> centres{{0, 0, 0}, {1, 1, 1}};
  const std::vector<double> one_score{0.5};
  CHECK(vertex_map(m, centres, one_score, 0.1).status().code() == ErrorCode::invalid_argument);
  const std::vector<double> two{0.5, 0.7};
  CHECK(vertex_map(m, centres, two, 0).status().code() == ErrorCode::invalid_argument);
  CHECK(vertex_map(m, centres, two, 0.5).ok());

  std::vector<float> rows(4 * 8);
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = float(i % 7);
  AnnIndex index = AnnIndex::build(rows, 8, {}).value();
  const std::vector<std::uint32_t> point_mesh{0, 0, 1, 1}, row_mesh{0, 0, 1, 1};
  const std::vector<int> labels{0, 0};
  ApproximateOptions ao;
  ao.neighbors = 2;
  CHECK(approximate_distinctions(index, rows, point_mesh, row_mesh, labels, ao).ok());
  const std::vector<std::uint32_t> short_map{0, 0, 1};
  CHECK(approximate_distinctions(index, rows, short_map, row_mesh, labels, ao).status().code() == ErrorCode::invalid_argument);
  const std::vector<std::uint32_t> bad_rows{0, 0, 1, 5};
  CHECK(approximate_distinctions(index, rows, point_mesh, bad_rows, labels, ao).status().code() == ErrorCode::invalid_argument);
  CHECK(approximate_distinctions(index, std::span(rows).first(8), point_mesh, row_mesh, labels, ao).status().code() ==
        ErrorCode::invalid_argument);
}

TEST_CASE("parallel_for covers every index once on any number of threads, worker exceptions reach the caller") {
  for (unsigned threads : {1u, 2u, 3u, 8u})
    for (std::size_t grain : {std::size_t(1), std::size_t(7), std::size_t(1000)}) {
      std::vector<std::atomic<int>> hits(997);
      detail::parallel_for(hits.size(), threads, grain, [&](std::size_t b, std::size_t e, unsigned w) {
        CHECK(w < threads);
        for (std::size_t i = b; i < e; ++i) ++hits[i];
      });
      for (const auto& h : hits) CHECK(h.load() == 1);
    }
  // A Failure thrown on a worker becomes the caller's Status under guarded(), as on one thread.
  for (unsigned threads : {1u, 2u, 4u}) {
    Status s = detail::guarded([&]() -> Status {
      detail::parallel_for(100, threads, 1, [&](std::size_t b, std::size_t, unsigned) {
        if (b == 57) detail::fail(ErrorCode::resource_limit, "item 57");
      });
      return Status();
    });
    CHECK(s.code() == ErrorCode::resource_limit);
    CHECK(s.message() == "item 57");
  }
  CHECK_THROWS_AS(detail::run_workers(3, [](unsigned w) {
                    if (w == 2) throw std::runtime_error("worker 2");
                  }),
                  std::runtime_error);
}

// Self profiles of 3 meshes of 4 rows of 8 floats: a small call of the profile kernel.
static Status small_self_profiles(const ProfileOptions& options = {}) {
  std::vector<float> x(3 * 4 * 8);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = float(std::sin(double(i)));
  DescriptorSet set;
  set.data = x;
  set.dimension = 8;
  set.mesh_offsets = {0, 4, 8, 12};
  std::vector<float> out(12 * 3);
  return self_distance_profiles(set, out, options);
}

TEST_CASE("profile kernels restore the caller's OpenBLAS thread count") {
  const int before = openblas_get_num_threads();
  openblas_set_num_threads(2);
  REQUIRE(small_self_profiles().ok());
  CHECK(openblas_get_num_threads() == 2);
  openblas_set_num_threads(before);
}

TEST_CASE("the CLI's stop_blas_pool joins OpenBLAS's idle threads, and sgemm is right after it, also when threads come back") {
  auto threads = [] {
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator("/proc/self/task")) n += e.is_directory();
    return n;
  };
  // A product large enough for OpenBLAS to split, and its value computed plainly.
  const int n = 256;
  std::vector<float> a(std::size_t(n) * n), b(a.size()), c(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i] = float(std::sin(double(i)));
    b[i] = float(std::cos(double(i) * 0.5));
  }
  auto product_is_right = [&] {
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, n, n, 1.0f, a.data(), n, b.data(), n, 0.0f, c.data(), n);
    for (int i = 0; i < n; i += 37)
      for (int j = 0; j < n; j += 41) {
        double want = 0;
        for (int k = 0; k < n; ++k) want += double(a[std::size_t(i) * n + k]) * b[std::size_t(k) * n + j];
        if (std::abs(c[std::size_t(i) * n + j] - want) > 1e-3 * (1 + std::abs(want))) return false;
      }
    return true;
  };
  const int before = openblas_get_num_threads();
  openblas_set_num_threads(2);
  REQUIRE(product_is_right());  // starts OpenBLAS's pool if a test before stopped it
  const std::size_t with_pool = threads();
  cli::stop_blas_pool();
  CHECK(openblas_get_num_threads() == 1);
  if (std::thread::hardware_concurrency() > 1) CHECK(threads() < with_pool);  // the pool's threads were joined
  CHECK(product_is_right());
  // The engine's kernels (each worker a single-threaded sgemm) do not start the pool again.
  const std::size_t stopped = threads();
  ProfileOptions one;
  one.threads = 1;
  REQUIRE(small_self_profiles(one).ok());
  CHECK(threads() <= stopped);  // (another test's thread may end meanwhile; none starts)
  CHECK(openblas_get_num_threads() == 1);
  openblas_set_num_threads(2);  // a later multi-threaded call starts them again
  CHECK(product_is_right());
  openblas_set_num_threads(before);
}

TEST_CASE("pair cover: adding k meshes selects those k, every missing pair is covered") {
  const std::size_t m = 6;
  std::vector<char> fresh(m * m, 1), dirty;
  for (std::size_t l = 0; l < m; ++l) {  // meshes 2 and 5 are new
    fresh[2 * m + l] = fresh[l * m + 2] = 0;
    fresh[5 * m + l] = fresh[l * m + 5] = 0;
  }
  CHECK(detail::pair_cover(fresh, m, dirty) == std::vector<std::size_t>{2, 5});
  CHECK(dirty == std::vector<char>{0, 0, 1, 0, 0, 1});
  // From scratch: the cover touches every pair.
  std::vector<char> none(m * m, 0);
  const std::vector<std::size_t> all = detail::pair_cover(none, m, dirty);
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = 0; b < m; ++b)
      if (a != b) CHECK((dirty[a] || dirty[b]));
  CHECK(all.size() == m - 1);
  CHECK(detail::pair_cover(std::vector<char>(m * m, 1), m, dirty).empty());
  CHECK(detail::pair_cover({}, 0, dirty).empty());
}
