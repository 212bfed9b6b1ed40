// gmapp/math/twist.hpp — tangent vectors of Spin(3)⋉R³: Twist (velocity) and Wrench (force).
//
// Ordering follows the paper's implementation (gafro): angular part first, then linear part.
// gmapp stores the angular part as an axis-angle rate vector ω = (ωx, ωy, ωz); gafro's bivector
// generator [e12, e13, e23] equals (ωz, −ωy, ωx). See docs/math.md.
#pragma once

#include "gmapp/core/config.hpp"
#include "gmapp/core/vec3.hpp"

namespace gmapp {

template <class T>
struct Twist {
  Vec3<T> angular;  ///< ω, rad/s (or rad for a generator)
  Vec3<T> linear;  ///< v, m/s (or m)

  GMAPP_HD Twist() = default;
  GMAPP_HD Twist(const Vec3<T>& w, const Vec3<T>& v) : angular(w), linear(v) {}
  GMAPP_HD Twist operator+(const Twist& o) const { return {angular + o.angular, linear + o.linear}; }
  GMAPP_HD Twist operator-(const Twist& o) const { return {angular - o.angular, linear - o.linear}; }
  GMAPP_HD Twist operator*(const T& s) const { return {angular * s, linear * s}; }
  /// Element i of the 6-vector [ωx, ωy, ωz, vx, vy, vz].
  GMAPP_HD T operator[](int i) const {
    const Vec3<T>& h = i < 3 ? angular : linear;
    const int j = i % 3;
    return j == 0 ? h.x : (j == 1 ? h.y : h.z);
  }
};

template <class T>
struct Wrench {
  Vec3<T> torque;  ///< N·m
  Vec3<T> force;  ///< N

  GMAPP_HD Wrench() = default;
  GMAPP_HD Wrench(const Vec3<T>& m, const Vec3<T>& f) : torque(m), force(f) {}
  GMAPP_HD Wrench operator+(const Wrench& o) const { return {torque + o.torque, force + o.force}; }
  GMAPP_HD Wrench operator*(const T& s) const { return {torque * s, force * s}; }
};

}  // namespace gmapp
