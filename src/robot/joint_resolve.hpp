// The resolution of a task-space twist into joint velocities under position and velocity limits
// (docs/robot.md, "Arm motion"): one definition for the built-in Panda (fixed 6 × 7 matrices) and
// any chain from a URDF (6 × n, Eigen::Dynamic). Internal to the library (Eigen in the interface).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "gmapp/robot/chain.hpp"

namespace gmapp::robot::detail {

template <int N>
using JacobianN = Eigen::Matrix<double, 6, N>;
template <int N>
using JointsN = Eigen::Matrix<double, N, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Damped least squares q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ v.
template <int N>
JointsN<N> dls(const JacobianN<N>& j, const Vec6& v, double lambda) {
  Eigen::Matrix<double, 6, 6> a = j * j.transpose();
  a.diagonal().array() += lambda * lambda;
  return j.transpose() * a.ldlt().solve(v);
}

/// Per joint: position limits (±infinity for a continuous joint) and velocity limit (> 0).
struct JointLimits {
  const double* lower;
  const double* upper;
  const double* velocity;
};

/// Joint velocities that realise v (in the frame of the Jacobian j) at q as well as the limits
/// allow over a step of dt: the damped pseudo-inverse; a joint whose step would leave its range is
/// put exactly onto its limit and taken out of the solve, and the others realise what remains of
/// v (at most one pass a joint); then one common factor scales q̇ so that |q̇_i| <= velocity_i,
/// which keeps the direction of the motion, and a shorter step stays inside the position limits.
/// `limited` (if not null) tells whether a position or velocity limit changed the solution.
/// Inputs are validated by the caller; at most kMaxChainJoints columns.
template <int N>
JointsN<N> resolve_limited(const JacobianN<N>& j, const double* q, const Vec6& v6, double dt, double damping,
                           const JointLimits& lim, bool* limited = nullptr) {
  const int n = static_cast<int>(j.cols());
  bool fixed[kMaxChainJoints] = {};
  JointsN<N> dq = JointsN<N>::Zero(n);
  for (int pass = 0; pass <= n; ++pass) {
    JacobianN<N> jm = j;
    Vec6 rest = v6;
    for (int i = 0; i < n; ++i) {
      if (!fixed[i]) continue;
      rest -= j.col(i) * dq(i);
      jm.col(i).setZero();
    }
    const JointsN<N> sol = dls<N>(jm, rest, damping);
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      if (fixed[i]) continue;
      dq(i) = sol(i);
      const double next = q[i] + dt * dq(i);
      if (next > lim.upper[i]) {
        dq(i) = (lim.upper[i] - q[i]) / dt;
        fixed[i] = changed = true;
      } else if (next < lim.lower[i]) {
        dq(i) = (lim.lower[i] - q[i]) / dt;
        fixed[i] = changed = true;
      }
    }
    if (!changed) break;
  }
  double scale = 1.0;
  for (int i = 0; i < n; ++i) scale = std::max(scale, std::fabs(dq(i)) / lim.velocity[i]);
  if (limited) {
    *limited = scale > 1.0;
    for (int i = 0; i < n; ++i) *limited = *limited || fixed[i];
  }
  return dq / scale;
}

}  // namespace gmapp::robot::detail
