// Line plots (see plot.h), drawn in a palette of flat colours and written by libpng
// (distinct::write_png, engine/render/raster.cpp).
#include "plot.h"

#include <iostream>

#include "distinct/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace distinct::cli {
namespace {

constexpr int kW = 960, kH = 640, kLeft = 70, kRight = 330, kTop = 40, kBottom = 60;

// Palette: 0 white, 1 black, 2 grid grey, then curve colours.
const std::vector<std::array<std::uint8_t, 3>> kPalette = {
    {255, 255, 255}, {0, 0, 0}, {220, 220, 220}, {214, 39, 40}, {31, 119, 180}, {44, 160, 44}, {255, 127, 14},
    {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207},
    {120, 0, 0}, {0, 60, 120}};
constexpr int kCurveColours = 12;

struct Canvas {
  std::vector<std::uint8_t> px = std::vector<std::uint8_t>(std::size_t(kW) * kH, 0);
  void set(int x, int y, std::uint8_t c) {
    if (x >= 0 && y >= 0 && x < kW && y < kH) px[std::size_t(y) * kW + std::size_t(x)] = c;
  }
  void dot(int x, int y, std::uint8_t c, int r) {
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) set(x + dx, y + dy, c);
  }
  // A line of half-width r; dashed: 8 pixels on, 6 off, continuing along a polyline by `phase`.
  void line(double x0, double y0, double x1, double y1, std::uint8_t c, int r, bool dashed = false, double* phase = nullptr) {
    const int steps = int(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
    const double length = std::hypot(x1 - x0, y1 - y0);
    double p = phase ? *phase : 0;
    for (int i = 0; i <= steps; ++i) {
      const double t = double(i) / steps;
      if (!dashed || std::fmod(p + t * length, 14.0) < 8.0)
        dot(int(std::lround(x0 + (x1 - x0) * t)), int(std::lround(y0 + (y1 - y0) * t)), c, r);
    }
    if (phase) *phase = p + length;
  }
  // Text at scale 2 (6 x 10 px per glyph, 8 px advance); vertical: rotated 90 degrees left.
  void text(int x, int y, const std::string& s, std::uint8_t c, bool vertical = false) {
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::array<std::uint8_t, 5>* g = glyph(s[i]);
      if (!g) continue;
      for (int row = 0; row < 5; ++row)
        for (int col = 0; col < 3; ++col)
          if ((*g)[std::size_t(row)] & (4 >> col))
            for (int k = 0; k < 4; ++k) {
              const int gx = col * 2 + k % 2, gy = row * 2 + k / 2;
              if (vertical) set(x + gy, y - int(i) * 8 - gx, c);
              else set(x + int(i) * 8 + gx, y + gy, c);
            }
    }
  }
};

}  // namespace

Image plot_image(const std::vector<PlotCurve>& curves, const std::string& title, const std::string& x_label,
                 const std::string& y_label, const PlotAxes& axes) {
  Canvas img;
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  const double span = axes.y_high > axes.y_low ? axes.y_high - axes.y_low : 1.0;
  auto X = [&](double x) { return kLeft + x * pw; };
  auto Y = [&](double y) { return kTop + (1 - (y - axes.y_low) / span) * ph; };
  for (int k = 0; k <= 10; ++k) {
    const double v = k / 10.0, y = axes.y_low + v * span;
    img.line(X(0), Y(y), X(1), Y(y), 2, 0);
    char buf[16];
    std::snprintf(buf, sizeof buf, span < 0.5 ? "%.2f" : "%.1f", y);
    img.text(kLeft - (span < 0.5 ? 42 : 34), int(Y(y)) - 5, buf, 1);
    if (!axes.x_ticks.empty()) continue;
    img.line(X(v), Y(axes.y_low), X(v), Y(axes.y_low + span), 2, 0);
    std::snprintf(buf, sizeof buf, "%.1f", v);
    img.text(int(X(v)) - 11, int(Y(axes.y_low)) + 8, buf, 1);
  }
  for (const auto& [x, label] : axes.x_ticks) {
    img.line(X(x), Y(axes.y_low), X(x), Y(axes.y_low + span), 2, 0);
    img.text(int(X(x)) - int(label.size()) * 4, int(Y(axes.y_low)) + 8, label, 1);
  }
  auto Y01 = [&](double y) { return Y(axes.y_low + y * span); };
  img.line(X(0), Y01(0), X(1), Y01(0), 1, 0);
  img.line(X(0), Y01(0), X(0), Y01(1), 1, 0);
  img.text(kLeft, 14, title, 1);
  img.text(kLeft + pw / 2 - int(x_label.size()) * 4, kH - 24, x_label, 1);
  img.text(12, kTop + ph / 2 + int(y_label.size()) * 4, y_label, 1, true);
  for (std::size_t c = 0; c < curves.size(); ++c) {
    const int index = curves[c].colour >= 0 ? curves[c].colour : int(c);
    const std::uint8_t colour = std::uint8_t(3 + index % kCurveColours);
    const bool dashed = curves[c].dashed;
    const auto& p = curves[c].points;
    double phase = 0;
    for (std::size_t i = 0; i + 1 < p.size(); ++i)
      img.line(X(p[i].first), Y(p[i].second), X(p[i + 1].first), Y(p[i + 1].second), colour, 1, dashed, &phase);
    for (const auto& q : p) img.dot(int(X(q.first)), int(Y(q.second)), colour, 2);
    const int ly = kTop + 10 + int(c) * 18;
    img.line(kW - kRight + 20, ly + 4, kW - kRight + 44, ly + 4, colour, 1, dashed);
    img.text(kW - kRight + 52, ly, curves[c].label, 1);
  }
  Image out;
  out.width = kW;
  out.height = kH;
  out.rgb.reserve(img.px.size() * 3);
  for (std::uint8_t c : img.px) out.rgb.insert(out.rgb.end(), kPalette[c].begin(), kPalette[c].end());
  return out;
}

bool write_plot(const std::string& path, const std::vector<PlotCurve>& curves, const std::string& title,
                const std::string& x_label, const std::string& y_label, const PlotAxes& axes) {
  const Status st = write_png(path, plot_image(curves, title, x_label, y_label, axes));
  if (!st.ok()) std::cerr << "distinct: " << st.message() << "\n";
  return st.ok();
}

}  // namespace distinct::cli
