// The resolution of a task-space twist into joint velocities under position and velocity limits
// (docs/robot.md, "Arm motion"): one definition for the built-in Panda (fixed 6 × 7 matrices) and
// any chain from a URDF (6 × n, Eigen::Dynamic). Internal to the library (Eigen in the interface).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Dense>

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

/// The limit rule around a least-squares solve: `solve(fixed, dq)` returns the joint velocities
/// that realise what the joints not `fixed` still can, the fixed ones moving at dq's values. A
/// joint whose step would leave its range is put exactly onto its limit and taken out of the solve,
/// and the others re-solved (at most one pass a joint); then one common factor scales q̇ so that
/// |q̇_i| <= velocity_i, which keeps the direction of the motion, and a shorter step stays inside
/// the position limits. `limited` (if not null) tells whether a limit changed the solution.
template <int N, class Solve>
JointsN<N> apply_limits(int n, const double* q, double dt, const JointLimits& lim, bool* limited, const Solve& solve) {
  bool fixed[kMaxChainJoints] = {};
  JointsN<N> dq = JointsN<N>::Zero(n);
  for (int pass = 0; pass <= n; ++pass) {
    const JointsN<N> sol = solve(fixed, dq);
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

/// Joint velocities that realise v (in the frame of the Jacobian j) at q as well as the limits
/// allow over a step of dt: the damped pseudo-inverse under apply_limits' rule. Inputs are
/// validated by the caller; at most kMaxChainJoints columns.
template <int N>
JointsN<N> resolve_limited(const JacobianN<N>& j, const double* q, const Vec6& v6, double dt, double damping,
                           const JointLimits& lim, bool* limited = nullptr) {
  const int n = static_cast<int>(j.cols());
  return apply_limits<N>(n, q, dt, lim, limited, [&](const bool* fixed, const JointsN<N>& dq) {
    JacobianN<N> jm = j;
    Vec6 rest = v6;
    for (int i = 0; i < n; ++i) {
      if (!fixed[i]) continue;
      rest -= j.col(i) * dq(i);
      jm.col(i).setZero();
    }
    return JointsN<N>(dls<N>(jm, rest, damping));
  });
}

/// The same rule for a weighted least-squares task over many points: rows r of a (their weights
/// w_r >= 0) ask for velocities b_r; q̇ = (aᵀWa + λ²I)⁻¹ aᵀW b, the normal equations (n × n,
/// whatever the number of rows). With the tool's six rows at weight 1 alone it is the damped
/// pseudo-inverse above (the same solution; resolve_limited computes it in the 6 × 6 form).
inline Eigen::VectorXd resolve_weighted(const Eigen::MatrixXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& w,
                                        const double* q, double dt, double damping, const JointLimits& lim,
                                        bool* limited = nullptr) {
  const int n = static_cast<int>(a.cols());
  return apply_limits<Eigen::Dynamic>(n, q, dt, lim, limited, [&](const bool* fixed, const Eigen::VectorXd& dq) {
    Eigen::MatrixXd am = a;
    Eigen::VectorXd rest = b;
    for (int i = 0; i < n; ++i) {
      if (!fixed[i]) continue;
      rest -= a.col(i) * dq(i);
      am.col(i).setZero();
    }
    Eigen::MatrixXd m = am.transpose() * w.asDiagonal() * am;
    m.diagonal().array() += damping * damping;
    return Eigen::VectorXd(m.ldlt().solve(am.transpose() * (w.asDiagonal() * rest)));
  });
}

}  // namespace gmapp::robot::detail
