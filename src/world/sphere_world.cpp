#include "gmapp/world/sphere_world.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp::world {

namespace {
void check_sphere(std::size_t i, float x, float y, float z, float r) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
    throw Error("sphere " + std::to_string(i) + ": centre is not finite");
  if (!std::isfinite(r) || !(r > 0.0f))
    throw Error("sphere " + std::to_string(i) + ": radius must be finite and > 0, got " + std::to_string(r));
}
}  // namespace

SphereWorld::SphereWorld(std::vector<float> x, std::vector<float> y, std::vector<float> z, std::vector<float> r)
    : x_(std::move(x)), y_(std::move(y)), z_(std::move(z)), r_(std::move(r)) {
  if (y_.size() != x_.size() || z_.size() != x_.size() || r_.size() != x_.size())
    throw Error("SphereWorld: x, y, z and r must have the same length (got " + std::to_string(x_.size()) + ", " +
                std::to_string(y_.size()) + ", " + std::to_string(z_.size()) + ", " + std::to_string(r_.size()) + ")");
  for (std::size_t i = 0; i < x_.size(); ++i) {
    check_sphere(i, x_[i], y_[i], z_[i], r_[i]);
    r_max_ = std::max(r_max_, r_[i]);
  }
}

void SphereWorld::add(float x, float y, float z, float r) {
  check_sphere(x_.size(), x, y, z, r);
  x_.push_back(x);
  y_.push_back(y);
  z_.push_back(z);
  r_.push_back(r);
  r_max_ = std::max(r_max_, r);
}

void SphereWorld::append(const SphereWorld& o) {
  x_.insert(x_.end(), o.x_.begin(), o.x_.end());
  y_.insert(y_.end(), o.y_.begin(), o.y_.end());
  z_.insert(z_.end(), o.z_.begin(), o.z_.end());
  r_.insert(r_.end(), o.r_.begin(), o.r_.end());
  r_max_ = std::max(r_max_, o.r_max_);
}

void SphereWorld::reserve(std::size_t n) {
  x_.reserve(n);
  y_.reserve(n);
  z_.reserve(n);
  r_.reserve(n);
}

}  // namespace gmapp::world
