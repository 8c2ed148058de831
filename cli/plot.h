// A small line-plot renderer writing PNG, for the precision-recall plots of `distinct eval`
// (paper Figs. 11-12). No plotting or image library is needed for lines, a grid and
// labels; PNG is written with its own minimal deflate (fixed Huffman codes, runs).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace distinct::cli {

struct PlotCurve {
  std::string label;
  std::vector<std::pair<double, double>> points;  // (x, y), both in [0, 1]
  int colour = -1;      // index into the plot's curve colours; -1: by position
  bool dashed = false;
};

// The PNG file's bytes: axes [0, 1] x [0, 1], grid every 0.1, a colour (and dash) per curve, legend.
std::string plot_png(const std::vector<PlotCurve>& curves, const std::string& title, const std::string& x_label,
                     const std::string& y_label);

}  // namespace distinct::cli
