// The canonical text of an index's build parameters (what ann_indexes.params stores: an
// index built with other parameters is rebuilt) and its reading back.
#include <faiss/Index.h>

#include <sstream>
#include <string>

#include "distinct/ann.h"

namespace distinct {

namespace {

std::string chosen(int v) { return v > 0 ? std::to_string(v) : std::string("auto"); }

}  // namespace

std::string AnnParams::describe() const {
  if (kind == Kind::kdtree) return "kdtree trees=" + std::to_string(trees);
  if (kind == Kind::ivfpq)
    return "ivfpq lists=" + chosen(lists) + " subquantizers=" + chosen(subquantizers) + " bits=" + chosen(bits) +
           " refine=" + std::to_string(refine);
  return "kmeans branching=" + std::to_string(branching) + " iterations=" + std::to_string(iterations) + " centres=kmeans++";
}

bool AnnParams::parse(const std::string& text, AnnParams& out) {
  std::istringstream in(text);
  std::string kind;
  in >> kind;
  AnnParams p;
  p.kind = kind == "kdtree" ? Kind::kdtree : kind == "ivfpq" ? Kind::ivfpq : Kind::kmeans;
  for (std::string field; in >> field;) {
    const std::size_t eq = field.find('=');
    if (eq == std::string::npos) return false;
    const std::string name = field.substr(0, eq), value = field.substr(eq + 1);
    if (name == "centres") continue;  // kmeans++, the only one
    int v = 0;
    if (value != "auto") {
      try {
        std::size_t used = 0;
        v = std::stoi(value, &used);
        if (used != value.size()) return false;
      } catch (const std::exception&) {
        return false;
      }
    }
    int* slot = name == "branching" ? &p.branching : name == "iterations" ? &p.iterations : name == "trees" ? &p.trees
              : name == "lists" ? &p.lists : name == "subquantizers" ? &p.subquantizers : name == "bits" ? &p.bits
              : name == "refine" ? &p.refine : nullptr;
    if (slot == nullptr) return false;
    *slot = v;
  }
  if (p.describe() != text) return false;  // exactly what describe() writes
  out = p;
  return true;
}

const char* AnnIndex::faiss_version() {
  static const std::string v = std::to_string(FAISS_VERSION_MAJOR) + "." + std::to_string(FAISS_VERSION_MINOR) + "." +
                               std::to_string(FAISS_VERSION_PATCH);
  return v.c_str();
}

}  // namespace distinct
