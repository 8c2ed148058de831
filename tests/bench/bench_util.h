// Helpers shared by the benchmark programs: dataset lookup, a parallel loop, medians.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <chrono>
#include <cstdio>
#include <memory>

#include "distinct/classification.h"
#include "distinct/descriptor.h"
#include "distinct/distinction.h"
#include "distinct/retrieval.h"
#include "distinct/store.h"
#include "util/parallel.h"

namespace bench {

// Opens a store read-only; on failure prints why and returns null.
inline std::unique_ptr<distinct::Database> open_read_only(const std::string& path) {
  distinct::OpenOptions ro;
  ro.read_only = true;
  distinct::Result<std::unique_ptr<distinct::Database>> db = distinct::Database::open(path, ro);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().to_string().c_str());
    return nullptr;
  }
  return std::move(*db);
}

// The scale values of a store's parameter sets, in order (a bench names a scale by its index).
inline std::vector<double> scale_values(distinct::Database& db) {
  std::vector<double> out;
  const distinct::QueryResult rows =
      db.query("SELECT j.value FROM parameter_sets p, json_each(p.scales) j ORDER BY p.id, j.key").value();
  for (const auto& row : rows.rows) out.push_back(std::stod(row[0].text));
  return out;
}

// Runs f(i) for i in [0, n) on `threads` threads (dynamic scheduling): the engine's helper.
inline void parallel_for(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& f) {
  distinct::detail::parallel_for(n, threads, 1, [&](std::size_t i, std::size_t, unsigned) { f(i); });
}

// Runs a benchmark's main body; an exception (a failed Result read without a check, a
// filesystem error on a bad directory, ...) is printed as "NAME: error: ..." with status 1,
// never an abort, so a broken documented command says what broke.
inline int guarded_main(const char* name, const std::function<int()>& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", std::filesystem::path(name).filename().c_str(), e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: error: unknown exception\n", std::filesystem::path(name).filename().c_str());
  }
  return 1;
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The mesh file for a classification model id: DIR/ID.off, DIR/mID.obj, ... or "".
inline std::string find_model_file(const std::string& dir, const std::string& id) {
  for (const char* prefix : {"", "m"})
    for (const char* ext : {".off", ".obj", ".ply"}) {
      std::filesystem::path p = std::filesystem::path(dir) / (prefix + id + ext);
      if (std::filesystem::exists(p)) return p.string();
    }
  return "";
}

// Mesh files of a directory, sorted by name.
inline std::vector<std::string> mesh_files(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".off" || ext == ".obj" || ext == ".ply") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Leave-one-out retrieval with the global centroid descriptor over the models of a .cla found
// in `dir` (leaf classes as labels); shared by centroid_retrieval and the real-data tests.
struct CentroidRun {
  std::vector<std::string> files;   // models found, in classification order
  std::size_t missing = 0;          // listed in the .cla but absent from dir
  distinct::Result<distinct::Evaluation> evaluation = distinct::Status(distinct::ErrorCode::internal, "not run");
  double descriptor_seconds = 0;    // descriptors and their distance matrix
};

inline CentroidRun centroid_retrieval(const std::string& dir, const distinct::Classification& cla,
                                      const distinct::RegionDescriptor& descriptor, unsigned threads) {
  using namespace distinct;
  CentroidRun run;
  std::vector<int> labels;
  for (std::size_t c = 0; c < cla.classes.size(); ++c)
    for (const std::string& id : cla.classes[c].models) {
      const std::string f = find_model_file(dir, id);
      if (f.empty()) {
        ++run.missing;
        continue;
      }
      run.files.push_back(f);
      labels.push_back(int(c));
    }
  const std::size_t n = run.files.size();
  const auto t0 = std::chrono::steady_clock::now();
  // The engine's Centroid baseline (what `distinct eval --methods centroid` runs on a store).
  Result<std::vector<float>> dist = centroid_distance_matrix(
      n, [&](std::size_t i) { return read_mesh(run.files[i]); }, descriptor, threads);
  run.descriptor_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!dist.ok()) {
    run.evaluation = dist.status();
    return run;
  }
  run.evaluation = evaluate_leave_one_out(*dist, labels);
  return run;
}

}  // namespace bench
