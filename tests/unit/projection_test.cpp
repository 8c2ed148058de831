// The learned descriptor map (distinct/projection.h): KISSME over mined pairs recovers the
// class-bearing directions hidden under louder noise; the file format and its errors; the HSD
// with a map equals the map of the plain HSD, bit for bit; the store keeps the map, names it
// in the parameter set, rebuilds it for queries of new meshes, and refuses a damaged one.
#include <doctest/doctest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>

#include "distinct/projection.h"
#include "distinct/store.h"
#include "distinct/synth.h"
#include "demo_files.h"
#include "scratch_dir.h"

using namespace distinct;

namespace {

// classes x meshes x regions of dimension dim: the class sits in the first two dimensions
// (centres 1 apart, little spread), the others are loud noise shared by no class.
struct Synthetic {
  std::size_t dim = 16, meshes = 0, per_mesh = 20;
  std::vector<float> x;
  std::vector<std::uint32_t> mesh;
  std::vector<int> labels;
};

Synthetic synthetic(std::uint64_t seed, int classes = 3, int meshes_per_class = 6) {
  Synthetic s;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> noise(0, 3), small(0, 0.1f);
  for (int c = 0; c < classes; ++c)
    for (int m = 0; m < meshes_per_class; ++m) {
      s.labels.push_back(c);
      for (std::size_t r = 0; r < s.per_mesh; ++r) {
        for (std::size_t k = 0; k < s.dim; ++k)
          s.x.push_back(k == 0 ? float(c) + small(rng) : k == 1 ? float(c % 2) + small(rng) : noise(rng));
        s.mesh.push_back(std::uint32_t(s.meshes));
      }
      ++s.meshes;
    }
  return s;
}

LabelledDescriptors view(const Synthetic& s) {
  LabelledDescriptors d;
  d.rows = s.mesh.size();
  d.dim = s.dim;
  d.values = s.x.data();
  d.mesh = s.mesh;
  d.labels = s.labels;
  return d;
}

// Fraction of rows whose nearest row in another mesh is of their class, after x -> x L.
double nn_accuracy(const Synthetic& s, const Projection* p) {
  const std::size_t n = s.mesh.size(), out = p ? p->output : s.dim;
  std::vector<float> y(n * out);
  for (std::size_t r = 0; r < n; ++r) {
    if (p) p->apply(&s.x[r * s.dim], &y[r * out]);
    else std::copy(&s.x[r * s.dim], &s.x[r * s.dim] + s.dim, &y[r * out]);
  }
  std::size_t right = 0;
  for (std::size_t r = 0; r < n; ++r) {
    double best = INFINITY;
    std::size_t at = 0;
    for (std::size_t t = 0; t < n; ++t) {
      if (s.mesh[t] == s.mesh[r]) continue;
      double d = 0;
      for (std::size_t k = 0; k < out; ++k) d += (y[r * out + k] - y[t * out + k]) * (y[r * out + k] - y[t * out + k]);
      if (d < best) best = d, at = t;
    }
    right += s.labels[s.mesh[at]] == s.labels[s.mesh[r]];
  }
  return double(right) / double(n);
}

}  // namespace

TEST_CASE("learn_projection: the class directions come back from under the noise") {
  const Synthetic train = synthetic(1), test = synthetic(2);  // learned on one set, measured on another
  ProjectionLearning o;
  o.samples = 200;
  o.ridge = 0.01;  // the class directions vary 1000x less than the noise: a ridge of 1 would drown them
  const LearnedProjection l = learn_projection({view(train)}, o).value();
  CHECK(l.projection.input == 16);
  CHECK(l.projection.output >= 2);
  CHECK(l.projection.output <= 16);
  CHECK(l.pairs == 200);
  CHECK(validate(l.projection).ok());
  const double before = nn_accuracy(test, nullptr), after = nn_accuracy(test, &l.projection);
  MESSAGE("nearest other-mesh region of the same class: " << before << " plain, " << after << " mapped");
  CHECK(before < 0.6);
  CHECK(after > 0.9);
  // Same inputs and seed: the same bits; another seed another sample, so another map.
  const LearnedProjection again = learn_projection({view(train)}, o).value();
  CHECK(again.projection.matrix == l.projection.matrix);
  CHECK(again.projection.id() == l.projection.id());
  o.seed = 2;
  CHECK(learn_projection({view(train)}, o).value().projection.id() != l.projection.id());
  // rank keeps the largest directions only.
  o.rank = 2;
  CHECK(learn_projection({view(train)}, o).value().projection.output == 2);
}

TEST_CASE("learn_projection: bad input is refused with a reason") {
  const Synthetic s = synthetic(1);
  CHECK(learn_projection({}).status().code() == ErrorCode::invalid_argument);
  LabelledDescriptors d = view(s);
  d.mesh.pop_back();
  CHECK(learn_projection({d}).status().code() == ErrorCode::invalid_argument);
  ProjectionLearning o;
  o.rank = 17;  // at most 17 of 16: every positive direction
  CHECK(learn_projection({view(s)}, o).value().projection.output <= 16);
  // One class only: no pair of different classes.
  const Synthetic one = synthetic(1, 1, 4);
  const Result<LearnedProjection> r = learn_projection({view(one)});
  CHECK(r.status().code() == ErrorCode::invalid_argument);
  CHECK(r.status().message().find("another class") != std::string::npos);
  // Every mesh its own class: no class-mate in another mesh.
  Synthetic single = synthetic(1);
  for (std::size_t m = 0; m < single.labels.size(); ++m) single.labels[m] = int(m);
  CHECK(learn_projection({view(single)}).status().code() == ErrorCode::invalid_argument);
  // Unclassified meshes (label -1) are never mined.
  Synthetic part = synthetic(1);
  for (std::size_t m = 6; m < part.labels.size(); ++m) part.labels[m] = -1;
  CHECK(learn_projection({view(part)}).status().code() == ErrorCode::invalid_argument);  // class 0 alone is left
}

namespace {

// A map of 3 dimensions onto 2, small enough to check by hand.
Projection three_to_two() {
  Projection p;
  p.input = 3;
  p.output = 2;
  p.matrix = {1, 2, 3, 4, 5, 6};
  return p;
}

}  // namespace

TEST_CASE("projection files: round trip, apply by hand, and errors naming the file") {
  ScratchDir dir("distinct_projection_test");
  const Projection p = three_to_two();
  float out[2];
  const float in[3] = {1, -1, 2};
  p.apply(in, out);
  CHECK(out[0] == 1 - 3 + 10);
  CHECK(out[1] == 2 - 4 + 12);
  REQUIRE(write_projection(p, dir / "p.proj").ok());
  const Projection back = read_projection(dir / "p.proj").value();
  CHECK(back.input == 3);
  CHECK(back.output == 2);
  CHECK(back.matrix == p.matrix);
  CHECK(back.id() == p.id());
  Projection other = p;
  other.matrix[5] = 7;
  CHECK(other.id() != p.id());

  auto bytes = [&](const std::string& name, const std::string& b) {
    std::ofstream(dir / name, std::ios::binary) << b;
    return read_projection(dir / name).status();
  };
  const std::string good = [&] {
    std::ifstream f(dir / "p.proj", std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  }();
  Status s = bytes("truncated.proj", good.substr(0, good.size() - 3));
  CHECK(s.code() == ErrorCode::parse_error);
  CHECK(s.message().find("truncated.proj") != std::string::npos);
  CHECK(s.message().find("truncated") != std::string::npos);
  CHECK(bytes("trailing.proj", good + "x").code() == ErrorCode::parse_error);
  CHECK(bytes("magic.proj", "not-a-projection 1 3 2\n" + good.substr(good.find('\n') + 1)).code() == ErrorCode::parse_error);
  CHECK(bytes("wide.proj", "distinct-projection 1 2 3\n" + good.substr(good.find('\n') + 1)).code() == ErrorCode::parse_error);
  CHECK(bytes("version.proj", "distinct-projection 9 3 2\n" + good.substr(good.find('\n') + 1)).code() == ErrorCode::not_supported);
  std::string nan = good;
  const float q = NAN;
  std::memcpy(&nan[nan.size() - 4], &q, 4);
  CHECK(bytes("nan.proj", nan).code() == ErrorCode::parse_error);
  CHECK(read_projection(dir / "missing.proj").status().code() == ErrorCode::not_found);
  Projection bad = p;
  bad.matrix.pop_back();
  CHECK(write_projection(bad, dir / "bad.proj").code() == ErrorCode::invalid_argument);
  // A map without provenance is written as format 1, byte for byte what it always was.
  CHECK(good.rfind("distinct-projection 1 3 2\n", 0) == 0);
  CHECK(good.size() == std::string("distinct-projection 1 3 2\n").size() + 6 * sizeof(float));
}

TEST_CASE("projection files: format 2 names the training meshes, and a bad list is refused") {
  ScratchDir dir("distinct_projection_provenance_test");
  Projection p = three_to_two();
  const std::string a(64, 'a'), b(64, 'b'), c = std::string(63, '0') + "9";
  const std::string id = p.id();
  p.trained_on = {b, a, c};
  CHECK(validate(p).code() == ErrorCode::invalid_argument);  // not sorted
  std::sort(p.trained_on.begin(), p.trained_on.end());
  REQUIRE(write_projection(p, dir / "p.proj").ok());
  CHECK(p.id() == id);  // provenance is not part of which descriptor the map makes
  const Projection back = read_projection(dir / "p.proj").value();
  CHECK(back.trained_on == p.trained_on);
  CHECK(back.matrix == p.matrix);
  CHECK(back.id() == id);
  const std::string good = [&] {
    std::ifstream f(dir / "p.proj", std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  }();
  CHECK(good.rfind("distinct-projection 2 3 2 3\n" + c + "\n" + a + "\n" + b + "\n", 0) == 0);
  auto bytes = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return read_projection(dir / name).status();
  };
  const std::string matrix = good.substr(good.size() - 6 * sizeof(float));
  const std::string lines = c + "\n" + a + "\n" + b + "\n";
  CHECK(bytes("zero.proj", "distinct-projection 2 3 2 0\n" + matrix).ok());
  // Fewer lines than the header counts: the matrix bytes are read as a hash and refused.
  Status s = bytes("short.proj", "distinct-projection 2 3 2 4\n" + lines + matrix);
  CHECK(s.code() == ErrorCode::parse_error);
  CHECK(s.message().find("short.proj") != std::string::npos);
  CHECK(s.message().find("training mesh 4 of 4") != std::string::npos);
  CHECK(bytes("upper.proj", "distinct-projection 2 3 2 1\n" + std::string(64, 'A') + "\n" + matrix).code() ==
        ErrorCode::parse_error);
  CHECK(bytes("long.proj", "distinct-projection 2 3 2 1\n" + a + "0\n" + matrix).code() == ErrorCode::parse_error);
  s = bytes("twice.proj", "distinct-projection 2 3 2 2\n" + a + "\n" + a + "\n" + matrix);
  CHECK(s.code() == ErrorCode::parse_error);
  CHECK(s.message().find("sorted and unique") != std::string::npos);
  CHECK(bytes("count.proj", "distinct-projection 2 3 2\n" + lines + matrix).code() == ErrorCode::parse_error);
  CHECK(bytes("negative.proj", "distinct-projection 2 3 2 -1\n" + matrix).code() == ErrorCode::parse_error);
  CHECK(bytes("extra.proj", "distinct-projection 1 3 2 3\n" + matrix).code() == ErrorCode::parse_error);
}

namespace {

// A deterministic map of the 512 HSD dimensions onto 40.
std::shared_ptr<const Projection> hsd_map(float salt = 0) {
  auto p = std::make_shared<Projection>();
  p->input = 512;
  p->output = 40;
  p->matrix.resize(512 * 40);
  for (std::size_t i = 0; i < p->matrix.size(); ++i) p->matrix[i] = float(std::sin(0.37 * double(i) + salt));
  return p;
}

}  // namespace

TEST_CASE("HSD with a projection: the map of the plain descriptor, bit for bit, and named in its parameters") {
  const Mesh mug = synth::example("mug").value();
  HsdOptions plain, mapped;
  mapped.projection = hsd_map();
  const HarmonicShapeDescriptor a(plain), b(mapped);
  CHECK(b.info().dimension == 40);
  CHECK(b.info().parameters.find("\"projection\":\"" + mapped.projection->id() + "\"") != std::string::npos);
  CHECK(a.info().parameters.find("projection") == std::string::npos);
  const std::vector<Vec3> centres = {{0, 0, 0}, {0.2f, 0.1f, 0}};
  std::vector<float> x(2 * 512), y(2 * 40), want(40);
  REQUIRE(a.describe(mug, centres, 0.5, x.data()).ok());
  REQUIRE(b.describe(mug, centres, 0.5, y.data()).ok());
  for (std::size_t r = 0; r < 2; ++r) {
    mapped.projection->apply(&x[r * 512], want.data());
    CHECK(std::equal(want.begin(), want.end(), y.begin() + std::ptrdiff_t(r * 40)));
  }
  HsdOptions wrong;
  auto small = std::make_shared<Projection>();
  small->input = 16;
  small->output = 4;
  small->matrix.assign(64, 1.0f);
  wrong.projection = small;
  const Status s = validate(wrong);
  CHECK(s.code() == ErrorCode::invalid_argument);
  CHECK(s.message().find("512") != std::string::npos);
  CHECK(HarmonicShapeDescriptor::create(wrong).status().code() == ErrorCode::invalid_argument);
}

TEST_CASE("the store keeps a projection: ingest, queries of new meshes, learning, and damage") {
  ScratchDir dir("distinct_projection_store_test");
  const std::vector<synth::DemoMesh> demo = synth::demo_database(3, 2);
  const std::string list = write_demo_files(demo, dir);
  OpenOptions create;
  create.create = true;
  IngestOptions io;
  io.points = 8;
  io.scales = std::vector<double>{0.5, 1.0};
  // The plain store learns a map ...
  auto plain = Database::open(dir / "plain.db", create).value();
  plain->ingest({dir.path.string()}, io).value();
  REQUIRE(plain->classify("demo", parse_class_list(list, "demo").value()).ok());
  ProjectionLearning learning;
  learning.samples = 64;
  const LearnedProjection l = plain->learn_projection("", 0, learning).value();
  CHECK(l.projection.input == 512);
  CHECK(l.projection.output <= 128);  // the default rank
  CHECK(l.pairs > 0);
  CHECK(plain->learn_projection("no_such_classification").status().code() == ErrorCode::not_found);
  // ... and a second store is described with it.
  auto p = std::make_shared<const Projection>(l.projection);
  io.hsd.projection = p;
  auto db = Database::open(dir / "mapped.db", create).value();
  const IngestReport rep = db->ingest({dir.path.string()}, io).value();
  CHECK(rep.added == demo.size());
  CHECK(db->query("SELECT count(*) FROM projections WHERE id = '" + p->id() + "'").value().rows.at(0).at(0).text == "1");
  CHECK(db->query("SELECT dimension FROM parameter_sets").value().rows.at(0).at(0).text == std::to_string(p->output));
  CHECK(db->query("SELECT instr(parameters, '" + p->id() + "') > 0 FROM parameter_sets").value().rows.at(0).at(0).text == "1");
  // Stored descriptors are the map of the plain store's, bit for bit.
  const std::string name = demo.front().name;
  const StoredDescriptors a = plain->descriptors(name).value(), b = db->descriptors(name).value();
  REQUIRE(b.dimension == p->output);
  REQUIRE(a.values.size() / 512 == b.values.size() / p->output);
  std::vector<float> want(p->output);
  for (std::size_t r = 0; r < a.values.size() / 512; ++r) {
    p->apply(&a.values[r * 512], want.data());
    CHECK(std::equal(want.begin(), want.end(), b.values.begin() + std::ptrdiff_t(r * p->output)));
  }
  REQUIRE(db->classify("demo", parse_class_list(list, "demo").value()).ok());
  REQUIRE(db->recompute().ok());
  // Provenance: the map names every classified mesh's content, the store keeps the list, and
  // every query of the mapped store is one the map was learned on; the plain store is not mapped.
  std::vector<std::string> hashes;
  const std::vector<MeshRow> rows = plain->meshes().value();
  for (const MeshRow& m : rows) hashes.push_back(m.content_hash);
  std::sort(hashes.begin(), hashes.end());
  CHECK(l.projection.trained_on == hashes);
  CHECK(db->query("SELECT count(*) FROM projection_training WHERE projection = '" + p->id() + "'").value().rows.at(0).at(0).text ==
        std::to_string(demo.size()));
  const ProjectionUse all = db->projection_use().value();
  CHECK(all.id == p->id());
  CHECK(all.provenance);
  CHECK(all.trained_meshes == demo.size());
  CHECK(all.members == demo.size());
  CHECK(all.members_trained == demo.size());
  CHECK(plain->projection_use().value().id.empty());
  CHECK(db->projection_use("no_such_classification").status().code() == ErrorCode::not_found);
  {
    // The same numbers learned on two of the meshes only, and with provenance unknown.
    auto two = std::make_shared<Projection>(l.projection);
    two->trained_on.resize(2);
    auto unknown = std::make_shared<Projection>(l.projection);
    unknown->trained_on.clear();
    for (const auto& [file, map] : {std::pair{"two.db", two}, std::pair{"unknown.db", unknown}}) {
      IngestOptions other = io;
      other.hsd.projection = map;
      auto s2 = Database::open(dir / file, create).value();
      s2->ingest({dir.path.string()}, other).value();
      REQUIRE(s2->classify("demo", parse_class_list(list, "demo").value()).ok());
      const ProjectionUse u = s2->projection_use().value();
      CHECK(u.id == p->id());
      CHECK(u.members == demo.size());
      CHECK(u.provenance == !map->trained_on.empty());
      CHECK(u.trained_meshes == map->trained_on.size());
      CHECK(u.members_trained == map->trained_on.size());
    }
  }
  // A new mesh is described with the stored map: its own stored copy comes first at ~0.
  const Mesh file = read_mesh(dir / (name + ".off")).value();
  RetrievalQuery q;
  q.k = 3;
  q.top = 2;
  const RetrievalReport outside = db->retrieve(file, "outside.off", q).value();
  REQUIRE(!outside.results.empty());
  CHECK(outside.results[0].mesh == name);
  CHECK(outside.results[0].cost < 1e-2);
  // Damage: the map's bytes changed, or its row gone, is corruption, never a silent other descriptor.
  db.reset();
  auto exec = [&](const std::string& sql) {
    sqlite3* raw = nullptr;
    REQUIRE(sqlite3_open((dir / "mapped.db").c_str(), &raw) == SQLITE_OK);
    CHECK(sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK);
    sqlite3_close(raw);
  };
  auto query_status = [&] {
    auto again = Database::open(dir / "mapped.db").value();
    return again->retrieve(file, "outside.off", q).status();
  };
  CHECK(query_status().ok());
  exec("UPDATE projections SET value = zeroblob(length(value))");
  Status s = query_status();
  CHECK(s.code() == ErrorCode::corruption);
  CHECK(s.message().find("does not hash to its id") != std::string::npos);
  exec("DELETE FROM projections");
  s = query_status();
  CHECK(s.code() == ErrorCode::corruption);
  CHECK(s.message().find("not in table projections") != std::string::npos);
}
