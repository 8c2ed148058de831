// Classifications: partitions of a database's meshes into (possibly hierarchical) classes.
// Reads the Princeton Shape Benchmark `.cla` format (../shared/data/psb-train/format/).
#pragma once

#include <string>
#include <vector>

#include "distinct/status.h"

namespace distinct {

struct ClassEntry {
  std::string name;                 // unique within the classification
  std::string parent;               // empty at the root ("0" in the file)
  std::vector<std::string> models;  // model identifiers as written (PSB: numeric ids)
};

struct Classification {
  std::vector<ClassEntry> classes;  // in file order; parents precede children
  // Number of model entries over all classes.
  std::size_t model_count() const;
};

// Parses `.cla` text. Errors: parse_error naming `name` and the token position.
Result<Classification> parse_cla(const std::string& text, const std::string& name);
// Parses the plain class list: one "MESH CLASS" pair per line, '#' comments, each mesh once.
// Errors: parse_error naming `name` and the line.
Result<Classification> parse_class_list(const std::string& text, const std::string& name);
// Reads and parses a `.cla` file. Errors: not_found / io_error, parse_error.
Result<Classification> read_cla(const std::string& path);

}  // namespace distinct
