// The icon of a stored mesh (paper Sec. 6.2), shared by `distinct icon`, `icons` and `gallery`.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "distinct/render.h"
#include "distinct/store.h"

namespace distinct::cli {

// How pictures map distinction onto the colour map (docs/pictures.md "Colour ranges"):
//   shared (default): the 5th to 95th percentile of every region score of the classification
//     at that scale, the same for every mesh, so the colours span the range that occurs and a
//     mesh with nothing distinctive stays blue;
//   unit: the fixed 0 (blue) to 1 (red);
//   mesh: each mesh's own lowest to highest value (the old --stretch).
class ColourRanges {
 public:
  ColourRanges(Database& db, std::string mode, std::string classification, bool allow_stale = false)
      : db_(db), mode_(std::move(mode)), classification_(std::move(classification)), allow_stale_(allow_stale) {}
  // The scores to draw at `scale`: the classification's, stale ones too when allowed
  // (--allow-stale; each stale read is then the caller's to note).
  ScoreQuery query(double scale) const {
    ScoreQuery q;
    q.classification = classification_;
    q.scale = scale;
    q.allow_stale = allow_stale_;
    return q;
  }
  // The range for one mesh's vertex map at `scale` (shared ranges are read once per scale).
  Result<std::pair<double, double>> range(double scale, const std::vector<float>& values);
  // What the colour bar's caption says: "shared 5-95%", "0 to 1", "this mesh".
  std::string caption() const;
  const std::string& mode() const { return mode_; }

 private:
  Database& db_;
  std::string mode_, classification_;
  bool allow_stale_ = false;
  std::vector<std::pair<double, std::pair<double, double>>> shared_;  // scale -> range
};

// Adds --range (shared|unit|mesh, default shared) and --stretch (the same as --range mesh).
void add_range_options(CLI::App* cmd, std::string& mode, bool& stretch);
// Adds --allow-stale: draw the scores of a stale run (what the stale error suggests), noted on
// standard error.
void add_allow_stale_option(CLI::App* cmd, bool& allow_stale);
// Notes once per process on standard error that what is drawn comes from a stale run.
void note_stale(const RunInfo& run);

struct IconInfo {
  Image image;
  double scale = 0, score = 0;  // the smallest scale, and the framed region's distinction there
};

// The icon of `mesh`: its highest-scoring region at the parameter set's smallest scale,
// framed so that the image just covers that region's sphere (half-extent 1.1 x its radius),
// seen from the side where the region shows (region_view: the sum of its outward normal and
// the direction from the mesh's centre to it, unless the z-buffer finds that occluded or a
// clearly better side), coloured by the vertex map of that scale in `colours`' range. Errors:
// the store's, or not_found without a scored region.
Result<IconInfo> make_icon(Database& db, const std::string& mesh, int size,
                           ColourRanges& colours);

// The meshes of `classification` (empty: the database's only one) with their classes, ordered
// by class then mesh, as `icons` and `gallery` lay them out.
struct ClassifiedMeshes {
  std::string classification;
  std::vector<std::pair<std::string, std::string>> meshes;  // (mesh, class)
};
Result<ClassifiedMeshes> classified_meshes(Database& db, const std::string& classification);

}  // namespace distinct::cli
