// The learned projection a descriptor parameter set names: HarmonicShapeDescriptor::info()
// (hsd.cpp) writes its id into the canonical parameters as "projection":"<sha256>", the store
// rebuilds the map from it (store/corpus.cpp) and `eval` notes it (cli/retrieve.cpp).
#pragma once

#include <optional>
#include <string>

namespace distinct::detail {

inline constexpr const char* kProjectionKey = "\"projection\":\"";

// The parameters' projection id; nullopt when they name none, "" when the id is not closed
// (an id is never empty).
inline std::optional<std::string> named_projection(const std::string& parameters) {
  const std::string key = kProjectionKey;
  const std::size_t at = parameters.find(key);
  if (at == std::string::npos) return std::nullopt;
  const std::size_t end = parameters.find('"', at + key.size());
  if (end == std::string::npos) return std::string();
  return parameters.substr(at + key.size(), end - at - key.size());
}

}  // namespace distinct::detail
