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

// Writes through fill(std::ostream&) into PATH.part, then commits it. A PATH that exists and
// is not a regular file (a device, a FIFO such as /dev/stdout) is written in place: it cannot
// be replaced by a rename, and must not be.
template <class Fill>
Status write_atomically(const std::string& path, Fill&& fill) {
  std::error_code ec;
  const auto type = std::filesystem::status(path, ec).type();
  const bool in_place = !ec && type != std::filesystem::file_type::regular && type != std::filesystem::file_type::not_found;
  if (in_place && type == std::filesystem::file_type::directory)
    return Status(ErrorCode::invalid_argument, path + ": is a directory");
  const std::string target = in_place ? path : part_path(path);
  {
    std::ofstream out(target, std::ios::binary | std::ios::trunc);
    if (!out) return Status(ErrorCode::io_error, path + ": cannot create: " + std::strerror(errno));
    errno = 0;  // a failed write sets it (ENOSPC, EFBIG, EIO), during fill or the last flush
    fill(out);
    out.flush();
    if (!out) {
      const std::string why = errno ? std::strerror(errno) : "write failed";
      out.close();
      if (!in_place) std::remove(target.c_str());
      return Status(ErrorCode::io_error, path + ": cannot write: " + why + (in_place ? "" : " (nothing was written)"));
    }
  }
  return in_place ? Status() : commit_part(path);
}

}  // namespace distinct::detail
