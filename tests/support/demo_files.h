// The built-in demo meshes written as OFF files into a scratch directory, for tests that ingest
// files: each mesh as NAME.off (its path appended to `paths` when given), and the class list
// ("name class" lines, parse_class_list's input) that classifies them.
#pragma once

#include <doctest/doctest.h>

#include <string>
#include <vector>

#include "distinct/mesh.h"
#include "distinct/synth.h"
#include "scratch_dir.h"

inline std::string write_demo_files(const std::vector<distinct::synth::DemoMesh>& demo, const ScratchDir& dir,
                                    std::vector<std::string>* paths = nullptr) {
  std::string list;
  for (const distinct::synth::DemoMesh& m : demo) {
    const std::string path = dir / (m.name + ".off");
    REQUIRE(distinct::write_off(m.mesh, path).ok());
    if (paths) paths->push_back(path);
    list += m.name + " " + m.cls + "\n";
  }
  return list;
}
