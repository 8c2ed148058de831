// Helpers the store and unit tests share: small ingest options, synthetic meshes written to
// files, class lists, and a file's bytes. Each test says what it varies; the rest is here once.
#pragma once

#include <doctest/doctest.h>
#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "distinct/classification.h"
#include "distinct/mesh.h"
#include "distinct/store.h"
#include "distinct/synth.h"

namespace distinct::testing {

// Ingest options of a test-sized parameter set: `points` regions per mesh at scales 0.5 and 1,
// seed 1, `threads` workers.
inline IngestOptions small(std::uint32_t points = 4, unsigned threads = IngestOptions{}.threads) {
  IngestOptions o;
  o.points = points;
  o.seed = 1;
  o.scales = std::vector<double>{0.5, 1.0};
  o.threads = threads;
  return o;
}

// synth::example(shape), scaled by `scale` on every axis, written as OFF to `path`.
inline void write_shape(const std::string& path, const std::string& shape, double scale = 1.0) {
  Mesh m = synth::scaled(synth::example(shape).value(), {scale, scale, scale});
  REQUIRE(write_off(m, path).ok());
}

// The three kinds the store tests classify by: file i is kind i % 3.
inline const char* kind_of(int i) {
  static const char* kinds[] = {"mug", "cup", "torus"};
  return kinds[i % 3];
}

// Meshes <prefix><i>.off, i < count, in `dir`: kind_of(i) scaled by axes(i).
inline void write_kinds(const std::filesystem::path& dir, const std::string& prefix, int count,
                        const std::function<std::array<double, 3>(int)>& axes) {
  for (int i = 0; i < count; ++i) {
    const std::array<double, 3> a = axes(i);
    Mesh m = synth::scaled(synth::example(kind_of(i)).value(), {a[0], a[1], a[2]});
    REQUIRE(write_off(m, (dir / (prefix + std::to_string(i) + ".off")).string()).ok());
  }
}

// Classification "kinds": "<prefix><i> <kind_of(i)>" for each i in `present` (or the class
// `moved[i]`), then the lines of `extra`.
inline Classification kinds_of(const std::string& prefix, const std::vector<int>& present,
                               const std::map<int, std::string>& moved = {}, const std::string& extra = "") {
  std::string text;
  for (int i : present) text += prefix + std::to_string(i) + " " + (moved.count(i) ? moved.at(i) : kind_of(i)) + "\n";
  return parse_class_list(text + extra, "kinds").value();
}

// The bytes of a file ("" when it cannot be read).
inline std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs `sql` on the file at `path` through a connection of its own, beside the store's.
inline void exec_beside(const std::string& path, const char* sql) {
  sqlite3* raw = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &raw) == SQLITE_OK);
  CHECK(sqlite3_exec(raw, sql, nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(raw);
}

}  // namespace distinct::testing
