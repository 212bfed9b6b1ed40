// gmapp/math/motor.hpp — Motor<T>: an element of Spin(3)⋉R³, the double cover of SE(3).
//
// A motor is M = T(t)·R: a rotor R (a unit quaternion, so R and −R are distinct motors giving the
// same pose) followed by a translator T(t). It moves a point x to R x R̃ + t. All members are
// GMAPP_HD and plain (no Eigen, no exceptions) so they run inside CUDA kernels.
//
// Two exponential maps are offered (docs/math.md):
//  - exp/log, the paper's motor convention (gafro): exp(ω, v) = T(v)·R(ω), decoupled; log is its
//    exact inverse on the double cover (rotation angle in [0, 2π]).
//  - screw_exp/screw_log, the one-parameter-subgroup exponential of SE(3) lifted to Spin(3)⋉R³.
#pragma once

#include "gmapp/core/config.hpp"
#include "gmapp/core/vec3.hpp"
#include "gmapp/math/twist.hpp"

namespace gmapp {

/// Unit quaternion (w, x, y, z) used as the rotor of a motor.
template <class T>
struct Rotor {
  /// π in T (a constexpr scalar, so device code reads its value too).
  static constexpr T kPi = T(3.14159265358979323846);

  T w, x, y, z;

  GMAPP_HD Rotor() : w(1), x(0), y(0), z(0) {}
  GMAPP_HD Rotor(T w_, T x_, T y_, T z_) : w(w_), x(x_), y(y_), z(z_) {}

  GMAPP_HD Rotor operator*(const Rotor& b) const {
    return Rotor(w * b.w - x * b.x - y * b.y - z * b.z, w * b.x + x * b.w + y * b.z - z * b.y,
                 w * b.y - x * b.z + y * b.w + z * b.x, w * b.z + x * b.y - y * b.x + z * b.w);
  }
  /// The reverse R̃ (the inverse of a unit rotor).
  GMAPP_HD Rotor reverse() const { return Rotor(w, -x, -y, -z); }
  GMAPP_HD Rotor operator-() const { return Rotor(-w, -x, -y, -z); }
  /// R v R̃.
  GMAPP_HD Vec3<T> rotate(const Vec3<T>& v) const {
    const Vec3<T> q(x, y, z);
    const Vec3<T> t = cross(q, v) * T(2);
    return v + t * w + cross(q, t);
  }
  GMAPP_HD T squared_norm() const { return w * w + x * x + y * y + z * z; }
  GMAPP_HD Rotor normalized() const {
    const T inv = T(1) / ops::sqrt(squared_norm());
    return Rotor(w * inv, x * inv, y * inv, z * inv);
  }

  /// Rotor of a rotation by |r| about r / |r| (r = 0 gives the identity).
  GMAPP_HD static Rotor from_rotation_vector(const Vec3<T>& r) {
    const T theta = norm(r);
    if (theta < T(1e-12)) {
      // Second-order Taylor expansion keeps exp smooth at 0 and exactly unit up to rounding.
      const Rotor q(T(1) - theta * theta / T(8), r.x / T(2), r.y / T(2), r.z / T(2));
      return q.normalized();
    }
    const T h = theta / T(2);
    const T s = math::sin(h) / theta;
    return Rotor(math::cos(h), r.x * s, r.y * s, r.z * s);
  }
  /// Inverse of from_rotation_vector on the double cover: the angle lies in [0, 2π], so
  /// from_rotation_vector(to_rotation_vector()) returns this rotor, sign included.
  GMAPP_HD Vec3<T> to_rotation_vector() const {
    const Vec3<T> q(x, y, z);
    const T s = norm(q);
    if (s < T(1e-12)) {
      if (w >= T(0)) return q * T(2);  // first order: θ ≈ 2|q|
      // −1 is the rotation by 2π about any axis; pick the axis of q, else z.
      if (s > T(0)) return q * (T(2) * kPi / s);
      return Vec3<T>(T(0), T(0), T(2) * kPi);
    }
    const T angle = T(2) * math::atan2(s, w);
    return q * (angle / s);
  }
  /// 3×3 rotation matrix, row-major.
  GMAPP_HD void to_matrix(T* m) const {
    m[0] = T(1) - T(2) * (y * y + z * z);
    m[1] = T(2) * (x * y - w * z);
    m[2] = T(2) * (x * z + w * y);
    m[3] = T(2) * (x * y + w * z);
    m[4] = T(1) - T(2) * (x * x + z * z);
    m[5] = T(2) * (y * z - w * x);
    m[6] = T(2) * (x * z - w * y);
    m[7] = T(2) * (y * z + w * x);
    m[8] = T(1) - T(2) * (x * x + y * y);
  }
  /// From a row-major rotation matrix (Shepperd's method); the result has w >= 0.
  GMAPP_HD static Rotor from_matrix(const T* m) {
    const T tr = m[0] + m[4] + m[8];
    Rotor q;
    if (tr > m[0] && tr > m[4] && tr > m[8]) {
      const T s = ops::sqrt(tr + T(1)) * T(2);
      q = Rotor(s / T(4), (m[7] - m[5]) / s, (m[2] - m[6]) / s, (m[3] - m[1]) / s);
    } else if (m[0] > m[4] && m[0] > m[8]) {
      const T s = ops::sqrt(T(1) + m[0] - m[4] - m[8]) * T(2);
      q = Rotor((m[7] - m[5]) / s, s / T(4), (m[1] + m[3]) / s, (m[2] + m[6]) / s);
    } else if (m[4] > m[8]) {
      const T s = ops::sqrt(T(1) + m[4] - m[0] - m[8]) * T(2);
      q = Rotor((m[2] - m[6]) / s, (m[1] + m[3]) / s, s / T(4), (m[5] + m[7]) / s);
    } else {
      const T s = ops::sqrt(T(1) + m[8] - m[0] - m[4]) * T(2);
      q = Rotor((m[3] - m[1]) / s, (m[2] + m[6]) / s, (m[5] + m[7]) / s, s / T(4));
    }
    if (q.w < T(0)) q = -q;
    return q.normalized();
  }
};

template <class T>
struct Motor {
  Rotor<T> rotor;  ///< R
  Vec3<T> translation;  ///< t, in the frame the motor maps into

  GMAPP_HD Motor() = default;
  GMAPP_HD Motor(const Rotor<T>& r, const Vec3<T>& t) : rotor(r), translation(t) {}
  GMAPP_HD static Motor identity() { return Motor(); }
  GMAPP_HD static Motor from_translation(const Vec3<T>& t) { return Motor(Rotor<T>(), t); }
  /// From a quaternion (w, x, y, z), normalised here, and a translation.
  GMAPP_HD static Motor from_quaternion(T w, T x, T y, T z, const Vec3<T>& t) {
    return Motor(Rotor<T>(w, x, y, z).normalized(), t);
  }

  /// Composition (the geometric product): (a * b).act(x) == a.act(b.act(x)).
  GMAPP_HD Motor operator*(const Motor& b) const { return Motor(rotor * b.rotor, translation + rotor.rotate(b.translation)); }
  GMAPP_HD Motor compose(const Motor& b) const { return *this * b; }
  /// The inverse (the reverse M̃ of a unit motor).
  GMAPP_HD Motor inverse() const {
    const Rotor<T> r = rotor.reverse();
    return Motor(r, -r.rotate(translation));
  }
  /// a.between(b) = a⁻¹·b, the pose of b seen from a.
  GMAPP_HD Motor between(const Motor& b) const { return inverse() * b; }
  /// M x M̃ for a point x.
  GMAPP_HD Vec3<T> act(const Vec3<T>& p) const { return rotor.rotate(p) + translation; }
  /// Rotation only, for directions.
  GMAPP_HD Vec3<T> rotate(const Vec3<T>& d) const { return rotor.rotate(d); }
  /// The same pose with the rotor's sign chosen so that w >= 0 (the shorter rotation).
  GMAPP_HD Motor canonical() const { return rotor.w < T(0) ? Motor(-rotor, translation) : *this; }

  /// Paper / gafro exponential: exp(ω, v) = T(v)·R(ω).
  GMAPP_HD static Motor exp(const Twist<T>& xi) { return Motor(Rotor<T>::from_rotation_vector(xi.angular), xi.linear); }
  /// Exact inverse of exp on the double cover.
  GMAPP_HD Twist<T> log() const { return Twist<T>(rotor.to_rotation_vector(), translation); }

  /// Screw exponential: the one-parameter subgroup generated by the twist (ω, v).
  GMAPP_HD static Motor screw_exp(const Twist<T>& xi) {
    const Vec3<T>& w = xi.angular;
    const T th2 = squared_norm(w);
    const T th = ops::sqrt(th2);
    T a, b;  // V = I + a [ω]x + b [ω]x²
    if (th < T(1e-4)) {
      a = T(0.5) - th2 / T(24);
      b = T(1) / T(6) - th2 / T(120);
    } else {
      const T sh = math::sin(th / T(2));
      a = T(2) * sh * sh / th2;  // (1 − cos θ)/θ² without the cancellation
      b = (th - math::sin(th)) / (th2 * th);
    }
    const Vec3<T> wv = cross(w, xi.linear);
    const Vec3<T> t = xi.linear + wv * a + cross(w, wv) * b;
    return Motor(Rotor<T>::from_rotation_vector(w), t);
  }
  /// Inverse of screw_exp on the double cover for rotation angles in [0, 2π): V⁻¹ grows like
  /// cot(θ/2) and is singular at 2π (the rotor −1), where the translation part is not defined.
  GMAPP_HD Twist<T> screw_log() const {
    const Vec3<T> w = rotor.to_rotation_vector();
    const T th2 = squared_norm(w);
    const T th = ops::sqrt(th2);
    T c;  // V⁻¹ = I − ½[ω]x + c [ω]x²
    if (th < T(1e-4)) {
      c = T(1) / T(12) + th2 / T(720);
    } else {
      const T half = th / T(2);
      c = (T(1) - half * math::cos(half) / math::sin(half)) / th2;
    }
    const Vec3<T> wt = cross(w, translation);
    const Vec3<T> v = translation - wt * T(0.5) + cross(w, wt) * c;
    return Twist<T>(w, v);
  }

  /// Adjoint Ad_M (6×6, row-major) acting on [ω; v]: maps a body twist to the reference frame,
  /// [ω'; v'] = [R ω; R v + t × R ω].
  GMAPP_HD void adjoint(T* a) const {
    T r[9];
    rotor.to_matrix(r);
    const Vec3<T>& t = translation;
    const T tx[9] = {T(0), -t.z, t.y, t.z, T(0), -t.x, -t.y, t.x, T(0)};
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) a[i * 6 + j] = T(0);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        a[i * 6 + j] = r[i * 3 + j];
        a[(i + 3) * 6 + j + 3] = r[i * 3 + j];
        T s = T(0);
        for (int k = 0; k < 3; ++k) s += tx[i * 3 + k] * r[k * 3 + j];
        a[(i + 3) * 6 + j] = s;
      }
  }
  /// Applies the adjoint to a twist.
  GMAPP_HD Twist<T> adjoint(const Twist<T>& xi) const {
    const Vec3<T> w = rotor.rotate(xi.angular);
    return Twist<T>(w, rotor.rotate(xi.linear) + cross(translation, w));
  }

  /// Homogeneous 4×4 matrix, row-major.
  GMAPP_HD void to_matrix(T* m) const {
    T r[9];
    rotor.to_matrix(r);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i * 4 + j] = r[i * 3 + j];
    }
    m[3] = translation.x;
    m[7] = translation.y;
    m[11] = translation.z;
    m[12] = m[13] = m[14] = T(0);
    m[15] = T(1);
  }
  /// From a row-major 4×4 homogeneous matrix (rotor with w >= 0).
  GMAPP_HD static Motor from_matrix(const T* m) {
    const T r[9] = {m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
    return Motor(Rotor<T>::from_matrix(r), Vec3<T>(m[3], m[7], m[11]));
  }

  /// The 8 gafro coefficients [1, e12, e13, e23, e1∞, e2∞, e3∞, e123∞] of M = T·R,
  /// T = 1 − ½ t e∞ (docs/math.md derives them).
  GMAPP_HD void coefficients(T* c) const {
    const T s = rotor.w, b12 = -rotor.z, b13 = rotor.y, b23 = -rotor.x;
    const T t1 = translation.x, t2 = translation.y, t3 = translation.z;
    c[0] = s;
    c[1] = b12;
    c[2] = b13;
    c[3] = b23;
    c[4] = T(-0.5) * (t1 * s - t2 * b12 - t3 * b13);
    c[5] = T(-0.5) * (t2 * s + t1 * b12 - t3 * b23);
    c[6] = T(-0.5) * (t3 * s + t1 * b13 + t2 * b23);
    c[7] = T(-0.5) * (t1 * b23 - t2 * b13 + t3 * b12);
  }
  /// Inverse of coefficients(): t = −2 (M R̃) translator part.
  GMAPP_HD static Motor from_coefficients(const T* c) {
    const Rotor<T> r(c[0], -c[3], c[2], -c[1]);
    const T s = c[0], m12 = c[1], m13 = c[2], m23 = c[3];
    const T m1 = c[4], m2 = c[5], m3 = c[6], m123 = c[7];
    const Vec3<T> t(T(-2) * (s * m1 + m12 * m2 + m13 * m3 + m23 * m123), T(-2) * (-m12 * m1 + s * m2 + m23 * m3 - m13 * m123),
                    T(-2) * (-m13 * m1 - m23 * m2 + s * m3 + m12 * m123));
    return Motor(r, t);
  }

  template <class U>
  GMAPP_HD Motor<U> cast() const {
    return Motor<U>(Rotor<U>(U(rotor.w), U(rotor.x), U(rotor.y), U(rotor.z)), Vec3<U>::cast(translation));
  }
};

/// The gafro generator [e12, e13, e23, e1∞, e2∞, e3∞] of a twist: (ωz, −ωy, ωx, vx, vy, vz).
template <class T>
GMAPP_HD inline void to_gafro_generator(const Twist<T>& xi, T* g) {
  g[0] = xi.angular.z;
  g[1] = -xi.angular.y;
  g[2] = xi.angular.x;
  g[3] = xi.linear.x;
  g[4] = xi.linear.y;
  g[5] = xi.linear.z;
}
template <class T>
GMAPP_HD inline Twist<T> from_gafro_generator(const T* g) {
  return Twist<T>(Vec3<T>(g[2], -g[1], g[0]), Vec3<T>(g[3], g[4], g[5]));
}

using Motorf = Motor<float>;
using Motord = Motor<double>;

}  // namespace gmapp
