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
  // One branch-free pass (x − x is 0 exactly for finite x); the throwing check only to name the
  // first bad sphere.
  const std::size_t n = x_.size();
  const float *px = x_.data(), *py = y_.data(), *pz = z_.data(), *pr = r_.data();
  bool ok = true;
  float r_max = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    ok &= (px[i] - px[i] == 0.0f) & (py[i] - py[i] == 0.0f) & (pz[i] - pz[i] == 0.0f) & (pr[i] - pr[i] == 0.0f) & (pr[i] > 0.0f);
    r_max = std::max(r_max, pr[i]);
  }
  if (!ok)
    for (std::size_t i = 0; i < n; ++i) check_sphere(i, px[i], py[i], pz[i], pr[i]);
  r_max_ = r_max;
}

void SphereWorld::release(std::vector<float>& x, std::vector<float>& y, std::vector<float>& z, std::vector<float>& r) {
  x = std::move(x_);
  y = std::move(y_);
  z = std::move(z_);
  r = std::move(r_);
  x_.clear();
  y_.clear();
  z_.clear();
  r_.clear();
  r_max_ = 0.0f;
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
