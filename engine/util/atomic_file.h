// Output files that never exist half-written: write to PATH.part, then rename over PATH (an
// atomic replace on POSIX); on any failure the .part file is removed and PATH is untouched.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "distinct/status.h"

namespace distinct::detail {

inline std::string part_path(const std::string& path) { return path + ".part"; }

// Renames the finished PATH.part over PATH (or removes it and reports why not).
inline Status commit_part(const std::string& path) {
  std::error_code ec;
  std::filesystem::rename(part_path(path), path, ec);
  if (ec) {
    std::remove(part_path(path).c_str());
    return Status(ErrorCode::io_error, path + ": cannot write: " + ec.message());
  }
  return {};
}

// Writes through fill(std::ostream&) into PATH.part, then commits it.
template <class Fill>
Status write_atomically(const std::string& path, Fill&& fill) {
  {
    std::ofstream out(part_path(path), std::ios::binary | std::ios::trunc);
    if (!out) return Status(ErrorCode::io_error, path + ": cannot create: " + std::strerror(errno));
    fill(out);
    out.flush();
    if (!out) {
      out.close();
      std::remove(part_path(path).c_str());
      return Status(ErrorCode::io_error, path + ": write failed");
    }
  }
  return commit_part(path);
}

}  // namespace distinct::detail
