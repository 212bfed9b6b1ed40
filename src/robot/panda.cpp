#include "gmapp/robot/panda.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "gmapp/core/error.hpp"
#include "joint_resolve.hpp"

namespace gmapp::robot {

namespace {

using M = PandaModel;
using V3d = Vec3<double>;
using Mat67 = Eigen::Matrix<double, 6, kPandaJoints>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Vec7 = Eigen::Matrix<double, kPandaJoints, 1>;

constexpr double kLimitTolerance = 1e-9;

/// -1 when q is finite and within the limits, else the first bad joint (and whether it is finite).
int bad_joint(const JointVector& q, bool& finite) {
  for (int i = 0; i < kPandaJoints; ++i) {
    finite = std::isfinite(q[i]);
    if (!finite || q[i] < M::q_min[i] - kLimitTolerance || q[i] > M::q_max[i] + kLimitTolerance) return i;
  }
  return -1;
}

Rotor<double> rot_x(double a) { return Rotor<double>(std::cos(0.5 * a), std::sin(0.5 * a), 0.0, 0.0); }
Rotor<double> rot_z(double a) { return Rotor<double>(std::cos(0.5 * a), 0.0, 0.0, std::sin(0.5 * a)); }

/// T = RotX(α) · TransX(a) · RotZ(θ) · TransZ(d) as a motor.
Motord dh(double a, double d, double alpha, double theta) {
  const Rotor<double> rx = rot_x(alpha);
  const Rotor<double> r = rx * rot_z(theta);
  // TransX(a) is applied after RotX(α) (it moves along the rotated x, which RotX leaves fixed);
  // TransZ(d) moves along the final z.
  const V3d t = V3d(a, 0.0, 0.0) + r.rotate(V3d(0.0, 0.0, d));
  return Motord(r, t);
}

/// Frames without validation (the callers validate once).
std::array<Motord, 9> frames_unchecked(const JointVector& q) {
  std::array<Motord, 9> f;
  f[0] = Motord();
  for (int i = 0; i < 8; ++i) {
    const double theta = i < kPandaJoints ? q[i] : 0.0;
    f[i + 1] = f[i] * dh(M::a[i], M::d[i], M::alpha[i], theta);
    f[i + 1].rotor = f[i + 1].rotor.normalized();
  }
  return f;
}

Motord flange_to_tcp() { return Motord(rot_z(M::tcp_yaw), V3d(0.0, 0.0, M::tcp_offset)); }
Motord flange_to_hand() { return Motord(rot_z(M::tcp_yaw), V3d()); }

Jacobian jacobian_from(const std::array<Motord, 9>& f, bool body) {
  const Motord tcp = f[8] * flange_to_tcp();
  const V3d p = tcp.translation;
  const Rotor<double> r_inv = tcp.rotor.reverse();
  Jacobian j;
  for (int i = 0; i < kPandaJoints; ++i) {
    const Motord& fi = f[i + 1];  // joint i+1 turns about the z axis of frame i+1
    V3d z = fi.rotate(V3d(0.0, 0.0, 1.0));
    V3d v = cross(z, p - fi.translation);
    if (body) {
      z = r_inv.rotate(z);
      v = r_inv.rotate(v);
    }
    j(0, i) = z.x;
    j(1, i) = z.y;
    j(2, i) = z.z;
    j(3, i) = v.x;
    j(4, i) = v.y;
    j(5, i) = v.z;
  }
  return j;
}

Mat67 to_eigen(const Jacobian& j) {
  Mat67 m;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < kPandaJoints; ++c) m(r, c) = j(r, c);
  return m;
}
Vec6 to_eigen(const Twist<double>& v) {
  Vec6 e;
  for (int i = 0; i < 6; ++i) e(i) = v[i];
  return e;
}

Vec7 dls(const Mat67& j, const Vec6& v, double lambda) { return detail::dls<kPandaJoints>(j, v, lambda); }

void check_twist(const Twist<double>& v, const char* who) {
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(v[i])) throw Error(std::string(who) + ": the twist is not finite (component " + std::to_string(i) + ")");
}

}  // namespace

void validate_joints(const JointVector& q, const char* what) {
  bool finite = true;
  const int i = bad_joint(q, finite);
  if (i < 0) return;
  // The message is built only on failure (validation runs every arm step).
  char buf[128];
  if (!finite) {
    std::snprintf(buf, sizeof buf, ": joint %d (q%d) is not finite", i + 1, i + 1);
  } else {
    std::snprintf(buf, sizeof buf, ": joint %d (q%d) = %.6g rad is outside the Panda's limits [%.4f, %.4f]", i + 1, i + 1, q[i],
                  M::q_min[i], M::q_max[i]);
  }
  throw Error(std::string(what) + buf);
}

void check_finite(const JointVector& q, const char* what) {
  for (int i = 0; i < kPandaJoints; ++i) {
    if (std::isfinite(q[i])) continue;
    char buf[64];
    std::snprintf(buf, sizeof buf, ": joint %d (q%d) is not finite", i + 1, i + 1);
    throw Error(std::string(what) + buf);
  }
}

std::array<Motord, 9> panda_link_frames(const JointVector& q) {
  check_finite(q, "panda_link_frames");
  return frames_unchecked(q);
}

Motord panda_tcp(const JointVector& q) {
  check_finite(q, "panda_fk");
  return frames_unchecked(q)[8] * flange_to_tcp();
}

Motorf panda_fk(const JointVector& q) { return panda_tcp(q).cast<float>(); }

Jacobian geometric_jacobian(const JointVector& q) {
  check_finite(q, "geometric_jacobian");
  return jacobian_from(frames_unchecked(q), false);
}

Jacobian body_jacobian(const JointVector& q) {
  check_finite(q, "body_jacobian");
  return jacobian_from(frames_unchecked(q), true);
}

Twist<double> twist_from(const Jacobian& j, const JointVector& dq) {
  double out[6] = {0, 0, 0, 0, 0, 0};
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < kPandaJoints; ++c) out[r] += j(r, c) * dq[c];
  return Twist<double>(V3d(out[0], out[1], out[2]), V3d(out[3], out[4], out[5]));
}

JointVector damped_pseudo_inverse(const Jacobian& j, const Twist<double>& v, double lambda) {
  if (!(lambda >= 0.0) || !std::isfinite(lambda)) throw Error("damped_pseudo_inverse: lambda must be finite and >= 0");
  check_twist(v, "damped_pseudo_inverse");
  const Vec7 dq = dls(to_eigen(j), to_eigen(v), lambda);
  JointVector out;
  for (int i = 0; i < kPandaJoints; ++i) out[i] = dq(i);
  return out;
}

namespace {

/// PandaArm::resolve on a body Jacobian already computed (inputs validated by the caller).
Vec7 resolve_with(const Mat67& j, const JointVector& q, const Vec6& v6, double dt, double damping, bool* limited = nullptr) {
  return detail::resolve_limited<kPandaJoints>(j, q.data(), v6, dt, damping, {M::q_min, M::q_max, M::dq_max}, limited);
}

void check_step(const PandaArm& arm, const JointVector& q, const Twist<double>& v, double dt) {
  validate_joints(q, "panda arm");
  check_twist(v, "panda arm");
  if (!(dt > 0.0) || !std::isfinite(dt)) throw Error("panda arm: dt must be finite and > 0");
  if (!(arm.damping >= 0.0) || !std::isfinite(arm.damping)) throw Error("panda arm: damping must be finite and >= 0");
}

}  // namespace

JointVector PandaArm::resolve(const JointVector& q, const Twist<double>& v, double dt) const {
  check_step(*this, q, v, dt);
  const Vec7 dq = resolve_with(to_eigen(jacobian_from(frames_unchecked(q), true)), q, to_eigen(v), dt, damping);
  JointVector out;
  for (int i = 0; i < kPandaJoints; ++i) out[i] = dq(i);
  return out;
}

PandaState PandaArm::step(const PandaState& s, const Twist<double>& v, double dt, Twist<double>* achieved, bool* limited) const {
  check_step(*this, s.q, v, dt);
  const Mat67 j = to_eigen(jacobian_from(frames_unchecked(s.q), true));
  const Vec7 dq = resolve_with(j, s.q, to_eigen(v), dt, damping, limited);
  PandaState n;
  for (int i = 0; i < kPandaJoints; ++i) {
    n.dq[i] = dq(i);
    n.q[i] = std::clamp(s.q[i] + dt * dq(i), M::q_min[i], M::q_max[i]);
  }
  if (achieved) {
    const Vec6 t = j * dq;
    *achieved = Twist<double>(V3d(t(0), t(1), t(2)), V3d(t(3), t(4), t(5)));
  }
  return n;
}

Motorf PandaArm::pose(const JointVector& q) const { return base * panda_fk(q); }

const std::vector<LinkSphere>& panda_collision_spheres() {
  // Approximate, own fit (not copied from any model): centres in the link frames of
  // panda_link_frames (9 = the hand frame), radii in metres. Link frames at q = 0: frames 1, 3, 5
  // have z up; the upper arm runs along −y of frame 2, the forearm along −z of frame 5 (and +y of
  // frame 4 from x = −0.0825), link 7 along +z of frame 7 to the flange at 0.107; the hand's
  // fingers open along its y axis.
  static const std::vector<LinkSphere> s = {
      {0, {0.0f, 0.0f, 0.07f}, 0.075f},    {0, {-0.08f, 0.0f, 0.07f}, 0.065f},  // base
      {1, {0.0f, 0.0f, -0.19f}, 0.07f},    {1, {0.0f, 0.0f, -0.11f}, 0.07f},  // column
      {1, {0.0f, -0.07f, 0.0f}, 0.065f},   {1, {0.0f, -0.02f, 0.0f}, 0.065f},  // joint-2 housing
      {2, {0.0f, 0.0f, 0.04f}, 0.065f},    {2, {0.0f, -0.09f, 0.0f}, 0.065f},  // upper arm
      {2, {0.0f, -0.17f, 0.0f}, 0.065f},   {3, {0.0f, 0.0f, -0.10f}, 0.06f},
      {3, {0.0f, 0.0f, -0.03f}, 0.06f},  // upper arm, elbow
      {3, {0.08f, 0.05f, 0.0f}, 0.055f},   {3, {0.08f, 0.0f, 0.0f}, 0.055f},
      {4, {0.0f, 0.0f, 0.0f}, 0.06f},      {4, {-0.06f, 0.03f, 0.0f}, 0.055f},  // elbow
      {4, {-0.08f, 0.10f, 0.0f}, 0.055f},  {5, {0.0f, 0.0f, -0.27f}, 0.06f},
      {5, {0.0f, 0.0f, -0.20f}, 0.055f},  // forearm
      {5, {0.0f, 0.03f, -0.13f}, 0.05f},   {5, {0.0f, 0.02f, -0.06f}, 0.05f},
      {6, {0.0f, 0.0f, 0.0f}, 0.06f},      {6, {0.07f, 0.0f, 0.0f}, 0.05f},  // wrist
      {7, {0.0f, 0.0f, 0.06f}, 0.05f},     {7, {0.04f, 0.04f, 0.08f}, 0.03f},  // link 7, flange
      {9, {0.0f, -0.07f, 0.035f}, 0.035f}, {9, {0.0f, -0.025f, 0.035f}, 0.035f},  // hand
      {9, {0.0f, 0.025f, 0.035f}, 0.035f}, {9, {0.0f, 0.07f, 0.035f}, 0.035f},
      {9, {0.0f, -0.04f, 0.08f}, 0.018f},  {9, {0.0f, 0.04f, 0.08f}, 0.018f},  // fingers
      {9, {0.0f, -0.04f, 0.105f}, 0.015f}, {9, {0.0f, 0.04f, 0.105f}, 0.015f},
  };
  return s;
}

std::vector<world::Sphere> posed_spheres(const JointVector& q, const Motorf& base) {
  check_finite(q, "posed_spheres");
  const std::array<Motord, 9> f = frames_unchecked(q);
  const Motord b = base.cast<double>();
  std::array<Motord, 10> w;
  for (int i = 0; i < 9; ++i) w[i] = b * f[i];
  w[9] = b * f[8] * flange_to_hand();
  std::vector<world::Sphere> out;
  out.reserve(panda_collision_spheres().size());
  for (const LinkSphere& s : panda_collision_spheres())
    out.push_back(world::Sphere{Vec3<float>::cast(w[s.link].act(Vec3<double>::cast(s.centre))), s.radius});
  return out;
}

}  // namespace gmapp::robot
