// Ingest: mesh files -> validated geometry -> regions and HSDs (paper Sec. 3.1-3.2) -> the
// store. Descriptors are computed by `threads` workers; the calling thread alone writes, in
// transactions of `batch` meshes, each mesh with all its regions and descriptors, so a mesh is
// either complete or absent whenever the process stops.
#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "store/database_impl.h"
#include "store/ingest.h"
#include "store/schema.h"
#include "store/tables.h"
#include "util/failure.h"
#include "util/parallel.h"
#include "util/sha256.h"

namespace distinct {

static_assert(std::endian::native == std::endian::little, "blobs are stored little-endian as in memory");

using detail::Action;
using detail::Prepared;
using detail::Statement;
using detail::is_mesh_file;
using detail::hash_geometry;
using detail::sampling_for;
using detail::scales_json;
namespace fs = std::filesystem;


Result<IngestReport> Database::ingest(const std::vector<std::string>& paths, const IngestOptions& options) {
  return detail::guarded([&]() -> Result<IngestReport> {
    const auto t0 = std::chrono::steady_clock::now();
    impl_->require_writable();
    if (Status s = validate(options.hsd); !s.ok()) return s;
    // The damage check: PRAGMA quick_check of every tree but the profiles' (which ingest never
    // writes; 2.2 of the 3.5 GB at 907 meshes), with the schema and the freelist. It runs on
    // read-only connections of its own while the meshes are read and described, and is awaited
    // before the first write (and at the end, when nothing was written). Two of them: the
    // descriptors' tree (most of the rest: 417 of ~450 MB on SHREC07) and every other tree, so
    // that the check does not run on alone after a single mesh is described (one mesh on a
    // 2-core machine: the ingest 0.5 -> 0.45 s, docs/measurements.md).
    std::vector<std::future<std::vector<std::string>>> checks;
    if (options.check_integrity)
      for (const bool descriptors : {true, false})
        checks.push_back(std::async(std::launch::async, [path = impl_->path, descriptors] {
          const detail::Connection own(path, false, true);
          std::vector<std::string> tables;
          Statement s = own.prepare(descriptors ? "SELECT name FROM sqlite_schema WHERE type = 'table' AND name = 'descriptors'"
                                                : "SELECT name FROM sqlite_schema WHERE type = 'table' AND name NOT IN "
                                                  "('profiles', 'descriptors') AND name NOT LIKE 'sqlite_%'");
          while (s.step()) tables.push_back(s.text(0));
          return tables.empty() ? std::vector<std::string>{} : detail::damage(own, tables);
        }));
    auto await_check = [&] {
      std::vector<std::string> problems;
      for (auto& c : checks)
        if (c.valid())
          for (std::string& p : c.get()) problems.push_back(std::move(p));
      detail::fail_if_damaged(impl_->path, problems);
    };
    IngestReport report;
    const Result<DescribeOptions> chosen = sampling_for(*impl_->db, options, report.parameter_sets_before);
    if (!chosen.ok()) return chosen.status();
    DescribeOptions describe = *chosen;
    if (options.classification.empty() != options.class_name.empty())
      return Status(ErrorCode::invalid_argument, "give both a class and a classification, or neither");
    const HarmonicShapeDescriptor hsd(options.hsd);
    const DescriptorInfo info = hsd.info();

    // Expand the arguments into files: directories recursively (mesh extensions), files as given.
    const std::vector<std::string> files = detail::expand_mesh_files(paths, report.failures);
    report.files = files.size();
    const unsigned workers = std::max(1u, std::min<unsigned>(options.threads, unsigned(std::max<std::size_t>(files.size(), 1))));
    // Fewer files than threads: each worker describes several scales at once (same values).
    describe.threads = std::max(1u, options.threads / workers);

    // The parameter set, and a snapshot of what is stored.
    detail::Connection& db = *impl_->db;
    const std::string scales = scales_json(describe.scales);
    // The parameter set: looked up now, created with the first write (so an ingest that stores
    // nothing declares nothing, and makes nothing stale).
    auto find_parameter_set = [&]() -> std::int64_t {
      Statement s = impl_->prepare("parameter_set_id");
      s.bind(1, info.kind).bind(2, std::int64_t(info.version)).bind(3, info.parameters)
          .bind(4, std::int64_t(describe.sampling.count)).bind(5, std::int64_t(describe.sampling.seed))
          .bind(6, scales);
      return s.step() ? s.integer(0) : 0;
    };
    std::int64_t ps = find_parameter_set();
    auto create_parameter_set = [&] {
      if (const Projection* pr = options.hsd.projection.get()) {
        impl_->prepare("insert_projection").bind(1, pr->id()).bind(2, std::int64_t(pr->input))
            .bind(3, std::int64_t(pr->output))
            .bind_blob(4, pr->matrix.data(), pr->matrix.size() * sizeof(float)).run();
        Statement t = impl_->prepare("insert_projection_training");
        for (const std::string& h : pr->trained_on) {
          t.bind(1, pr->id()).bind(2, h).run();
          t.reset();
        }
      }
      impl_->prepare("insert_parameter_set").bind(1, info.kind).bind(2, std::int64_t(info.version))
          .bind(3, info.parameters).bind(4, std::int64_t(info.dimension))
          .bind(5, std::int64_t(describe.sampling.count))
          .bind(6, std::int64_t(describe.sampling.seed)).bind(7, scales).run();
      ps = db.last_insert_rowid();
      report.parameter_set_created = true;
    };
    std::map<std::string, std::string> stored_hash_of;  // name -> hash
    std::map<std::string, std::string> stored_name_of;  // hash -> name
    std::set<std::string> fresh;                        // names with fresh descriptors for ps
    {
      Statement s = impl_->prepare("all_mesh_hashes");
      while (s.step()) {
        stored_hash_of[s.text(0)] = s.text(1);
        stored_name_of.emplace(s.text(1), s.text(0));
      }
      Statement f = impl_->prepare("fresh_runs");
      f.bind(1, ps);
      while (f.step()) fresh.insert(f.text(0));
    }

    // Workers: read, hash, decide, describe.
    std::mutex mu;
    std::condition_variable ready;
    std::deque<Prepared> done;
    std::map<std::string, std::string> claimed_name;  // this run: name -> path
    std::map<std::string, std::string> claimed_hash;  // this run: hash -> name
    std::atomic<std::size_t> next{0};
    std::atomic<bool> stop{false};
    // Files are read and described in parallel, but which file claims a name or a content
    // (and which is the duplicate) is decided in input order, whatever order the reads finish.
    std::size_t decided = 0;  // files [0, decided) have had their claims decided
    std::condition_variable turn;
    // Stops every thread: the writer failed, or a worker did (an exception such as
    // bad_alloc; per-file errors are reported in the file's Prepared instead).
    auto halt = [&] {
      {
        std::lock_guard lock(mu);
        stop = true;
      }
      turn.notify_all();
      ready.notify_all();
    };
    auto work = [&] {
      for (std::size_t i; !stop && (i = next++) < files.size();) {
        Prepared p;
        p.path = files[i];
        p.name = fs::path(files[i]).stem().string();
        Result<Mesh> mesh = read_mesh(p.path, &p.load);
        if (mesh.ok()) {
          p.mesh = std::move(*mesh);
          p.hash = hash_geometry(p.mesh);
        }
        std::unique_lock order(mu);
        turn.wait(order, [&] { return stop || decided == i; });
        if (stop) return;
        if (!mesh.ok()) {
          p.status = mesh.status();
          ++decided;
          turn.notify_all();
          order.unlock();
        } else {
          {
            auto same = stored_name_of.find(p.hash);
            auto run_same = claimed_hash.find(p.hash);
            auto by_name = stored_hash_of.find(p.name);
            if (same != stored_name_of.end() && same->second == p.name) {
              p.action = fresh.count(p.name) ? Action::duplicate : Action::describe_existing;
              if (p.action == Action::duplicate) p.note = p.path + ": already stored as mesh " + p.name;
            } else if (!options.keep_duplicates && (same != stored_name_of.end() || run_same != claimed_hash.end())) {
              p.action = Action::duplicate;
              p.note = p.path + ": same content as mesh " + (same != stored_name_of.end() ? same->second : run_same->second) + "; skipped";
            } else if (claimed_name.count(p.name)) {
              p.status = Status(ErrorCode::invalid_argument, p.path + ": another file in this ingest (" +
                                                                 claimed_name[p.name] + ") has the name " + p.name);
            } else if (by_name != stored_hash_of.end() && !options.replace) {
              p.status = Status(ErrorCode::invalid_argument, p.path + ": a different mesh named " + p.name +
                                                                 " is already stored (use --replace to replace it)");
            } else {
              p.action = by_name != stored_hash_of.end() ? Action::replace : Action::add;
            }
            if (p.status.ok() && p.action != Action::duplicate) {
              claimed_name[p.name] = p.path;
              claimed_hash.emplace(p.hash, p.name);
            }
            ++decided;
            turn.notify_all();
            order.unlock();
          }
          if (p.status.ok() && p.action != Action::duplicate) {
            const auto a = std::chrono::steady_clock::now();
            Result<MeshDescriptors> d = describe_mesh(p.mesh, hsd, describe);
            p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
            if (!d.ok()) p.status = Status(d.status().code(), p.path + ": " + d.status().message());
            else p.descriptors = std::move(*d);
          }
        }
        if (!p.status.ok()) p.action = Action::failed;
        std::lock_guard lock(mu);
        done.push_back(std::move(p));
        ready.notify_one();
      }
    };

    // Writer: the calling thread (worker 0 below), the only one that talks to SQLite.
    std::int64_t cf = 0, cls = 0;
    detail::MeshWriter mesh_writer(*impl_, options);

    std::optional<detail::Transaction> tx;
    std::size_t in_tx = 0, finished = 0;
    auto commit = [&] {
      if (!tx) return;
      if (cf) impl_->bump(cf);
      tx->commit();
      tx.reset();
      in_tx = 0;
    };
    auto writer = [&] {
    while (finished < files.size()) {
      Prepared p;
      {
        std::unique_lock lock(mu);
        if (done.empty() && tx) {  // nothing to write right now: make what we have durable
          lock.unlock();
          commit();
          lock.lock();
        }
        ready.wait(lock, [&] { return !done.empty() || stop; });
        if (done.empty()) return;  // a worker failed: its exception is rethrown below
        p = std::move(done.front());
        done.pop_front();
      }
      ++finished;
      switch (p.action) {
        case Action::failed: report.failures.push_back({p.path, p.status}); break;
        case Action::duplicate: ++report.duplicates; report.notes.push_back(p.note); break;
        default:
          if (!tx) {
            await_check();
            tx.emplace(db);
            // Another process may have created the set since it was looked up (the write
            // lock is ours now): use it rather than fail on its uniqueness.
            if (ps == 0) ps = find_parameter_set();
            if (ps == 0) create_parameter_set();
            if (!options.classification.empty()) {
              cf = impl_->classification_id(options.classification, true);
              cls = impl_->class_id(cf, options.class_name);
            }
          }
          switch (mesh_writer.write(p, ps, cf, cls)) {
            case Action::add: ++report.added; break;
            case Action::replace: ++report.replaced; break;
            case Action::describe_existing: ++report.described; break;
            case Action::duplicate: ++report.duplicates; report.notes.push_back(p.note); break;
            case Action::failed: report.failures.push_back({p.path, p.status}); break;
          }
          if (++in_tx >= options.batch) commit();
      }
      if (options.progress) options.progress({finished, files.size(), p.path});
    }
    commit();
    report.parameter_set_id = ps;
    };
    detail::run_workers(files.empty() ? 1 : workers + 1, [&](unsigned w) {
      try {
        w == 0 ? writer() : work();
      } catch (...) {
        halt();
        throw;
      }
    });
    await_check();
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return report;
  });
}

}  // namespace distinct
