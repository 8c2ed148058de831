// A small line-plot renderer, for the precision-recall plots of `distinct eval` (paper Figs.
// 11-12) and its budget curve: lines, a grid and labels need no plotting library; the image
// is written as PNG by libpng (distinct::write_png).
#pragma once

#include "distinct/render.h"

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

// Axes other than [0, 1] x [0, 1] with a grid and labels every 0.1: y from y_low to y_high
// (ten grid lines), and x ticks at given positions in [0, 1] with their own labels.
struct PlotAxes {
  double y_low = 0, y_high = 1;
  std::vector<std::pair<double, std::string>> x_ticks;  // empty: 0.0 .. 1.0
};

// The plot: the axes, a colour (and dash) per curve, legend.
Image plot_image(const std::vector<PlotCurve>& curves, const std::string& title, const std::string& x_label,
                 const std::string& y_label, const PlotAxes& axes = {});
// ... written to `path` as PNG; false (with the error on stderr) when it cannot be.
bool write_plot(const std::string& path, const std::vector<PlotCurve>& curves, const std::string& title,
                const std::string& x_label, const std::string& y_label, const PlotAxes& axes = {});

}  // namespace distinct::cli
