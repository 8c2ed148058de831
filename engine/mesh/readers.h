// The per-format readers behind read_mesh()/parse_mesh(). Each throws Failure on bad input.
#pragma once

#include <string>
#include <string_view>

#include "distinct/mesh.h"

namespace distinct::detail {

bool looks_like_off(std::string_view bytes);
bool looks_like_ply(std::string_view bytes);
bool looks_like_obj(std::string_view bytes);

Mesh read_off(std::string_view bytes, const std::string& name, const ReadLimits& limits, LoadReport& report);
Mesh read_ply(std::string_view bytes, const std::string& name, const ReadLimits& limits, LoadReport& report);
Mesh read_obj(std::string_view bytes, const std::string& name, const ReadLimits& limits, LoadReport& report);

}  // namespace distinct::detail
