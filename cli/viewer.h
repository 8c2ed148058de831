// The interactive viewer beside a gallery (`distinct gallery`, the demo's gallery): DIR/viewer/
// with the page (cli/viewer/viewer.html, viewer.js), three.js (vendored, with its licence) and
// one data file per mesh: its geometry, its vertex map at every scale (paper Sec. 3.4), its most
// distinctive regions per scale (Fig. 10) and, for each of them, the regions of other meshes
// nearest to it by descriptor distance (Sec. 3.3), all computed here from the store.
#pragma once

#include <string>

#include "distinct/store.h"
#include "icon.h"

namespace distinct::cli {

struct ViewerOptions {
  std::string label;             // how the page names the database
  std::size_t regions = 8;       // most distinctive regions shown per mesh and scale (0.3 radii apart)
  std::size_t neighbours = 5;    // nearest regions in other meshes listed per shown region
  unsigned threads = 2;
};

struct ViewerSummary {
  std::size_t meshes = 0, regions = 0, failed = 0;
  double bytes = 0;  // written in data/
};

// Writes DIR/viewer/ for the meshes of `members`. Errors: the store's, io_error for files;
// a mesh that fails is reported on stderr, counted and left out of the viewer.
Result<ViewerSummary> write_viewer(Database& db, const ClassifiedMeshes& members, const std::string& dir,
                                   ColourRanges& colours, const ViewerOptions& options);

}  // namespace distinct::cli
