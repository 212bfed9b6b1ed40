// A synthetic depth-camera rig for the perception tests and benchmark: a known scene of
// axis-aligned boxes and balls (e.g. the Panda's collision spheres) rendered analytically to 16-bit
// depth images by ray casting, with depth noise and dropouts, and the true visible surface.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "gmapp/math/motor.hpp"
#include "gmapp/perception/io.hpp"

namespace gmapp::perception::testing {

struct AABB {
  Vec3<float> lo, hi;
};
struct Ball {
  Vec3<float> c;
  float r;
};
struct SyntheticScene {
  std::vector<AABB> boxes;
  std::vector<Ball> balls;

  /// Distance t > 1e-6 along o + t·d to the first surface, +inf when none.
  float cast(const Vec3<float>& o, const Vec3<float>& d) const {
    float best = std::numeric_limits<float>::infinity();
    for (const AABB& b : boxes) {
      float t0 = 0.0f, t1 = best;
      const float oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z};
      const float lo[3] = {b.lo.x, b.lo.y, b.lo.z}, hi[3] = {b.hi.x, b.hi.y, b.hi.z};
      bool hit = true;
      for (int a = 0; a < 3 && hit; ++a) {
        const float inv = 1.0f / dd[a];
        float ta = (lo[a] - oo[a]) * inv, tb = (hi[a] - oo[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
        hit = t0 <= t1;
      }
      if (hit && t0 > 1e-6f && t0 < best) best = t0;
    }
    const float dd = dot(d, d);
    for (const Ball& s : balls) {
      const Vec3<float> oc = o - s.c;
      const float b = dot(oc, d), c = dot(oc, oc) - s.r * s.r;
      const float disc = b * b - dd * c;
      if (disc < 0) continue;
      const float t = (-b - std::sqrt(disc)) / dd;
      if (t > 1e-6f && t < best) best = t;
    }
    return best;
  }
};

/// A pinhole camera at `eye` looking at `target` (optical frame: x right, y down, z forward).
struct Camera {
  Intrinsics k;
  std::uint32_t width = 848, height = 480;
  Motorf pose;  ///< camera → base

  static Camera look_at(const Vec3<float>& eye, const Vec3<float>& target, std::uint32_t w = 848, std::uint32_t h = 480,
                        float fov_x_deg = 87.0f) {
    Camera c;
    c.width = w;
    c.height = h;
    const float fx = 0.5f * static_cast<float>(w) / std::tan(0.5f * fov_x_deg * 3.14159265f / 180.0f);
    c.k = Intrinsics{fx, fx, 0.5f * static_cast<float>(w) - 0.5f, 0.5f * static_cast<float>(h) - 0.5f};
    const Vec3<float> z = normalize_or_zero(target - eye, 1e-9f);
    const Vec3<float> x = normalize_or_zero(cross(z, Vec3<float>(0, 0, 1)), 1e-9f);
    const Vec3<float> y = cross(z, x);
    const float m[9] = {x.x, y.x, z.x, x.y, y.y, z.y, x.z, y.z, z.z};
    c.pose = Motorf(Rotor<float>::from_matrix(m), eye);
    return c;
  }
  /// The ray through pixel (u, v) in the base frame, scaled so that its camera-z component is 1.
  Vec3<float> ray(float u, float v) const { return pose.rotate(Vec3<float>((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0f)); }
};

struct RenderNoise {
  float sigma0 = 0.0005f;  ///< depth noise σ = sigma0 + sigma2·z², m
  float sigma2 = 0.001f;
  float dropout = 0.03f;  ///< fraction of pixels with no measurement
  float max_range = 6.0f;  ///< m
};

/// Depth image (raw = round(z / scale), 0 = no measurement) of the scene seen by the camera.
inline DepthImage render(const SyntheticScene& s, const Camera& cam, float scale, const RenderNoise& n, std::uint32_t seed) {
  DepthImage d;
  d.width = cam.width;
  d.height = cam.height;
  d.data.assign(static_cast<std::size_t>(cam.width) * cam.height, 0);
  std::mt19937 rng(seed);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  std::uniform_real_distribution<float> uni(0.0f, 1.0f);
  for (std::uint32_t v = 0; v < cam.height; ++v)
    for (std::uint32_t u = 0; u < cam.width; ++u) {
      const float t = s.cast(cam.pose.translation, cam.ray(static_cast<float>(u), static_cast<float>(v)));
      const float g = gauss(rng), drop = uni(rng);
      if (!(t < n.max_range) || drop < n.dropout) continue;
      const float z = t + g * (n.sigma0 + n.sigma2 * t * t);
      const float raw = std::round(z / scale);
      if (raw >= 1.0f && raw < 65535.0f) d.data[static_cast<std::size_t>(v) * cam.width + u] = static_cast<std::uint16_t>(raw);
    }
  return d;
}

/// Whether point p (on a surface of the scene) is seen by the camera: inside the image and the
/// first surface along the ray is p itself.
inline bool visible(const SyntheticScene& s, const Camera& cam, const Vec3<float>& p) {
  const Vec3<float> pc = cam.pose.inverse().act(p);
  if (pc.z <= 0.05f) return false;
  const float u = cam.k.fx * pc.x / pc.z + cam.k.cx, v = cam.k.fy * pc.y / pc.z + cam.k.cy;
  if (u < -0.5f || v < -0.5f || u > static_cast<float>(cam.width) - 0.5f || v > static_cast<float>(cam.height) - 0.5f)
    return false;
  const Vec3<float> d = (p - cam.pose.translation) * (1.0f / pc.z);  // camera-z component 1
  return s.cast(cam.pose.translation, d) >= pc.z - 1e-4f;
}

/// Points on the faces of box b, `step` apart.
inline std::vector<Vec3<float>> surface_samples(const AABB& b, float step) {
  std::vector<Vec3<float>> out;
  const float lo[3] = {b.lo.x, b.lo.y, b.lo.z}, hi[3] = {b.hi.x, b.hi.y, b.hi.z};
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, w = (a + 2) % 3;
    for (int side = 0; side < 2; ++side)
      for (float pu = lo[u]; pu <= hi[u]; pu += step)
        for (float pw = lo[w]; pw <= hi[w]; pw += step) {
          float p[3];
          p[a] = side ? hi[a] : lo[a];
          p[u] = pu;
          p[w] = pw;
          out.emplace_back(p[0], p[1], p[2]);
        }
  }
  return out;
}

/// The test scene: a table (top at z = 0) in front of a robot at the origin, with three boxes on it
/// (boxes[5..7]; none of their faces lies on a 2 or 4 cm voxel boundary), in a room (floor, walls).
constexpr std::size_t kFirstObject = 5;
inline SyntheticScene table_scene() {
  SyntheticScene s;
  s.boxes.push_back({{0.25f, -0.6f, -0.05f}, {1.05f, 0.6f, 0.0f}});  // table
  // the room: floor 0.75 m below the table top, walls behind the robot and to the sides
  s.boxes.push_back({{-3.0f, -3.0f, -0.80f}, {3.0f, 3.0f, -0.75f}});
  s.boxes.push_back({{-1.55f, -3.0f, -0.80f}, {-1.50f, 3.0f, 2.5f}});
  s.boxes.push_back({{-3.0f, -2.55f, -0.80f}, {3.0f, -2.50f, 2.5f}});
  s.boxes.push_back({{-3.0f, 2.50f, -0.80f}, {3.0f, 2.55f, 2.5f}});
  s.boxes.push_back({{0.453f, -0.317f, 0.0f}, {0.613f, -0.157f, 0.21f}});
  s.boxes.push_back({{0.627f, 0.113f, 0.0f}, {0.767f, 0.293f, 0.13f}});
  s.boxes.push_back({{0.815f, -0.093f, 0.0f}, {0.905f, 0.047f, 0.35f}});
  return s;
}
/// Two cameras on either side in front of the robot, looking at the table.
inline std::array<Camera, 2> table_cameras(std::uint32_t w = 848, std::uint32_t h = 480) {
  return {Camera::look_at({1.45f, -0.85f, 0.85f}, {0.55f, 0.0f, 0.15f}, w, h),
          Camera::look_at({1.45f, 0.85f, 0.85f}, {0.55f, 0.0f, 0.15f}, w, h)};
}

}  // namespace gmapp::perception::testing
