#include "gmapp/robot/chain_arm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"
#include "joint_resolve.hpp"

namespace gmapp::robot {

namespace {

constexpr double kLimitTolerance = 1e-9;
using JacobianX = detail::JacobianN<Eigen::Dynamic>;

std::vector<std::string> names_of(const UrdfRobot& r) {
  std::vector<std::string> n;
  for (const UrdfJoint& j : r.joints) n.push_back(j.name);
  return n;
}

JacobianX to_eigen(const ChainJacobian<double>& j) {
  JacobianX m(6, j.cols);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < j.cols; ++c) m(r, c) = j(r, c);
  return m;
}

/// Both steps' end: q ← clamp(q + dt q̇) and the achieved body twist J_b q̇ (jb: 6 × joints).
ChainState integrate(const Chain<double>& c, const std::vector<double>& q, const Eigen::VectorXd& dq, const JacobianX& jb,
                     double dt, Twist<double>* achieved) {
  ChainState out;
  out.q.resize(static_cast<std::size_t>(c.num_joints));
  out.dq.resize(static_cast<std::size_t>(c.num_joints));
  for (int i = 0; i < c.num_joints; ++i) {
    out.dq[static_cast<std::size_t>(i)] = dq(i);
    out.q[static_cast<std::size_t>(i)] = std::clamp(q[static_cast<std::size_t>(i)] + dt * dq(i), c.lower[i], c.upper[i]);
  }
  if (achieved) {
    const detail::Vec6 t = jb * dq;
    *achieved = Twist<double>(Vec3<double>(t(0), t(1), t(2)), Vec3<double>(t(3), t(4), t(5)));
  }
  return out;
}

}  // namespace

ChainArm::ChainArm(const Chain<double>& chain, std::vector<std::string> joint_names, const Motorf& base, double damping)
    : chain_(chain), names_(std::move(joint_names)), base_(base), damping_(damping) {
  const int n = chain_.num_joints;
  if (n < 1 || n > kMaxChainJoints)
    throw Error("chain arm: the chain must have 1 to " + std::to_string(kMaxChainJoints) + " movable joints, got " +
                std::to_string(n));
  if (chain_.num_links < 2 || chain_.num_links > kMaxChainLinks)
    throw Error("chain arm: the chain must have 2 to " + std::to_string(kMaxChainLinks) + " links, got " +
                std::to_string(chain_.num_links));
  if (static_cast<int>(names_.size()) != n)
    throw Error("chain arm: " + std::to_string(names_.size()) + " joint names for " + std::to_string(n) + " joints");
  for (int i = 0; i < n; ++i) {
    const std::string at = "chain arm: joint '" + names_[static_cast<std::size_t>(i)] + "'";
    if (!(chain_.velocity[i] > 0) || !std::isfinite(chain_.velocity[i]))
      throw Error(at + " needs a finite velocity limit > 0, got " + std::to_string(chain_.velocity[i]));
    if (!(chain_.lower[i] <= chain_.upper[i]))
      throw Error(at + ": its lower limit " + std::to_string(chain_.lower[i]) + " is above its upper " +
                  std::to_string(chain_.upper[i]));
  }
  if (!(damping_ >= 0.0) || !std::isfinite(damping_)) throw Error("chain arm: damping must be finite and >= 0");
  const float b[7] = {base_.rotor.w,       base_.rotor.x,       base_.rotor.y,      base_.rotor.z,
                      base_.translation.x, base_.translation.y, base_.translation.z};
  for (float x : b)
    if (!std::isfinite(x)) throw Error("chain arm: the base pose is not finite");
}

ChainArm::ChainArm(const UrdfRobot& robot, const Motorf& base, double damping)
    : ChainArm(robot.chain, names_of(robot), base, damping) {
  std::vector<ArmSphere> s;
  for (const UrdfSphere& u : robot.spheres) s.push_back({u.link, u.centre, u.radius});
  set_spheres(std::move(s));
}

void ChainArm::set_spheres(std::vector<ArmSphere> spheres) {
  for (std::size_t i = 0; i < spheres.size(); ++i) {
    const ArmSphere& s = spheres[i];
    const std::string at = "chain arm: sphere " + std::to_string(i);
    if (s.link < 0 || s.link >= chain_.num_links)
      throw Error(at + ": link " + std::to_string(s.link) + " is not on the chain (0 to " + std::to_string(chain_.num_links - 1) +
                  ")");
    if (!(s.radius > 0) || !std::isfinite(s.radius)) throw Error(at + ": the radius must be a positive finite number");
    if (!std::isfinite(s.centre.x) || !std::isfinite(s.centre.y) || !std::isfinite(s.centre.z))
      throw Error(at + ": the centre is not finite");
  }
  spheres_ = std::move(spheres);
}

std::vector<world::Sphere> ChainArm::posed_spheres(const std::vector<double>& q) const {
  validate(q, "chain arm");
  Motord frames[kMaxChainLinks];
  link_frames(chain_, q.data(), frames);
  const Motord b = base_.cast<double>();
  std::vector<world::Sphere> out;
  out.reserve(spheres_.size());
  for (const ArmSphere& s : spheres_)
    out.push_back(world::Sphere{Vec3<float>::cast((b * frames[s.link]).act(s.centre)), static_cast<float>(s.radius)});
  return out;
}

void ChainArm::validate(const std::vector<double>& q, const char* what) const {
  const int n = chain_.num_joints;
  if (static_cast<int>(q.size()) != n)
    throw Error(std::string(what) + ": " + std::to_string(q.size()) + " joint values for " + std::to_string(n) + " joints");
  for (int i = 0; i < n; ++i) {
    const double v = q[static_cast<std::size_t>(i)];
    if (std::isfinite(v) && v >= chain_.lower[i] - kLimitTolerance && v <= chain_.upper[i] + kLimitTolerance) continue;
    const std::string& name = names_[static_cast<std::size_t>(i)];
    if (!std::isfinite(v)) throw Error(std::string(what) + ": joint '" + name + "' is not finite");
    char buf[160];
    std::snprintf(buf, sizeof buf, " = %.6g is outside its limits [%.6g, %.6g]", v, chain_.lower[i], chain_.upper[i]);
    throw Error(std::string(what) + ": joint '" + name + "'" + buf);
  }
}

Motord ChainArm::tip(const std::vector<double>& q) const {
  validate(q, "chain arm");
  Motord frames[kMaxChainLinks];
  link_frames(chain_, q.data(), frames);
  return frames[chain_.num_links - 1];
}

Motorf ChainArm::pose(const std::vector<double>& q) const { return base_ * tip(q).cast<float>(); }

ChainJacobian<double> ChainArm::body_jacobian(const std::vector<double>& q) const {
  validate(q, "chain arm");
  Motord frames[kMaxChainLinks];
  link_frames(chain_, q.data(), frames);
  const int last = chain_.num_links - 1;
  ChainJacobian<double> j = point_jacobian(chain_, frames, last, frames[last].translation);
  const Rotor<double> r_inv = frames[last].rotor.reverse();
  for (int c = 0; c < j.cols; ++c) {
    const Vec3<double> w = r_inv.rotate(Vec3<double>(j(0, c), j(1, c), j(2, c)));
    const Vec3<double> v = r_inv.rotate(Vec3<double>(j(3, c), j(4, c), j(5, c)));
    j(0, c) = w.x;
    j(1, c) = w.y;
    j(2, c) = w.z;
    j(3, c) = v.x;
    j(4, c) = v.y;
    j(5, c) = v.z;
  }
  return j;
}

void ChainArm::check_step(const std::vector<double>& q, const Twist<double>& v, double dt) const {
  validate(q, "chain arm");
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(v[i])) throw Error("chain arm: the twist is not finite (component " + std::to_string(i) + ")");
  if (!(dt > 0.0) || !std::isfinite(dt)) throw Error("chain arm: dt must be finite and > 0");
}

std::vector<double> ChainArm::resolve(const std::vector<double>& q, const Twist<double>& v, double dt) const {
  ChainState s{q, {}};
  return step(s, v, dt).dq;
}

ChainState ChainArm::step(const ChainState& s, const Twist<double>& v, double dt, Twist<double>* achieved, bool* limited) const {
  check_step(s.q, v, dt);
  const JacobianX j = to_eigen(body_jacobian(s.q));
  detail::Vec6 v6;
  for (int i = 0; i < 6; ++i) v6(i) = v[i];
  const Eigen::VectorXd dq = detail::resolve_limited<Eigen::Dynamic>(j, s.q.data(), v6, dt, damping_,
                                                                     {chain_.lower, chain_.upper, chain_.velocity}, limited);
  return integrate(chain_, s.q, dq, j, dt, achieved);
}

ChainState ChainArm::step(const ChainState& s, const Twist<double>& v, double dt, const std::vector<AvoidRow>& avoid,
                          Twist<double>* achieved, bool* limited) const {
  std::size_t active = 0;
  for (std::size_t r = 0; r < avoid.size(); ++r) {
    const AvoidRow& a = avoid[r];
    const std::string at = "chain arm: avoid[" + std::to_string(r) + "]";
    if (a.sphere < 0 || static_cast<std::size_t>(a.sphere) >= spheres_.size())
      throw Error(at + " names sphere " + std::to_string(a.sphere) + " of " + std::to_string(spheres_.size()));
    if (!std::isfinite(a.velocity.x) || !std::isfinite(a.velocity.y) || !std::isfinite(a.velocity.z))
      throw Error(at + ": the velocity is not finite");
    if (!(a.weight >= 0) || !std::isfinite(a.weight)) throw Error(at + ": the weight must be finite and >= 0");
    active += a.weight > 0;
  }
  if (active == 0) return step(s, v, dt, achieved, limited);
  check_step(s.q, v, dt);
  const int n = chain_.num_joints;
  Motord frames[kMaxChainLinks];
  link_frames(chain_, s.q.data(), frames);
  const JacobianX jb = to_eigen(body_jacobian(s.q));
  // One row a sphere: its velocity along the pushed direction, so that it stays free to slide
  // along the obstacle (three rows asking for the whole velocity would hold that still too).
  const Eigen::Index rows = 6 + static_cast<Eigen::Index>(active);
  Eigen::MatrixXd a(rows, n);
  Eigen::VectorXd b(rows), w(rows);
  a.topRows(6) = jb;
  for (int i = 0; i < 6; ++i) b(i) = v[i];
  w.head(6).setOnes();
  Eigen::Index row = 6;
  for (const AvoidRow& r : avoid) {
    if (!(r.weight > 0)) continue;
    const ArmSphere& sp = spheres_[static_cast<std::size_t>(r.sphere)];
    const Vec3<double> p = frames[sp.link].act(sp.centre);
    const ChainJacobian<double> jp = point_jacobian(chain_, frames, sp.link, p);
    const double speed = norm(r.velocity);
    const Vec3<double> dir = speed > 0 ? r.velocity * (1.0 / speed) : Vec3<double>();
    for (int c = 0; c < n; ++c) a(row, c) = dir.x * jp(3, c) + dir.y * jp(4, c) + dir.z * jp(5, c);
    b(row) = speed;
    w(row) = r.weight;
    ++row;
  }
  const Eigen::VectorXd dq =
      detail::resolve_weighted(a, b, w, s.q.data(), dt, damping_, {chain_.lower, chain_.upper, chain_.velocity}, limited);
  return integrate(chain_, s.q, dq, jb, dt, achieved);
}

}  // namespace gmapp::robot
