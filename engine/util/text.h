// Line and token scanning shared by the text parsers (OFF, ASCII PLY, OBJ checks, .cla and class lists).
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <string>
#include <string_view>

namespace distinct::detail {

// Splits a buffer into lines (LF or CRLF), counting them from 1.
class LineReader {
 public:
  explicit LineReader(std::string_view data) : data_(data) {}
  // Next line without its terminator; false at end of data.
  bool next(std::string_view& line) {
    if (pos_ >= data_.size()) return false;
    std::size_t end = data_.find('\n', pos_);
    if (end == std::string_view::npos) end = data_.size();
    line = data_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_;
    return true;
  }
  std::size_t line_number() const { return line_; }  // of the line last returned
  std::size_t offset() const { return pos_; }        // byte offset just after that line

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

// The value among `all` whose name(value) is `text` into `out`: the parse_* of the enums that
// have a *_name(); false (out unchanged) when none is.
template <class T, class Name>
bool parse_named(std::string_view text, std::initializer_list<T> all, Name name, T& out) {
  for (T v : all)
    if (text == name(v)) {
      out = v;
      return true;
    }
  return false;
}

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Pops the next whitespace-separated token off `s`; false when none is left.
inline bool next_token(std::string_view& s, std::string_view& token) {
  std::size_t i = 0;
  while (i < s.size() && is_space(s[i])) ++i;
  if (i == s.size()) {
    s = {};
    return false;
  }
  std::size_t j = i;
  while (j < s.size() && !is_space(s[j])) ++j;
  token = s.substr(i, j - i);
  s.remove_prefix(j);
  return true;
}

// `s` with a trailing '#' comment removed.
inline std::string_view strip_comment(std::string_view s) {
  std::size_t h = s.find('#');
  return h == std::string_view::npos ? s : s.substr(0, h);
}

inline bool is_blank(std::string_view s) {
  for (char c : s)
    if (!is_space(c)) return false;
  return true;
}

// Parses a whole token as a number; false if it is not one (or trailing junk follows).
// Non-finite values parse: callers decide whether they are allowed.
inline bool parse_double(std::string_view token, double& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

inline bool parse_u64(std::string_view token, std::uint64_t& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

inline bool parse_i64(std::string_view token, std::int64_t& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

// Quotes a token for an error message, shortened if long.
inline std::string quoted(std::string_view token) {
  // Appended piecewise: GCC 12 raises a false -Wrestrict on "'" + std::string(...) (PR 105329).
  std::string out(1, '\'');
  out.append(token.substr(0, 40));
  out.append(token.size() > 40 ? "...'" : "'");
  return out;
}

// A number for a message, in the fewest characters ("%g": 0.25, 60, 1e+30).
inline std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace distinct::detail
