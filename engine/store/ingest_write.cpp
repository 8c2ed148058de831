// Ingest's writer (see store/ingest.h): one mesh with all its regions and descriptors, inside
// the ingest's transaction, decided again under the write lock.
#include "store/ingest.h"

#include "store/schema.h"

namespace distinct::detail {

MeshWriter::MeshWriter(Database::Impl& impl, const IngestOptions& options)
    : impl_(impl), o_(options), insert_mesh_(impl.prepare("insert_mesh")), update_mesh_(impl.prepare("update_mesh")),
      insert_region_(impl.prepare("insert_region")), insert_desc_(impl.prepare("insert_descriptor")),
      upsert_run_(impl.prepare("upsert_descriptor_run")), delete_regions_(impl.prepare("delete_regions")),
      by_name_(impl.prepare("mesh_by_name")), by_hash_(impl.prepare("mesh_by_hash")),
      run_fresh_(impl.prepare("descriptor_run_fresh")) {}

Action MeshWriter::write(Prepared& p, std::int64_t ps, std::int64_t cf, std::int64_t cls) {
  std::int64_t id = 0;
  by_name_.reset();
  by_name_.bind(1, p.name);
  const bool named = by_name_.step();
  const std::int64_t named_id = named ? by_name_.integer(0) : 0;
  const std::string named_hash = named ? by_name_.text(1) : std::string();
  by_name_.reset();
  Action action;
  if (named && named_hash == p.hash) {
    run_fresh_.reset();
    run_fresh_.bind(1, named_id).bind(2, ps);
    const bool fresh_now = run_fresh_.step();
    run_fresh_.reset();
    if (fresh_now) {
      p.note = p.path + ": already stored as mesh " + p.name + " (by another ingest meanwhile)";
      return Action::duplicate;
    }
    action = Action::describe_existing;
    id = named_id;
  } else {
    if (!o_.keep_duplicates) {
      by_hash_.reset();
      by_hash_.bind(1, p.hash);
      if (by_hash_.step()) {
        p.note = p.path + ": same content as mesh " + by_hash_.text(0) + "; skipped";
        by_hash_.reset();
        return Action::duplicate;
      }
      by_hash_.reset();
    }
    if (named && !o_.replace) {
      p.status = Status(ErrorCode::invalid_argument, p.path + ": a different mesh named " + p.name +
                                                         " is already stored (use --replace to replace it)");
      return Action::failed;
    }
    action = named ? Action::replace : Action::add;
    id = named_id;
  }
  if (action == Action::add || action == Action::replace) {
    Statement& s = action == Action::add ? insert_mesh_ : update_mesh_;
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
    if (action == Action::add) id = impl_.db->last_insert_rowid();
  }
  delete_regions_.reset();
  delete_regions_.bind(1, id).bind(2, ps).run();
  const MeshDescriptors& d = p.descriptors;
  for (std::size_t i = 0; i < d.points.size(); ++i) {
    const SurfacePoint& pt = d.points[i];
    insert_region_.reset();
    insert_region_.bind(1, id).bind(2, ps).bind(3, std::int64_t(i)).bind(4, double(pt.position[0]))
        .bind(5, double(pt.position[1])).bind(6, double(pt.position[2])).bind(7, double(pt.normal[0]))
        .bind(8, double(pt.normal[1])).bind(9, double(pt.normal[2])).run();
    const std::int64_t region = impl_.db->last_insert_rowid();
    for (std::size_t s = 0; s < d.scales.size(); ++s) {
      insert_desc_.reset();
      insert_desc_.bind(1, region).bind(2, std::int64_t(s)).bind_blob(3, d.at(s, i), d.info.dimension * sizeof(float)).run();
    }
  }
  upsert_run_.reset();
  upsert_run_.bind(1, id).bind(2, ps).bind(3, p.hash).bind(4, p.seconds).run();
  if (action == Action::add) impl_.attach_pending(id, p.name);
  if (cf) impl_.prepare("set_membership").bind(1, cf).bind(2, id).bind(3, cls).run();
  return action;
}

}  // namespace distinct::detail
