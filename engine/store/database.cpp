// Database: open/create with migrations, listing, removal, relabeling, status and read-only
// SQL. Every entry point converts internal failures into a Status (detail::guarded).
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>

#include "store/database_impl.h"
#include "util/failure.h"

namespace distinct {

using detail::fail;
using detail::guarded;
using detail::Statement;
using detail::Transaction;

void Database::Impl::require_writable() const {
  if (read_only) fail(ErrorCode::invalid_argument, path + ": opened read-only");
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
    std::error_code ec;
    const bool exists = std::filesystem::exists(path, ec);
    if (!exists && (!options.create || options.read_only))
      return Status(ErrorCode::not_found, path + ": no such database (create it with `distinct init`)");
    if (exists && std::filesystem::is_directory(path, ec))
      return Status(ErrorCode::invalid_argument, path + ": is a directory");
    auto impl = std::make_unique<Impl>();
    impl->path = path;
    impl->read_only = options.read_only;
    impl->db = std::make_unique<detail::Connection>(path, options.create, options.read_only);
    detail::Connection& db = *impl->db;
    // Check the schema before anything writes: a newer or foreign file is left untouched.
    impl->schema_version = detail::migrate(db, options.read_only);
    if (!options.read_only) {
      db.exec("PRAGMA journal_mode = WAL");
      db.exec("PRAGMA synchronous = NORMAL");
    }
    db.exec("PRAGMA foreign_keys = ON");
    if (options.max_pages > 0) db.exec("PRAGMA max_page_count = " + std::to_string(options.max_pages));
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
    for (const std::string& name : names) {
      Statement s = impl_->prepare("mesh_by_name");
      s.bind(1, name);
      if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + name + "' (nothing was removed)");
      const std::int64_t id = s.integer(0);
      impl_->prepare("bump_classifications_of_mesh").bind(1, id).run();
      impl_->prepare("delete_profiles_from_mesh").bind(1, id).run();
      impl_->prepare("delete_profiles_to_mesh").bind(1, id).run();
      impl_->prepare("delete_mesh").bind(1, id).run();
      ++removed;
    }
    tx.commit();
    return removed;
  });
}

Status Database::relabel(const std::string& classification, const std::string& mesh, const std::string& class_name) {
  return guarded([&]() -> Status {
    impl_->require_writable();
    if (class_name.empty()) return Status(ErrorCode::invalid_argument, "empty class name");
    Transaction tx(*impl_->db);
    Statement s = impl_->prepare("mesh_by_name");
    s.bind(1, mesh);
    if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + mesh + "'");
    const std::int64_t mesh_id = s.integer(0);
    const std::int64_t cf = impl_->classification_id(classification, true);
    impl_->prepare("set_membership").bind(1, cf).bind(2, mesh_id).bind(3, impl_->class_id(cf, class_name)).run();
    impl_->bump(cf);
    tx.commit();
    return Status();
  });
}

Result<StoreStatus> Database::status(std::size_t stale_limit) {
  return guarded([&]() -> Result<StoreStatus> {
    StoreStatus st;
    st.schema_version = impl_->schema_version;
    st.path = impl_->path;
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

Result<QueryResult> Database::query(const std::string& sql) {
  return guarded([&]() -> Result<QueryResult> {
    Statement s = impl_->db->prepare(sql);
    if (!s.read_only()) return Status(ErrorCode::invalid_argument, "only read-only SQL is allowed here");
    QueryResult r;
    for (int i = 0; i < s.columns(); ++i) r.columns.emplace_back(s.column_name(i));
    while (s.step()) {
      std::vector<QueryResult::Value> row;
      for (int i = 0; i < s.columns(); ++i) {
        QueryResult::Value v;
        switch (s.type(i)) {
          case SQLITE_INTEGER: v.type = QueryResult::Type::integer; v.text = s.text(i); break;
          case SQLITE_FLOAT: v.type = QueryResult::Type::real; v.text = s.text(i); break;
          case SQLITE_TEXT: v.type = QueryResult::Type::text; v.text = s.text(i); break;
          case SQLITE_BLOB: {
            v.type = QueryResult::Type::blob;
            const auto b = s.blob(i);
            v.bytes.assign(b.begin(), b.end());
            break;
          }
          default: break;
        }
        row.push_back(std::move(v));
      }
      r.rows.push_back(std::move(row));
    }
    return r;
  });
}

}  // namespace distinct
