// Recompute: brings a distinction run up to date, computing only what is stale (README
// "Distinction"). Stages, each in its own place:
//   inputs       parameter set, classification, ranked meshes, labels    store/tables.cpp
//   profiles     per scale: the stored ones read in one pass, which pairs are missing
//                (distinction/pair_cover.cpp), exact distance profiles for those
//                (distinction/profiles.cpp, paper Sec. 3.3), stored per pair (on a second
//                thread beside the kernel when from scratch) and patched into the matrix
//   scores       exact: distinctions() over each scale's matrix in memory (distinction/measures.cpp);
//                approx: the scale's FLANN index kept up to date (store/ann_store.cpp), the
//                stored neighbour lists brought up to date with it (searched or merged,
//                search_scale) and scored by neighbor_distinctions() (distinction/measures.cpp)
//   vertex maps  computed when read (store/read.cpp); stored only when asked, then for the
//                meshes with a changed score (distinction/vertex_maps.cpp, Sec. 3.4)
// This file only orders the stages and decides what is fresh: a profile pair while both
// meshes' content hashes match; a run while its classification version, ranked meshes,
// method and sigma match (a fresh run ends the recompute before anything is read). Profiles
// commit per chunk of meshes (a kill loses one chunk); a run is then updated in place,
// writing only the scores that changed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <set>
#include <tuple>
#include <unordered_map>

#include "distinct/profile_runner.h"
#include "distinction/pair_cover.h"
#include "store/ann_store.h"
#include "store/database_impl.h"
#include "store/schema.h"
#include "store/tables.h"
#include "util/clock.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct {

using detail::fail;
using detail::Clock;
using detail::seconds_since;

namespace {


class Recompute {
 public:
  // check (if given): the damage in the named tables' trees, the schema or the freelist
  // (detail::damage), on a connection of its own: the first check runs beside the run's
  // reads and ranking and is awaited before the first write.
  using Check = std::function<std::vector<std::string>(const std::vector<std::string>& tables)>;
  Recompute(detail::Connection& db, const RecomputeOptions& o, Check check) : db_(db), o_(o), check_(std::move(check)) {}

  Result<RecomputeReport> run() {
    if (!(o_.sigma > 0) || !std::isfinite(o_.sigma)) return Status(ErrorCode::invalid_argument, "sigma must be positive");
    if (o_.approximate && (o_.neighbors == 0 || o_.checks < 1))
      return Status(ErrorCode::invalid_argument, "--neighbors and --checks must be positive");
    resolve();
    if (meshes_.size() < 2) return report_;
    // Profiles gone wholesale (the table dropped and made again, or emptied, by hand) while a
    // run stands: every pair is computed again, on the full path (evaluation reads them all).
    profiles_lost_ = !o_.approximate && std::any_of(scale_idx_.begin(), scale_idx_.end(), [&](std::size_t si) {
                       return !detail::profiles_exist(db_, ps_.id, si);
                     });
    // The integrity check covers what this run can write, not the whole file (at 907 meshes
    // the profiles are 2.2 GB of 3.5 and a relabel writes none of them): the run, its scores
    // and maps, the ANN tables when approximate; the profiles just before pairs are stored.
    std::vector<std::string> tables{"distinction_runs", "distinctions", "vertex_maps", "run_ranks", "run_mate_keys", "removed_meshes"};
    if (o_.approximate) tables.insert(tables.end(), {"ann_indexes", "ann_neighbor_lists", "ann_removed_points"});
    // A run computed from these very inputs is the answer: nothing is read or computed (its
    // scores came from fresh profiles; profiles missing since are computed when next needed).
    if (run_is_fresh(tables)) {
      report_.scores_were_fresh = true;
      return report_;
    }
    // Pairs will be stored when a ranked mesh is new to the run (or there is none): then the
    // profiles are checked in the same pass, beside the reads (otherwise just before storing).
    std::vector<std::string> first = tables;
    if (!o_.approximate && meshes_new_to_run()) {
      first.push_back("profiles");
      profiles_checked_ = true;
    }
    if (check_) checked_ = std::async(std::launch::async, check_, first);
    const auto t_prof = Clock::now();
    std::vector<std::vector<double>> scores(ps_.scales.size());
    ranks_.assign(ps_.scales.size(), {});
    if (!o_.approximate && !rerank_relabelled() && !rank_joined_left()) {
      ranks_.assign(ps_.scales.size(), {});
      report_.rows_ranked = report_.rows_rescored = 0;
      for (std::size_t scale : scale_idx_)
        if (Status s = update_profiles(scale); !s.ok()) return s;
    }
    if (!o_.approximate) {
      const std::size_t m = meshes_.size(), all = m * (m - 1) * scale_idx_.size();
      report_.pairs_reused = all - std::min(report_.pairs_computed, all);
    }
    report_.profile_seconds = seconds_since(t_prof) - early_score_seconds_;
    const auto t_score = Clock::now();
    regions();
    await_check();
    if (o_.approximate)
      if (Status s = approximate_scores(scores); !s.ok()) return s;
    if (Status s = write_run(scores); !s.ok()) return s;
    report_.score_seconds = seconds_since(t_score) + early_score_seconds_;
    return report_;
  }

 private:
  // Parameter set, classification, scales, the ranked meshes and their labels.
  void resolve() {
    ps_ = detail::resolve_parameter_set(db_, o_.parameter_set);
    cf_ = detail::resolve_classification(db_, o_.classification);
    if (o_.scales.empty()) {
      for (std::size_t i = 0; i < ps_.scales.size(); ++i) scale_idx_.push_back(i);
    } else {
      for (double want : o_.scales) scale_idx_.push_back(detail::scale_index(ps_, want));
    }
    meshes_ = detail::ranked_meshes(db_, ps_.id);
    report_.meshes = meshes_.size();
    inputs_.labels = detail::class_ids(db_, cf_.id, meshes_);
    labels_ = detail::dense_labels(inputs_.labels);
    key_ = {ps_.id, cf_.id, measure_name(o_.measure),
            o_.approximate ? "approx checks=" + std::to_string(o_.checks) + " " + o_.ann.describe() : std::string("exact"),
            o_.approximate ? std::int64_t(o_.neighbors) : 0};
    inputs_.classification_version = cf_.version;
    inputs_.fingerprint = meshes_.fingerprint();
    inputs_.sigma = o_.sigma;
    exact_.assign(ps_.scales.size(), {});
    row_mesh_.resize(meshes_.size() * ps_.points);
    for (std::size_t i = 0; i < row_mesh_.size(); ++i) row_mesh_[i] = std::uint32_t(i / ps_.points);
  }

  // The descriptors of one scale of every ranked mesh as a DescriptorSet over x_.
  DescriptorSet load_descriptors(std::size_t scale) {
    detail::read_scale_descriptors(db_, ps_, scale, regions(), x_);
    DescriptorSet set;
    set.data = x_;
    set.dimension = ps_.dimension;
    set.mesh_offsets.resize(meshes_.size() + 1);
    for (std::size_t l = 0; l <= meshes_.size(); ++l) set.mesh_offsets[l] = l * ps_.points;
    return set;
  }

  // Brings the profiles of one scale up to date and scores them: the stored rows are read in
  // one pass (values and freshness) into the scale's matrix, the stale pairs are computed
  // chunk by chunk, stored and written into the matrix, and the matrix is ranked in memory.
  Status update_profiles(std::size_t scale) {
    const std::size_t m = meshes_.size();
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

  // Computes and stores the pairs of one scale that involve the meshes `d` (a cover of the
  // stale pairs; dirty[l] marks its members), writing them into `prof` too. The chunks are
  // computed by the options' ProfileRunner (this process unless distinct-mpi gives its own);
  // each is stored here, in chunk order, as the runner hands it back.
  // The incremental path hands each chunk's distances to `keep` (members, their rows `out`,
  // every other mesh's column of them `back`, laid out as ProfileRunner::cross gives them)
  // and stores the pairs from them; without `keep` they are written into `prof`.
  using Keep = std::function<void(const std::vector<std::size_t>& mem, std::span<const float> out, std::span<const float> back)>;
  Status compute_profiles(std::size_t scale, const std::vector<std::size_t>& d, const std::vector<char>& dirty,
                          std::vector<float>& prof, const Keep& keep = {}) {
    const std::size_t m = meshes_.size(), points = ps_.points;
    const std::size_t chunk = std::max<std::size_t>(1, o_.chunk_meshes);
    // One incremental chunk computed here (an add of a few meshes): streamed (stream_chunk), from
    // a database file other connections can read (not an in-memory one).
    std::error_code ec;
    const bool streamed = !o_.runner && d.size() + 1 < m && d.size() <= chunk &&
                          std::filesystem::is_regular_file(db_.path(), ec) && !ranges().order.empty();
    DescriptorSet set;
    if (!streamed) {
      const auto t_read = Clock::now();
      set = load_descriptors(scale);
      report_.descriptor_read_seconds += seconds_since(t_read);
    }
    detail::ProfileWriter put(db_, ps_.id, scale, meshes_);
    ProfileRunner local;
    ProfileRunner& runner = o_.runner ? *o_.runner : local;
    ProfileOptions po;
    po.threads = o_.threads;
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

  // After a relabel (the same meshes and sigma; the stored run complete, with the labels it
  // was ranked with): only regions of the classes a mesh left or joined can score otherwise.
  // Every measure depends only on where a region's own class lies in its ranked list, and the
  // list (every other labelled mesh, by distance) is the same while no mesh gained or lost a
  // label; so only those meshes' profile rows are read and ranked, and every other region
  // keeps its stored score. At 907 meshes that reads ~2% of the profiles instead of all.
  // False when this does not apply (or a row is not fresh): then every region is ranked.
  bool rerank_relabelled() {
    if (profiles_lost_) return false;
    if (!o_.scales.empty()) return false;
    const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
    if (!run || run->inputs.fingerprint != inputs_.fingerprint || run->inputs.sigma != inputs_.sigma) return false;
    const std::vector<std::int64_t>&was = run->inputs.labels, &now = inputs_.labels;
    const std::size_t m = meshes_.size(), points = ps_.points, scales = ps_.scales.size();
    if (was.size() != m || detail::run_score_count(db_, run->id) != m * points * scales) return false;
    std::vector<std::int64_t> moved;  // the classes a mesh left or joined
    for (std::size_t l = 0; l < m; ++l)
      if (was[l] != now[l]) {
        if (was[l] < 0 || now[l] < 0) return false;  // the ranked meshes change: every list
        moved.insert(moved.end(), {was[l], now[l]});
      }
    std::vector<std::size_t> rows;  // the meshes whose scores can change
    for (std::size_t l = 0; l < m; ++l)
      if (std::find(moved.begin(), moved.end(), now[l]) != moved.end()) rows.push_back(l);
    old_ = detail::read_run_scores(db_, run->id, scales, scale_idx_, regions(), meshes_);
    for (const std::vector<double>& o : old_)
      if (std::find(o.begin(), o.end(), detail::kAbsent) != o.end()) return false;
    std::vector<std::vector<double>> ranked(scales);
    for (std::size_t scale : scale_idx_) {
      ranked[scale] = old_[scale];
      if (!rank_rows(scale, rows, ranked[scale])) return false;
    }
    for (std::size_t scale : scale_idx_) exact_[scale] = std::move(ranked[scale]);
    report_.rows_ranked = rows.size() * points * scale_idx_.size();
    return true;
  }

  // Ranks the regions of the meshes `rows` from their stored profile rows at one scale, into
  // scores[(mesh * points + p)], keeping their class-mate ranks. False when a row is missing
  // or stale.
  bool rank_rows(std::size_t scale, std::span<const std::size_t> rows, std::vector<double>& scores) {
    const std::size_t points = ps_.points;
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

  // Keeps the class-mate ranks distinctions_with_ranks gave for the rows of `meshes` (points
  // rows each, in that order), to be stored with the run.
  void keep_ranks(std::size_t scale, std::span<const std::size_t> meshes, const std::vector<detail::RelevantRank>& mates,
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

  // Whether a ranked mesh is not among the stored run's (or there is no run): pairs will be
  // computed and stored.
  bool meshes_new_to_run() {
    const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
    if (!run) return true;
    if (run->inputs.fingerprint == inputs_.fingerprint) return false;
    std::vector<std::int64_t> ids;
    std::vector<std::string> hashes;
    if (!parse_fingerprint(run->inputs.fingerprint, ids, hashes)) return true;
    std::unordered_map<std::int64_t, std::string> was;
    for (std::size_t i = 0; i < ids.size(); ++i) was.emplace(ids[i], hashes[i]);
    for (const detail::RankedMesh& mesh : meshes_.meshes) {
      const auto it = was.find(mesh.id);
      if (it == was.end() || it->second != mesh.hash) return true;
    }
    return false;
  }

  // A run's meshes_fingerprint ('id:hash,...'): false when malformed.
  static bool parse_fingerprint(const std::string& fingerprint, std::vector<std::int64_t>& ids, std::vector<std::string>& hashes) {
    for (std::size_t at = 0; at < fingerprint.size();) {
      std::size_t end = fingerprint.find(',', at);
      if (end == std::string::npos) end = fingerprint.size();
      const std::string entry = fingerprint.substr(at, end - at);
      const std::size_t colon = entry.find(':');
      if (colon == 0 || colon == std::string::npos || entry.find_first_not_of("0123456789") != colon || colon > 18) return false;
      ids.push_back(std::stoll(entry.substr(0, colon)));
      hashes.push_back(entry.substr(colon + 1));
      at = end + 1;
    }
    return true;
  }

  // After meshes were added or removed (every other mesh's content and label unchanged, the
  // stored run complete with its labels and class-mate ranks): a region's list changed only by
  // the meshes that joined or left it. A region whose class gained no member is re-scored from
  // its stored class-mate ranks and its distances to those meshes (detail::rescore): the pairs
  // just computed for an added mesh, the pairs a removed mesh left behind (removed_meshes);
  // the regions of the new meshes and of a class that gained one are ranked from their
  // profile rows. So an add or remove reads and ranks a few meshes' rows instead of all.
  // False when this does not apply (nothing is changed then): every region is ranked.
  bool rank_joined_left() {
    if (profiles_lost_) return false;
    if (!o_.scales.empty()) return false;
    const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
    if (!run || run->inputs.fingerprint == inputs_.fingerprint || run->inputs.sigma != inputs_.sigma) return false;
    // The run's meshes ('id:hash,...', by id) and labels.
    std::vector<std::int64_t> old_ids;
    std::vector<std::string> old_hashes;
    if (!parse_fingerprint(run->inputs.fingerprint, old_ids, old_hashes)) return false;
    const std::vector<std::int64_t>&was = run->inputs.labels, &now = inputs_.labels;
    if (was.size() != old_ids.size()) return false;
    const std::size_t m = meshes_.size(), points = ps_.points, scales = ps_.scales.size();
    std::unordered_map<std::int64_t, std::size_t> old_at;
    for (std::size_t i = 0; i < old_ids.size(); ++i) old_at[old_ids[i]] = i;
    // Kept meshes keep their content and their class: the same partition, whatever the class
    // ids (an imported classification may number its classes anew).
    std::vector<char> added(m, 0);
    std::vector<std::size_t> joined;        // added meshes, ascending
    std::vector<std::int64_t> old_label(m, -1);
    std::map<std::int64_t, std::int64_t> to_new, to_old;
    for (std::size_t l = 0; l < m; ++l) {
      const auto it = old_at.find(meshes_.meshes[l].id);
      if (it == old_at.end()) {
        added[l] = 1;
        joined.push_back(l);
        continue;
      }
      const std::int64_t a = was[it->second], b = now[l];
      if (old_hashes[it->second] != meshes_.meshes[l].hash || (a < 0) != (b < 0)) return false;  // changed: its pairs, or two lists
      if (a < 0) continue;
      if (to_new.emplace(a, b).first->second != b || to_old.emplace(b, a).first->second != a) return false;  // moved
      old_label[l] = a;
    }
    std::set<std::int64_t> gained;  // classes with an added member
    for (std::size_t l : joined)
      if (now[l] >= 0) gained.insert(now[l]);
    if (joined.size() + 1 >= m) return false;  // (mostly new: from scratch)
    // Removed meshes that were ranked (labelled): their distances to every region are the
    // pairs kept for them.
    const std::vector<std::pair<std::int64_t, std::string>> removed = detail::removed_meshes(db_);
    struct Gone {
      std::int64_t id;
      std::string hash;
    };
    std::vector<Gone> gone;
    for (std::size_t i = 0; i < old_ids.size(); ++i) {
      if (meshes_.find(old_ids[i]) != SIZE_MAX || was[i] < 0) continue;
      const auto r = std::find_if(removed.begin(), removed.end(), [&](const auto& x) { return x.first == old_ids[i]; });
      if (r == removed.end() || r->second != old_hashes[i]) return false;
      gone.push_back({old_ids[i], old_hashes[i]});
    }
    old_ = detail::read_run_scores(db_, run->id, scales, scale_idx_, regions(), meshes_);
    for (std::size_t l = 0; l < m; ++l)
      if (!added[l])
        for (std::size_t s = 0; s < scales; ++s)
          for (std::size_t p = 0; p < points; ++p)
            if (old_[s][l * points + p] == detail::kAbsent) return false;
    // Each kept labelled mesh's class-mates in the run (by id) and their stored ranks; a mesh
    // of a class that gained a member, or without valid stored ranks, is ranked from its rows.
    std::map<std::int64_t, std::vector<std::int64_t>> members;  // class -> the run's labelled members, by id
    for (std::size_t i = 0; i < old_ids.size(); ++i)
      if (was[i] >= 0) members[was[i]].push_back(old_ids[i]);
    const detail::RunRanks stored = detail::read_run_ranks(db_, run->id, scales);
    std::vector<char> full(m, 0), rescored(m, 0);
    std::vector<std::vector<std::int64_t>> mate_ids(m);
    for (std::size_t l = 0; l < m; ++l) {
      if (now[l] < 0) continue;
      if (added[l] || gained.count(now[l])) {
        full[l] = 1;
        continue;
      }
      for (std::int64_t id : members[old_label[l]])
        if (id != meshes_.meshes[l].id) mate_ids[l].push_back(id);
      const auto it = stored.find(meshes_.meshes[l].id);
      const bool valid = it != stored.end() && it->second.each == points * mate_ids[l].size();
      (valid ? rescored : full)[l] = 1;
    }
    // The removed meshes' columns, for the regions re-scored: read before anything is computed
    // (a missing one means every region is ranked instead).
    std::vector<std::vector<std::vector<float>>> gone_cols(scales, std::vector<std::vector<float>>(gone.size()));
    const auto t_cols = Clock::now();
    for (std::size_t scale : scale_idx_)
      for (std::size_t g = 0; g < gone.size(); ++g)
        if (!detail::read_profile_column(db_, ps_, scale, meshes_, gone[g].id, gone[g].hash, rescored, gone_cols[scale][g]))
          return false;
    report_.profile_read_seconds += seconds_since(t_cols);
    // From here on this path is taken (a false below leaves only valid stored pairs behind).
    ranks_.assign(scales, {});
    std::vector<std::size_t> rows;  // meshes ranked from their rows
    for (std::size_t l = 0; l < m; ++l)
      if (full[l]) rows.push_back(l);
    std::size_t labelled = 0;
    for (std::int64_t c : now) labelled += c >= 0;
    std::vector<float> joined_cols;  // joined_cols[(y * points + p) * |joined| + k]: mesh y's point p to joined[k]
    for (std::size_t scale : scale_idx_) {
      if (!joined.empty()) {
        joined_cols.assign(m * points * joined.size(), 0.0f);
        std::size_t first = 0;  // position of the chunk's first member in `joined`
        Status st = compute_profiles(scale, joined, added, matrix_,
                                     [&](const std::vector<std::size_t>& mem, std::span<const float>, std::span<const float> back) {
          // Before the chunk's pairs are stored (the check ran beside the reads and the kernel).
          await_check();
          if (check_ && !profiles_checked_) detail::fail_if_damaged(db_.path(), check_({"profiles"}));
          profiles_checked_ = true;
          for (std::size_t y = 0; y < m; ++y)
            if (!added[y])
              for (std::size_t p = 0; p < points; ++p)
                for (std::size_t k = 0; k < mem.size(); ++k)
                  joined_cols[(y * points + p) * joined.size() + first + k] = back[(y * points + p) * mem.size() + k];
          first += mem.size();
        });
        if (!st.ok()) fail(st.code(), st.message());
      }
      std::vector<double> scores(m * points, std::numeric_limits<double>::quiet_NaN());
      if (!rank_rows(scale, rows, scores)) return false;
      const auto t_rank = Clock::now();
      // The others: their stored class-mates, less the removed meshes, past the joined ones.
      ScaleRanks& kept = ranks_[scale];
      std::vector<std::size_t> todo;
      for (std::size_t l = 0; l < m; ++l)
        if (rescored[l]) todo.push_back(l);
      detail::parallel_for(todo.size(), o_.threads, 4, [&](std::size_t begin, std::size_t end, unsigned) {
        std::vector<detail::ListChange> leaving(gone.size()), joining;
        std::vector<detail::RelevantRank> mates_p;
        std::vector<std::int64_t> ids_p;
        for (std::size_t t = begin; t < end; ++t) {
          const std::size_t l = todo[t], c = mate_ids[l].size();
          const detail::StoredRanks& was_ranks = stored.at(meshes_.meshes[l].id);
          std::vector<detail::RelevantRank> out;
          out.reserve(points * c);
          for (std::size_t p = 0; p < points; ++p) {
            for (std::size_t g = 0; g < gone.size(); ++g)
              leaving[g] = {gone[g].id, detail::distance_key(gone_cols[scale][g][l * points + p])};
            joining.clear();
            for (std::size_t k = 0; k < joined.size(); ++k)
              if (now[joined[k]] >= 0)
                joining.push_back({meshes_.meshes[joined[k]].id, detail::distance_key(joined_cols[(l * points + p) * joined.size() + k])});
            was_ranks.entries(scale, p * c, c, mates_p);
            ids_p = mate_ids[l];
            scores[l * points + p] = detail::rescore(mates_p, ids_p, leaving, joining, labelled - 1, o_.measure);
            out.insert(out.end(), mates_p.begin(), mates_p.end());
          }
          kept.keys[l] = ids_p.size() != mate_ids[l].size();  // a class-mate left
          kept.mates[l] = std::move(out);
          kept.have[l] = 1;
        }
      });
      exact_[scale] = std::move(scores);
      early_score_seconds_ += seconds_since(t_rank);
      report_.rows_ranked += rows.size() * points;
      report_.rows_rescored += todo.size() * points;
    }
    return true;
  }

  // The meshes' region id ranges (detail::mesh_id_ranges), found when first needed.
  const detail::MeshIdRanges& ranges() {
    if (!ranges_) ranges_ = detail::mesh_id_ranges(regions(), ps_.points);
    return *ranges_;
  }

  // One incremental chunk (the pairs of the meshes `mem` with every mesh, as
  // compute_cross_chunk gives them) from the scale's descriptors streamed in blocks of whole
  // meshes, instead of read whole into one array first: each of `threads` readers scans its
  // share of the meshes on a read-only connection of its own and computes each block as it
  // comes (compute_cross_block, the same values bit for bit), so the reads run on every core,
  // between the products, from blocks that stay in cache, and no array of a whole scale is
  // made (SHREC07: 104 MB per scale, whose first touch alone took 0.06-0.2 s). `read_seconds`:
  // the readers' mean time in the scans.
  void stream_chunk(std::size_t scale, const std::vector<std::size_t>& mem, std::vector<float>& out,
                    std::vector<float>& back, double& read_seconds) {
    const std::size_t m = meshes_.size(), points = ps_.points, dim = ps_.dimension;
    const detail::MeshIdRanges& rg = ranges();
    std::vector<std::size_t> at(m);  // mesh -> its place in rg.order
    for (std::size_t i = 0; i < m; ++i) at[rg.order[i]] = i;
    const auto t_members = Clock::now();
    std::vector<float> members(mem.size() * points * dim);
    DescriptorSet q;
    q.dimension = dim;
    q.mesh_offsets = {0};
    if (blocks_.empty()) blocks_.resize(1);
    for (std::size_t k = 0; k < mem.size(); ++k) {
      detail::stream_scale_descriptors(db_, ps_, scale, regions_, rg, at[mem[k]], at[mem[k]] + 1, points, blocks_[0],
                                       [&](std::size_t, std::size_t, std::span<const float> rows) {
        std::copy(rows.begin(), rows.end(), members.begin() + std::ptrdiff_t(k * points * dim));
      });
      q.mesh_offsets.push_back((k + 1) * points);
    }
    q.data = members;
    const double members_seconds = seconds_since(t_members);
    std::vector<std::size_t> offsets(m + 1);
    for (std::size_t l = 0; l <= m; ++l) offsets[l] = l * points;
    out.assign(mem.size() * points * m, 0.0f);
    back.assign(m * points * mem.size(), 0.0f);
    const unsigned readers = unsigned(std::clamp<std::size_t>(o_.threads, 1, m));
    while (readers_.size() < readers) readers_.push_back(std::make_unique<detail::Connection>(db_.path(), false, true));
    if (blocks_.size() < readers) blocks_.resize(readers);
    ProfileOptions po;
    po.threads = 1;  // one per reader
    std::vector<double> reading(readers, 0.0);
    detail::run_workers(readers, [&](unsigned w) {
      std::vector<std::size_t> block_meshes;
      DescriptorSet b;
      b.dimension = dim;
      auto t = Clock::now();
      detail::stream_scale_descriptors(*readers_[w], ps_, scale, regions_, rg, m * w / readers, m * (w + 1) / readers,
                                       po.block_rows, blocks_[w],
                                       [&](std::size_t first, std::size_t last, std::span<const float> rows) {
        reading[w] += seconds_since(t);
        block_meshes.assign(rg.order.begin() + std::ptrdiff_t(first), rg.order.begin() + std::ptrdiff_t(last));
        b.data = rows;
        b.mesh_offsets.resize(last - first + 1);
        for (std::size_t i = 0; i <= last - first; ++i) b.mesh_offsets[i] = i * points;
        if (Status s = compute_cross_block(q, b, block_meshes, offsets, po, out, back); !s.ok()) fail(s.code(), s.message());
        t = Clock::now();
      });
      reading[w] += seconds_since(t);
    });
    read_seconds = members_seconds + std::accumulate(reading.begin(), reading.end(), 0.0) / readers;
  }

  // The ranked meshes' regions, read when first needed.
  const detail::RegionTable& regions() {
    if (regions_.ids.empty()) regions_ = detail::read_regions(db_, ps_, meshes_);
    return regions_;
  }

  // Fails if the check started in run() found damage (waits for it; once).
  void await_check() {
    if (!checked_.valid()) return;
    detail::fail_if_damaged(db_.path(), checked_.get());
  }

  // Nothing to do: the stored run has the same inputs and method and all its scores (and
  // maps, when they are to be stored).
  // (`tables`: what to check before recording the labels of a run of an earlier schema.)
  bool run_is_fresh(const std::vector<std::string>& tables) {
    const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
    if (!run) return false;
    const detail::RunInputs& in = run->inputs;
    if (in.classification_version != inputs_.classification_version || in.fingerprint != inputs_.fingerprint ||
        in.sigma != inputs_.sigma)
      return false;
    if (detail::run_score_count(db_, run->id) != meshes_.size() * ps_.points * scale_idx_.size()) return false;
    if (profiles_lost_) return false;
    // Maps asked to be stored and some missing (the run was computed without): written then.
    if (o_.store_vertex_maps) {
      const std::vector<std::size_t> have = detail::vertex_map_counts(db_, run->id, meshes_);
      for (std::size_t n : have)
        if (n != scale_idx_.size()) return false;
    }
    // A run of an earlier schema: its labels are the current ones (the version is the same).
    if (in.labels.empty()) {
      if (check_) detail::fail_if_damaged(db_.path(), check_(tables));
      detail::set_run_labels(db_, run->id, inputs_.labels);
    }
    return true;
  }

  // Approximate distinction: each scale's FLANN index is brought up to date and committed
  // on its own (a kill keeps the indexes already built), then searched. A FLANN k-means build
  // runs on one core, so the next scale's index is built on a second thread while this
  // scale's search runs (one build at a time: FLANN seeds its k-means from the process's one
  // rand() state, and two at once would make the indexes depend on timing). Only this
  // thread talks to SQLite.
  struct ScaleIndex {
    std::vector<float> x;  // the scale's descriptors
    detail::AnnSync sync;
    std::future<void> building;
  };

  // Reads scale si's descriptors and stored index; a needed build starts on its own thread.
  void open_scale_index(std::size_t si, ScaleIndex& out) {
    const std::size_t scale = scale_idx_[si];
    const auto t_ann = Clock::now();
    detail::read_scale_descriptors(db_, ps_, scale, regions(), out.x);
    detail::Transaction itx(db_);
    out.sync = detail::sync_ann_index(db_, ps_.id, scale, o_.ann, out.x, ps_.dimension, regions_.ids, true);
    itx.commit();
    if (out.sync.built)  // deferred: built here, beside the search of the scale before
      out.building = std::async(std::launch::async, [this, &out] { detail::build_ann_index(out.sync, out.x, ps_.dimension, o_.ann); });
    report_.ann_index_seconds += seconds_since(t_ann);
  }

  Status approximate_scores(std::vector<std::vector<double>>& scores) {
    std::vector<ScaleIndex> idx(scale_idx_.size());
    if (!idx.empty()) open_scale_index(0, idx[0]);
    for (std::size_t si = 0; si < scale_idx_.size(); ++si) {
      ScaleIndex& cur = idx[si];
      const auto t_ann = Clock::now();
      if (cur.building.valid()) {
        cur.building.get();  // rethrows a failed build
        detail::Transaction itx(db_);
        detail::store_ann_index(db_, ps_.id, scale_idx_[si], o_.ann, ps_.dimension, cur.sync);
        itx.commit();
      }
      report_.ann_index_seconds += seconds_since(t_ann);
      // Wait for nothing else: the next scale's index builds beside this search.
      if (si + 1 < idx.size()) open_scale_index(si + 1, idx[si + 1]);
      // On an error (or a throw) the next scale's build is waited for by its future's destructor
      // (std::async's), before its buffers go.
      if (Status s = search_scale(si, cur, scores[scale_idx_[si]]); !s.ok()) return s;
      cur = ScaleIndex{};  // frees the descriptors and the index
    }
    return {};
  }

  // Brings scale si's neighbour lists up to date and scores them. A stored list stays valid
  // while its mesh's content and the index build are the same: a list holding a point removed
  // since is searched again, the others are merged with the points added since they were
  // searched (AnnIndex::merge: the result is what a new search gives, since removed points are
  // still visited by FLANN and points added since the build are searched exhaustively), and
  // the lists of new meshes are searched. So an incremental run equals a run of the same index
  // with no stored list (tested), and a relabel searches nothing. Lists that changed are stored.
  Status search_scale(std::size_t si, const ScaleIndex& in, std::vector<double>& out) {
    const std::size_t scale = scale_idx_[si];
    const detail::AnnSync& sync = in.sync;
    const AnnIndex& index = sync.index;
    report_.ann_built += sync.built;
    report_.ann_added += sync.built ? 0 : sync.added;
    report_.ann_removed += sync.removed;
    if (sync.built) report_.ann_build_reasons.push_back(sync.why_built);
    const std::string where = " scale " + std::to_string(ps_.scales[scale]);
    if (o_.progress) o_.progress({"index" + where, si + 1, scale_idx_.size()});
    // Index point -> ranked mesh (UINT32_MAX: removed, or a region of no ranked mesh).
    std::vector<std::uint32_t> point_mesh(sync.slots.size(), std::uint32_t(-1));
    for (std::size_t k = 0; k < sync.slots.size(); ++k) {
      auto it = sync.slots[k] == 0 ? regions_.row_of.end() : regions_.row_of.find(sync.slots[k]);
      if (it != regions_.row_of.end()) point_mesh[k] = std::uint32_t(it->second / ps_.points);
    }
    const std::size_t m = meshes_.size(), points = ps_.points, k = o_.neighbors, d = ps_.dimension;
    const std::size_t now = index.points();
    const auto t_knn = Clock::now();
    // The stored lists; those of an earlier index build are gone with it.
    if (sync.built) detail::drop_neighbor_lists_of_other_builds(db_, ps_.id, scale, sync.sha256);
    const std::string search = "checks=" + std::to_string(o_.checks) + " neighbors=" + std::to_string(k);
    std::vector<std::size_t> ids;
    const std::vector<detail::NeighborListStamp> stamp =
        detail::read_neighbor_lists(db_, ps_.id, scale, search, meshes_, points, k, ids);
    // Per mesh: searched (all its rows), or valid, and then per row searched or merged.
    std::vector<std::size_t> to_search;                           // rows
    std::vector<std::pair<std::size_t, std::size_t>> to_merge;    // (points searched against, row)
    std::vector<char> write(m, 0);
    for (std::size_t l = 0; l < m; ++l) {
      const detail::NeighborListStamp& st = stamp[l];
      const bool valid = st.present && st.content_hash == meshes_.meshes[l].hash && st.index_sha256 == sync.sha256 &&
                         st.index_points >= index.base_points() && st.index_points <= now;
      if (!valid) write[l] = 1;
      for (std::size_t p = 0; p < points; ++p) {
        const std::size_t row = l * points + p;
        bool again = !valid;
        for (std::size_t j = 0; j < k && !again; ++j) {
          const std::size_t id = ids[row * k + j];
          again = id != SIZE_MAX && (id >= st.index_points || !index.is_live(id));
        }
        if (again) {
          to_search.push_back(row);
          write[l] = 1;
        } else if (st.index_points < now) {
          to_merge.emplace_back(st.index_points, row);
        }
      }
    }
    report_.ann_lists_searched += to_search.size();
    report_.ann_lists_merged += to_merge.size();
    report_.ann_lists_kept += m * points - to_search.size() - to_merge.size();
    // Search, in blocks of queries gathered from the scale's descriptors.
    const std::size_t block = 8192, blocks = (to_search.size() + block - 1) / block;
    std::vector<float> q;
    std::vector<std::size_t> bid;
    std::vector<float> bdist;
    for (std::size_t b = 0; b < to_search.size(); b += block) {
      const std::size_t n = std::min(block, to_search.size() - b);
      q.resize(n * d);
      bid.resize(n * k);
      bdist.resize(n * k);
      for (std::size_t i = 0; i < n; ++i)
        std::copy_n(in.x.data() + to_search[b + i] * d, d, q.data() + i * d);
      if (Status st = index.knn(q, k, o_.checks, bid, bdist, o_.threads); !st.ok()) return st;
      for (std::size_t i = 0; i < n; ++i) std::copy_n(bid.data() + i * k, k, ids.data() + to_search[b + i] * k);
      if (o_.progress) o_.progress({"search" + where, b / block + 1, blocks});
    }
    // Merge, grouped by the points each list was searched against.
    std::sort(to_merge.begin(), to_merge.end());
    for (std::size_t b = 0; b < to_merge.size();) {
      std::size_t e = b;
      while (e < to_merge.size() && e - b < block && to_merge[e].first == to_merge[b].first) ++e;
      const std::size_t n = e - b;
      q.resize(n * d);
      bid.resize(n * k);
      for (std::size_t i = 0; i < n; ++i) {
        std::copy_n(in.x.data() + to_merge[b + i].second * d, d, q.data() + i * d);
        std::copy_n(ids.data() + to_merge[b + i].second * k, k, bid.data() + i * k);
      }
      if (Status st = index.merge(q, k, to_merge[b].first, bid, o_.threads); !st.ok()) return st;
      for (std::size_t i = 0; i < n; ++i) {
        std::size_t* list = ids.data() + to_merge[b + i].second * k;
        if (!std::equal(list, list + k, bid.data() + i * k)) {
          std::copy_n(bid.data() + i * k, k, list);
          write[to_merge[b + i].second / points] = 1;
        }
      }
      b = e;
    }
    {
      detail::Transaction tx(db_);
      for (std::size_t l = 0; l < m; ++l)
        if (write[l])
          detail::write_neighbor_lists(db_, ps_.id, scale, search, meshes_.meshes[l], sync.sha256, now,
                                       std::span<const std::size_t>(ids).subspan(l * points * k, points * k));
      tx.commit();
    }
    // Score every list (cheap beside a search: it depends on the labels, the lists do not).
    std::vector<std::uint32_t> nb(ids.size());
    for (std::size_t j = 0; j < ids.size(); ++j) nb[j] = ids[j] < point_mesh.size() ? point_mesh[ids[j]] : std::uint32_t(-1);
    ids = {};
    Result<std::vector<double>> scores = neighbor_distinctions(nb, k, row_mesh_, labels_, o_.measure, o_.threads);
    report_.ann_search_seconds += seconds_since(t_knn);
    if (!scores.ok()) return scores.status();
    out = std::move(*scores);
    report_.rows_ranked += out.size();
    return {};
  }

  // Scores every computed scale and writes the run in one transaction: only the scores that
  // changed, and (store_vertex_maps) the vertex maps of the meshes with a changed score (a
  // relabel changes the rankings of the classes it moves a mesh between, so it rewrites those,
  // not the database). Without store_vertex_maps every stored map of the run is dropped.
  Status write_run(std::vector<std::vector<double>>& scores) {
    detail::Transaction tx(db_);
    const std::optional<detail::StoredRun> stored = detail::find_run(db_, key_);
    const double old_sigma = stored ? stored->inputs.sigma : o_.sigma;
    const std::int64_t run = detail::upsert_run(db_, key_, inputs_, stored ? std::optional(stored->id) : std::nullopt);
    // Scales not computed now leave the run: the run's inputs no longer describe them.
    if (stored) detail::drop_run_scales(db_, run, scale_idx_, o_.store_vertex_maps);
    const std::vector<std::vector<double>> old =
        old_.empty() ? detail::read_run_scores(db_, run, ps_.scales.size(), scale_idx_, regions_, meshes_) : std::move(old_);
    std::vector<char> changed(meshes_.size(), old_sigma != o_.sigma);  // meshes whose vertex maps are out of date
    // The changed scores are written in the table's key order (region, then scale): each
    // write lands beside the last (in scale order, 1.6x as long on SHREC07's 136k).
    struct Put {
      std::int64_t region;
      std::uint32_t scale;
      bool existed;
      double value;
    };
    std::vector<Put> puts;
    for (std::size_t scale : scale_idx_) {
      if (!o_.approximate) scores[scale] = std::move(exact_[scale]);  // ranked with the profiles
      for (std::size_t i = 0; i < scores[scale].size(); ++i) {
        const double now = scores[scale][i], before = old[scale][i];
        ++report_.scores;
        if (std::isnan(now)) ++report_.unrankable;
        if (std::isnan(now) ? std::isnan(before) : now == before) continue;
        changed[i / ps_.points] = 1;
        puts.push_back({regions_.ids[i], std::uint32_t(scale), before != detail::kAbsent, now});
      }
    }
    std::sort(puts.begin(), puts.end(), [](const Put& a, const Put& b) { return std::tie(a.region, a.scale) < std::tie(b.region, b.scale); });
    detail::ScoreWriter writer(db_, run);
    for (std::size_t k = 0; k < puts.size(); ++k) {
      writer.put(puts[k].region, puts[k].scale, puts[k].value, puts[k].existed);
      if (o_.progress && (k + 1) % 65536 == 0) o_.progress({"scores", k + 1, puts.size()});
    }
    report_.scores_written += puts.size();
    if (o_.progress) o_.progress({"scores", puts.size(), puts.size()});
    if (!o_.approximate) {
      // The class-mate ranks of the regions ranked or re-scored now (all of them replace the
      // run's when every region was ranked); the pairs to removed meshes are no longer needed.
      // Only a run of every scale keeps them (a mesh's row holds all scales, ascending).
      std::vector<char> computed(ps_.scales.size(), 0);
      for (std::size_t scale : scale_idx_) computed[scale] = 1;
      const bool every = std::find(computed.begin(), computed.end(), 0) == computed.end();
      if (ranks_complete_ || !every) detail::delete_run_ranks(db_, run);
      for (std::size_t l = 0; every && l < meshes_.size(); ++l) {
        std::vector<const std::vector<detail::RelevantRank>*> per;
        bool keys = false;
        for (std::size_t scale = 0; scale < ps_.scales.size(); ++scale) {
          const ScaleRanks& r = ranks_[scale];
          if (r.have.empty() || !r.have[l]) continue;
          per.push_back(&r.mates[l]);
          keys = keys || r.keys[l];
        }
        // Every path ranks or re-scores a mesh at all scales or at none.
        if (!per.empty() && per.size() != ps_.scales.size()) fail(ErrorCode::internal, "class-mate ranks of some scales only");
        if (!per.empty()) detail::write_run_ranks(db_, run, meshes_.meshes[l].id, per, keys);
      }
      for (const auto& [id, hash] : detail::removed_meshes(db_)) detail::forget_removed_mesh(db_, id, hash);
    }
    if (o_.store_vertex_maps) {
      const auto t_maps = Clock::now();
      if (Status s = write_vertex_maps(run, scores, changed); !s.ok()) return s;
      report_.vertex_map_seconds = seconds_since(t_maps);
    }
    tx.commit();
    return {};
  }

  // Vertex maps of the meshes with a changed score, or missing a map of a computed scale.
  // Geometry is read here (one thread talks to SQLite); maps are computed on all threads.
  Status write_vertex_maps(std::int64_t run, const std::vector<std::vector<double>>& scores, std::vector<char>& changed) {
    const std::vector<std::size_t> have = detail::vertex_map_counts(db_, run, meshes_);
    std::vector<std::size_t> todo;
    for (std::size_t l = 0; l < meshes_.size(); ++l)
      if (changed[l] || have[l] != scale_idx_.size()) todo.push_back(l);
    std::vector<Mesh> geometry(todo.size());
    for (std::size_t k = 0; k < todo.size(); ++k) geometry[k] = detail::read_geometry(db_, meshes_.meshes[todo[k]].id, false);
    std::vector<std::vector<std::vector<float>>> maps(todo.size());  // -> scale -> vertex values
    const std::size_t points = ps_.points;
    detail::parallel_for(todo.size(), o_.threads, 1, [&](std::size_t k, std::size_t, unsigned) {
      const std::size_t l = todo[k];
      std::vector<std::span<const double>> layers(scale_idx_.size());
      for (std::size_t si = 0; si < scale_idx_.size(); ++si)
        layers[si] = std::span<const double>(scores[scale_idx_[si]]).subspan(l * points, points);
      Result<std::vector<std::vector<float>>> m = vertex_maps(geometry[k], std::span<const Vec3>(regions_.centres).subspan(l * points, points),
                                                              layers, o_.sigma * meshes_.meshes[l].radius_max);
      if (!m.ok()) fail(m.status().code(), m.status().message());
      maps[k] = std::move(*m);
    });
    for (std::size_t k = 0; k < todo.size(); ++k)
      for (std::size_t si = 0; si < scale_idx_.size(); ++si) {
        detail::write_vertex_map(db_, run, meshes_.meshes[todo[k]].id, scale_idx_[si], maps[k][si]);
        ++report_.vertex_maps_written;
      }
    return {};
  }

  detail::Connection& db_;
  const RecomputeOptions& o_;
  Check check_;
  std::future<std::vector<std::string>> checked_;  // the first check, running beside the reads
  bool profiles_checked_ = false;
  bool profiles_lost_ = false;      // a scale has no profile at all (a table made again, emptied): every pair is computed
  RecomputeReport report_;
  // Inputs.
  detail::ParameterSetInfo ps_;
  detail::ClassificationInfo cf_;
  std::vector<std::size_t> scale_idx_;   // the scales to compute
  detail::RankedMeshes meshes_;          // the ranked meshes, by id
  std::vector<int> labels_;              // dense class per mesh, -1 unclassified
  detail::RunKey key_;
  detail::RunInputs inputs_;
  std::vector<std::uint32_t> row_mesh_;  // mesh of each (mesh, point) row
  std::vector<std::vector<double>> exact_;  // per scale: exact scores, ranked with the profiles
  double early_score_seconds_ = 0;          // time spent computing exact_
  std::vector<std::vector<double>> old_;    // the stored run's scores, when already read
  // Class-mate ranks computed now, per scale: mesh l's (points x class-mates) when have[l].
  // keys[l]: mesh l's class-mates (and so their distance keys) are not the stored ones.
  struct ScaleRanks {
    std::vector<char> have, keys;
    std::vector<std::vector<detail::RelevantRank>> mates;
  };
  std::vector<ScaleRanks> ranks_;
  bool ranks_complete_ = false;  // every region was ranked: the run's stored ranks are replaced
  // Working state.
  std::vector<float> x_;                 // descriptors of one scale
  // The profile matrix of one scale, (a * points + p) * m + b: one buffer for every scale (a
  // new 81 MB allocation per scale cost ~0.3 s of page faults on SHREC07).
  std::vector<float> matrix_;
  std::vector<float> rows_;  // some meshes' profile rows (rank_rows)
  detail::RegionTable regions_;
  // stream_chunk: the meshes' region id ranges (once), the readers' connections and blocks.
  std::optional<detail::MeshIdRanges> ranges_;
  std::vector<std::unique_ptr<detail::Connection>> readers_;
  std::vector<std::vector<float>> blocks_;
};

}  // namespace

Result<RecomputeReport> Database::recompute(const RecomputeOptions& options) {
  return detail::guarded([&]() -> Result<RecomputeReport> {
    impl_->require_writable();
    if (options.approximate && options.ann.kind != AnnParams::Kind::kmeans)
      return Status(ErrorCode::invalid_argument,
                    "approximate distinction keeps a k-means index (" + options.ann.describe() +
                        " is not reproducible and is not read back)");
    detail::Connection& db = *impl_->db;
    std::vector<std::string> restored;
    for (const detail::SchemaObject& o : detail::restore_schema(db)) restored.push_back(o.type + " " + o.name);
    // Recompute reads the whole profile table (and all descriptors) per scale.
    const detail::ScopedMmap mapped(db, options.memory_map);
    Recompute::Check check;
    if (options.check_integrity)
      check = [path = impl_->path](const std::vector<std::string>& tables) {
        const detail::Connection own(path, false, true);
        return detail::damage(own, tables);
      };
    Result<RecomputeReport> report = Recompute(db, options, std::move(check)).run();
    if (report.ok()) report->restored = std::move(restored);
    return report;
  });
}

}  // namespace distinct
