// gmapp/core/vec3.hpp — a plain 3-vector usable on host, device and with SIMD packs as T.
#pragma once

#include "gmapp/core/config.hpp"
#include "gmapp/core/scalar_ops.hpp"

namespace gmapp {

template <class T>
struct Vec3 {
  T x, y, z;

  GMAPP_HD GMAPP_INLINE Vec3() : x(0), y(0), z(0) {}
  GMAPP_HD GMAPP_INLINE Vec3(const T& x_, const T& y_, const T& z_) : x(x_), y(y_), z(z_) {}
  template <class U>
  GMAPP_HD GMAPP_INLINE static Vec3 cast(const Vec3<U>& o) {
    return Vec3(static_cast<T>(o.x), static_cast<T>(o.y), static_cast<T>(o.z));
  }

  GMAPP_HD GMAPP_INLINE Vec3 operator+(const Vec3& o) const { return Vec3(x + o.x, y + o.y, z + o.z); }
  GMAPP_HD GMAPP_INLINE Vec3 operator-(const Vec3& o) const { return Vec3(x - o.x, y - o.y, z - o.z); }
  GMAPP_HD GMAPP_INLINE Vec3 operator-() const { return Vec3(-x, -y, -z); }
  GMAPP_HD GMAPP_INLINE Vec3 operator*(const T& s) const { return Vec3(x * s, y * s, z * s); }
  GMAPP_HD GMAPP_INLINE Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  GMAPP_HD GMAPP_INLINE Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
};

template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> operator*(const T& s, const Vec3<T>& v) {
  return v * s;
}
template <class T>
GMAPP_HD GMAPP_INLINE T dot(const Vec3<T>& a, const Vec3<T>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
  return Vec3<T>(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
template <class T>
GMAPP_HD GMAPP_INLINE T squared_norm(const Vec3<T>& a) {
  return dot(a, a);
}
template <class T>
GMAPP_HD GMAPP_INLINE T norm(const Vec3<T>& a) {
  return ops::sqrt(dot(a, a));
}

/// Lane-wise select of whole vectors.
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> select(const typename ScalarOps<T>::mask_type& m, const Vec3<T>& a, const Vec3<T>& b) {
  return Vec3<T>(ops::select(m, a.x, b.x), ops::select(m, a.y, b.y), ops::select(m, a.z, b.z));
}

/// a / |a|, or the zero vector where |a| <= tiny (no NaN for a zero input).
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> normalize_or_zero(const Vec3<T>& a, const T& tiny) {
  const T n = norm(a);
  const typename ScalarOps<T>::mask_type ok = n > tiny;
  const T inv = ops::select(ok, T(1) / ops::max(n, tiny), T(0));
  return a * inv;
}

}  // namespace gmapp
