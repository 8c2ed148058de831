// Output helpers shared by the subcommands: tables as aligned text, CSV or JSON; progress
// lines on a terminal (and nothing when stderr is piped); opening a database with a message.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "distinct/store.h"

namespace distinct::cli {

struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  std::vector<bool> numeric;  // per column: print unquoted in JSON, right-aligned in text
};

std::string json_string(const std::string& s);
// format: "table" (aligned, for people), "csv" or "json" (array of objects).
void print_table(std::ostream& out, const Table& t, const std::string& format);

// Opens a database or prints why not; exit code 1 on failure.
std::unique_ptr<Database> open_or_report(const std::string& path, const char* command, const OpenOptions& options = {});

// A one-line progress indicator on stderr when it is a terminal.
class Progress {
 public:
  Progress() : tty_(isatty(STDERR_FILENO) != 0) {}
  void update(std::size_t done, std::size_t total, const std::string& item) {
    if (!tty_) return;
    std::fprintf(stderr, "\r\033[K[%zu/%zu] %s", done, total, item.c_str());
    std::fflush(stderr);
    shown_ = true;
  }
  // Clears the progress line; call before printing results.
  void finish() {
    if (shown_) std::fprintf(stderr, "\r\033[K");
    shown_ = false;
  }
  ~Progress() { finish(); }

 private:
  bool tty_;
  bool shown_ = false;
};

}  // namespace distinct::cli
