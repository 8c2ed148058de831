// Princeton Shape Benchmark classification files (Shilane et al. 2004; format notes in
// ../shared/data/psb-train/format/classification_format.html):
//   PSB <version> / <numClasses> <numModels> / then per class "<name> <parent|0> <count>"
//   followed by <count> model ids. Whitespace-separated tokens, no comments.
// Also the plain class list: one "MESH CLASS" pair per line, '#' comments.
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "distinct/classification.h"
#include "util/text.h"
#include "util/failure.h"

namespace distinct {

std::size_t Classification::model_count() const {
  std::size_t n = 0;
  for (const ClassEntry& c : classes) n += c.models.size();
  return n;
}

Result<Classification> parse_cla(const std::string& text, const std::string& name) {
  return detail::guarded([&]() -> Result<Classification> {
    // Newlines are plain whitespace in this format; the token scanner treats them as separators
    // only within a line, so flatten first.
    std::string flat = text;
    for (char& c : flat)
      if (c == '\n') c = ' ';
    std::string_view rest = flat, token;
    std::size_t index = 0;  // tokens read so far, for error messages
    auto next = [&](const char* what) {
      if (!detail::next_token(rest, token))
        detail::fail(ErrorCode::parse_error, name + ": file ends where " + what + " was expected");
      ++index;
      return token;
    };
    auto count = [&](const char* what) {
      std::string_view t = next(what);
      std::uint64_t v;
      if (!detail::parse_u64(t, v))
        detail::fail(ErrorCode::parse_error, name + ": token " + std::to_string(index) + ": " + what + " " +
                                                 detail::quoted(t) + " is not a non-negative integer");
      return v;
    };
    if (next("'PSB'") != "PSB") detail::fail(ErrorCode::parse_error, name + ": does not start with 'PSB'");
    const std::uint64_t version = count("version");
    if (version != 1) detail::fail(ErrorCode::not_supported, name + ": .cla version " + std::to_string(version));
    const std::uint64_t num_classes = count("class count");
    const std::uint64_t num_models = count("model count");
    if (num_classes > flat.size() || num_models > flat.size())
      detail::fail(ErrorCode::parse_error, name + ": header counts exceed what the file can hold");
    Classification cla;
    std::set<std::string, std::less<>> names;
    for (std::uint64_t c = 0; c < num_classes; ++c) {
      ClassEntry e;
      e.name = next("class name");
      std::string parent(next("parent class"));
      if (parent != "0") {
        if (!names.count(parent))
          detail::fail(ErrorCode::parse_error, name + ": class " + e.name + " names parent " + parent +
                                                   " before it is defined");
        e.parent = parent;
      }
      if (!names.insert(e.name).second) detail::fail(ErrorCode::parse_error, name + ": class " + e.name + " defined twice");
      const std::uint64_t n = count("class size");
      if (n > flat.size()) detail::fail(ErrorCode::parse_error, name + ": class " + e.name + " claims too many models");
      for (std::uint64_t k = 0; k < n; ++k) e.models.emplace_back(next("model id"));
      cla.classes.push_back(std::move(e));
    }
    if (cla.model_count() != num_models)
      detail::fail(ErrorCode::parse_error, name + ": header says " + std::to_string(num_models) + " models, classes list " +
                                               std::to_string(cla.model_count()));
    return cla;
  });
}

Result<Classification> parse_class_list(const std::string& text, const std::string& name) {
  return detail::guarded([&]() -> Result<Classification> {
    Classification c;
    std::map<std::string, std::size_t> index;
    std::set<std::string> seen;
    detail::LineReader lines(text);
    std::string_view line, mesh, cls, extra;
    while (lines.next(line)) {
      line = detail::strip_comment(line);
      if (!detail::next_token(line, mesh)) continue;
      if (!detail::next_token(line, cls) || detail::next_token(line, extra))
        return Status(ErrorCode::parse_error,
                      name + ": line " + std::to_string(lines.line_number()) + ": expected 'MESH CLASS'");
      if (!seen.insert(std::string(mesh)).second)
        return Status(ErrorCode::parse_error, name + ": line " + std::to_string(lines.line_number()) + ": mesh " +
                                                  std::string(mesh) + " listed twice");
      auto [it, added] = index.emplace(std::string(cls), c.classes.size());
      if (added) c.classes.push_back({std::string(cls), "", {}});
      c.classes[it->second].models.emplace_back(mesh);
    }
    if (c.classes.empty()) return Status(ErrorCode::parse_error, name + ": no 'MESH CLASS' lines");
    return c;
  });
}

Result<Classification> read_cla(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(ErrorCode::not_found, path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_cla(ss.str(), path);
}

}  // namespace distinct
