// Recompute, exact profiles (paper Sec. 3.3; see recompute.h): the stored rows of a scale read
// in one pass, the stale pairs computed chunk by chunk (distinction/profiles.cpp through the
// options' ProfileRunner), stored, and the scale ranked in memory (distinction/measures.cpp).
#include "store/recompute.h"

namespace distinct::detail {

Status Recompute::update_profiles(std::size_t scale) {
  const std::size_t m = meshes_.size();
  if (free_) {
    std::vector<std::size_t> all(m);
    std::iota(all.begin(), all.end(), std::size_t(0));
    exact_[scale].assign(m * ps_.points, std::numeric_limits<double>::quiet_NaN());
    count_rows(scale, std::move(all), exact_[scale]);
    ranks_complete_ = true;
    report_.rows_ranked += m * ps_.points;
    return {};
  }
  std::vector<float>& prof = matrix_;
  std::vector<char> fresh, dirty;
  const auto t_stored = Clock::now();
  detail::read_profiles(db_, ps_, scale, meshes_, prof, fresh);
  report_.profile_read_seconds += seconds_since(t_stored);
  const std::vector<std::size_t> d = detail::pair_cover(fresh, m, dirty);
  fresh = {};
  if (!d.empty()) {
    await_check();
    if (check_ && !profiles_checked_) detail::fail_if_damaged(db_.path(), check_({"profiles"}));
    profiles_checked_ = true;
    if (Status st = compute_profiles(scale, d, dirty, prof); !st.ok()) return st;
  }
  const auto t_score = Clock::now();
  std::vector<detail::RelevantRank> mates;
  std::vector<std::size_t> offsets;
  Result<std::vector<double>> exact = detail::distinctions_with_ranks(prof, m, row_mesh_, labels_, o_.measure, o_.threads, mates, offsets);
  if (!exact.ok()) return exact.status();
  exact_[scale] = std::move(*exact);
  std::vector<std::size_t> all(m);
  std::iota(all.begin(), all.end(), std::size_t(0));
  keep_ranks(scale, all, mates, offsets);
  ranks_complete_ = true;
  report_.rows_ranked += m * ps_.points;
  early_score_seconds_ += seconds_since(t_score);
  return {};
}

Status Recompute::compute_profiles(std::size_t scale, const std::vector<std::size_t>& d, const std::vector<char>& dirty,
                        std::vector<float>& prof, const Keep& keep) {
  const std::size_t m = meshes_.size(), points = ps_.points;
  const std::size_t chunk = std::max<std::size_t>(1, o_.chunk_meshes);
  // One incremental chunk computed here (an add of a few meshes): streamed (stream_chunk), from
  // a database file other connections can read (not an in-memory one).
  std::error_code ec;
  const bool streamed = !o_.runner && d.size() + 1 < m && d.size() <= chunk &&
                        std::filesystem::is_regular_file(db_.path(), ec) && !ranges().order.empty();
  const DescriptorSet set = streamed ? DescriptorSet{} : load_descriptors(scale);
  detail::ProfileWriter put(db_, ps_.id, scale, meshes_);
  ProfileRunner local;
  ProfileRunner& runner = o_.runner ? *o_.runner : local;
  const ProfileOptions po = kernel_options();
  const std::string stage = "profiles scale " + std::to_string(ps_.scales[scale]);
  const std::size_t before = put.written();
  double stored_seconds = 0;  // time inside the ready callbacks: not the kernel's
  const auto t_run = Clock::now();
  if (d.size() + 1 >= m) {
    // From scratch (the cover of all pairs holds all meshes but one, and every pair has one
    // of them): symmetric chunks over all meshes, each pair of blocks once. (Taking the
    // cross path here computed every pair from both sides: twice the kernel time.) Chunk c
    // completes the rows of its own meshes (their pairs with earlier meshes came from
    // earlier chunks), and only those are written: in key order, so every insert appends.
    // A kill loses the other direction of the chunks done; the resumed run takes the
    // incremental path for the meshes whose rows are missing.
    //
    // Chunk c's rows are written on a second thread (the only one talking to SQLite
    // meanwhile) while the kernel computes chunk c + 1, which writes only rows of later
    // meshes: the writes overlap the kernel instead of following it (SHREC07: 4.8 s of
    // writes, of which the kernel waited 0.2 s). Progress is reported on the calling thread.
    const std::vector<SymmetricChunk> chunks = symmetric_chunks(m, chunk);
    std::future<void> writing;
    auto write_chunk = [&](SymmetricChunk c) {
      const auto t_write = Clock::now();
      detail::Transaction tx(db_);
      for (std::size_t a = c.begin; a < c.end; ++a) put.put_mesh(a, prof.data() + a * points * m, points);
      tx.commit();
      report_.profile_write_seconds += seconds_since(t_write);
    };
    auto wait_for_write = [&](std::size_t done) {
      const auto t_wait = Clock::now();
      writing.get();
      report_.profile_write_wait_seconds += seconds_since(t_wait);
      if (o_.progress) o_.progress({stage, done, chunks.size()});
    };
    Status st = runner.symmetric(set, chunks, po, prof, [&](std::size_t c) -> Status {
      const auto t_ready = Clock::now();
      if (writing.valid()) wait_for_write(c);
      writing = std::async(std::launch::async, write_chunk, chunks[c]);
      stored_seconds += seconds_since(t_ready);
      return {};
    });
    const auto t_last = Clock::now();
    if (writing.valid()) wait_for_write(chunks.size());  // also when the runner failed: no write left running
    stored_seconds += seconds_since(t_last);
    if (!st.ok()) return st;
  } else {
    // Incremental: pairs of the dirty meshes with everything, chunk by chunk; both
    // directions come from one pass (the dirty rows of `back` are not needed: pairs among
    // dirty meshes are rows of their own chunk's `out`).
    std::vector<std::vector<std::size_t>> members;
    for (std::size_t b = 0; b < d.size(); b += chunk)
      members.emplace_back(d.begin() + std::ptrdiff_t(b), d.begin() + std::ptrdiff_t(std::min(d.size(), b + chunk)));
    auto ready = [&](std::size_t c, std::span<const float> out, std::span<const float> back) -> Status {
      const auto t_ready = Clock::now();
      const std::vector<std::size_t>& mem = members[c];
      if (keep) {
        keep(mem, out, back);
      } else {  // into the matrix
        for (std::size_t k = 0; k < mem.size(); ++k)
          for (std::size_t p = 0; p < points; ++p) {
            float* row = prof.data() + (mem[k] * points + p) * m;
            const float* from = out.data() + (k * points + p) * m;
            for (std::size_t b = 0; b < m; ++b)
              if (b != mem[k]) row[b] = from[b];
          }
        for (std::size_t y = 0; y < m; ++y)
          if (!dirty[y])
            for (std::size_t p = 0; p < points; ++p)
              for (std::size_t k = 0; k < mem.size(); ++k)
                prof[(y * points + p) * m + mem[k]] = back[(y * points + p) * mem.size() + k];
      }
      if (free_) {  // nothing stored: the pairs were counted
        report_.pairs_computed += mem.size() * (m - 1) * 2;
        if (o_.progress) o_.progress({stage, c + 1, members.size()});
        stored_seconds += seconds_since(t_ready);
        return {};
      }
      const auto t_write = Clock::now();
      detail::Transaction tx(db_);
      for (std::size_t k = 0; k < mem.size(); ++k) put.put_mesh(mem[k], out.data() + k * points * m, points);
      for (std::size_t y = 0; y < m; ++y)
        if (!dirty[y])
          for (std::size_t k = 0; k < mem.size(); ++k)
            put.put(y, mem[k], back.data() + y * points * mem.size() + k, mem.size(), points);
      tx.commit();
      report_.profile_write_seconds += seconds_since(t_write);
      if (o_.progress) o_.progress({stage, c + 1, members.size()});
      stored_seconds += seconds_since(t_ready);
      return {};
    };
    Status st;
    if (streamed) {
      std::vector<float> out, back;
      double read_seconds = 0;
      stream_chunk(scale, members.front(), out, back, read_seconds);
      report_.descriptor_read_seconds += read_seconds;
      stored_seconds += read_seconds;  // (not the kernel's)
      st = ready(0, out, back);
    } else {
      st = runner.cross(set, members, po, ready);
    }
    if (!st.ok()) return st;
  }
  report_.kernel_seconds += seconds_since(t_run) - stored_seconds;
  report_.pairs_computed += put.written() - before;
  return {};
}

bool Recompute::rank_rows(std::size_t scale, std::span<const std::size_t> rows, std::vector<double>& scores) {
  const std::size_t points = ps_.points;
  if (free_) {
    count_rows(scale, std::vector<std::size_t>(rows.begin(), rows.end()), scores);
    return true;
  }
  const auto t_read = Clock::now();
  if (!detail::read_profile_rows(db_, ps_, scale, meshes_, rows, rows_)) return false;
  report_.profile_read_seconds += seconds_since(t_read);
  const auto t_rank = Clock::now();
  std::vector<std::uint32_t> row_mesh(rows.size() * points);
  for (std::size_t i = 0; i < row_mesh.size(); ++i) row_mesh[i] = std::uint32_t(rows[i / points]);
  std::vector<detail::RelevantRank> mates;
  std::vector<std::size_t> offsets;
  Result<std::vector<double>> r =
      detail::distinctions_with_ranks(rows_, meshes_.size(), row_mesh, labels_, o_.measure, o_.threads, mates, offsets);
  if (!r.ok()) fail(r.status().code(), r.status().message());
  keep_ranks(scale, rows, mates, offsets);
  for (std::size_t i = 0; i < row_mesh.size(); ++i) scores[rows[i / points] * points + i % points] = (*r)[i];
  early_score_seconds_ += seconds_since(t_rank);
  return true;
}

void Recompute::keep_ranks(std::size_t scale, std::span<const std::size_t> meshes, const std::vector<detail::RelevantRank>& mates,
                const std::vector<std::size_t>& offsets) {
  ScaleRanks& r = ranks_[scale];
  if (r.have.empty()) {
    r.have.assign(meshes_.size(), 0);
    r.keys.assign(meshes_.size(), 0);
    r.mates.assign(meshes_.size(), {});
  }
  const std::size_t points = ps_.points;
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const std::size_t l = meshes[k];
    r.mates[l].assign(mates.begin() + std::ptrdiff_t(offsets[k * points]), mates.begin() + std::ptrdiff_t(offsets[(k + 1) * points]));
    r.have[l] = r.keys[l] = 1;
  }
}

void Recompute::count_rows(std::size_t scale, std::vector<std::size_t> rows, std::vector<double>& scores) {
  std::sort(rows.begin(), rows.end());
  if (rows.empty()) {  // (the scale's kept ranks are made, as rank_rows makes them)
    keep_ranks(scale, rows, {}, {});
    return;
  }
  const std::size_t m = meshes_.size(), points = ps_.points;
  const DescriptorSet set = load_descriptors(scale);
  const auto t_run = Clock::now();
  const ProfileOptions po = kernel_options();
  MateKeys mates;
  std::vector<std::uint32_t> counts;
  const std::size_t tile = o_.tile_meshes > 0 ? o_.tile_meshes : std::max<std::size_t>(1, kTileRows / std::max<std::size_t>(1, points));
  ProfileRunner local;
  ProfileRunner& runner = o_.runner ? *o_.runner : local;
  const std::string stage = "distances scale " + std::to_string(ps_.scales[scale]);
  Status st = runner.counted(set, labels_, rows, tile, po, mates, counts, [&](std::size_t done, std::size_t total) {
    if (o_.progress) o_.progress({stage, done, total});
  });
  if (!st.ok()) fail(st.code(), st.message());
  report_.kernel_seconds += seconds_since(t_run);
  report_.pairs_computed += rows.size() == m ? m * (m - 1) : rows.size() * (m - 1);
  const auto t_score = Clock::now();
  Result<CountedScores> r = counted_scores(labels_, mates, counts, o_.measure);
  if (!r.ok()) fail(r.status().code(), r.status().message());
  std::vector<detail::RelevantRank> mates_ranks(mates.keys.size());
  for (std::size_t i = 0; i < mates_ranks.size(); ++i) mates_ranks[i] = {r->mate_key[i], r->mate_rank[i]};
  keep_ranks(scale, rows, mates_ranks, mates.offsets);
  for (std::size_t i = 0; i < rows.size() * points; ++i) scores[rows[i / points] * points + i % points] = r->scores[i];
  early_score_seconds_ += seconds_since(t_score);
}

}  // namespace distinct::detail
