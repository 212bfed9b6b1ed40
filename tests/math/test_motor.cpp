// Motor, Twist: group axioms, exp/log (both conventions), conversions, against Eigen as an
// independent computation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "gmapp/math/motor.hpp"

namespace gmapp {
namespace {

template <class T>
struct Tol;
template <>
struct Tol<float> {
  static constexpr double v = 2e-4;
};
template <>
struct Tol<double> {
  static constexpr double v = 1e-10;
};

template <class T>
class MotorTest : public ::testing::Test {
 protected:
  std::mt19937 rng{1234};
  T uni(T lo, T hi) { return std::uniform_real_distribution<T>(lo, hi)(rng); }
  Vec3<T> vec(T s) { return {uni(-s, s), uni(-s, s), uni(-s, s)}; }
  Vec3<T> unit() {
    Vec3<T> v;
    do v = vec(1);
    while (norm(v) < T(0.1));
    return v * (T(1) / norm(v));
  }
  // Random motors, with rotation angles spread over [0, 2π] and the edge cases near 0, π and 2π.
  Motor<T> motor(int i) {
    const T edge[] = {
        T(0), T(1e-7), T(1e-3), Rotor<T>::kPi - T(1e-3), Rotor<T>::kPi, Rotor<T>::kPi + T(1e-3), T(2) * Rotor<T>::kPi - T(1e-2)};
    const T angle = i < 7 ? edge[i] : uni(0, T(2) * Rotor<T>::kPi);
    return Motor<T>(Rotor<T>::from_rotation_vector(unit() * angle), vec(2));
  }
  static double tol() { return Tol<T>::v; }
  static void expect_same_motor(const Motor<T>& a, const Motor<T>& b, double tol) {
    EXPECT_NEAR(a.rotor.w, b.rotor.w, tol);
    EXPECT_NEAR(a.rotor.x, b.rotor.x, tol);
    EXPECT_NEAR(a.rotor.y, b.rotor.y, tol);
    EXPECT_NEAR(a.rotor.z, b.rotor.z, tol);
    EXPECT_NEAR(a.translation.x, b.translation.x, tol);
    EXPECT_NEAR(a.translation.y, b.translation.y, tol);
    EXPECT_NEAR(a.translation.z, b.translation.z, tol);
  }
  static void expect_same_vec(const Vec3<T>& a, const Vec3<T>& b, double tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
  }
  static Eigen::Matrix<double, 4, 4> eigen_matrix(const Motor<T>& m) {
    const Eigen::Quaterniond q(double(m.rotor.w), double(m.rotor.x), double(m.rotor.y), double(m.rotor.z));
    Eigen::Matrix4d h = Eigen::Matrix4d::Identity();
    h.block<3, 3>(0, 0) = q.normalized().toRotationMatrix();
    h.block<3, 1>(0, 3) = Eigen::Vector3d(double(m.translation.x), double(m.translation.y), double(m.translation.z));
    return h;
  }
  static Eigen::Matrix<double, 4, 4> gmapp_matrix(const Motor<T>& m) {
    T a[16];
    m.to_matrix(a);
    Eigen::Matrix4d h;
    for (int i = 0; i < 16; ++i) h(i / 4, i % 4) = double(a[i]);
    return h;
  }
};

using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(MotorTest, Scalars);

TYPED_TEST(MotorTest, GroupAxioms) {
  using T = TypeParam;
  for (int i = 0; i < 200; ++i) {
    const Motor<T> a = this->motor(i), b = this->motor(i + 1), c = this->motor(i + 2);
    this->expect_same_motor((a * b) * c, a * (b * c), 10 * this->tol());
    this->expect_same_motor(a * Motor<T>::identity(), a, this->tol());
    this->expect_same_motor(Motor<T>::identity() * a, a, this->tol());
    const Motor<T> e = a * a.inverse();
    this->expect_same_motor(e, Motor<T>::identity(), 10 * this->tol());
    const Vec3<T> p = this->vec(3);
    this->expect_same_vec((a * b).act(p), a.act(b.act(p)), 20 * this->tol());
    this->expect_same_vec(a.inverse().act(a.act(p)), p, 20 * this->tol());
    this->expect_same_vec(a.between(b).act(p), a.inverse().act(b.act(p)), 20 * this->tol());
  }
}

TYPED_TEST(MotorTest, ExpLogRoundTripsOnTheDoubleCover) {
  using T = TypeParam;
  for (int i = 0; i < 300; ++i) {
    const Motor<T> m = this->motor(i);
    // exp∘log = id, sign of the rotor included (angles up to 2π).
    this->expect_same_motor(Motor<T>::exp(m.log()), m, 20 * this->tol());
    this->expect_same_motor(Motor<T>::screw_exp(m.screw_log()), m, 200 * this->tol());
    // log∘exp = id for generators with angle < 2π.
    const T angle = this->uni(0, T(1.95) * Rotor<T>::kPi);
    const Twist<T> xi(this->unit() * angle, this->vec(2));
    const Twist<T> back = Motor<T>::exp(xi).log();
    this->expect_same_vec(back.angular, xi.angular, 50 * this->tol());
    this->expect_same_vec(back.linear, xi.linear, 50 * this->tol());
    // The screw log's V⁻¹ grows like cot(θ/2) towards 2π; test it where it is well conditioned.
    const Twist<T> xs(this->unit() * this->uni(0, T(1.5) * Rotor<T>::kPi), this->vec(2));
    const Twist<T> sback = Motor<T>::screw_exp(xs).screw_log();
    this->expect_same_vec(sback.angular, xs.angular, 50 * this->tol());
    this->expect_same_vec(sback.linear, xs.linear, 200 * this->tol());
  }
}

TYPED_TEST(MotorTest, ExpIsDecoupledTranslationThenRotation) {
  using T = TypeParam;
  // exp(ω, v) = T(v)·R(ω): the translation is v itself, the rotation is about ω by |ω|.
  const Twist<T> xi(Vec3<T>(0, 0, T(0.5) * Rotor<T>::kPi), Vec3<T>(1, 2, 3));
  const Motor<T> m = Motor<T>::exp(xi);
  this->expect_same_vec(m.translation, Vec3<T>(1, 2, 3), this->tol());
  this->expect_same_vec(m.rotate(Vec3<T>(1, 0, 0)), Vec3<T>(0, 1, 0), this->tol());
  // gafro's generator of a rotation θ about z is [e12, e13, e23] = (θ, 0, 0).
  T g[6];
  to_gafro_generator(xi, g);
  EXPECT_NEAR(g[0], T(0.5) * Rotor<T>::kPi, this->tol());
  EXPECT_NEAR(g[1], 0, this->tol());
  EXPECT_NEAR(g[2], 0, this->tol());
  const Twist<T> r = from_gafro_generator<T>(g);
  this->expect_same_vec(r.angular, xi.angular, this->tol());
  // Rotor coefficients: R = cos(θ/2) − sin(θ/2) e12 for that rotation (gafro's rotor convention).
  T c[8];
  m.coefficients(c);
  EXPECT_NEAR(c[0], std::cos(T(0.25) * Rotor<T>::kPi), this->tol());
  EXPECT_NEAR(c[1], -std::sin(T(0.25) * Rotor<T>::kPi), this->tol());
}

TYPED_TEST(MotorTest, QuaternionSignGivesTheSamePose) {
  using T = TypeParam;
  for (int i = 0; i < 100; ++i) {
    const Motor<T> m = this->motor(i);
    const Motor<T> n(-m.rotor, m.translation);
    const Vec3<T> p = this->vec(2);
    this->expect_same_vec(m.act(p), n.act(p), 10 * this->tol());
    EXPECT_TRUE(this->gmapp_matrix(m).isApprox(this->gmapp_matrix(n), 10 * this->tol()));
    this->expect_same_motor(m.canonical(), n.canonical(), 10 * this->tol());
    EXPECT_GE(m.canonical().rotor.w, T(0));
    // log of either sign maps back to the same pose.
    const Vec3<T> pa = Motor<T>::exp(m.log()).act(p), pb = Motor<T>::exp(n.log()).act(p);
    this->expect_same_vec(pa, pb, 50 * this->tol());
  }
}

TYPED_TEST(MotorTest, AgreesWithEigenMatrices) {
  using T = TypeParam;
  for (int i = 0; i < 100; ++i) {
    const Motor<T> a = this->motor(i), b = this->motor(i + 3);
    EXPECT_TRUE(this->gmapp_matrix(a).isApprox(this->eigen_matrix(a), 10 * this->tol()));
    // Composition is the matrix product; the inverse is the matrix inverse.
    EXPECT_TRUE(this->gmapp_matrix(a * b).isApprox(this->eigen_matrix(a) * this->eigen_matrix(b), 20 * this->tol()));
    EXPECT_TRUE(this->gmapp_matrix(a.inverse()).isApprox(this->eigen_matrix(a).inverse(), 20 * this->tol()));
    // Matrix round trip (canonical sign).
    T h[16];
    a.to_matrix(h);
    this->expect_same_motor(Motor<T>::from_matrix(h), a.canonical(), 50 * this->tol());
    // The screw exponential is the matrix exponential of the twist's 4×4 form.
    const Twist<T> xi(this->unit() * this->uni(0, 3), this->vec(2));
    Eigen::Matrix4d X = Eigen::Matrix4d::Zero();
    const Eigen::Vector3d w(xi.angular.x, xi.angular.y, xi.angular.z), v(xi.linear.x, xi.linear.y, xi.linear.z);
    X.block<3, 3>(0, 0) << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    X.block<3, 1>(0, 3) = v;
    const Eigen::Matrix4d E = X.exp();
    EXPECT_TRUE(this->gmapp_matrix(Motor<T>::screw_exp(xi)).isApprox(E, 50 * this->tol()));
  }
}

TYPED_TEST(MotorTest, AdjointConjugatesTheScrewExponential) {
  using T = TypeParam;
  for (int i = 0; i < 100; ++i) {
    const Motor<T> m = this->motor(i);
    const Twist<T> xi(this->vec(1), this->vec(1));
    const Motor<T> lhs = m * Motor<T>::screw_exp(xi) * m.inverse();
    const Motor<T> rhs = Motor<T>::screw_exp(m.adjoint(xi));
    EXPECT_TRUE(this->gmapp_matrix(lhs).isApprox(this->gmapp_matrix(rhs), 100 * this->tol()));
    // The 6×6 matrix form equals the function form.
    T a[36];
    m.adjoint(a);
    const Twist<T> y = m.adjoint(xi);
    for (int r = 0; r < 6; ++r) {
      T s = 0;
      for (int c = 0; c < 6; ++c) s += a[r * 6 + c] * xi[c];
      EXPECT_NEAR(s, y[r], 20 * this->tol());
    }
  }
}

TYPED_TEST(MotorTest, GafroCoefficientsRoundTrip) {
  using T = TypeParam;
  for (int i = 0; i < 100; ++i) {
    const Motor<T> m = this->motor(i);
    T c[8];
    m.coefficients(c);
    this->expect_same_motor(Motor<T>::from_coefficients(c), m, 20 * this->tol());
  }
  // A pure translator is 1 − ½ t e∞.
  T c[8];
  Motor<T>::from_translation(Vec3<T>(2, -4, 6)).coefficients(c);
  EXPECT_NEAR(c[4], -1, this->tol());
  EXPECT_NEAR(c[5], 2, this->tol());
  EXPECT_NEAR(c[6], -3, this->tol());
  EXPECT_NEAR(c[7], 0, this->tol());
}

TYPED_TEST(MotorTest, NearZeroAndNearPiStayFinite) {
  using T = TypeParam;
  for (T a : {T(0), T(1e-30), T(1e-12), T(1e-6), Rotor<T>::kPi, T(2) * Rotor<T>::kPi}) {
    const Motor<T> m = Motor<T>::exp(Twist<T>(Vec3<T>(a, 0, 0), Vec3<T>(1, 0, 0)));
    const Twist<T> l = m.log(), s = m.screw_log();
    for (int k = 0; k < 6; ++k) {
      EXPECT_TRUE(std::isfinite(l[k])) << "angle " << a;
      if (a < T(6)) {
        EXPECT_TRUE(std::isfinite(s[k])) << "angle " << a;
      }
    }
    EXPECT_NEAR(m.rotor.squared_norm(), 1, 10 * this->tol());
  }
}

}  // namespace
}  // namespace gmapp
