// The ivfpq index (faiss's IVF-PQ behind AnnIndex, engine/ann/ivfpq.cpp): exact distances on
// its re-ranked candidates, a build whose bytes do not depend on the thread counts, lists that
// do not depend on how queries are batched (what the MPI split needs), the incremental steps'
// argument (removal and merges as for the k-means tree), and damaged arrays refused before
// faiss gets them.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <set>

#include "clustered.h"
#include "distinct/ann.h"

using namespace distinct;

namespace {

constexpr std::size_t kDim = 32;

std::vector<float> clustered(std::size_t n, std::uint64_t seed) { return test::clustered_points(n, kDim, 40, 0.5, seed); }

AnnParams ivfpq() {
  AnnParams p;
  p.kind = AnnParams::Kind::ivfpq;
  return p;
}

float exact(const float* a, const float* b) {
  float s = 0;
  for (std::size_t t = 0; t < kDim; ++t) s += (a[t] - b[t]) * (a[t] - b[t]);
  return s;
}

}  // namespace

TEST_CASE("ivfpq: exact re-ranked distances, recall, and bytes that do not depend on the thread count") {
  const std::size_t n = 4000, k = 10, nq = 200;
  const std::vector<float> data = clustered(n, 31), queries = clustered(nq, 32);
  const int threads = omp_get_max_threads();
  AnnIndex index = AnnIndex::build(data, kDim, ivfpq()).value();
  const std::vector<std::uint8_t> saved = index.save().value();
  omp_set_num_threads(1);
  const std::vector<std::uint8_t> one_thread = AnnIndex::build(data, kDim, ivfpq()).value().save().value();
  omp_set_num_threads(std::max(2, threads));
  const std::vector<std::uint8_t> two_threads = AnnIndex::build(data, kDim, ivfpq()).value().save().value();
  omp_set_num_threads(threads);
  CHECK(saved.size() > 4000);
  CHECK(saved == one_thread);
  CHECK(saved == two_threads);

  std::vector<std::size_t> ids(nq * k);
  std::vector<float> dists(nq * k);
  REQUIRE(index.knn(queries, k, 16, ids, dists).ok());
  std::size_t hits = 0;
  for (std::size_t q = 0; q < nq; ++q) {
    std::vector<std::pair<float, std::size_t>> all;
    for (std::size_t i = 0; i < n; ++i) all.emplace_back(exact(&queries[q * kDim], &data[i * kDim]), i);
    std::partial_sort(all.begin(), all.begin() + k, all.end());
    std::set<std::size_t> want;
    for (std::size_t j = 0; j < k; ++j) want.insert(all[j].second);
    for (std::size_t j = 0; j < k; ++j) {
      REQUIRE(ids[q * k + j] < n);
      hits += want.count(ids[q * k + j]);
      // The distances are exact (re-ranked from the vectors), not the codes' estimates.
      CHECK(dists[q * k + j] == doctest::Approx(exact(&queries[q * kDim], &data[ids[q * k + j] * kDim])).epsilon(1e-5));
    }
    CHECK(std::is_sorted(dists.begin() + std::ptrdiff_t(q * k), dists.begin() + std::ptrdiff_t((q + 1) * k)));
  }
  MESSAGE("ivfpq recall@10 at 16 lists probed: " << double(hits) / double(nq * k));
  CHECK(double(hits) / double(nq * k) > 0.9);

  // A query's list depends on it alone: searched alone, in a batch, on one or two threads.
  std::vector<std::size_t> alone(k), batch(nq * k);
  std::vector<float> d1(k), dbatch(nq * k);
  REQUIRE(index.knn(queries, k, 16, batch, dbatch, 1).ok());
  CHECK(batch == ids);
  for (std::size_t q : {0, 17, 199}) {
    REQUIRE(index.knn(std::span<const float>(queries).subspan(q * kDim, kDim), k, 16, alone, d1).ok());
    CHECK(std::equal(alone.begin(), alone.end(), ids.begin() + std::ptrdiff_t(q * k)));
  }

  // Round trip: the loaded index gives the same lists.
  AnnIndex loaded = AnnIndex::load(saved, data, kDim, ivfpq(), n).value();
  std::vector<std::size_t> again(nq * k);
  std::vector<float> dagain(nq * k);
  REQUIRE(loaded.knn(queries, k, 16, again, dagain).ok());
  CHECK(again == ids);
  CHECK(dagain == dists);

  // Too few points for codes: a clear error.
  CHECK(AnnIndex::build(std::span<const float>(data).first(50 * kDim), kDim, ivfpq()).status().code() ==
        ErrorCode::invalid_argument);
}

TEST_CASE("ivfpq: removal changes only the lists that held the point, and merged lists equal a new search") {
  const std::size_t n = 3000, k = 12, nq = 300;
  const std::vector<float> data = clustered(n, 41), queries = clustered(nq, 42);
  AnnIndex index = AnnIndex::build(data, kDim, ivfpq()).value();
  std::vector<std::size_t> before(nq * k);
  std::vector<float> dist(nq * k);
  REQUIRE(index.knn(queries, k, 2, before, dist).ok());  // 2 lists probed: approximate lists
  std::set<std::size_t> removed;
  for (std::size_t i = 5; i < n; i += 41) removed.insert(i);
  for (std::size_t i : removed) index.remove(i);
  const std::vector<float> extra = clustered(40, 43);
  REQUIRE(index.add(extra).ok());
  std::vector<std::size_t> now(nq * k);
  std::vector<float> now_dist(nq * k);
  REQUIRE(index.knn(queries, k, 2, now, now_dist).ok());
  std::size_t kept = 0, changed = 0, held = 0;
  for (std::size_t q = 0; q < nq; ++q) {
    const auto row = std::span<const std::size_t>(before).subspan(q * k, k);
    if (std::any_of(row.begin(), row.end(), [&](std::size_t id) { return removed.count(id) > 0; })) {
      ++held;
      continue;
    }
    std::vector<std::size_t> merged(row.begin(), row.end());
    REQUIRE(index.merge(std::span<const float>(queries).subspan(q * kDim, kDim), k, n, merged, 1).ok());
    CHECK(merged == std::vector<std::size_t>(now.begin() + std::ptrdiff_t(q * k), now.begin() + std::ptrdiff_t((q + 1) * k)));
    changed += !std::equal(row.begin(), row.end(), merged.begin());
    ++kept;
  }
  MESSAGE(kept << " lists merged (" << changed << " took an added point), " << held << " held a removed point");
  CHECK(kept > 100);
  CHECK(changed > 0);
  CHECK(held > 0);
  for (std::size_t id : now) CHECK(removed.count(id) == 0);
}

TEST_CASE("a damaged ivfpq index is refused before faiss gets it, never a crash") {
  const std::size_t n = 600;
  const std::vector<float> data = clustered(n, 51);
  const std::vector<std::uint8_t> saved = AnnIndex::build(data, kDim, ivfpq()).value().save().value();
  REQUIRE(AnnIndex::load(saved, data, kDim, ivfpq(), n).ok());
  auto code = [&](const std::vector<std::uint8_t>& s) { return AnnIndex::load(s, data, kDim, ivfpq(), n).status().code(); };
  // Truncated anywhere, or one byte more.
  for (std::size_t cut : {std::size_t(0), std::size_t(7), std::size_t(40), saved.size() / 2, saved.size() - 1})
    CHECK(code(std::vector<std::uint8_t>(saved.begin(), saved.begin() + std::ptrdiff_t(cut))) == ErrorCode::corruption);
  std::vector<std::uint8_t> longer = saved;
  longer.push_back(0);
  CHECK(code(longer) == ErrorCode::corruption);
  // A header that names other sizes, or another number of points than the dataset.
  std::vector<std::uint8_t> bad = saved;
  bad[8] ^= 1;  // dimension
  CHECK(code(bad) == ErrorCode::corruption);
  CHECK(AnnIndex::load(saved, std::vector<float>(data.begin(), data.end() - kDim), kDim, ivfpq(), n - 1).status().code() ==
        ErrorCode::corruption);
  AnnParams other = ivfpq();
  other.lists = 3;
  CHECK(AnnIndex::load(saved, data, kDim, other, n).status().code() == ErrorCode::corruption);
  // A non-finite centre; a point listed twice (the first list's first id copied into the last).
  std::uint64_t head[5];
  std::memcpy(head, saved.data() + 8, sizeof head);
  const std::size_t centres_at = 8 + sizeof head;
  bad = saved;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(bad.data() + centres_at, &nan, sizeof nan);
  CHECK(code(bad) == ErrorCode::corruption);
  const std::size_t lists_at = centres_at + (head[2] * kDim + head[3] * (std::size_t(1) << head[4]) * (kDim / head[3])) * 4;
  bad = saved;
  std::uint64_t count = 0;
  std::memcpy(&count, bad.data() + lists_at, sizeof count);
  REQUIRE(count >= 2);
  std::memcpy(bad.data() + lists_at + 8 + 4, bad.data() + lists_at + 8, 4);
  CHECK(code(bad) == ErrorCode::corruption);
  // Every byte of the header and the first list overwritten in turn: ok or corruption.
  for (std::size_t at = 0; at < std::min(saved.size(), lists_at + 64); at += (at < centres_at ? 1 : 61)) {
    bad = saved;
    bad[at] ^= 0xA5;
    const ErrorCode c = code(bad);
    CHECK((c == ErrorCode::ok || c == ErrorCode::corruption));
  }
}

TEST_CASE("index parameters read back exactly what describe() wrote, and nothing else") {
  AnnParams kd, ivf = ivfpq(), sized = ivfpq();
  kd.kind = AnnParams::Kind::kdtree;
  sized.lists = 5;
  sized.bits = 6;
  for (const AnnParams& p : {AnnParams{}, kd, ivf, sized}) {
    AnnParams back;
    REQUIRE(AnnParams::parse(p.describe(), back));
    CHECK(back.describe() == p.describe());
    CHECK(back.kind == p.kind);
  }
  CHECK(sized.describe() == "ivfpq lists=5 subquantizers=auto bits=6 refine=4");
  AnnParams out;
  for (const char* bad : {"", "ivfpq", "ivfpq lists=x subquantizers=auto bits=auto refine=4",
                          "kmeans branching=64 iterations=5 centres=kmeans++ extra=1", "hnsw m=32"})
    CHECK_FALSE(AnnParams::parse(bad, out));
  CHECK(ivf.default_checks() == 16);
  CHECK(AnnParams{}.default_checks() == 1024);
}
