// gmapp/robot/chain.hpp — a serial kinematic chain as plain data, its forward kinematics and the
// geometric Jacobian of any point on any of its links (docs/robot.md, "Robots from URDF").
//
// The chain is fixed-size (no pointers, no allocation, no virtuals), so a Chain<float> can be
// copied to the GPU as it is and the functions below run inside a kernel: they are GMAPP_HD
// templates over float and double. robot::load_urdf (urdf.hpp) builds a Chain<double> from a URDF.
//
// Links are numbered along the chain: 0 is the base, link i (i >= 1) hangs from link i−1 by joint i.
// Joint i's frame at q = 0 is origin[i] in link i−1's frame (the URDF <origin>); the joint moves
// link i relative to that frame by a rotation about axis[i] (revolute, continuous) or a translation
// along it (prismatic); a fixed joint does not move. Link i's frame is the moved joint frame, as in
// URDF. Movable joints are numbered 0..num_joints−1 in chain order; q holds one value each
// (radians or metres). All poses are in the base frame.
#pragma once

#include "gmapp/core/config.hpp"
#include "gmapp/core/vec3.hpp"
#include "gmapp/math/motor.hpp"

namespace gmapp::robot {

/// At most this many movable joints (q's length) and links (base included) on a chain.
constexpr int kMaxChainJoints = 16;
constexpr int kMaxChainLinks = 40;

/// The joint types a chain may hold (URDF's names; floating and planar joints are not chains').
enum class JointType : int { fixed = 0, revolute = 1, continuous = 2, prismatic = 3 };

template <class T>
struct Chain {
  int num_links = 1;  ///< links on the chain, base included (>= 1)
  int num_joints = 0;  ///< movable joints (<= kMaxChainJoints)
  /// Per link i >= 1 (index 0 unused): joint i's frame at q = 0 in link i−1's frame, its unit
  /// axis in that frame, its type, and its index into q (−1 for a fixed joint).
  Motor<T> origin[kMaxChainLinks];
  Vec3<T> axis[kMaxChainLinks];
  JointType type[kMaxChainLinks] = {};
  int joint[kMaxChainLinks] = {};
  /// Per movable joint: position limits (±infinity for a continuous joint) and velocity limit.
  T lower[kMaxChainJoints] = {};
  T upper[kMaxChainJoints] = {};
  T velocity[kMaxChainJoints] = {};
  /// The link each movable joint moves (its child link on the chain).
  int link_of_joint[kMaxChainJoints] = {};

  template <class U>
  GMAPP_HD Chain<U> cast() const {
    Chain<U> c;
    c.num_links = num_links;
    c.num_joints = num_joints;
    for (int i = 0; i < kMaxChainLinks; ++i) {
      c.origin[i] = origin[i].template cast<U>();
      c.axis[i] = Vec3<U>(U(axis[i].x), U(axis[i].y), U(axis[i].z));
      c.type[i] = type[i];
      c.joint[i] = joint[i];
    }
    for (int j = 0; j < kMaxChainJoints; ++j) {
      c.lower[j] = U(lower[j]);
      c.upper[j] = U(upper[j]);
      c.velocity[j] = U(velocity[j]);
      c.link_of_joint[j] = link_of_joint[j];
    }
    return c;
  }
};

/// The motion of link i relative to joint i's frame at position v.
template <class T>
GMAPP_HD inline Motor<T> joint_motion(JointType type, const Vec3<T>& axis, T v) {
  if (type == JointType::prismatic) return Motor<T>::from_translation(axis * v);
  if (type == JointType::fixed) return Motor<T>();
  const T h = v / T(2);
  const T s = math::sin(h);
  return Motor<T>(Rotor<T>(math::cos(h), axis.x * s, axis.y * s, axis.z * s), Vec3<T>());
}

/// Every link's frame in the base frame at q (q[0..num_joints)): frames[0] is the identity,
/// frames[i] = frames[i−1] · origin[i] · joint_motion(i). `frames` holds num_links motors.
template <class T>
GMAPP_HD inline void link_frames(const Chain<T>& c, const T* q, Motor<T>* frames) {
  frames[0] = Motor<T>();
  for (int i = 1; i < c.num_links; ++i) {
    const T v = c.joint[i] >= 0 ? q[c.joint[i]] : T(0);
    frames[i] = frames[i - 1] * c.origin[i] * joint_motion(c.type[i], c.axis[i], v);
  }
}

/// A 6 × num_joints Jacobian, rows [ωx, ωy, ωz, vx, vy, vz] (gmapp's Twist ordering).
template <class T>
struct ChainJacobian {
  int cols = 0;
  T m[6][kMaxChainJoints] = {};
  GMAPP_HD T& operator()(int r, int c) { return m[r][c]; }
  GMAPP_HD T operator()(int r, int c) const { return m[r][c]; }
};

/// The geometric Jacobian, in the base frame, of the point p (base coordinates) rigidly attached
/// to link `link`, at the configuration whose link frames are `frames` (link_frames): column j is
/// [a; a × (p − o)] for a revolute or continuous joint with axis a through o (the joint's child
/// frame's origin), [0; a] for a prismatic one, and zero for a joint that does not move `link`.
template <class T>
GMAPP_HD inline ChainJacobian<T> point_jacobian(const Chain<T>& c, const Motor<T>* frames, int link, const Vec3<T>& p) {
  ChainJacobian<T> jac;
  jac.cols = c.num_joints;
  for (int i = 1; i <= link && i < c.num_links; ++i) {
    const int j = c.joint[i];
    if (j < 0) continue;
    const Vec3<T> a = frames[i].rotate(c.axis[i]);
    if (c.type[i] == JointType::prismatic) {
      jac(3, j) = a.x;
      jac(4, j) = a.y;
      jac(5, j) = a.z;
    } else {
      const Vec3<T> v = cross(a, p - frames[i].translation);
      jac(0, j) = a.x;
      jac(1, j) = a.y;
      jac(2, j) = a.z;
      jac(3, j) = v.x;
      jac(4, j) = v.y;
      jac(5, j) = v.z;
    }
  }
  return jac;
}

}  // namespace gmapp::robot
