// Links the installed distinct package: describes a built-in shape, then stores it in a
// database and reads it back with SQL (the README's library example).
#include <cstdio>
#include <filesystem>

#include <distinct/descriptor.h>
#include <distinct/store.h>
#include <distinct/synth.h>

int main() {
  distinct::Result<distinct::Mesh> mesh = distinct::synth::example("mug");
  if (!mesh.ok()) return 1;
  distinct::HarmonicShapeDescriptor hsd;
  distinct::DescribeOptions options;
  options.sampling.count = 4;
  distinct::Result<distinct::MeshDescriptors> d = distinct::describe_mesh(*mesh, hsd, options);
  if (!d.ok()) {
    std::fprintf(stderr, "%s\n", d.status().to_string().c_str());
    return 1;
  }
  std::printf("consumer: %zu descriptors of %zu floats\n", d->values.size() / d->info.dimension, d->info.dimension);

  const auto dir = std::filesystem::temp_directory_path() / "distinct_consumer";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  if (!distinct::write_off(*mesh, (dir / "mug.off").string()).ok()) return 1;
  distinct::OpenOptions create;
  create.create = true;
  auto db = distinct::Database::open((dir / "shapes.db").string(), create);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().to_string().c_str());
    return 1;
  }
  distinct::IngestOptions ingest;
  ingest.points = 4;
  ingest.classification = "kinds";
  ingest.class_name = "mug";
  distinct::Result<distinct::IngestReport> r = (*db)->ingest({dir.string()}, ingest);
  distinct::Result<distinct::QueryResult> q = (*db)->query("SELECT mesh, class FROM mesh_classes");
  if (!r.ok() || !q.ok() || q->rows.size() != 1) return 1;
  std::printf("consumer: stored %s in class %s\n", q->rows[0][0].text.c_str(), q->rows[0][1].text.c_str());
  std::filesystem::remove_all(dir);
  return 0;
}
