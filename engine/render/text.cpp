// A 3 x 5 pixel font for captions and plot labels (digits, capitals, a little punctuation):
// images need a few words, not typography.
#include <algorithm>
#include <cctype>
#include <map>

#include "distinct/render.h"

namespace distinct {
namespace {

// 3 x 5 glyphs, one row of 3 bits per entry (MSB left); lower case drawn as upper case.
const std::map<char, std::array<std::uint8_t, 5>>& glyphs() {
  static const std::map<char, std::array<std::uint8_t, 5>> g = {
      {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}}, {'3', {7, 1, 7, 1, 7}},
      {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}}, {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 1, 1}},
      {'8', {7, 5, 7, 5, 7}}, {'9', {7, 5, 7, 1, 7}}, {'A', {2, 5, 7, 5, 5}}, {'B', {6, 5, 6, 5, 6}},
      {'C', {3, 4, 4, 4, 3}}, {'D', {6, 5, 5, 5, 6}}, {'E', {7, 4, 6, 4, 7}}, {'F', {7, 4, 6, 4, 4}},
      {'G', {3, 4, 5, 5, 3}}, {'H', {5, 5, 7, 5, 5}}, {'I', {7, 2, 2, 2, 7}}, {'J', {1, 1, 1, 5, 2}},
      {'K', {5, 5, 6, 5, 5}}, {'L', {4, 4, 4, 4, 7}}, {'M', {5, 7, 7, 5, 5}}, {'N', {6, 5, 5, 5, 5}},
      {'O', {2, 5, 5, 5, 2}}, {'P', {6, 5, 6, 4, 4}}, {'Q', {2, 5, 5, 6, 3}}, {'R', {6, 5, 6, 5, 5}},
      {'S', {3, 4, 2, 1, 6}}, {'T', {7, 2, 2, 2, 2}}, {'U', {5, 5, 5, 5, 7}}, {'V', {5, 5, 5, 5, 2}},
      {'W', {5, 5, 7, 7, 5}}, {'X', {5, 5, 2, 5, 5}}, {'Y', {5, 5, 2, 2, 2}}, {'Z', {7, 1, 2, 4, 7}},
      {'.', {0, 0, 0, 0, 2}}, {',', {0, 0, 0, 2, 4}}, {'=', {0, 7, 0, 7, 0}}, {'-', {0, 0, 7, 0, 0}},
      {'(', {1, 2, 2, 2, 1}}, {')', {4, 2, 2, 2, 4}}, {':', {0, 2, 0, 2, 0}}, {'_', {0, 0, 0, 0, 7}},
      {'/', {1, 1, 2, 4, 4}}, {'%', {5, 1, 2, 4, 5}}, {'+', {0, 2, 7, 2, 0}}, {' ', {0, 0, 0, 0, 0}}};
  return g;
}

}  // namespace

const std::array<std::uint8_t, 5>* glyph(char c) {
  auto it = glyphs().find(char(std::toupper(static_cast<unsigned char>(c))));
  return it == glyphs().end() ? nullptr : &it->second;
}

void draw_text(Image& img, int x, int y, const std::string& s, Rgb colour, int scale) {
  scale = std::max(1, scale);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const std::array<std::uint8_t, 5>* g = glyph(s[i]);
    if (!g) continue;
    for (int row = 0; row < 5; ++row)
      for (int col = 0; col < 3; ++col) {
        if (!((*g)[std::size_t(row)] & (4 >> col))) continue;
        for (int dy = 0; dy < scale; ++dy)
          for (int dx = 0; dx < scale; ++dx) {
            const int px = x + int(i) * 4 * scale + col * scale + dx, py = y + row * scale + dy;
            if (px < 0 || py < 0 || px >= img.width || py >= img.height) continue;
            std::uint8_t* p = &img.rgb[(std::size_t(py) * img.width + px) * 3];
            p[0] = colour.r;
            p[1] = colour.g;
            p[2] = colour.b;
          }
      }
  }
}

}  // namespace distinct
