// Database: open/create with migrations, listing, removal, relabeling and status (read-only
// SQL: store/sql_query.cpp). Every entry point converts internal failures into a Status (detail::guarded).
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>

#include "store/database_impl.h"
#include "store/schema.h"
#include "store/tables.h"
#include "util/failure.h"
#include "util/text.h"

namespace distinct {

using detail::fail;
using detail::guarded;
using detail::Statement;
using detail::Transaction;

void Database::Impl::require_writable() const {
  if (read_only) fail(ErrorCode::invalid_argument, path + ": opened read-only");
}

namespace detail {

std::vector<std::string> damage(const Connection& db, const std::vector<std::string>& tables) {
  std::vector<std::string> problems;
  std::vector<Statement> checks;
  if (tables.empty()) {
    checks.push_back(db.prepare(statement("quick_check")));
  } else {
    // PRAGMA quick_check(T) walks T and its indexes; naming sqlite_schema adds the freelist
    // (tried: a freelist pointing at a page in use is reported then, not with another T).
    // The names are the engine's own tables, never user input.
    checks.push_back(db.prepare("PRAGMA quick_check(sqlite_schema)"));
    for (const std::string& t : tables) checks.push_back(db.prepare("PRAGMA quick_check(" + t + ")"));
  }
  for (Statement& s : checks)
    while (s.step()) {
      const std::string row = s.text(0);
      if (row == "ok") continue;
      // Rows may hold several lines, headed "*** in database main ***": one problem per line.
      std::size_t start = 0;
      while (start < row.size()) {
        std::size_t end = row.find('\n', start);
        if (end == std::string::npos) end = row.size();
        std::string line = row.substr(start, end - start);
        while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
        if (!line.empty() && !line.starts_with("*** in database")) problems.push_back(std::move(line));
        start = end + 1;
      }
    }
  return problems;
}

void fail_if_damaged(const std::string& path, const std::vector<std::string>& problems) {
  if (problems.empty()) return;
  std::string text;
  for (const std::string& p : problems) text += (text.empty() ? "" : "; ") + p;
  fail(ErrorCode::corruption, path + ": the database is damaged (" + text +
                                  "); nothing was written. Recover what is readable with `sqlite3 " + path +
                                  " .recover`, or restore a copy");
}

}  // namespace detail

std::vector<std::string> Database::Impl::damage(const std::vector<std::string>& tables) const {
  return detail::damage(*db, tables);
}

std::int64_t Database::Impl::classification_id(const std::string& name, bool create, const std::string& source) {
  Statement s = prepare("classification_by_name");
  s.bind(1, name);
  if (s.step()) return s.integer(0);
  if (!create) return 0;
  Statement ins = prepare("insert_classification");
  ins.bind(1, name);
  if (source.empty()) ins.bind_null(2);
  else ins.bind(2, source);
  ins.run();
  return db->last_insert_rowid();
}

std::int64_t Database::Impl::class_id(std::int64_t cf, const std::string& name) {
  Statement s = prepare("class_by_name");
  s.bind(1, cf).bind(2, name);
  if (s.step()) return s.integer(0);
  prepare("insert_class").bind(1, cf).bind(2, name).bind_null(3).run();
  return db->last_insert_rowid();
}

void Database::Impl::bump(std::int64_t classification_id) {
  prepare("bump_classification").bind(1, classification_id).bind_null(2).run();
}

void Database::Impl::attach_pending(std::int64_t mesh_id, const std::string& name) {
  std::vector<std::string> keys{name};
  if (name.size() > 1 && name[0] == 'm') keys.push_back(name.substr(1));  // PSB: file m123 is model 123
  for (const std::string& key : keys) {
    std::vector<std::pair<std::int64_t, std::int64_t>> found;
    {
      Statement s = prepare("pending_for_mesh");
      s.bind(1, key);
      while (s.step()) found.emplace_back(s.integer(0), s.integer(1));
    }
    for (auto [cf, cls] : found) {
      prepare("set_membership").bind(1, cf).bind(2, mesh_id).bind(3, cls).run();
      bump(cf);
    }
    if (!found.empty()) prepare("clear_pending_for_mesh").bind(1, key).run();
  }
}

Database::Database(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Database::~Database() = default;
const std::string& Database::path() const { return impl_->path; }
int Database::schema_version() const { return impl_->schema_version; }

Result<std::unique_ptr<Database>> Database::open(const std::string& path, const OpenOptions& options) {
  return guarded([&]() -> Result<std::unique_ptr<Database>> {
    if (options.create && options.read_only)
      return Status(ErrorCode::invalid_argument, path + ": create and read_only cannot both be set (a read-only open never writes)");
    std::error_code ec;
    const bool exists = std::filesystem::exists(path, ec);
    if (!exists && !options.create)
      return Status(ErrorCode::not_found, path + ": no such database (create it with `distinct init`)");
    if (exists && std::filesystem::is_directory(path, ec))
      return Status(ErrorCode::invalid_argument, path + ": is a directory");
    // A database this call creates and cannot finish (a full disk, an I/O error) is removed
    // rather than left as an empty or half-initialised file.
    struct RemoveIfUnfinished {
      std::string path;
      bool armed;
      ~RemoveIfUnfinished() {
        if (!armed) return;
        for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
      }
    } cleanup{path, !exists};
    auto impl = std::make_unique<Impl>();
    impl->path = path;
    impl->read_only = options.read_only;
    impl->db = std::make_unique<detail::Connection>(path, options.create, options.read_only);
    detail::Connection& db = *impl->db;
    db.set_lock_timeout(options.lock_timeout_seconds, options.on_lock_wait);
    // Check the schema before anything writes: a newer or foreign file is left untouched.
    impl->schema_version = detail::migrate(db, options.read_only);
    if (!options.read_only) {
      db.exec("PRAGMA journal_mode = WAL");
      db.exec("PRAGMA synchronous = NORMAL");
    }
    db.exec("PRAGMA foreign_keys = ON");
    if (options.max_pages > 0) db.exec("PRAGMA max_page_count = " + std::to_string(options.max_pages));
    cleanup.armed = false;
    return std::unique_ptr<Database>(new Database(std::move(impl)));
  });
}

Result<std::vector<MeshRow>> Database::meshes() {
  return guarded([&]() -> Result<std::vector<MeshRow>> {
    std::vector<MeshRow> out;
    Statement s = impl_->prepare("list_meshes");
    while (s.step()) {
      MeshRow r;
      r.id = s.integer(0);
      r.name = s.text(1);
      r.source_path = s.text(2);
      r.format = s.text(3);
      r.vertices = std::size_t(s.integer(4));
      r.triangles = std::size_t(s.integer(5));
      r.dropped_triangles = std::size_t(s.integer(6));
      r.radius_max = s.real(7);
      r.content_hash = s.text(8);
      r.regions = std::size_t(s.integer(9));
      out.push_back(std::move(r));
    }
    return out;
  });
}

Result<std::vector<ClassRow>> Database::classes(const std::string& classification) {
  return guarded([&]() -> Result<std::vector<ClassRow>> {
    if (!classification.empty() && impl_->classification_id(classification, false) == 0)
      return Status(ErrorCode::not_found, "no classification named '" + classification + "'");
    std::vector<ClassRow> out;
    Statement s = impl_->prepare("list_classes");
    if (classification.empty()) s.bind_null(1);
    else s.bind(1, classification);
    while (s.step()) out.push_back({s.text(0), s.text(1), s.text(2), std::size_t(s.integer(3))});
    return out;
  });
}

Result<std::size_t> Database::remove(const std::vector<std::string>& names) {
  return guarded([&]() -> Result<std::size_t> {
    impl_->require_writable();
    Transaction tx(*impl_->db);
    std::size_t removed = 0;
    std::set<std::string> seen;
    for (const std::string& name : names) {
      if (!seen.insert(name).second) continue;
      Statement s = impl_->prepare("mesh_by_name");
      s.bind(1, name);
      if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + name + "' (nothing was removed)");
      const std::int64_t id = s.integer(0);
      impl_->prepare("bump_classifications_of_mesh").bind(1, id).run();
      // Its own profile rows go; the other meshes' pairs to it stay until the next exact
      // recompute has taken it out of their regions' lists (removed_meshes, migration 0013).
      impl_->prepare("delete_profiles_from_mesh").bind(1, id).run();
      impl_->prepare("insert_removed_mesh").bind(1, id).run();
      // And its descriptors, from which a recompute without stored profiles takes it out of
      // the regions' lists (removed_descriptors, migration 0019).
      impl_->prepare("keep_removed_descriptors").bind(1, id).run();
      impl_->prepare("delete_mesh").bind(1, id).run();
      ++removed;
    }
    tx.commit();
    return removed;
  });
}

Status Database::relabel(const std::string& classification, const std::string& mesh, const std::string& class_name,
                         bool create_classification) {
  return guarded([&]() -> Status {
    impl_->require_writable();
    if (class_name.empty()) return Status(ErrorCode::invalid_argument, "empty class name");
    Transaction tx(*impl_->db);
    Statement s = impl_->prepare("mesh_by_name");
    s.bind(1, mesh);
    if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + mesh + "'");
    const std::int64_t mesh_id = s.integer(0);
    // No name: the only classification, as every reading call takes it (or, asked to create
    // one in a database without any, "default").
    std::string name = classification;
    if (name.empty()) {
      Statement any = impl_->prepare("classification_ids");
      name = !any.step() && create_classification ? "default" : detail::resolve_classification(*impl_->db, "").name;
    }
    const std::int64_t cf = impl_->classification_id(name, create_classification);
    if (cf == 0)
      return Status(ErrorCode::not_found, "no classification named '" + name +
                                              "' (nothing was changed; to start a new one, ask to create it)");
    const std::int64_t cls = impl_->class_id(cf, class_name);
    Statement cur = impl_->prepare("membership_class");
    cur.bind(1, cf).bind(2, mesh_id);
    if (cur.step() && cur.integer(0) == cls) return Status();  // already there: nothing goes stale
    impl_->prepare("set_membership").bind(1, cf).bind(2, mesh_id).bind(3, cls).run();
    impl_->bump(cf);
    tx.commit();
    return Status();
  });
}

Result<StoreStatus> Database::status(std::size_t stale_limit, bool check, bool deep) {
  return guarded([&]() -> Result<StoreStatus> {
    StoreStatus st;
    if (check) {
      st.checked = true;
      st.damage = impl_->damage();
    }
    st.schema_version = impl_->schema_version;
    st.path = impl_->path;
    // Objects dropped by hand: the rest of the status would read them, so it stops here.
    const std::vector<detail::SchemaObject> missing = detail::missing_schema(*impl_->db);
    for (const detail::SchemaObject& o : missing)
      st.damage.push_back("missing " + o.type + " " + o.name + " (dropped outside distinct): `distinct recompute` makes it again and recomputes what it held");
    if (!missing.empty()) {
      st.checked = st.incomplete = true;
      return st;
    }
    if (deep) {
      st.deep = st.checked = true;
      const std::pair<const char*, const char*> blobs[] = {
          {"deep_mesh_blobs", "meshes: geometry blobs of the wrong size (first: mesh "},
          {"deep_descriptor_blobs", "descriptors: blobs of the wrong size (first: region "},
          {"deep_missing_descriptors", "regions: without a descriptor at every scale (first: region "},
          {"deep_profile_blobs", "profiles: blobs of the wrong size (first: of mesh id "},
          {"deep_vertex_map_blobs", "vertex_maps: blobs of the wrong size (first: mesh "},
          {"deep_ann_blobs", "ann_indexes: slot lists of the wrong size (first: scale "}};
      for (const auto& [name, what] : blobs) {
        Statement s = impl_->prepare(name);
        if (s.step() && s.integer(0) > 0)
          st.damage.push_back(std::to_string(s.integer(0)) + " " + what + s.text(1) +
                              "): reingest the meshes or recompute what the rows hold");
      }
    }
    {
      Statement s = impl_->prepare("counts");
      s.step();
      st.meshes = std::size_t(s.integer(0));
      st.regions = std::size_t(s.integer(1));
      st.descriptors = std::size_t(s.integer(2));
      st.classifications = std::size_t(s.integer(3));
      st.dropped_triangles = std::size_t(s.integer(4));
    }
    {
      Statement s = impl_->prepare("list_parameter_sets");
      while (s.step()) {
        ParameterSetRow p;
        p.id = s.integer(0);
        p.kind = s.text(1);
        p.version = int(s.integer(2));
        p.parameters = s.text(3);
        p.dimension = std::size_t(s.integer(4));
        p.points = std::size_t(s.integer(5));
        p.seed = std::uint64_t(s.integer(6));
        p.scales = s.text(7);
        p.meshes = std::size_t(s.integer(8));
        st.parameter_sets.push_back(std::move(p));
      }
    }
    {
      Statement s = impl_->prepare("list_classifications");
      while (s.step())
        st.classification_rows.push_back({s.text(0), s.integer(1), s.text(2), std::size_t(s.integer(3)),
                                          std::size_t(s.integer(4)), std::size_t(s.integer(5))});
    }
    {
      Statement s = impl_->prepare("list_distinction_runs");
      while (s.step())
        st.distinction_runs.push_back({s.text(0), s.integer(1), s.text(2), s.text(3), s.text(4), s.text(5), std::size_t(s.integer(6))});
    }
    {
      Statement s = impl_->prepare("list_selections");
      while (s.step())
        st.selections.push_back({s.text(0), s.text(1), s.text(2), s.text(3), std::size_t(s.integer(4)),
                                 std::size_t(s.integer(5)), s.text(6)});
    }
    {
      Statement s = impl_->prepare("list_target_sets");
      while (s.step()) st.target_sets.push_back({s.text(0), s.text(1), s.text(2), std::size_t(s.integer(3)), std::size_t(s.integer(4))});
    }
    {
      Statement s = impl_->prepare("stale_summary");
      while (s.step()) st.stale_total += std::size_t(s.integer(2));
    }
    {
      Statement s = impl_->prepare("stale_list");
      s.bind(1, std::int64_t(stale_limit));
      while (s.step()) st.stale.push_back({s.text(0), s.integer(1), s.text(2)});
    }
    return st;
  });
}


}  // namespace distinct
