#include "gmapp/world/primitives.hpp"

#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp::world {

namespace {
void check_positive(const char* what, float v) {
  if (!std::isfinite(v) || !(v > 0.0f)) throw Error(std::string(what) + " must be finite and > 0, got " + std::to_string(v));
}
void check_pose(const char* what, const Motorf& m) {
  const float vals[7] = {m.rotor.w, m.rotor.x, m.rotor.y, m.rotor.z, m.translation.x, m.translation.y, m.translation.z};
  for (float v : vals)
    if (!std::isfinite(v)) throw Error(std::string(what) + " pose is not finite");
  if (std::fabs(m.rotor.squared_norm() - 1.0f) > 1e-3f) throw Error(std::string(what) + " pose rotor is not a unit quaternion");
}
// At most this many spheres from one primitive (a 16 m cube at r_O = 2 cm): beyond it a typo in a
// size or r_O would exhaust memory.
constexpr double kMaxSpheres = 6.4e7;
void check_total(double n) {
  if (n > kMaxSpheres)
    throw Error("primitive would sample " + std::to_string(static_cast<long long>(n)) + " spheres (more than " +
                std::to_string(static_cast<long long>(kMaxSpheres)) + "): check its size and r_O");
}

// Lattice points along one axis: n = max(1, round(extent / spacing)) cells centred on 0.
int cells(float extent, float spacing) {
  const double n = std::floor(static_cast<double>(extent) / spacing + 0.5);
  if (n > 1e5)
    throw Error("primitive too large for its lattice (" + std::to_string(extent) + " m at spacing " + std::to_string(spacing) +
                " m)");
  return n < 1.0 ? 1 : static_cast<int>(n);
}
float offset(int i, int n, float spacing) { return (static_cast<float>(i) - 0.5f * static_cast<float>(n - 1)) * spacing; }
}  // namespace

SphereWorld sample(const Box& b, float r_o) {
  check_positive("r_O", r_o);
  check_positive("box size x", b.size.x);
  check_positive("box size y", b.size.y);
  check_positive("box size z", b.size.z);
  check_pose("box", b.pose);
  const float s = 2.0f * r_o;
  const int nx = cells(b.size.x, s), ny = cells(b.size.y, s), nz = cells(b.size.z, s);
  check_total(double(nx) * ny * nz);
  SphereWorld w;
  w.reserve(static_cast<std::size_t>(nx) * ny * nz);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Vec3<float> p = b.pose.act({offset(i, nx, s), offset(j, ny, s), offset(k, nz, s)});
        w.add(p.x, p.y, p.z, r_o);
      }
  return w;
}

SphereWorld sample(const Sphere& sp, float r_o) {
  check_positive("r_O", r_o);
  check_positive("sphere radius", sp.radius);
  const float s = 2.0f * r_o;
  const int n = cells(2.0f * sp.radius, s);
  check_total(double(n) * n * n);
  SphereWorld w;
  const float lim = sp.radius * sp.radius * (1.0f + 1e-5f);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec3<float> o(offset(i, n, s), offset(j, n, s), offset(k, n, s));
        if (squared_norm(o) <= lim) w.add(sp.centre.x + o.x, sp.centre.y + o.y, sp.centre.z + o.z, r_o);
      }
  if (w.empty()) w.add(sp.centre.x, sp.centre.y, sp.centre.z, r_o);
  return w;
}

SphereWorld sample(const Cylinder& c, float r_o) {
  check_positive("r_O", r_o);
  check_positive("cylinder radius", c.radius);
  check_positive("cylinder height", c.height);
  check_pose("cylinder", c.pose);
  const float s = 2.0f * r_o;
  const int n = cells(2.0f * c.radius, s), nz = cells(c.height, s);
  check_total(double(n) * n * nz);
  const float lim = c.radius * c.radius * (1.0f + 1e-5f);
  SphereWorld w;
  for (int k = 0; k < nz; ++k) {
    bool any = false;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const float ox = offset(i, n, s), oy = offset(j, n, s);
        if (ox * ox + oy * oy > lim) continue;
        const Vec3<float> p = c.pose.act({ox, oy, offset(k, nz, s)});
        w.add(p.x, p.y, p.z, r_o);
        any = true;
      }
    if (!any) {
      const Vec3<float> p = c.pose.act({0.0f, 0.0f, offset(k, nz, s)});
      w.add(p.x, p.y, p.z, r_o);
    }
  }
  return w;
}

}  // namespace gmapp::world
