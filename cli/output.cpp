// Table printing (text, CSV, JSON) and database opening for the subcommands.
#include "output.h"

#include <algorithm>
#include <cctype>
#include <cstring>

namespace distinct::cli {

namespace {

// Length of the well-formed UTF-8 sequence at s[i] (RFC 3629: no overlong forms, no
// surrogates, nothing above U+10FFFF), or 0 when the byte there starts none.
std::size_t utf8_length(const std::string& s, std::size_t i) {
  const auto b = [&](std::size_t k) { return i + k < s.size() ? static_cast<unsigned char>(s[i + k]) : 0u; };
  const unsigned c = b(0);
  const auto cont = [&](std::size_t k) { return (b(k) & 0xC0u) == 0x80u; };
  if (c < 0x80) return 1;
  if (c >= 0xC2 && c <= 0xDF) return cont(1) ? 2 : 0;
  if (c >= 0xE0 && c <= 0xEF) {
    const unsigned lo = c == 0xE0 ? 0xA0 : 0x80, hi = c == 0xED ? 0x9F : 0xBF;
    return b(1) >= lo && b(1) <= hi && cont(2) ? 3 : 0;
  }
  if (c >= 0xF0 && c <= 0xF4) {
    const unsigned lo = c == 0xF0 ? 0x90 : 0x80, hi = c == 0xF4 ? 0x8F : 0xBF;
    return b(1) >= lo && b(1) <= hi && cont(2) && cont(3) ? 4 : 0;
  }
  return 0;
}

}  // namespace

// JSON text must be UTF-8: a byte that is not part of a well-formed sequence (a file name
// in another encoding, say) becomes U+FFFD, as a browser would show it.
std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (std::size_t i = 0; i < s.size();) {
    const char c = s[i];
    const std::size_t n = utf8_length(s, i);
    if (n == 0) {
      out += "\\ufffd";
      ++i;
      continue;
    }
    if (n > 1) {
      out.append(s, i, n);
      i += n;
      continue;
    }
    ++i;
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(static_cast<unsigned char>(c)));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// A number as JSON allows it (SQLite prints overflowed reals as "Inf" and NaN as NULL).
bool json_number(const std::string& v) {
  if (v.empty()) return false;
  std::size_t i = v[0] == '-' ? 1 : 0;
  if (i >= v.size() || !std::isdigit(static_cast<unsigned char>(v[i]))) return false;
  if (v[i] == '0' && i + 1 < v.size() && std::isdigit(static_cast<unsigned char>(v[i + 1]))) return false;
  for (; i < v.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(v[i])) && !std::strchr(".eE+-", v[i])) return false;
  return true;
}

namespace {
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}
}  // namespace

void print_table(std::ostream& out, const Table& t, const std::string& format) {
  auto numeric = [&](std::size_t c) { return c < t.numeric.size() && t.numeric[c]; };
  if (format == "json") {
    out << "[";
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      out << (r ? ",\n " : "") << "{";
      for (std::size_t c = 0; c < t.columns.size(); ++c) {
        const std::string& v = t.rows[r][c];
        out << (c ? "," : "") << json_string(t.columns[c]) << ":"
            << (v == "\x01NULL" ? "null" : numeric(c) && json_number(v) ? v : json_string(v));
      }
      out << "}";
    }
    out << "]\n";
    return;
  }
  auto shown = [](const std::string& v) { return v == "\x01NULL" ? std::string() : v; };
  if (format == "csv") {
    for (std::size_t c = 0; c < t.columns.size(); ++c) out << (c ? "," : "") << csv_field(t.columns[c]);
    out << "\n";
    for (const auto& row : t.rows) {
      for (std::size_t c = 0; c < row.size(); ++c) out << (c ? "," : "") << csv_field(shown(row[c]));
      out << "\n";
    }
    return;
  }
  std::vector<std::size_t> width(t.columns.size());
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    width[c] = t.columns[c].size();
    for (const auto& row : t.rows) width[c] = std::max(width[c], shown(row[c]).size());
  }
  auto line = [&](const std::vector<std::string>& cells) {
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const std::string v = shown(cells[c]);
      const std::string pad(width[c] - v.size(), ' ');
      out << (c ? "  " : "") << (numeric(c) ? pad + v : (c + 1 < cells.size() ? v + pad : v));
    }
    out << "\n";
  };
  line(t.columns);
  for (const auto& row : t.rows) line(row);
}

std::unique_ptr<Database> open_or_report(const std::string& path, const char* command, const OpenOptions& options) {
  OpenOptions o = options;
  if (!o.on_lock_wait)
    o.on_lock_wait = [path, cmd = std::string(command)] {
      std::cerr << "distinct " << cmd << ": waiting for " << path
                << ": another process is writing to it (this runs when it is done)\n";
    };
  Result<std::unique_ptr<Database>> db = Database::open(path, o);
  if (!db.ok()) {
    std::cerr << "distinct " << command << ": " << db.status().message() << "\n";
    return nullptr;
  }
  return std::move(*db);
}

}  // namespace distinct::cli
