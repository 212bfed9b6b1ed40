// The generic serial chain (robot/chain.hpp) and the sphere covers (robot/urdf.hpp), without URDF:
// FK against 4×4 homogeneous matrices built independently, the point Jacobian against central
// differences of FK in float and double, and every point of each primitive inside its cover.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/robot/chain.hpp"
#include "gmapp/robot/urdf.hpp"

namespace gmapp::robot {
namespace {

using V = Vec3<double>;
using Mat4 = std::array<double, 16>;  // row-major

Mat4 mul(const Mat4& a, const Mat4& b) {
  Mat4 c{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) c[4 * i + j] += a[4 * i + k] * b[4 * k + j];
  return c;
}
Mat4 translation(const V& t) { return {1, 0, 0, t.x, 0, 1, 0, t.y, 0, 0, 1, t.z, 0, 0, 0, 1}; }
// Rodrigues' formula about the unit axis u.
Mat4 rotation(const V& u, double a) {
  const double c = std::cos(a), s = std::sin(a), t = 1 - c;
  return {t * u.x * u.x + c,
          t * u.x * u.y - s * u.z,
          t * u.x * u.z + s * u.y,
          0,
          t * u.x * u.y + s * u.z,
          t * u.y * u.y + c,
          t * u.y * u.z - s * u.x,
          0,
          t * u.x * u.z - s * u.y,
          t * u.y * u.z + s * u.x,
          t * u.z * u.z + c,
          0,
          0,
          0,
          0,
          1};
}
// URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
Mat4 rpy(double r, double p, double y) {
  return mul(rotation({0, 0, 1}, y), mul(rotation({0, 1, 0}, p), rotation({1, 0, 0}, r)));
}

struct TestJoint {
  JointType type;
  V xyz, rpy, axis;
};

// A 7-link chain with every joint type, axes not along the frame axes.
const std::vector<TestJoint> kJoints = {
    {JointType::revolute, {0, 0, 0.3}, {0, 0, 0}, {0, 0, 1}},
    {JointType::revolute, {0.05, 0, 0}, {-1.5707963267948966, 0, 0.2}, {0, 1, 0}},
    {JointType::fixed, {0.1, 0.02, 0.3}, {0.3, -0.2, 0.1}, {0, 0, 1}},
    {JointType::prismatic, {0, 0.1, 0}, {0, 0.4, 0}, {0.6, 0, 0.8}},
    {JointType::continuous, {0, 0, 0.2}, {1.0, 0.5, -0.7}, {0.48, 0.6, 0.64}},
    {JointType::revolute, {0.08, -0.05, 0.1}, {0, 0, 0}, {1, 0, 0}},
};

Motord motor_of(const Mat4& m) { return Motord::from_matrix(m.data()); }

Chain<double> test_chain() {
  Chain<double> c;
  for (const TestJoint& j : kJoints) {
    const int i = c.num_links++;
    c.origin[i] = motor_of(mul(translation(j.xyz), rpy(j.rpy.x, j.rpy.y, j.rpy.z)));
    c.axis[i] = j.axis;
    c.type[i] = j.type;
    c.joint[i] = j.type == JointType::fixed ? -1 : c.num_joints++;
  }
  return c;
}

std::vector<Mat4> reference_frames(const std::vector<double>& q) {
  std::vector<Mat4> f = {translation({0, 0, 0})};
  int k = 0;
  for (const TestJoint& j : kJoints) {
    Mat4 m = mul(f.back(), mul(translation(j.xyz), rpy(j.rpy.x, j.rpy.y, j.rpy.z)));
    if (j.type == JointType::prismatic) m = mul(m, translation(j.axis * q[k++]));
    if (j.type == JointType::revolute || j.type == JointType::continuous) m = mul(m, rotation(j.axis, q[k++]));
    f.push_back(m);
  }
  return f;
}

std::vector<double> random_q(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::vector<double> q(static_cast<std::size_t>(n));
  for (double& v : q) v = u(rng);
  return q;
}

TEST(Chain, FramesEqualHomogeneousMatrices) {
  const Chain<double> c = test_chain();
  ASSERT_EQ(c.num_links, 7);
  ASSERT_EQ(c.num_joints, 5);
  std::mt19937 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    const std::vector<double> q = random_q(rng, c.num_joints);
    Motord f[kMaxChainLinks];
    link_frames(c, q.data(), f);
    const std::vector<Mat4> ref = reference_frames(q);
    for (int i = 0; i < c.num_links; ++i) {
      double m[16];
      f[i].to_matrix(m);
      for (int k = 0; k < 12; ++k)
        ASSERT_NEAR(m[k], ref[static_cast<std::size_t>(i)][k], 1e-12) << "link " << i << " entry " << k;
    }
  }
}

// Central differences of FK: the point's velocity and the link's angular velocity (from the
// rotation's change R(q + h e_j) R(q − h e_j)ᵀ).
template <class T>
void check_jacobian(T h, T tol) {
  const Chain<T> c = test_chain().cast<T>();
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<double> qd = random_q(rng, c.num_joints);
    std::vector<T> q(qd.begin(), qd.end());
    Motor<T> f[kMaxChainLinks];
    link_frames(c, q.data(), f);
    for (int link = 0; link < c.num_links; ++link) {
      const Vec3<T> local(T(0.03), T(-0.02), T(0.05));
      const Vec3<T> p = f[link].act(local);
      const ChainJacobian<T> jac = point_jacobian(c, f, link, p);
      ASSERT_EQ(jac.cols, c.num_joints);
      for (int j = 0; j < c.num_joints; ++j) {
        std::vector<T> qp = q, qm = q;
        qp[static_cast<std::size_t>(j)] += h;
        qm[static_cast<std::size_t>(j)] -= h;
        Motor<T> fp[kMaxChainLinks], fm[kMaxChainLinks];
        link_frames(c, qp.data(), fp);
        link_frames(c, qm.data(), fm);
        const Vec3<T> v = (fp[link].act(local) - fm[link].act(local)) * (T(1) / (T(2) * h));
        const Vec3<T> w = (fp[link].rotor * fm[link].rotor.reverse()).to_rotation_vector() * (T(1) / (T(2) * h));
        const T num[6] = {w.x, w.y, w.z, v.x, v.y, v.z};
        for (int r = 0; r < 6; ++r) ASSERT_NEAR(jac(r, j), num[r], tol) << "link " << link << " joint " << j << " row " << r;
      }
    }
  }
}

TEST(Chain, JacobianMatchesFiniteDifferencesDouble) { check_jacobian<double>(1e-6, 1e-8); }
TEST(Chain, JacobianMatchesFiniteDifferencesFloat) { check_jacobian<float>(1e-2f, 2e-3f); }

TEST(Chain, JointsBeyondALinkDoNotMoveIt) {
  const Chain<double> c = test_chain();
  const std::vector<double> q = {0.1, 0.2, 0.3, 0.4, 0.5};
  Motord f[kMaxChainLinks];
  link_frames(c, q.data(), f);
  // Link 2 hangs from joints 0 and 1 only: the others' columns are zero.
  const ChainJacobian<double> jac = point_jacobian(c, f, 2, f[2].translation);
  for (int j = 2; j < c.num_joints; ++j)
    for (int r = 0; r < 6; ++r) EXPECT_EQ(jac(r, j), 0.0);
  EXPECT_NE(jac(3, 0) * jac(3, 0) + jac(4, 0) * jac(4, 0), 0.0);
  // The prismatic joint (index 2) has no angular part and its axis as linear part.
  const ChainJacobian<double> j5 = point_jacobian(c, f, 5, f[5].translation);
  const V a = f[4].rotate(V(0.6, 0, 0.8));
  EXPECT_NEAR(j5(3, 2), a.x, 1e-15);
  EXPECT_NEAR(j5(5, 2), a.z, 1e-15);
  EXPECT_EQ(j5(0, 2), 0.0);
}

// --- covers ----------------------------------------------------------------------------------------

bool covered(const std::vector<CoverSphere>& s, const V& p) {
  for (const CoverSphere& c : s)
    if (norm(p - c.centre) <= c.radius * (1 + 1e-12) + 1e-12) return true;
  return false;
}

// Points of the box [−h, h]: a dense grid through the whole volume (faces, edges and corners
// included), plus random points.
std::vector<V> box_points(const V& h, int n) {
  std::vector<V> pts;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j)
      for (int k = 0; k <= n; ++k) pts.emplace_back(-h.x + 2 * h.x * i / n, -h.y + 2 * h.y * j / n, -h.z + 2 * h.z * k / n);
  return pts;
}

// How far the spheres reach beyond a shape: sd over points of each sphere's surface.
double sampled_bulge(const std::vector<CoverSphere>& s, const std::function<double(const V&)>& sd) {
  double worst = 0;
  const int n = 24;
  for (const CoverSphere& c : s)
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j < 2 * n; ++j) {
        const double th = 3.141592653589793 * i / n, ph = 3.141592653589793 * j / n;
        const V u(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        worst = std::max(worst, sd(c.centre + u * c.radius));
      }
  return worst;
}

double box_sd(const V& h, const V& p) {
  const V q(std::abs(p.x) - h.x, std::abs(p.y) - h.y, std::abs(p.z) - h.z);
  const V o(std::max(q.x, 0.0), std::max(q.y, 0.0), std::max(q.z, 0.0));
  return norm(o) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
}

TEST(SphereCover, BoxEveryPointInsideAndBulgeBounded) {
  for (const V size : {V(0.1, 0.2, 0.3), V(0.01, 0.08, 0.05), V(0.3, 0.2, 0.25), V(0.02, 0.02, 0.02)}) {
    double bulge = -1;
    const auto s = cover_box(size, 0.01, 4096, bulge);
    ASSERT_FALSE(s.empty());
    EXPECT_GT(bulge, 0);
    EXPECT_LE(bulge, 0.01);
    const V h = size * 0.5;
    for (const V& p : box_points(h, 40)) ASSERT_TRUE(covered(s, p)) << p.x << " " << p.y << " " << p.z;
    const double sampled = sampled_bulge(s, [h](const V& p) { return box_sd(h, p); });
    EXPECT_LE(sampled, bulge + 1e-12);
    // The bound is the true reach of the cover, not a loose one (it is exact for boxes).
    EXPECT_GE(sampled, 0.95 * bulge) << "size " << size.x << " " << size.y << " " << size.z;
  }
}

TEST(SphereCover, CylinderEveryPointInsideAndBulgeBounded) {
  for (const auto& [r, l] : std::vector<std::pair<double, double>>{{0.09, 0.283}, {0.05, 0.02}, {0.02, 0.4}}) {
    double bulge = -1;
    const auto s = cover_cylinder(r, l, 0.02, 4096, bulge);
    EXPECT_LE(bulge, 0.02);
    const int n = 40;
    for (int i = 0; i <= n; ++i)  // along the axis, both end faces included
      for (int k = 0; k <= n; ++k)  // radius, the rim included
        for (int a = 0; a < 64; ++a) {  // angle
          const double rr = r * k / n, ang = 2 * 3.141592653589793 * a / 64;
          const V p(rr * std::cos(ang), rr * std::sin(ang), -l / 2 + l * i / n);
          ASSERT_TRUE(covered(s, p)) << p.x << " " << p.y << " " << p.z;
        }
    const auto sd = [r, l](const V& p) {
      const double dr = std::hypot(p.x, p.y) - r, dz = std::abs(p.z) - l / 2;
      return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0)) + std::min(std::max(dr, dz), 0.0);
    };
    EXPECT_LE(sampled_bulge(s, sd), bulge + 1e-12);
  }
}

TEST(SphereCover, CapsuleEveryPointInsideAndBulgeExact) {
  const double r = 0.09, l = 0.283;
  double bulge = -1;
  const auto s = cover_capsule(r, l, 0.01, 4096, bulge);
  EXPECT_LE(bulge, 0.01);
  EXPECT_GE(s.size(), 2u);
  const auto sd = [r, l](const V& p) { return std::hypot(std::hypot(p.x, p.y), std::max(std::abs(p.z) - l / 2, 0.0)) - r; };
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  int inside = 0;
  for (int i = 0; i < 200000; ++i) {
    const V p(u(rng) * r, u(rng) * r, u(rng) * (l / 2 + r));
    if (sd(p) > 0) continue;
    ++inside;
    ASSERT_TRUE(covered(s, p));
  }
  EXPECT_GT(inside, 100000);
  // The points on the surface midway between two centres: the tightest spot.
  const double step = l / static_cast<double>(s.size() - 1);
  for (std::size_t i = 0; i + 1 < s.size(); ++i)
    for (int a = 0; a < 64; ++a) {
      const double ang = 2 * 3.141592653589793 * a / 64;
      ASSERT_TRUE(covered(s, V(r * std::cos(ang), r * std::sin(ang), -l / 2 + step * (i + 0.5))));
    }
  const double sampled = sampled_bulge(s, sd);
  EXPECT_LE(sampled, bulge + 1e-12);
  EXPECT_GE(sampled, 0.99 * bulge);
}

TEST(SphereCover, MeshCubeSolidInsideAndBulgeBounded) {
  // A closed cube of edge 0.1, outward triangles.
  const std::vector<V> v = {{0, 0, 0},   {0.1, 0, 0},   {0.1, 0.1, 0},   {0, 0.1, 0},
                            {0, 0, 0.1}, {0.1, 0, 0.1}, {0.1, 0.1, 0.1}, {0, 0.1, 0.1}};
  const std::vector<int> t = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                              1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
  double bulge = -1;
  const auto s = cover_mesh(v, t, 0.01, 4096, bulge);
  EXPECT_LE(bulge, 0.01);
  const V h(0.05, 0.05, 0.05);
  for (const V& p : box_points(h, 30)) ASSERT_TRUE(covered(s, p + h));
  EXPECT_LE(sampled_bulge(s, [h](const V& p) { return box_sd(h, p - h); }), bulge + 1e-12);
  // Interior spheres are larger than the boundary's: a solid cover, not a shell.
  double largest = 0;
  for (const CoverSphere& c : s) largest = std::max(largest, c.radius);
  EXPECT_GT(largest, 0.02);
}

TEST(SphereCover, BadArgumentsAreErrors) {
  double b = 0;
  EXPECT_THROW(cover_box(V(0, 1, 1), 0.01, 100, b), Error);
  EXPECT_THROW(cover_cylinder(-1, 1, 0.01, 100, b), Error);
  EXPECT_THROW(cover_capsule(0.1, 1, 0, 100, b), Error);
  try {
    cover_box(V(1, 1, 1), 1e-4, 50, b);
    FAIL() << "a cover over its limits";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("give a larger max_bulge"), std::string::npos) << e.what();
  }
  // A wide, thin disc at a fine bulge (a fuzzer's input, tests/fuzz/regressions/urdf): refused
  // for its sphere limit, not after minutes of containment tests.
  try {
    cover_cylinder(6.08, 0.3, 0.05, 256, b);
    FAIL() << "a cover over its limits";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("covering the cylinder within"), std::string::npos) << e.what();
  }
}

TEST(Urdf, SupportMatchesTheBuild) {
#if defined(GMAPP_HAVE_URDF)
  EXPECT_TRUE(urdf_supported());
#else
  EXPECT_FALSE(urdf_supported());
  try {
    load_urdf("robot.urdf", UrdfOptions{});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("without URDF support"), std::string::npos) << e.what();
  }
#endif
}

}  // namespace
}  // namespace gmapp::robot
