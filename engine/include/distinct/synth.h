// Procedural meshes built from simple parts (spheres, tori, cylinders, boxes): test inputs and
// the built-in example shapes, so that nothing needs external data.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "distinct/mesh.h"
#include "distinct/status.h"

namespace distinct::synth {

Mesh sphere(double radius, int segments = 32);
// Torus in the xy-plane around the z axis.
Mesh torus(double major_radius, double minor_radius, int segments = 48, int sides = 16);
// Cylinder along z from z = 0 to z = height; caps as requested.
Mesh cylinder(double radius, double height, int segments = 48, bool bottom_cap = true, bool top_cap = true);
Mesh box(double sx, double sy, double sz);

// Rotation about an axis (radians), then translation.
Mesh rotated(Mesh m, Vec3d axis, double angle);
Mesh translated(Mesh m, Vec3d offset);
Mesh scaled(Mesh m, Vec3d factors);
// Concatenates meshes into one soup (parts may intersect).
Mesh merged(const std::vector<Mesh>& parts);

// Names accepted by example(): "sphere", "torus", "box", "cup", "mug".
std::vector<std::string> example_names();
// A named example shape. Errors: invalid_argument for an unknown name.
Result<Mesh> example(const std::string& name);

// The built-in classified database with planted distinctive parts (issue 4): classes built
// from simple parts where some differ from others by one part only: mug vs cup (the handle),
// chair vs stool (the back), hammer vs screwdriver (the head vs the shaft). Random
// proportions, vertex noise and a random pose per mesh; deterministic for a seed.
struct DemoMesh {
  std::string name;     // unique, e.g. "mug_03"
  std::string cls;      // class name
  Mesh mesh;
  std::vector<std::pair<std::string, std::size_t>> parts;  // (part name, first triangle), in order
  std::string planted;  // the part that tells this class apart, or empty
  // The part triangle t belongs to.
  const std::string& part_of(std::size_t triangle) const;
};

std::vector<DemoMesh> demo_database(std::uint64_t seed = 1, int per_class = 8);

}  // namespace distinct::synth
