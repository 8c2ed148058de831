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
#include "store/schema.h"
#include "store/tables.h"
#include "util/failure.h"
#include "util/parallel.h"
#include "util/sha256.h"

namespace distinct {

static_assert(std::endian::native == std::endian::little, "blobs are stored little-endian as in memory");

using detail::Statement;
namespace fs = std::filesystem;

constexpr double kMaxScale = 100;  // region radius / radius_max: beyond 2 a region is the whole mesh

namespace {

bool is_mesh_file(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".obj" || ext == ".off" || ext == ".ply";
}

std::string hash_geometry(const Mesh& m) {
  detail::Sha256 h;
  h.update(m.vertices.data(), m.vertices.size() * sizeof(Vec3));
  h.update(m.triangles.data(), m.triangles.size() * sizeof(Triangle));
  return h.hex();
}

std::string scales_json(const std::vector<double>& scales) {
  std::string s = "[";
  char buf[32];
  for (std::size_t i = 0; i < scales.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", scales[i]);
    if (i) s += ',';
    s += buf;
  }
  return s + "]";
}

// The sampling an ingest uses: each option left unset comes from the base parameter set
// (store.h, IngestOptions). `sets` receives how many parameter sets the database has.
Result<DescribeOptions> sampling_for(const detail::Connection& db, const IngestOptions& o, std::size_t& sets) {
  DescribeOptions d;  // the defaults, for an empty database
  bool have_base = false;
  std::int64_t base_id = 0;
  {
    Statement s = db.prepare(detail::statement("parameter_sets_sampling"));
    while (s.step()) {
      ++sets;
      if (o.parameter_set != 0 ? s.integer(0) == o.parameter_set : sets == 1) {
        have_base = true;
        base_id = s.integer(0);
        d.sampling.count = std::uint32_t(s.integer(1));
        d.sampling.seed = std::uint64_t(s.integer(2));
      }
    }
  }
  if (o.parameter_set != 0 && !have_base)
    return Status(ErrorCode::not_found, "no parameter set " + std::to_string(o.parameter_set) + " (see `distinct status`)");
  if (o.parameter_set == 0 && sets > 1 && !(o.points && o.seed && o.scales))
    return Status(ErrorCode::invalid_argument, "the database has " + std::to_string(sets) +
                                                   " parameter sets: choose one with --parameter-set (see `distinct status`), "
                                                   "or give --points, --seed and --scales");
  if (have_base) d.scales = detail::resolve_parameter_set(db, base_id).scales;
  if (o.points) d.sampling.count = *o.points;
  if (o.seed) d.sampling.seed = *o.seed;
  if (o.scales) d.scales = *o.scales;
  if (d.sampling.count == 0 || d.sampling.count > kMaxRegionPoints)
    return Status(ErrorCode::invalid_argument, "points per mesh must be 1 to " + std::to_string(kMaxRegionPoints));
  if (d.scales.empty()) return Status(ErrorCode::invalid_argument, "no scales given");
  for (double s : d.scales)
    if (!(s > 0) || !(s <= kMaxScale))
      return Status(ErrorCode::invalid_argument, "scales must be positive and at most " + std::to_string(int(kMaxScale)));
  return d;
}

enum class Action { add, replace, describe_existing, duplicate, failed };

// One file's outcome, handed from a worker to the writer.
struct Prepared {
  std::string path, name;
  Action action = Action::failed;
  Status status;              // why it failed
  std::string note;           // for duplicates
  Mesh mesh;
  LoadReport load;
  SurfaceFrame frame;
  std::string hash;
  MeshDescriptors descriptors;
  double seconds = 0;
};

}  // namespace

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
    std::vector<std::string> files;
    for (const std::string& p : paths) {
      std::error_code ec;
      if (fs::is_directory(p, ec)) {
        std::vector<std::string> found;
        for (auto it = fs::recursive_directory_iterator(p, fs::directory_options::skip_permission_denied, ec);
             !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
          if (it->is_regular_file(ec) && is_mesh_file(it->path())) found.push_back(it->path().string());
        if (ec) report.failures.push_back({p, Status(ErrorCode::io_error, p + ": " + ec.message())});
        std::sort(found.begin(), found.end());
        files.insert(files.end(), found.begin(), found.end());
      } else if (fs::exists(p, ec)) {
        files.push_back(p);
      } else {
        report.failures.push_back({p, Status(ErrorCode::not_found, p + ": no such file or directory")});
      }
    }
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
    Statement insert_mesh = impl_->prepare("insert_mesh"), update_mesh = impl_->prepare("update_mesh");
    Statement insert_region = impl_->prepare("insert_region"), insert_desc = impl_->prepare("insert_descriptor");
    Statement upsert_run = impl_->prepare("upsert_descriptor_run"), delete_regions = impl_->prepare("delete_regions");
    Statement by_name = impl_->prepare("mesh_by_name"), by_hash = impl_->prepare("mesh_by_hash");
    Statement run_fresh = impl_->prepare("descriptor_run_fresh");
    // Decides again, inside the write transaction (which holds the database's write lock),
    // what to do with `p`: another process may have stored, replaced or removed meshes since
    // the snapshot the workers decided from. Returns the action taken (duplicate: nothing).
    auto write = [&](Prepared& p) -> Action {
      std::int64_t id = 0;
      by_name.reset();
      by_name.bind(1, p.name);
      const bool named = by_name.step();
      const std::int64_t named_id = named ? by_name.integer(0) : 0;
      const std::string named_hash = named ? by_name.text(1) : std::string();
      by_name.reset();
      Action action;
      if (named && named_hash == p.hash) {
        run_fresh.reset();
        run_fresh.bind(1, named_id).bind(2, ps);
        const bool fresh_now = run_fresh.step();
        run_fresh.reset();
        if (fresh_now) {
          p.note = p.path + ": already stored as mesh " + p.name + " (by another ingest meanwhile)";
          return Action::duplicate;
        }
        action = Action::describe_existing;
        id = named_id;
      } else {
        if (!options.keep_duplicates) {
          by_hash.reset();
          by_hash.bind(1, p.hash);
          if (by_hash.step()) {
            p.note = p.path + ": same content as mesh " + by_hash.text(0) + "; skipped";
            by_hash.reset();
            return Action::duplicate;
          }
          by_hash.reset();
        }
        if (named && !options.replace) {
          p.status = Status(ErrorCode::invalid_argument, p.path + ": a different mesh named " + p.name +
                                                             " is already stored (use --replace to replace it)");
          return Action::failed;
        }
        action = named ? Action::replace : Action::add;
        id = named_id;
      }
      if (action == Action::add || action == Action::replace) {
        Statement& s = action == Action::add ? insert_mesh : update_mesh;
        const SurfaceFrame& f = p.descriptors.frame;
        s.reset();
        if (action == Action::add) s.bind(1, p.name);
        else s.bind(1, id);
        s.bind(2, p.path).bind(3, p.hash).bind(4, std::string_view(mesh_format_name(p.load.format)))
            .bind(5, std::int64_t(p.mesh.vertices.size())).bind(6, std::int64_t(p.mesh.triangles.size()))
            .bind(7, std::int64_t(p.load.degenerate_dropped)).bind(8, f.centre[0]).bind(9, f.centre[1])
            .bind(10, f.centre[2]).bind(11, f.radius_max).bind(12, f.radius_rms).bind(13, f.area)
            .bind_blob(14, p.mesh.vertices.data(), p.mesh.vertices.size() * sizeof(Vec3))
            .bind_blob(15, p.mesh.triangles.data(), p.mesh.triangles.size() * sizeof(Triangle));
        s.run();
        if (action == Action::add) id = db.last_insert_rowid();
      }
      delete_regions.reset();
      delete_regions.bind(1, id).bind(2, ps).run();
      const MeshDescriptors& d = p.descriptors;
      for (std::size_t i = 0; i < d.points.size(); ++i) {
        const SurfacePoint& pt = d.points[i];
        insert_region.reset();
        insert_region.bind(1, id).bind(2, ps).bind(3, std::int64_t(i)).bind(4, double(pt.position[0]))
            .bind(5, double(pt.position[1])).bind(6, double(pt.position[2])).bind(7, double(pt.normal[0]))
            .bind(8, double(pt.normal[1])).bind(9, double(pt.normal[2])).run();
        const std::int64_t region = db.last_insert_rowid();
        for (std::size_t s = 0; s < d.scales.size(); ++s) {
          insert_desc.reset();
          insert_desc.bind(1, region).bind(2, std::int64_t(s)).bind_blob(3, d.at(s, i), d.info.dimension * sizeof(float)).run();
        }
      }
      upsert_run.reset();
      upsert_run.bind(1, id).bind(2, ps).bind(3, p.hash).bind(4, p.seconds).run();
      if (action == Action::add) impl_->attach_pending(id, p.name);
      if (cf) impl_->prepare("set_membership").bind(1, cf).bind(2, id).bind(3, cls).run();
      return action;
    };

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
          switch (write(p)) {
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
