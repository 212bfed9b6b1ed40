// Private: FCL collision check and the obstacle pose at time t (shared with scene.cpp).
#pragma once

#include "gmapp/eval/scene.hpp"

namespace gmapp::eval::detail {

/// The pose of an obstacle at time t: turned by its angular velocity about its centre, moved by its
/// linear velocity.
inline Motorf posed(const Motorf& m0, const Motion& mo, float t) {
  const Rotor<float> r = Rotor<float>::from_rotation_vector(mo.angular * t) * m0.rotor;
  return Motorf(r.normalized(), m0.translation + mo.linear * t);
}

/// Whether an agent sphere of radius r_a at p touches the true geometry at time t (FCL).
bool fcl_collides(const Scene& s, float t, const Vec3<float>& p, float r_a);

}  // namespace gmapp::eval::detail
