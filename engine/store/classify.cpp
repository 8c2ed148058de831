// Importing classifications into the store: Princeton .cla hierarchies and plain class lists
// (both parsed by engine/classify/).
#include <map>
#include <set>

#include "store/database_impl.h"
#include "util/failure.h"

namespace distinct {

using detail::guarded;
using detail::Statement;

namespace {

// A classification's contents with ids resolved to names: classes (name -> parent), meshes
// (id -> class) and pending models (name -> class). Two imports with equal contents are the
// same classification, whatever the order of their lines.
struct Contents {
  std::map<std::string, std::string> classes;
  std::map<std::int64_t, std::string> members;
  std::map<std::string, std::string> pending;
  bool operator==(const Contents&) const = default;
};

Contents stored_contents(const detail::Connection& db, std::int64_t cf) {
  Contents c;
  Statement cl = db.prepare(detail::statement("classification_contents_classes"));
  cl.bind(1, cf);
  while (cl.step()) c.classes[cl.text(0)] = cl.text(1);
  Statement me = db.prepare(detail::statement("classification_contents_members"));
  me.bind(1, cf);
  while (me.step()) c.members[me.integer(0)] = me.text(1);
  Statement pe = db.prepare(detail::statement("classification_contents_pending"));
  pe.bind(1, cf);
  while (pe.step()) c.pending[pe.text(0)] = pe.text(1);
  return c;
}

}  // namespace

Result<ClassifyReport> Database::classify(const std::string& name, const Classification& classification,
                                          const std::string& source) {
  return guarded([&]() -> Result<ClassifyReport> {
    impl_->require_writable();
    if (name.empty()) return Status(ErrorCode::invalid_argument, "classification name is empty");
    if (classification.classes.empty())
      return Status(ErrorCode::invalid_argument, "classification " + name + " has no classes (nothing was changed)");
    ClassifyReport report;
    // Mesh names, and PSB-style aliases: model id 123 is mesh m123.
    std::map<std::string, std::int64_t> meshes;
    {
      Statement s = impl_->prepare("mesh_names");
      while (s.step()) {
        const std::string n = s.text(1);
        meshes.emplace(n, s.integer(0));
        if (n.size() > 1 && n[0] == 'm') meshes.emplace(n.substr(1), s.integer(0));
      }
    }
    // The new contents, checked before anything is written.
    Contents incoming;
    {
      std::set<std::string> defined;
      std::set<std::int64_t> placed;
      for (const ClassEntry& e : classification.classes) {
        if (!e.parent.empty() && !defined.count(e.parent))
          return Status(ErrorCode::invalid_argument, "class " + e.name + ": parent " + e.parent + " is not defined before it");
        if (!defined.insert(e.name).second)
          return Status(ErrorCode::invalid_argument, "class " + e.name + " is defined more than once");
        incoming.classes[e.name] = e.parent;
        for (const std::string& model : e.models) {
          auto m = meshes.find(model);
          if (m == meshes.end()) {
            incoming.pending[model] = e.name;
          } else {
            if (!placed.insert(m->second).second)
              return Status(ErrorCode::invalid_argument, "model " + model + " is listed in more than one class");
            incoming.members[m->second] = e.name;
          }
        }
      }
    }
    detail::Transaction tx(*impl_->db);
    const bool existed = impl_->classification_id(name, false) != 0;
    const std::int64_t cf = impl_->classification_id(name, true, source);
    if (existed && stored_contents(*impl_->db, cf) == incoming) {
      // The same classification again: nothing changes, and no distinction goes stale.
      Statement v = impl_->prepare("classification_by_name");
      v.bind(1, name);
      v.step();
      report.version = v.integer(1);
      report.classes = incoming.classes.size();
      report.assigned = incoming.members.size();
      report.absent = incoming.pending.size();
      for (const auto& [model, cls] : incoming.pending)
        if (report.absent_examples.size() < 5) report.absent_examples.push_back(model);
      report.unchanged = true;
      return report;
    }
    if (existed) {
      impl_->prepare("replace_classification_contents").bind(1, cf).run();  // cascades to members
      impl_->prepare("clear_pending_of_classification").bind(1, cf).run();
      Statement bump = impl_->prepare("bump_classification");
      bump.bind(1, cf);
      if (source.empty()) bump.bind_null(2);
      else bump.bind(2, source);
      bump.run();
    }
    // Written as checked above: every parent is defined before its children, every mesh in
    // one class.
    std::map<std::string, std::int64_t> class_ids;
    for (const ClassEntry& e : classification.classes) {
      Statement ins = impl_->prepare("insert_class");
      ins.bind(1, cf).bind(2, e.name);
      if (e.parent.empty()) ins.bind_null(3);
      else ins.bind(3, class_ids.at(e.parent));
      ins.run();
      const std::int64_t cls = impl_->db->last_insert_rowid();
      class_ids[e.name] = cls;
      ++report.classes;
      for (const std::string& model : e.models) {
        auto m = meshes.find(model);
        if (m == meshes.end()) {
          impl_->prepare("set_pending").bind(1, cf).bind(2, model).bind(3, cls).run();
          ++report.absent;
          if (report.absent_examples.size() < 5) report.absent_examples.push_back(model);
          continue;
        }
        impl_->prepare("set_membership").bind(1, cf).bind(2, m->second).bind(3, cls).run();
        ++report.assigned;
      }
    }
    Statement v = impl_->prepare("classification_by_name");
    v.bind(1, name);
    v.step();
    report.version = v.integer(1);
    tx.commit();
    return report;
  });
}

}  // namespace distinct
