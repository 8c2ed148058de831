// PLY reader (Turk's Stanford format): ASCII, binary_little_endian and binary_big_endian;
// the "vertex" element's x, y, z (any numeric type; other properties ignored) and the
// "face" element's vertex_indices / vertex_index list; other elements are skipped.
#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "mesh/builder.h"
#include "mesh/readers.h"
#include "util/text.h"
#include "util/failure.h"

namespace distinct::detail {
namespace {

// A count or index read as a number (PLY allows float list types): a whole number in
// 0 .. 2^53, else false. Converting anything else to an integer would be undefined (NaN, 1e300).
bool whole_number(double v, std::uint64_t& out) {
  if (!(v >= 0 && v <= 9007199254740992.0) || v != std::floor(v)) return false;
  out = static_cast<std::uint64_t>(v);
  return true;
}

enum class Type { none, i8, u8, i16, u16, i32, u32, f32, f64 };

Type parse_type(std::string_view t) {
  if (t == "char" || t == "int8") return Type::i8;
  if (t == "uchar" || t == "uint8") return Type::u8;
  if (t == "short" || t == "int16") return Type::i16;
  if (t == "ushort" || t == "uint16") return Type::u16;
  if (t == "int" || t == "int32") return Type::i32;
  if (t == "uint" || t == "uint32") return Type::u32;
  if (t == "float" || t == "float32") return Type::f32;
  if (t == "double" || t == "float64") return Type::f64;
  return Type::none;
}

std::size_t type_size(Type t) {
  switch (t) {
    case Type::i8: case Type::u8: return 1;
    case Type::i16: case Type::u16: return 2;
    case Type::i32: case Type::u32: case Type::f32: return 4;
    case Type::f64: return 8;
    case Type::none: return 0;
  }
  return 0;
}

bool is_integer(Type t) { return t != Type::f32 && t != Type::f64; }

struct Property {
  std::string name;
  Type type = Type::none;        // scalar type, or the list's item type
  Type count_type = Type::none;  // list length type; none for scalars
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

enum class Encoding { ascii, little, big };

// Reads binary values at a byte cursor with bounds checks.
class BinaryCursor {
 public:
  BinaryCursor(std::string_view data, std::size_t pos, bool big, const MeshBuilder& b)
      : data_(data), pos_(pos), swap_(big != (std::endian::native == std::endian::big)), builder_(b) {}

  double read(Type t) {
    const std::size_t n = type_size(t);
    if (pos_ + n > data_.size()) builder_.error(Where{"byte offset", pos_}, "file ends inside an element");
    unsigned char raw[8];
    std::memcpy(raw, data_.data() + pos_, n);
    if (swap_)
      for (std::size_t i = 0; i < n / 2; ++i) std::swap(raw[i], raw[n - 1 - i]);
    pos_ += n;
    switch (t) {
      case Type::i8: { std::int8_t v; std::memcpy(&v, raw, 1); return v; }
      case Type::u8: return raw[0];
      case Type::i16: { std::int16_t v; std::memcpy(&v, raw, 2); return v; }
      case Type::u16: { std::uint16_t v; std::memcpy(&v, raw, 2); return v; }
      case Type::i32: { std::int32_t v; std::memcpy(&v, raw, 4); return v; }
      case Type::u32: { std::uint32_t v; std::memcpy(&v, raw, 4); return v; }
      case Type::f32: { float v; std::memcpy(&v, raw, 4); return v; }
      case Type::f64: { double v; std::memcpy(&v, raw, 8); return v; }
      case Type::none: break;
    }
    return 0;
  }
  void skip(std::size_t n) {
    if (pos_ + n > data_.size()) builder_.error(Where{"byte offset", pos_}, "file ends inside an element");
    pos_ += n;
  }
  std::size_t pos() const { return pos_; }

 private:
  std::string_view data_;
  std::size_t pos_;
  bool swap_;
  const MeshBuilder& builder_;
};

}  // namespace

bool looks_like_ply(std::string_view bytes) {
  return bytes.starts_with("ply\n") || bytes.starts_with("ply\r\n");
}

Mesh read_ply(std::string_view bytes, const std::string& name, const ReadLimits& limits, LoadReport& report) {
  MeshBuilder builder(name, limits, report);
  LineReader lines(bytes);
  std::string_view line, token;
  auto here = [&] { return Where{"line", lines.line_number()}; };

  lines.next(line);  // "ply"
  Encoding encoding = Encoding::ascii;
  bool have_format = false, ended = false;
  std::vector<Element> elements;
  while (lines.next(line)) {
    std::string_view rest = line;
    if (!next_token(rest, token)) continue;
    if (token == "comment" || token == "obj_info") continue;
    if (token == "end_header") {
      ended = true;
      break;
    }
    if (token == "format") {
      next_token(rest, token);
      if (token == "ascii") encoding = Encoding::ascii;
      else if (token == "binary_little_endian") encoding = Encoding::little;
      else if (token == "binary_big_endian") encoding = Encoding::big;
      else builder.error(here(), "unknown PLY format " + quoted(token));
      have_format = true;
    } else if (token == "element") {
      Element e;
      if (!next_token(rest, token)) builder.error(here(), "element without a name");
      e.name = token;
      if (!next_token(rest, token) || !parse_u64(token, e.count))
        builder.error(here(), "element " + e.name + " has no valid count");
      elements.push_back(std::move(e));
    } else if (token == "property") {
      if (elements.empty()) builder.error(here(), "property before any element");
      Property p;
      if (!next_token(rest, token)) builder.error(here(), "property without a type");
      if (token == "list") {
        if (!next_token(rest, token) || (p.count_type = parse_type(token)) == Type::none || !is_integer(p.count_type))
          builder.error(here(), "list property needs an integer count type, not " + quoted(token));
        if (!next_token(rest, token) || (p.type = parse_type(token)) == Type::none)
          builder.error(here(), "unknown list item type " + quoted(token));
      } else if ((p.type = parse_type(token)) == Type::none) {
        builder.error(here(), "unknown property type " + quoted(token));
      }
      if (!next_token(rest, token)) builder.error(here(), "property without a name");
      p.name = token;
      elements.back().properties.push_back(std::move(p));
    } else {
      builder.error(here(), "unexpected header keyword " + quoted(token));
    }
  }
  if (!ended) builder.error(here(), "header has no end_header");
  if (!have_format) builder.error(here(), "header has no format line");

  // Locate x, y, z and the face index list.
  const Element* vertex = nullptr;
  const Element* face = nullptr;
  int xyz[3] = {-1, -1, -1};
  int face_list = -1;
  for (const Element& e : elements) {
    if (e.name == "vertex" && !vertex) {
      vertex = &e;
      for (std::size_t i = 0; i < e.properties.size(); ++i)
        for (int k = 0; k < 3; ++k)
          if (e.properties[i].name == std::string(1, char('x' + k)) && e.properties[i].count_type == Type::none)
            xyz[k] = static_cast<int>(i);
    } else if (e.name == "face" && !face) {
      face = &e;
      for (std::size_t i = 0; i < e.properties.size(); ++i)
        if ((e.properties[i].name == "vertex_indices" || e.properties[i].name == "vertex_index") &&
            e.properties[i].count_type != Type::none && is_integer(e.properties[i].type))
          face_list = static_cast<int>(i);
    }
  }
  if (!vertex) builder.error(here(), "no vertex element");
  if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) builder.error(here(), "vertex element lacks x, y or z");
  if (face && face_list < 0) builder.error(here(), "face element has no integer vertex_indices list");
  if (!face || face->count == 0) builder.error(here(), "no faces");

  // Reject counts the rest of the file cannot hold before allocating anything.
  const std::uint64_t remaining = bytes.size() - std::min(bytes.size(), lines.offset());
  for (const Element& e : elements) {
    std::uint64_t min_size = 0;  // bytes per element at the very least
    for (const Property& p : e.properties)
      min_size += encoding == Encoding::ascii ? 2 : type_size(p.count_type == Type::none ? p.type : p.count_type);
    if (min_size == 0) min_size = 1;
    const std::size_t limit = &e == vertex ? limits.max_vertices : &e == face ? limits.max_faces : SIZE_MAX;
    builder.check_count(e.name.c_str(), e.count, remaining / min_size, limit, here());
  }
  builder.reserve(vertex->count, face->count);

  std::vector<std::uint64_t> corners;
  std::vector<double> values;
  if (encoding == Encoding::ascii) {
    for (const Element& e : elements) {
      for (std::uint64_t n = 0; n < e.count; ++n) {
        do {
          if (!lines.next(line))
            builder.error(here(), "file ends after " + std::to_string(n) + " of " + std::to_string(e.count) + " " + e.name);
        } while (is_blank(line));
        if (&e != vertex && &e != face) continue;
        values.clear();
        corners.clear();
        for (std::size_t i = 0; i < e.properties.size(); ++i) {
          const Property& p = e.properties[i];
          std::uint64_t items = 1;
          if (p.count_type != Type::none) {
            if (!next_token(line, token) || !parse_u64(token, items))
              builder.error(here(), "list length " + quoted(token) + " is not a non-negative integer");
            if (items > line.size() / 2 + 1) builder.error(here(), "list claims " + std::to_string(items) + " items but the line is too short");
          }
          for (std::uint64_t k = 0; k < items; ++k) {
            double v;
            if (!next_token(line, token)) builder.error(here(), e.name + " " + std::to_string(n) + " has too few values");
            if (!parse_double(token, v)) builder.error(here(), "value " + quoted(token) + " is not a number");
            if (&e == face && static_cast<int>(i) == face_list) {
              std::uint64_t index;
              if (!whole_number(v, index))
                builder.error(here(), "face index " + quoted(token) + " is not a non-negative integer");
              corners.push_back(index);
            } else if (p.count_type == Type::none) {
              values.push_back(v);
            }
          }
          if (&e == vertex && p.count_type != Type::none) values.push_back(0);
        }
        if (&e == vertex) builder.add_vertex(values[xyz[0]], values[xyz[1]], values[xyz[2]], here());
        else builder.add_polygon(corners, here());
      }
    }
  } else {
    BinaryCursor cur(bytes, lines.offset(), encoding == Encoding::big, builder);
    for (const Element& e : elements) {
      const bool wanted = &e == vertex || &e == face;
      for (std::uint64_t n = 0; n < e.count; ++n) {
        const std::size_t start = cur.pos();
        double pos[3] = {0, 0, 0};
        corners.clear();
        for (std::size_t i = 0; i < e.properties.size(); ++i) {
          const Property& p = e.properties[i];
          if (p.count_type == Type::none) {
            if (!wanted) { cur.skip(type_size(p.type)); continue; }
            double v = cur.read(p.type);
            for (int k = 0; k < 3; ++k)
              if (&e == vertex && xyz[k] == static_cast<int>(i)) pos[k] = v;
            continue;
          }
          std::uint64_t items;
          if (!whole_number(cur.read(p.count_type), items))
            builder.error(Where{"byte offset", start}, "list length is not a non-negative integer");
          if (items * type_size(p.type) > bytes.size())
            builder.error(Where{"byte offset", start}, "list claims " + std::to_string(items) + " items, beyond the end of the file");
          if (&e == face && static_cast<int>(i) == face_list) {
            for (std::uint64_t k = 0; k < items; ++k) {
              std::uint64_t index;
              if (!whole_number(cur.read(p.type), index))
                builder.error(Where{"byte offset", start}, "face index is not a non-negative integer");
              corners.push_back(index);
            }
          } else {
            cur.skip(items * type_size(p.type));
          }
        }
        if (&e == vertex) builder.add_vertex(pos[0], pos[1], pos[2], Where{"byte offset", start});
        else if (&e == face) builder.add_polygon(corners, Where{"byte offset", start});
      }
    }
  }
  return builder.finish();
}

}  // namespace distinct::detail
