// A file embedded in the binary at build time (cmake/embed_files.cmake), in pieces.
#pragma once

#include <cstddef>
#include <string>

namespace distinct::cli {

struct EmbeddedFile {
  const char* name;
  const char* const* parts;
  std::size_t part_count;
  std::size_t size;
  std::string text() const {
    std::string s;
    s.reserve(size);
    for (std::size_t i = 0; i < part_count; ++i) s += parts[i];
    return s;
  }
};

// The viewer's files (cli/viewer/: the page, its script, three.js and its licence).
extern const EmbeddedFile kViewerFiles[];
extern const std::size_t kViewerFilesCount;

}  // namespace distinct::cli
