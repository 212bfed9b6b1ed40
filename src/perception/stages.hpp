// The per-point arithmetic of the perception pipeline, one definition for the CPU loops
// (pipeline.cpp) and the CUDA kernels (cuda/perception.cu): back-projection, the extrinsic
// transform, the finite test, the crop box, the self-filter grid lookup and the voxel index. Both
// compile it without FMA contraction, so both round alike and the CPU and CUDA pipelines give the
// same voxels bit for bit. Private to the library.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "gmapp/core/config.hpp"
#include "gmapp/math/motor.hpp"

namespace gmapp::perception::stages {

/// The rotation matrix (row-major, from the normalised rotor) and translation of a sensor's
/// extrinsics.
struct Transform {
  float m[9];
  float tx, ty, tz;
};
inline Transform make_transform(const Motorf& e) {
  Transform t{};
  e.rotor.normalized().to_matrix(t.m);
  t.tx = e.translation.x;
  t.ty = e.translation.y;
  t.tz = e.translation.z;
  return t;
}
GMAPP_HD GMAPP_INLINE void apply(const Transform& t, float x, float y, float z, float& X, float& Y, float& Z) {
  X = t.m[0] * x + t.m[1] * y + t.m[2] * z + t.tx;
  Y = t.m[3] * x + t.m[4] * y + t.m[5] * z + t.ty;
  Z = t.m[6] * x + t.m[7] * y + t.m[8] * z + t.tz;
}

/// x − x is 0 for finite x and NaN for NaN or ±inf.
GMAPP_HD GMAPP_INLINE bool finite3(float x, float y, float z) { return (x - x == 0.0f) & (y - y == 0.0f) & (z - z == 0.0f); }

/// Pinhole back-projection of one pixel with raw depth != 0, in double then rounded once:
/// z = raw·scale, x = (u − cx) z / fx, y = (v − cy) z / fy.
struct Camera {
  double fx, fy, cx, cy, scale;
};
GMAPP_HD GMAPP_INLINE void back_project(const Camera& k, std::uint16_t raw, std::uint32_t u, std::uint32_t v, float& x, float& y,
                                        float& z) {
  const double d = raw * k.scale;
  x = static_cast<float>((u - k.cx) * d / k.fx);
  y = static_cast<float>((v - k.cy) * d / k.fy);
  z = static_cast<float>(d);
}

/// The crop box, inclusive.
struct Crop {
  float x0, y0, z0, x1, y1, z1;
};
GMAPP_HD GMAPP_INLINE bool in_crop(const Crop& c, float x, float y, float z) {
  return (x >= c.x0) & (x <= c.x1) & (y >= c.y0) & (y <= c.y1) & (z >= c.z0) & (z <= c.z1);
}

/// The self-filter's uniform grid over the grown robot spheres (cell → sphere ids, CSR).
struct SelfGrid {
  float lx, ly, lz, hx, hy, hz;  ///< the grown spheres' box
  float inv;  ///< 1 / cell
  std::int32_t mx, my, mz;  ///< dims − 1
  std::int32_t ny, nz;  ///< dims[1], dims[2]
  const std::uint32_t* start;  ///< cell c's ids are ids[start[c] .. start[c + 1])
  const std::uint32_t* ids;
  const float *sx, *sy, *sz, *r2;  ///< centres and (r + margin)²
};
GMAPP_HD GMAPP_INLINE std::int32_t self_cell(float q, std::int32_t m) {
  const auto c = static_cast<std::int32_t>(q);
  return c < m ? c : m;
}
GMAPP_HD GMAPP_INLINE bool inside_robot(const SelfGrid& g, float x, float y, float z) {
  if (!(x >= g.lx && x <= g.hx && y >= g.ly && y <= g.hy && z >= g.lz && z <= g.hz)) return false;
  const std::int32_t cx = self_cell((x - g.lx) * g.inv, g.mx), cy = self_cell((y - g.ly) * g.inv, g.my),
                     cz = self_cell((z - g.lz) * g.inv, g.mz);
  const std::size_t cell = (static_cast<std::size_t>(cx) * g.ny + cy) * g.nz + cz;
  for (std::uint32_t j = g.start[cell]; j < g.start[cell + 1]; ++j) {
    const std::uint32_t s = g.ids[j];
    const float ex = x - g.sx[s], ey = y - g.sy[s], ez = z - g.sz[s];
    if (ex * ex + ey * ey + ez * ez <= g.r2[s]) return true;
  }
  return false;
}

/// floor(q) for the voxel index, branchless (so that GCC vectorises the CPU loop, which a clamp
/// before the conversion prevents): where |q| < 2^21 the quotient is truncated and lowered by one
/// where truncation rounded up; elsewhere (which keeps the conversion defined) the result is 2^22,
/// outside the key's index range, so the point counts as cropped.
GMAPP_HD GMAPP_INLINE std::int32_t voxel_floor(float q) {
#if defined(GMAPP_ON_DEVICE)
  const std::int32_t ok = fabsf(q) < 2097152.0f;
#else
  const std::int32_t ok = std::fabs(q) < 2097152.0f;
#endif
  const float qs = q * static_cast<float>(ok);
  const auto t = static_cast<std::int32_t>(qs);
  return t - static_cast<std::int32_t>(qs < static_cast<float>(t)) + (1 - ok) * 4194304;
}
/// Inside the voxel key's index range [−2^20, 2^20).
GMAPP_HD GMAPP_INLINE bool index_in_range(std::int32_t i) { return (i >= -(1 << 20)) & (i < (1 << 20)); }

/// The centre of voxel index i, in double then rounded once.
GMAPP_HD GMAPP_INLINE float voxel_centre(std::int32_t i, double voxel) { return static_cast<float>((i + 0.5) * voxel); }

}  // namespace gmapp::perception::stages
