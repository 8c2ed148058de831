// The icon of a stored mesh (paper Sec. 6.2), shared by `distinct icon`, `icons` and `gallery`.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "distinct/render.h"
#include "distinct/store.h"

namespace distinct::cli {

struct IconInfo {
  Image image;
  double scale = 0, score = 0;  // the smallest scale, and the framed region's distinction there
};

// The icon of `mesh`: its highest-scoring region at the parameter set's smallest scale,
// framed so that the image just covers that region's sphere (half-extent 1.1 x its radius),
// seen from outside along the sum of the region's outward normal and the direction from the
// mesh's centre to the region, coloured by the vertex map of that scale (stretch: from the
// mesh's own lowest to highest value). Errors: the store's, or not_found without a scored region.
Result<IconInfo> make_icon(Database& db, const std::string& mesh, int size, const std::string& classification, bool stretch);

// The meshes of `classification` (empty: the database's only one) with their classes, ordered
// by class then mesh, as `icons` and `gallery` lay them out.
struct ClassifiedMeshes {
  std::string classification;
  std::vector<std::pair<std::string, std::string>> meshes;  // (mesh, class)
};
Result<ClassifiedMeshes> classified_meshes(Database& db, const std::string& classification);

}  // namespace distinct::cli
