// gmapp/world/primitives.hpp — scene primitives and their sampling to spheres.
//
// A primitive is sampled onto the lattice of spacing 2·r_O anchored at the primitive's own centre:
// every lattice point inside the (solid) primitive becomes a sphere of radius r_O. A primitive
// thinner than the lattice still gets one layer through its centre, so nothing is lost.
#pragma once

#include "gmapp/math/motor.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::world {

struct Box {
  Motorf pose;  ///< centre and orientation in the world frame
  Vec3<float> size;  ///< full edge lengths along the box axes, m
};
struct Sphere {
  Vec3<float> centre;
  float radius = 0.0f;  ///< m
};
struct Cylinder {
  Motorf pose;  ///< centre and orientation; the axis is the local z axis
  float radius = 0.0f;  ///< m
  float height = 0.0f;  ///< full length along the axis, m
};

/// Sphere centres of a solid primitive on the 2·r_O lattice. Throws gmapp::Error on a
/// non-positive or non-finite size or r_O.
SphereWorld sample(const Box& b, float r_o);
SphereWorld sample(const Sphere& s, float r_o);
SphereWorld sample(const Cylinder& c, float r_o);

}  // namespace gmapp::world
