// PNG line plots (see plot.h). PNG: ISO/IEC 15948 (8-bit palette image, filter 0); zlib
// (RFC 1950) around deflate (RFC 1951) with the fixed Huffman code and distance-1 runs,
// which is all that flat-coloured plots need to come out small.
#include "plot.h"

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

struct Image {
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

std::uint32_t crc32(const std::string& s) {
  static std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) c = table[(c ^ b) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void put32(std::string& s, std::uint32_t v) {
  for (int k = 3; k >= 0; --k) s.push_back(char((v >> (8 * k)) & 0xFF));
}

void chunk(std::string& out, const char* type, const std::string& data) {
  put32(out, std::uint32_t(data.size()));
  const std::string body = std::string(type, 4) + data;
  out += body;
  put32(out, crc32(body));
}

// Deflate bit writer (LSB first); Huffman codes are written most significant bit first.
struct Bits {
  std::string out;
  std::uint32_t acc = 0;
  int n = 0;
  void put(std::uint32_t v, int bits) {
    for (int i = 0; i < bits; ++i) {
      acc |= ((v >> i) & 1u) << n;
      if (++n == 8) {
        out.push_back(char(acc));
        acc = 0;
        n = 0;
      }
    }
  }
  void code(std::uint32_t c, int bits) {
    std::uint32_t r = 0;
    for (int i = 0; i < bits; ++i) r |= ((c >> i) & 1u) << (bits - 1 - i);
    put(r, bits);
  }
  void literal(int v) {  // fixed code, 0..287
    if (v < 144) code(std::uint32_t(0x30 + v), 8);
    else if (v < 256) code(std::uint32_t(0x190 + v - 144), 9);
    else if (v < 280) code(std::uint32_t(v - 256), 7);
    else code(std::uint32_t(0xC0 + v - 280), 8);
  }
  void flush() {
    if (n) out.push_back(char(acc));
    acc = 0;
    n = 0;
  }
};

std::string zlib_compress(const std::string& data) {
  static const int base[29] = {3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
  static const int extra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
  Bits b;
  b.put(1, 1);  // final block
  b.put(1, 2);  // fixed Huffman
  std::size_t i = 0;
  while (i < data.size()) {
    std::size_t run = 0;  // repeats of the previous byte (distance 1)
    if (i > 0)
      while (i + run < data.size() && run < 258 && data[i + run] == data[i - 1]) ++run;
    if (run >= 3) {
      int k = 28;
      while (base[k] > int(run)) --k;
      b.literal(257 + k);
      b.put(std::uint32_t(int(run) - base[k]), extra[k]);
      b.code(0, 5);  // distance code 0: distance 1
      i += run;
    } else {
      b.literal(static_cast<unsigned char>(data[i]));
      ++i;
    }
  }
  b.literal(256);
  b.flush();
  std::uint32_t a = 1, s2 = 0;
  for (unsigned char c : data) {
    a = (a + c) % 65521;
    s2 = (s2 + a) % 65521;
  }
  std::string z = "\x78\x01";
  z += b.out;
  put32(z, (s2 << 16) | a);
  return z;
}

std::string encode_png(const Image& img) {
  std::string out = "\x89PNG\r\n\x1a\n";
  std::string ihdr;
  put32(ihdr, kW);
  put32(ihdr, kH);
  ihdr += std::string("\x08\x03\x00\x00\x00", 5);  // 8-bit palette, no interlace
  chunk(out, "IHDR", ihdr);
  std::string plte;
  for (const auto& c : kPalette) plte += std::string{char(c[0]), char(c[1]), char(c[2])};
  chunk(out, "PLTE", plte);
  std::string raw;
  raw.reserve(std::size_t(kW + 1) * kH);
  for (int y = 0; y < kH; ++y) {
    raw.push_back('\0');
    raw.append(reinterpret_cast<const char*>(img.px.data()) + std::size_t(y) * kW, kW);
  }
  chunk(out, "IDAT", zlib_compress(raw));
  chunk(out, "IEND", "");
  return out;
}

}  // namespace

std::string plot_png(const std::vector<PlotCurve>& curves, const std::string& title, const std::string& x_label,
                     const std::string& y_label, const PlotAxes& axes) {
  Image img;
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
  return encode_png(img);
}

}  // namespace distinct::cli
