// Procedural meshes built from simple parts (spheres, tori, cylinders, boxes): test inputs and
// the built-in example shapes, so that nothing needs external data.
#pragma once

#include <string>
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

}  // namespace distinct::synth
