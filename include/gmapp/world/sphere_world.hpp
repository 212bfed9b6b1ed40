// gmapp/world/sphere_world.hpp — the sphere world S_W: N_O spheres in struct-of-arrays form.
#pragma once

#include <cstddef>
#include <vector>

#include "gmapp/core/vec3.hpp"

namespace gmapp::world {

/// A world of spheres (centres in metres, radii in metres), stored as four arrays.
/// Construction validates: every coordinate finite, every radius finite and > 0; otherwise
/// gmapp::Error names the sphere index and the problem.
class SphereWorld {
 public:
  SphereWorld() = default;
  SphereWorld(std::vector<float> x, std::vector<float> y, std::vector<float> z, std::vector<float> r);

  /// Appends one sphere (validated).
  void add(float x, float y, float z, float r);
  /// Appends all spheres of another world.
  void append(const SphereWorld& other);
  void reserve(std::size_t n);
  /// Moves the arrays out (their memory can be refilled and given back through the constructor),
  /// leaving the world empty.
  void release(std::vector<float>& x, std::vector<float>& y, std::vector<float>& z, std::vector<float>& r);

  std::size_t size() const { return x_.size(); }
  bool empty() const { return x_.empty(); }
  const std::vector<float>& x() const { return x_; }
  const std::vector<float>& y() const { return y_; }
  const std::vector<float>& z() const { return z_; }
  const std::vector<float>& r() const { return r_; }
  Vec3<float> centre(std::size_t i) const { return {x_[i], y_[i], z_[i]}; }
  float radius(std::size_t i) const { return r_[i]; }
  /// Largest radius (0 for an empty world).
  float max_radius() const { return r_max_; }

 private:
  std::vector<float> x_, y_, z_, r_;
  float r_max_ = 0.0f;
};

}  // namespace gmapp::world
