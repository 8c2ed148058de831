// The growth plot of docs/scale.md: bench_growth.sh's table (its "| meshes | step | seconds |
// ..." rows, from a file or stdin) as time against meshes, log-log, one curve per step, drawn
// by the CLI's plot renderer (cli/plot.cpp). Rows whose seconds end in "e" (extrapolated, as
// docs/scale.md marks them) are drawn dashed, from the last measured point.
//   ./build/tests/plot_growth TABLE OUT.png
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "plot.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: plot_growth TABLE OUT.png\n");
    return 2;
  }
  std::ifstream in(argv[1]);
  if (!in) {
    std::fprintf(stderr, "plot_growth: cannot read %s\n", argv[1]);
    return 1;
  }
  struct Point {
    double meshes, seconds;
    bool extrapolated;
  };
  std::map<std::string, std::vector<Point>> steps;
  std::vector<std::string> order;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, '|');) {
      const auto b = c.find_first_not_of(' '), e = c.find_last_not_of(' ');
      cells.push_back(b == std::string::npos ? "" : c.substr(b, e - b + 1));
    }
    if (cells.size() < 4 || cells[1].empty() || !std::isdigit(static_cast<unsigned char>(cells[1][0]))) continue;
    std::string step = cells[2];
    if (step.rfind("ingest", 0) == 0) step = "ingest";
    const bool ex = !cells[3].empty() && cells[3].back() == 'e';
    const double meshes = std::stod(cells[1]), seconds = std::stod(cells[3]);
    if (!steps.count(step)) order.push_back(step);
    steps[step].push_back({meshes, seconds, ex});
  }
  if (steps.empty()) {
    std::fprintf(stderr, "plot_growth: no table rows in %s\n", argv[1]);
    return 1;
  }
  double x0 = 1e300, x1 = 0, y0 = 1e300, y1 = 0;
  for (const auto& [name, pts] : steps)
    for (const Point& p : pts) {
      x0 = std::min(x0, std::log10(p.meshes));
      x1 = std::max(x1, std::log10(p.meshes));
      y0 = std::min(y0, std::log10(p.seconds));
      y1 = std::max(y1, std::log10(p.seconds));
    }
  y0 = std::floor(y0 * 2) / 2;
  y1 = std::ceil(y1 * 2) / 2;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  auto fx = [&](double m) { return (std::log10(m) - x0) / (x1 - x0); };
  auto fy = [&](double s) { return std::log10(s); };  // (the axes map y_low..y_high)
  std::vector<distinct::cli::PlotCurve> curves;
  int colour = 0;
  for (const std::string& name : order) {
    distinct::cli::PlotCurve measured{name, {}, colour, false}, extrapolated{name + ", extrap.", {}, colour, true};
    for (const Point& p : steps[name]) {
      if (!p.extrapolated) measured.points.push_back({fx(p.meshes), fy(p.seconds)});
      else {
        if (extrapolated.points.empty() && !measured.points.empty()) extrapolated.points.push_back(measured.points.back());
        extrapolated.points.push_back({fx(p.meshes), fy(p.seconds)});
      }
    }
    if (!measured.points.empty()) curves.push_back(measured);
    if (extrapolated.points.size() > 1) curves.push_back(extrapolated);
    ++colour;
  }
  distinct::cli::PlotAxes axes;
  axes.y_low = y0;
  axes.y_high = y1;
  for (double m : {250.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0, 20000.0, 51300.0})
    if (std::log10(m) >= x0 - 1e-9 && std::log10(m) <= x1 + 1e-9) axes.x_ticks.push_back({fx(m), std::to_string(int(m))});
  return distinct::cli::write_plot(argv[2], curves, "Time against database size, one scale, 128 points (log-log)", "meshes (log scale)",
                                   "log10 seconds", axes)
             ? 0
             : 1;
}
