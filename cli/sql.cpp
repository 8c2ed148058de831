// `distinct sql DB "SELECT ..."`: runs read-only SQL and prints a table, CSV or JSON. Blobs
// print as their length ("<blob 2048 bytes>") or, with --blobs hex, as SQLite's quote() form
// X'0A1B..' (the sqlite3 shell's quote mode); by default length in a table, hex in csv/json.
// Read-only by construction (Database::query: authorizer, one statement) and bounded by
// --timeout and --max-rows.
#include "commands.h"
#include "output.h"

namespace distinct::cli {

void add_sql(CLI::App& app, int& exit_code) {
  struct SqlArgs {
    std::string db, sql, format = "table", blobs;
    QueryLimits limits;
  };
  auto a = std::make_shared<SqlArgs>();
  auto* cmd = app.add_subcommand("sql", "Run read-only SQL (tables and views: sql/README.md)");
  cmd->add_option("db", a->db, "Database file")->required();
  cmd->add_option("query", a->sql, "One SQL statement")->required();
  cmd->add_option("-f,--format", a->format, "table, csv or json")->capture_default_str()
      ->check(CLI::IsMember({"table", "csv", "json"}));
  cmd->add_option("--blobs", a->blobs, "Blobs as hex or length (default: length in a table, hex in csv and json)")
      ->check(CLI::IsMember({"hex", "length"}));
  cmd->add_option("--timeout", a->limits.timeout_seconds, "Stop the query after this many seconds (0: no limit)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e7));
  cmd->add_option("--max-rows", a->limits.max_rows, "Fail when the result has more rows (0: no limit)")
      ->capture_default_str();
  cmd->callback([a, &exit_code] {
    OpenOptions ro;
    ro.read_only = true;
    auto db = open_or_report(a->db, "sql", ro);
    if (!db) {
      exit_code = 1;
      return;
    }
    Result<QueryResult> r = db->query(a->sql, a->limits);
    if (!r.ok()) {
      std::cerr << "distinct sql: " << r.status().message() << "\n";
      exit_code = 1;
      return;
    }
    const bool hex = a->blobs.empty() ? a->format != "table" : a->blobs == "hex";
    auto blob_text = [hex](const std::vector<std::uint8_t>& b) {
      if (!hex) return "<blob " + std::to_string(b.size()) + " bytes>";
      static const char digits[] = "0123456789ABCDEF";
      std::string s = "X'";
      s.reserve(b.size() * 2 + 3);
      for (std::uint8_t c : b) {
        s += digits[c >> 4];
        s += digits[c & 15];
      }
      return s + "'";
    };
    Table t;
    t.columns = r->columns;
    t.numeric.assign(t.columns.size(), true);
    for (const auto& row : r->rows) {
      std::vector<std::string> cells;
      for (std::size_t c = 0; c < row.size(); ++c) {
        const QueryResult::Value& v = row[c];
        if (v.type != QueryResult::Type::integer && v.type != QueryResult::Type::real &&
            v.type != QueryResult::Type::null)
          t.numeric[c] = false;
        cells.push_back(v.type == QueryResult::Type::null ? "\x01NULL"
                        : v.type == QueryResult::Type::blob ? blob_text(v.bytes)
                                                            : v.text);
      }
      t.rows.push_back(std::move(cells));
    }
    print_table(std::cout, t, a->format);
  });
}

}  // namespace distinct::cli
