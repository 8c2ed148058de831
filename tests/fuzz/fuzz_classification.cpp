// libFuzzer target: the classification parsers on untrusted text: Princeton .cla
// (DISTINCT_FUZZ_CLA=1) or the plain "MESH CLASS" list (0). A parsed classification must be
// self-consistent: every parent named is a class defined before it.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <set>
#include <string>

#include "distinct/classification.h"

#ifndef DISTINCT_FUZZ_CLA
#define DISTINCT_FUZZ_CLA 1
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace distinct;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Result<Classification> c = DISTINCT_FUZZ_CLA ? parse_cla(text, "fuzz.cla") : parse_class_list(text, "fuzz.txt");
  if (!c.ok()) return 0;
  std::set<std::string> defined;
  for (const ClassEntry& e : c->classes) {
    if (!e.parent.empty() && !defined.count(e.parent)) std::abort();  // parser accepted an undefined parent
    defined.insert(e.name);
  }
  return 0;
}
