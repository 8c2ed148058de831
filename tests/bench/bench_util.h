// Helpers shared by the benchmark programs: dataset lookup, a thread pool loop, medians.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "distinct/classification.h"

namespace bench {

// Runs f(i) for i in [0, n) on `threads` threads (dynamic scheduling).
inline void parallel_for(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& f) {
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < std::max(1u, threads); ++t)
    pool.emplace_back([&] {
      for (std::size_t i; (i = next++) < n;) f(i);
    });
  for (auto& t : pool) t.join();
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

}  // namespace bench
