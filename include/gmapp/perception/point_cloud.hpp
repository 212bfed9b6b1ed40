// gmapp/perception/point_cloud.hpp — the point cloud the perception pipeline moves around.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "gmapp/math/motor.hpp"

namespace gmapp::perception {

/// Points as struct-of-arrays, in metres. An organised cloud (height > 1, from a depth image or an
/// organised PCD) keeps one entry per pixel, row-major, with NaN where there is no measurement; an
/// unorganised one has height 1. Readers keep invalid points (NaN, ±inf) as they are in the file:
/// the pipeline drops and counts them.
struct PointCloud {
  std::vector<float> x, y, z;
  std::uint32_t width = 0, height = 0;
  /// The sensor pose the file declares (PCD VIEWPOINT), identity otherwise.
  Motorf viewpoint;

  std::size_t size() const { return x.size(); }
  bool organised() const { return height > 1; }
  void reserve(std::size_t n) {
    x.reserve(n);
    y.reserve(n);
    z.reserve(n);
  }
  void push_back(float px, float py, float pz) {
    x.push_back(px);
    y.push_back(py);
    z.push_back(pz);
  }
};

}  // namespace gmapp::perception
