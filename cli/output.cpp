// Table printing (text, CSV, JSON) and database opening for the subcommands.
#include "output.h"

#include <algorithm>

namespace distinct::cli {

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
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
            << (v == "\x01NULL" ? "null" : numeric(c) && !v.empty() ? v : json_string(v));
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
  Result<std::unique_ptr<Database>> db = Database::open(path, options);
  if (!db.ok()) {
    std::cerr << "distinct " << command << ": " << db.status().message() << "\n";
    return nullptr;
  }
  return std::move(*db);
}

}  // namespace distinct::cli
