// Where the rollout kernels write what a cycle returns: the caller's own arrays where the driver
// lets them be registered (mapped over the bus: nothing to copy after the launch), else the
// engine's pinned outputs, copied into the caller's after the wait.
#pragma once

#include <algorithm>
#include <cstddef>

#include "launch.cuh"

namespace gmapp::exec::detail {

/// A caller's host array that the kernels write into directly: registered (cudaHostRegisterMapped)
/// at its first use, unregistered when another array takes its place or the outputs go. bind
/// returns its device address, or null where it cannot be registered (the driver refuses, e.g.
/// memory pinned already). A refused array is not tried again until another takes its place.
struct HostTarget {
  HostTarget() = default;
  HostTarget(const HostTarget&) = delete;
  HostTarget& operator=(const HostTarget&) = delete;
  ~HostTarget() { release(); }
  void* bind(void* p, std::size_t n) {
    if (p == host && n == bytes) return dev;
    release();
    host = p;
    bytes = n;
    if (p == nullptr || n == 0) return nullptr;
    if (cudaHostRegister(p, n, cudaHostRegisterMapped) != cudaSuccess) {
      (void)cudaGetLastError();  // not sticky: clear it, the copies take over
      return nullptr;
    }
    registered = true;
    if (cudaHostGetDevicePointer(&dev, p, 0) != cudaSuccess) {
      (void)cudaGetLastError();
      dev = nullptr;
    }
    return dev;
  }
  void release() {
    if (registered && cudaHostUnregister(host) != cudaSuccess) (void)cudaGetLastError();  // not left for a later check
    registered = false;
    host = dev = nullptr;
    bytes = 0;
  }
  void* host = nullptr;
  void* dev = nullptr;
  std::size_t bytes = 0;
  bool registered = false;
};

/// The pinned outputs of n agents × steps samples, their device addresses, and the caller's
/// arrays where registered. Not thread-safe; one cycle at a time.
class RolloutOutputs {
 public:
  explicit RolloutOutputs(bool register_targets) : register_(register_targets) {}
  /// Sizes the pinned outputs (no allocation once large enough) and takes their device addresses
  /// (a driver call each). Until it returns, ready() is false.
  void reserve(int agents, int steps) {
    mapped_ = {};
    const std::size_t samples = static_cast<std::size_t>(agents) * steps;
    poses_.reserve(samples);
    twists_.reserve(samples);
    clear_.reserve(samples);
    costs_.reserve(static_cast<std::size_t>(agents));
    bad_.reserve(static_cast<std::size_t>(agents));
    Mapped m;
    m.poses = device_address(poses_.p);
    m.twists = device_address(twists_.p);
    m.clearance = device_address(clear_.p);
    m.costs = device_address(costs_.p);
    m.bad = device_address(bad_.p);
    mapped_ = m;
    agents_ = agents;
    samples_ = samples;
  }
  bool ready() const { return mapped_.poses != nullptr; }
  /// The launch's output addresses: the pinned outputs.
  void bind_pinned(RolloutArgs& a) const {
    a.out_poses = mapped_.poses;
    a.out_twists = mapped_.twists;
    a.out_clearance = mapped_.clearance;
    a.out_costs = mapped_.costs;
    a.out_bad = mapped_.bad;
  }
  /// The launch's output addresses: the caller's arrays where they can be registered (and the
  /// engine was not told otherwise), else the pinned outputs. Returns how many of the three sample
  /// arrays are written in place.
  int bind(RolloutArgs& a, Motorf* poses, Twist<float>* twists, float* clearance) {
    direct_poses_ = target(0, poses);
    direct_twists_ = target(1, twists);
    direct_clearance_ = target(2, clearance);
    bind_pinned(a);
    if (direct_poses_) a.out_poses = direct_poses_;
    if (direct_twists_) a.out_twists = direct_twists_;
    if (direct_clearance_) a.out_clearance = direct_clearance_;
    return (direct_poses_ != nullptr) + (direct_twists_ != nullptr) + (direct_clearance_ != nullptr);
  }
  /// Clears the agents' error flags (no launch may be in flight).
  void clear_flags() { std::fill(bad_.p, bad_.p + agents_, 0); }
  /// The first agent whose force was not finite in the last cycle, or -1 (after the wait).
  int first_bad() const {
    const int* b = std::find(bad_.p, bad_.p + agents_, 1);
    return b == bad_.p + agents_ ? -1 : static_cast<int>(b - bad_.p);
  }
  /// After the wait: what was not written in place, into the caller's arrays, and the costs.
  void copy_back(Motorf* poses, Twist<float>* twists, float* clearance, planner::Costs* costs) const {
    if (!direct_poses_) std::copy(poses_.p, poses_.p + samples_, poses);
    if (!direct_twists_) std::copy(twists_.p, twists_.p + samples_, twists);
    if (!direct_clearance_) std::copy(clear_.p, clear_.p + samples_, clearance);
    std::copy(costs_.p, costs_.p + agents_, costs);
  }
  /// Unregisters the caller's arrays (no launch of the engine's may still write into them).
  void release_targets() {
    for (HostTarget& t : targets_) t.release();
  }

 private:
  template <class T>
  T* target(int i, T* p) {
    return register_ ? static_cast<T*>(targets_[i].bind(p, samples_ * sizeof(T))) : nullptr;
  }
  template <class T>
  static T* device_address(T* host) {
    void* d = nullptr;
    GMAPP_CUDA(cudaHostGetDevicePointer(&d, host, 0));
    return static_cast<T*>(d);
  }
  struct Mapped {
    Motorf* poses = nullptr;
    Twist<float>* twists = nullptr;
    float* clearance = nullptr;
    planner::Costs* costs = nullptr;
    int* bad = nullptr;
  };
  bool register_;
  int agents_ = 0;
  std::size_t samples_ = 0;
  PinnedBuffer<Motorf> poses_;
  PinnedBuffer<Twist<float>> twists_;
  PinnedBuffer<float> clear_;
  PinnedBuffer<planner::Costs> costs_;
  PinnedBuffer<int> bad_;
  Mapped mapped_;
  HostTarget targets_[3];  ///< the caller's poses, twists and clearances, where registered
  Motorf* direct_poses_ = nullptr;
  Twist<float>* direct_twists_ = nullptr;
  float* direct_clearance_ = nullptr;
};

}  // namespace gmapp::exec::detail
