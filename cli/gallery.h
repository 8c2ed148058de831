// The static HTML gallery (`distinct gallery`, and the one `distinct demo` writes).
#pragma once

#include <string>

#include "distinct/store.h"

namespace distinct::cli {

struct GalleryOptions {
  std::string label;           // how the page names the database
  std::string out;             // directory: index.html and img/
  std::string classification;  // empty: the only one
  std::string eval_dir;        // a `distinct eval --out` directory (its pr.png), or empty
  int size = 512, icon = 96;   // render and icon sizes in pixels (thumbnails: size / 2)
  std::string range = "shared";  // colour range: shared, unit or mesh (icon.h, ColourRanges)
  bool viewer = true;            // also the interactive viewer, DIR/viewer/ (viewer.h)
  bool allow_stale = false;      // draw the scores of a stale run (noted on standard error)
  double scale = 0.25;         // the renders' scale
};

// A file name stem for a mesh or class name (names may hold any character): what the
// gallery's images, the icons and the viewer's data files are called. Unique by construction:
// a name of at most 80 letters, digits, '-' and '_' is its own stem; any other is its first 40
// characters made safe, a '.', and a 64-bit hash of the whole name (so `a<b`, `a>b` and `a_b`
// get three stems).
std::string file_stem(const std::string& name);

// Writes the gallery; prints what it wrote (or why not) and returns the exit code (0 or 1).
int write_gallery(Database& db, const GalleryOptions& options);

}  // namespace distinct::cli
