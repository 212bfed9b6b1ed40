// A device-built snapshot against the host snapshot of the same spheres: every array bit for bit.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "gmapp/world/device_snapshot.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::test {

inline void expect_same_snapshot(const world::DeviceSnapshotCopy& d, const world::WorldSnapshot& h, const std::string& what) {
  const world::GridIndex& g = h.grid();
  const std::size_t n = g.size();
  ASSERT_EQ(d.x.size(), n) << what;
  const auto bits = [](float v) {
    std::uint32_t u;
    std::memcpy(&u, &v, sizeof u);
    return u;
  };
  EXPECT_EQ(bits(d.shape.cell), bits(g.cell_size())) << what;
  EXPECT_EQ(bits(d.shape.ox), bits(g.origin().x)) << what;
  EXPECT_EQ(bits(d.shape.oy), bits(g.origin().y)) << what;
  EXPECT_EQ(bits(d.shape.oz), bits(g.origin().z)) << what;
  EXPECT_EQ(bits(d.shape.margin), bits(g.margin())) << what;
  EXPECT_EQ(d.shape.nx, g.nx()) << what;
  EXPECT_EQ(d.shape.ny, g.ny()) << what;
  EXPECT_EQ(d.shape.nz, g.nz()) << what;
  EXPECT_EQ(d.max_radius, g.max_radius()) << what;
  EXPECT_EQ(d.cell_start, g.cell_start()) << what;
  EXPECT_EQ(d.original_index, g.original_index()) << what;
  if (n == 0) return;
  const auto same = [&](const std::vector<float>& a, const float* b, const char* name) {
    std::size_t bad = 0, first = n;
    for (std::size_t k = 0; k < n; ++k)
      if (std::memcmp(&a[k], &b[k], sizeof(float)) != 0) {
        if (first == n) first = k;
        ++bad;
      }
    EXPECT_EQ(bad, 0u) << what << ": " << name << " differs at " << bad << " of " << n << " spheres, first at " << first
                       << " (device " << (first < n ? a[first] : 0.0f) << ", host " << (first < n ? b[first] : 0.0f) << ")";
  };
  same(d.x, g.x(), "x");
  same(d.y, g.y(), "y");
  same(d.z, g.z(), "z");
  same(d.r, g.r(), "r");
  if (h.has_neighbours()) {
    same(d.nn_x, h.nn_x(), "nn x");
    same(d.nn_y, h.nn_y(), "nn y");
    same(d.nn_z, h.nn_z(), "nn z");
  }
}

}  // namespace gmapp::test
