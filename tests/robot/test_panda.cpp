// The Franka Emika Panda model: FK against hand-computed configurations, the Jacobian against finite
// differences of FK, the damped pseudo-inverse, joint limits, bad input, collision spheres.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/robot/panda.hpp"

namespace gmapp::robot {
namespace {

using V3d = Vec3<double>;
constexpr double kPi = 3.14159265358979323846;

void expect_near(const V3d& a, const V3d& b, double tol, const std::string& what) {
  EXPECT_NEAR(a.x, b.x, tol) << what;
  EXPECT_NEAR(a.y, b.y, tol) << what;
  EXPECT_NEAR(a.z, b.z, tol) << what;
}
V3d axis(const Motord& m, int i) { return m.rotate(V3d(i == 0 ? 1.0 : 0.0, i == 1 ? 1.0 : 0.0, i == 2 ? 1.0 : 0.0)); }

JointVector random_q(std::mt19937& rng, double margin) {
  JointVector q;
  for (int i = 0; i < kPandaJoints; ++i)
    q[i] = std::uniform_real_distribution<double>(PandaModel::q_min[i] + margin, PandaModel::q_max[i] - margin)(rng);
  return q;
}

TEST(PandaFk, ZeroConfigurationByHand) {
  // By hand from the DH table (T_i = RotX(α_i) TransX(a_i) RotZ(θ_i) TransZ(d_i)), all θ = 0:
  //   frame 1: d1 = 0.333 up.  frame 2: RotX(−π/2).  frame 3: RotX(+π/2) undoes it, d3 = 0.316 up
  //   → (0, 0, 0.649).  frame 4: a4 = 0.0825 along x → (0.0825, 0, 0.649), then RotX(π/2).
  //   frame 5: a5 = −0.0825 back along x, RotX(−π/2) (z up again), d5 = 0.384 → (0, 0, 1.033).
  //   frame 6: RotX(π/2).  frame 7: a7 = 0.088 along x → (0.088, 0, 1.033), RotX(π/2) twice =
  //   RotX(π): x = +x, y = −y, z = −z.  flange: d = 0.107 along −z → (0.088, 0, 0.926).
  //   TCP: RotZ(−π/4), 0.1034 along −z → (0.088, 0, 0.8226); axes x = (s, s, 0), y = (s, −s, 0),
  //   z = (0, 0, −1) with s = √½.
  const JointVector q{};
  const auto f = panda_link_frames(q);
  expect_near(f[0].translation, {0, 0, 0}, 1e-12, "base");
  expect_near(f[1].translation, {0, 0, 0.333}, 1e-12, "frame 1");
  expect_near(f[2].translation, {0, 0, 0.333}, 1e-12, "frame 2");
  expect_near(f[3].translation, {0, 0, 0.649}, 1e-12, "frame 3");
  expect_near(f[4].translation, {0.0825, 0, 0.649}, 1e-12, "frame 4");
  expect_near(f[5].translation, {0, 0, 1.033}, 1e-12, "frame 5");
  expect_near(f[6].translation, {0, 0, 1.033}, 1e-12, "frame 6");
  expect_near(f[7].translation, {0.088, 0, 1.033}, 1e-12, "frame 7");
  expect_near(f[8].translation, {0.088, 0, 0.926}, 1e-12, "flange");
  expect_near(axis(f[8], 0), {1, 0, 0}, 1e-12, "flange x");
  expect_near(axis(f[8], 2), {0, 0, -1}, 1e-12, "flange z");
  // Joint axes (z of frames 1..7): up, +y, up, −y, up, −y, down.
  const V3d z_expected[7] = {{0, 0, 1}, {0, 1, 0}, {0, 0, 1}, {0, -1, 0}, {0, 0, 1}, {0, -1, 0}, {0, 0, -1}};
  for (int i = 0; i < 7; ++i) expect_near(axis(f[i + 1], 2), z_expected[i], 1e-12, "axis " + std::to_string(i + 1));
  const Motord tcp = panda_tcp(q);
  const double s = std::sqrt(0.5);
  expect_near(tcp.translation, {0.088, 0, 0.8226}, 1e-12, "tcp");
  expect_near(axis(tcp, 0), {s, s, 0}, 1e-12, "tcp x");
  expect_near(axis(tcp, 1), {s, -s, 0}, 1e-12, "tcp y");
  expect_near(axis(tcp, 2), {0, 0, -1}, 1e-12, "tcp z");
  // The float pose is the same.
  const Motorf tf = panda_fk(q);
  EXPECT_NEAR(tf.translation.z, 0.8226f, 1e-6f);
}

TEST(PandaFk, ReadyPoseByHand) {
  // q = (0, −π/4, 0, −3π/4, 0, π/2, π/4): the arm stays in the x–z plane. Measure link directions
  // by their angle φ from +z towards +x. Joint 2 turns about +y: the upper arm (0.316) points at
  // φ = −π/4, the elbow offset a4 (0.0825) at φ = +π/4. Joint 4 turns about −y by −3π/4, i.e.
  // φ += 3π/4: the return offset a5 then points at φ = π/4 + 3π/4 = π (straight down, so −a5 moves
  // up by 0.0825), the forearm (0.384) at φ = π/2 (+x). Joint 6 turns about −y by π/2: a7 (0.088)
  // points along +x, the flange axis straight down (0.107, then the TCP's 0.1034). With s = √½:
  const double s = std::sqrt(0.5);
  const V3d o3(-0.316 * s, 0, 0.333 + 0.316 * s);  // (−0.22345, 0, 0.55645)
  const V3d o4 = o3 + V3d(0.0825 * s, 0, 0.0825 * s);  // (−0.16511, 0, 0.61478)
  const V3d o5 = o4 + V3d(0.384, 0, 0.0825);  // ( 0.21889, 0, 0.69728)
  const V3d o7 = o5 + V3d(0.088, 0, 0);  // ( 0.30689, 0, 0.69728)
  const V3d flange = o7 - V3d(0, 0, 0.107);  // ( 0.30689, 0, 0.59028)
  const V3d tcp_p = flange - V3d(0, 0, 0.1034);  // ( 0.30689, 0, 0.48688)
  const auto f = panda_link_frames(kPandaReady);
  expect_near(f[3].translation, o3, 1e-12, "frame 3");
  expect_near(f[4].translation, o4, 1e-12, "frame 4");
  expect_near(f[5].translation, o5, 1e-12, "frame 5");
  expect_near(f[7].translation, o7, 1e-12, "frame 7");
  expect_near(f[8].translation, flange, 1e-12, "flange");
  // The planar turns add up to 0 (−π/4 + 3π/4 − π/2), so the flange is turned like at q = 0 and
  // then by q7 = π/4 about its own z: its x axis is RotX(π)·(s, s, 0) = (s, −s, 0). The TCP's
  // −π/4 undoes q7: TCP axes (1, 0, 0), (0, −1, 0), (0, 0, −1), a rotation by π about x.
  expect_near(axis(f[8], 0), {s, -s, 0}, 1e-12, "flange x");
  const Motord tcp = panda_tcp(kPandaReady);
  expect_near(tcp.translation, tcp_p, 1e-12, "tcp");
  expect_near(axis(tcp, 0), {1, 0, 0}, 1e-12, "tcp x");
  expect_near(axis(tcp, 1), {0, -1, 0}, 1e-12, "tcp y");
  expect_near(axis(tcp, 2), {0, 0, -1}, 1e-12, "tcp z");
  // Franka's documented ready pose: O_T_EE translation (0.307, 0, 0.487).
  EXPECT_NEAR(tcp.translation.x, 0.307, 1e-3);
  EXPECT_NEAR(tcp.translation.z, 0.487, 1e-3);
}

TEST(PandaFk, JointOneTurnsTheWholeArmAboutZ) {
  // q1 = π/2 (others 0): the zero-configuration flange (0.088, 0, 0.926) turns to (0, 0.088, 0.926).
  JointVector q{};
  q[0] = kPi / 2;
  expect_near(panda_link_frames(q)[8].translation, {0, 0.088, 0.926}, 1e-12, "flange");
  // q7 turns the TCP about the flange axis only: the position stays, x turns by −q7 about world z
  // (the flange z points down).
  JointVector q7 = kPandaReady;
  q7[6] += 0.3;
  expect_near(panda_tcp(q7).translation, panda_tcp(kPandaReady).translation, 1e-12, "tcp");
  expect_near(axis(panda_tcp(q7), 0), {std::cos(0.3), -std::sin(0.3), 0}, 1e-12, "tcp x");
}

TEST(PandaJacobian, MatchesCentralDifferencesOfFk) {
  std::mt19937 rng(11);
  const double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const JointVector q = random_q(rng, 0.01);
    const Jacobian jw = geometric_jacobian(q);
    const Jacobian jb = body_jacobian(q);
    const Motord m0 = panda_tcp(q);
    for (int c = 0; c < kPandaJoints; ++c) {
      JointVector qp = q, qm = q;
      qp[c] += h;
      qm[c] -= h;
      const Motord mp = panda_tcp(qp), mm = panda_tcp(qm);
      // Angular, world frame: log(R(q+h) R(q−h)⁻¹) / 2h; body frame: log(R(q−h)⁻¹ R(q+h)) / 2h.
      Rotor<double> dw = mp.rotor * mm.rotor.reverse();
      if (dw.w < 0) dw = -dw;
      Rotor<double> db = mm.rotor.reverse() * mp.rotor;
      if (db.w < 0) db = -db;
      const V3d w_fd = dw.to_rotation_vector() * (1.0 / (2 * h));
      const V3d wb_fd = db.to_rotation_vector() * (1.0 / (2 * h));
      const V3d v_fd = (mp.translation - mm.translation) * (1.0 / (2 * h));
      const V3d vb_fd = m0.rotor.reverse().rotate(v_fd);
      const std::string at = "trial " + std::to_string(trial) + " joint " + std::to_string(c + 1);
      expect_near({jw(0, c), jw(1, c), jw(2, c)}, w_fd, 1e-7, "world angular, " + at);
      expect_near({jw(3, c), jw(4, c), jw(5, c)}, v_fd, 1e-7, "world linear, " + at);
      expect_near({jb(0, c), jb(1, c), jb(2, c)}, wb_fd, 1e-7, "body angular, " + at);
      expect_near({jb(3, c), jb(4, c), jb(5, c)}, vb_fd, 1e-7, "body linear, " + at);
    }
  }
}

TEST(PandaJacobian, BodyTwistIntegratesLikeTheAgentsExp) {
  // The body Jacobian is the agents' twist: moving q by dt·q̇ moves the pose like ξ·exp(dt·J_b q̇).
  std::mt19937 rng(3);
  const JointVector q = random_q(rng, 0.1);
  JointVector dq;
  for (double& v : dq) v = std::uniform_real_distribution<double>(-1, 1)(rng);
  const double dt = 1e-5;
  JointVector q1 = q;
  for (int i = 0; i < kPandaJoints; ++i) q1[i] += dt * dq[i];
  const Motord predicted = panda_tcp(q) * Motord::exp(twist_from(body_jacobian(q), dq) * dt);
  const Motord actual = panda_tcp(q1);
  expect_near(predicted.translation, actual.translation, 1e-9, "position");
  Rotor<double> e = predicted.rotor.reverse() * actual.rotor;
  if (e.w < 0) e = -e;
  EXPECT_LT(norm(e.to_rotation_vector()), 1e-9);
}

TEST(PandaDls, JTimesPseudoInverseIsIdentityAwayFromSingularities) {
  for (const JointVector& q : {kPandaReady, JointVector{0.3, -0.2, 0.4, -1.9, -0.3, 1.9, 0.1}}) {
    const Jacobian j = body_jacobian(q);
    for (int k = 0; k < 6; ++k) {
      const V3d a(k == 0, k == 1, k == 2), l(k == 3, k == 4, k == 5);
      const Twist<double> e(a, l);
      const Twist<double> back = twist_from(j, damped_pseudo_inverse(j, e, 1e-6));
      for (int r = 0; r < 6; ++r) EXPECT_NEAR(back[r], r == k ? 1.0 : 0.0, 1e-6) << "column " << k << " row " << r;
    }
  }
}

TEST(PandaDls, DampingBoundsJointSpeedsAtASingularity) {
  // q = 0 is the stretched arm (joints 1, 3, 5 on one vertical line): J has rank 5. A twist along
  // the lost direction still gives |q̇| <= |v| / (2λ) (σ/(σ² + λ²) <= 1/(2λ)).
  const JointVector q{};
  const Jacobian j = body_jacobian(q);
  const double lambda = 0.02;
  for (int k = 0; k < 6; ++k) {
    const Twist<double> e(V3d(k == 0, k == 1, k == 2), V3d(k == 3, k == 4, k == 5));
    const JointVector dq = damped_pseudo_inverse(j, e, lambda);
    double n = 0;
    for (double v : dq) n += v * v;
    EXPECT_LE(std::sqrt(n), 1.0 / (2 * lambda) + 1e-9) << k;
    for (double v : dq) EXPECT_TRUE(std::isfinite(v));
  }
  // Away from the singularity the same damping tracks closely: ready pose, 1e-3 relative.
  const Jacobian jr = body_jacobian(kPandaReady);
  const Twist<double> v(V3d(0.1, -0.2, 0.05), V3d(0.05, 0.1, -0.1));
  const Twist<double> got = twist_from(jr, damped_pseudo_inverse(jr, v, lambda));
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(got[r], v[r], 1e-2 * 0.25) << r;
}

TEST(PandaArm, FreeMotionRealisesTheTwist) {
  PandaArm arm;
  arm.damping = 1e-6;
  const Twist<double> v(V3d(0.1, 0.0, -0.2), V3d(0.1, -0.05, 0.02));
  Twist<double> achieved;
  const PandaState n = arm.step(PandaState{}, v, 0.01, &achieved);
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(achieved[r], v[r], 1e-6) << r;
  for (int i = 0; i < kPandaJoints; ++i) EXPECT_DOUBLE_EQ(n.q[i], kPandaReady[i] + 0.01 * n.dq[i]);
  // The pose follows FK and the base.
  arm.base = Motorf::from_translation({1, 2, 3});
  const Motorf p = arm.pose(kPandaReady);
  EXPECT_NEAR(p.translation.x, 1.0f + 0.30689f, 1e-5f);
  EXPECT_NEAR(p.translation.z, 3.0f + 0.48688f, 1e-5f);
}

TEST(PandaArm, LimitsHoldOverLongRolloutsPushingIntoThem) {
  PandaArm arm;
  const double dt = 0.01;
  auto world_twist = [](Twist<double> w) {
    return [w](const JointVector& q) {
      const Rotor<double> r_inv = panda_tcp(q).rotor.reverse();
      return Twist<double>(r_inv.rotate(w.angular), r_inv.rotate(w.linear));
    };
  };
  struct Push {
    const char* what;
    std::function<Twist<double>(const JointVector&)> body_twist;
  };
  const Push pushes[] = {
      {"the twist of straightening the elbow (joint 4 onto its upper limit)",
       [](const JointVector& q) {
         const Jacobian j = body_jacobian(q);
         return Twist<double>(V3d(j(0, 3), j(1, 3), j(2, 3)), V3d(j(3, 3), j(4, 3), j(5, 3)));
       }},
      {"spin about world z (joint 7, then the others onto limits)", world_twist(Twist<double>(V3d(0, 0, 2.0), V3d()))},
      {"dive down and back while turning", world_twist(Twist<double>(V3d(0.3, 0, 0), V3d(-0.4, 0.2, -0.6)))},
  };
  for (const Push& p : pushes) {
    PandaState s;
    int on_limit_steps = 0;
    for (int k = 0; k < 2000; ++k) {
      const PandaState n = arm.step(s, p.body_twist(s.q), dt);
      bool on_limit = false;
      for (int i = 0; i < kPandaJoints; ++i) {
        ASSERT_GE(n.q[i], PandaModel::q_min[i]) << p.what << ", joint " << i + 1 << ", step " << k;
        ASSERT_LE(n.q[i], PandaModel::q_max[i]) << p.what << ", joint " << i + 1 << ", step " << k;
        ASSERT_LE(std::fabs(n.dq[i]), PandaModel::dq_max[i] * (1 + 1e-12)) << p.what << ", joint " << i + 1;
        on_limit = on_limit || n.q[i] == PandaModel::q_min[i] || n.q[i] == PandaModel::q_max[i];
      }
      on_limit_steps += on_limit;
      s = n;
    }
    EXPECT_GT(on_limit_steps, 1000) << p.what << ": the push must reach a limit and stay on it";
  }
}

TEST(PandaArm, NoVelocityIntoALimitAndTheOthersCompensate) {
  PandaArm arm;
  arm.damping = 1e-4;
  PandaState s;
  s.q[6] = PandaModel::q_max[6];  // joint 7 on its upper limit
  // Turning about the tool axis the way that needs q7 > q_max: joint 7 holds, the rest turn the tool.
  const Jacobian j = body_jacobian(s.q);
  const Twist<double> v(V3d(j(0, 6), j(1, 6), j(2, 6)) * 0.5, V3d());
  Twist<double> achieved;
  const PandaState n = arm.step(s, v, 0.01, &achieved);
  EXPECT_EQ(n.dq[6], 0.0);
  EXPECT_EQ(n.q[6], PandaModel::q_max[6]);
  EXPECT_GT(dot(achieved.angular, v.angular), 0.9 * squared_norm(v.angular)) << "joints 1–6 take over";
  // The opposite direction leaves the limit.
  const PandaState back = arm.step(s, v * -1.0, 0.01);
  EXPECT_LT(back.dq[6], 0.0);
  // A step that would cross a limit lands exactly on it.
  PandaState near = s;
  near.q[6] = PandaModel::q_max[6] - 1e-3;
  const PandaState landed = arm.step(near, v, 0.01);
  EXPECT_NEAR(landed.q[6], PandaModel::q_max[6], 1e-12);
  EXPECT_LE(landed.q[6], PandaModel::q_max[6]);
}

TEST(PandaArm, VelocityLimitsScaleTheWholeMotion) {
  PandaArm arm;
  const Twist<double> fast(V3d(0, 0, 0), V3d(0, 0, -20.0));  // 20 m/s down
  const JointVector dq = arm.resolve(kPandaReady, fast, 0.001);
  double worst = 0;
  for (int i = 0; i < kPandaJoints; ++i) worst = std::max(worst, std::fabs(dq[i]) / PandaModel::dq_max[i]);
  EXPECT_NEAR(worst, 1.0, 1e-12) << "the fastest joint runs at its limit";
  // The direction is kept: the achieved twist is a positive multiple of the slow solution's.
  const JointVector slow = arm.resolve(kPandaReady, fast * 0.001, 0.001);
  const double ratio = dq[1] / slow[1];
  EXPECT_GT(ratio, 1.0);
  for (int i = 0; i < kPandaJoints; ++i) EXPECT_NEAR(dq[i], ratio * slow[i], 1e-9) << i;
}

TEST(PandaArm, BadInputNamesTheProblem) {
  PandaArm arm;
  auto message = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "(no error)";
  };
  JointVector nan_q = kPandaReady;
  nan_q[2] = std::nan("");
  EXPECT_NE(message([&] { panda_fk(nan_q); }).find("joint 3 (q3) is not finite"), std::string::npos);
  EXPECT_NE(message([&] { body_jacobian(nan_q); }).find("not finite"), std::string::npos);
  EXPECT_NE(message([&] { posed_spheres(nan_q); }).find("not finite"), std::string::npos);
  JointVector out = kPandaReady;
  out[3] = 0.0;  // joint 4's upper limit is −0.0698
  const std::string m = message([&] { arm.step(PandaState{out, {}}, Twist<double>(), 0.01); });
  EXPECT_NE(m.find("joint 4 (q4) = 0 rad is outside the Panda's limits [-3.0718, -0.0698]"), std::string::npos) << m;
  EXPECT_THROW(validate_joints(out), Error);
  EXPECT_NO_THROW(validate_joints(kPandaReady));
  const Twist<double> bad(V3d(0, std::numeric_limits<double>::infinity(), 0), V3d());
  EXPECT_NE(message([&] { arm.resolve(kPandaReady, bad, 0.01); }).find("twist is not finite"), std::string::npos);
  EXPECT_NE(message([&] { arm.resolve(kPandaReady, Twist<double>(), 0.0); }).find("dt must be"), std::string::npos);
  EXPECT_NE(message([&] { damped_pseudo_inverse(body_jacobian(kPandaReady), Twist<double>(), -1); }).find("lambda"),
            std::string::npos);
  PandaArm neg;
  neg.damping = -0.1;
  EXPECT_NE(message([&] { neg.resolve(kPandaReady, Twist<double>(), 0.01); }).find("damping"), std::string::npos);
}

TEST(PandaSpheres, MoveWithFk) {
  const auto& model = panda_collision_spheres();
  ASSERT_GT(model.size(), 20u);
  const std::vector<world::Sphere> a = posed_spheres(kPandaReady);
  ASSERT_EQ(a.size(), model.size());
  // Turning joint 1 by π/2 turns every sphere but the base's by π/2 about the world z axis.
  JointVector q = kPandaReady;
  q[0] += kPi / 2;
  const std::vector<world::Sphere> b = posed_spheres(q);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Vec3<float> expect = model[i].link == 0 ? a[i].centre : Vec3<float>(-a[i].centre.y, a[i].centre.x, a[i].centre.z);
    EXPECT_NEAR(b[i].centre.x, expect.x, 1e-5f) << i;
    EXPECT_NEAR(b[i].centre.y, expect.y, 1e-5f) << i;
    EXPECT_NEAR(b[i].centre.z, expect.z, 1e-5f) << i;
    EXPECT_EQ(b[i].radius, model[i].radius);
  }
  // Joint 6 moves only the spheres of links 6, 7 and the hand (those of 7 and the hand, off its
  // axis, for sure); a base pose moves all of them.
  JointVector q6 = kPandaReady;
  q6[5] -= 0.5;
  const std::vector<world::Sphere> c = posed_spheres(q6);
  const std::vector<world::Sphere> d = posed_spheres(kPandaReady, Motorf::from_translation({1, -2, 0.5f}));
  for (std::size_t i = 0; i < a.size(); ++i) {
    const float moved = norm(c[i].centre - a[i].centre);
    if (model[i].link <= 5) {
      EXPECT_LT(moved, 1e-6f) << i;
    }
    if (model[i].link >= 7) {
      EXPECT_GT(moved, 1e-3f) << i;
    }
    EXPECT_NEAR(norm(d[i].centre - a[i].centre - Vec3<float>(1, -2, 0.5f)), 0.0f, 1e-5f) << i;
  }
  // The hand's spheres sit between the flange and the TCP.
  const Motord tcp = panda_tcp(kPandaReady);
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (model[i].link == 9) {
      EXPECT_LT(norm(Vec3<double>::cast(a[i].centre) - tcp.translation), 0.13) << i;
    }
  }
}

TEST(PandaSpheres, CoverTheKinematicChain) {
  // Every point of the chain base → o1 → o3 → o4 → (elbow return) → o5 → o7 → flange lies inside
  // some sphere, at random configurations.
  std::mt19937 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const JointVector q = trial == 0 ? kPandaReady : random_q(rng, 0.0);
    const auto f = panda_link_frames(q);
    const std::vector<world::Sphere> s = posed_spheres(q);
    const V3d elbow_return = f[4].act(V3d(-0.0825, 0, 0));
    const V3d pts[] = {f[0].translation, f[1].translation, f[3].translation, f[4].translation,
                       elbow_return,     f[5].translation, f[7].translation, f[8].translation};
    for (int seg = 0; seg + 1 < 8; ++seg) {
      for (int k = 0; k <= 20; ++k) {
        const V3d p = pts[seg] + (pts[seg + 1] - pts[seg]) * (k / 20.0);
        double best = 1e9;
        for (const auto& sp : s) best = std::min(best, norm(p - Vec3<double>::cast(sp.centre)) - sp.radius);
        EXPECT_LE(best, 1e-6) << "trial " << trial << " segment " << seg << " at " << k;
      }
    }
  }
}

}  // namespace
}  // namespace gmapp::robot
