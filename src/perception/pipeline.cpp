// Sensor clouds to the sphere world: the CPU pipeline, one function a stage, and FrameSync
// (docs/perception.md). The per-point stages are point_stages.hpp, the voxel grouping voxelize.hpp,
// the self-filter grid self_grid.hpp; the CUDA pipeline is cuda/perception.cu.
#include "gmapp/perception/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>
#include <utility>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/policy.hpp"
#include "pipeline_hooks.hpp"
#include "pipeline_impl.hpp"

namespace gmapp::perception {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// The occupied voxels with at least minp points, in order (branch-free compaction).
void keep_min_points(const std::vector<std::uint64_t>& keys, const std::vector<std::uint32_t>& counts, std::uint32_t minp,
                     std::vector<std::uint64_t>& out) {
  out.resize(keys.size());
  std::size_t kept = 0;
  for (std::size_t j = 0; j < keys.size(); ++j) {
    out[kept] = keys[j];
    kept += static_cast<std::size_t>(counts[j] >= minp);
  }
  out.resize(kept);
}

// Checks every frame; returns the total number of points (pixels).
std::size_t check_frames(const std::vector<SensorFrame>& frames) {
  std::size_t total = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const SensorFrame& fr = frames[f];
    const std::string which = "perception: frame " + std::to_string(f);
    if ((fr.cloud == nullptr) == (fr.depth == nullptr))
      throw Error(which + (fr.cloud ? " has both a cloud and a depth image" : " has neither a cloud nor a depth image"));
    if (fr.cloud) {
      const PointCloud& pc = *fr.cloud;
      if (pc.y.size() != pc.x.size() || pc.z.size() != pc.x.size())
        throw Error(which + ": the cloud's x, y, z arrays differ in length");
      total += pc.size();
    } else {
      const DepthImage& d = *fr.depth;
      const Intrinsics& k = fr.intrinsics;
      if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.fx) || !std::isfinite(k.fy))
        throw Error(which + ": the intrinsics' fx and fy must be finite and > 0 (got " + num(k.fx) + ", " + num(k.fy) + ")");
      if (!std::isfinite(k.cx) || !std::isfinite(k.cy)) throw Error(which + ": the intrinsics' cx and cy must be finite");
      if (!(fr.depth_scale > 0) || !std::isfinite(fr.depth_scale))
        throw Error(which + ": the depth scale must be finite and > 0 (got " + num(fr.depth_scale) + ")");
      if (d.data.size() != static_cast<std::size_t>(d.width) * d.height)
        throw Error(which + ": the depth image holds " + std::to_string(d.data.size()) + " values, not " +
                    std::to_string(d.width) + " x " + std::to_string(d.height));
      total += d.data.size();
    }
    const Rotor<float>& q = fr.extrinsics.rotor;
    const Vec3<float>& t = fr.extrinsics.translation;
    const float v[7] = {q.w, q.x, q.y, q.z, t.x, t.y, t.z};
    for (float e : v)
      if (!std::isfinite(e)) throw Error(which + ": the extrinsics are not finite");
    if (std::fabs(q.squared_norm() - 1.0f) > 1e-3f)
      throw Error(which + ": the extrinsics' rotation is not a unit quaternion (|q|² = " + num(q.squared_norm()) + ")");
  }
  return total;
}

}  // namespace

void validate(const PipelineSettings& s) {
  if (!(std::isfinite(s.voxel) && s.voxel > 0.0f))
    throw Error("perception: voxel must be a finite size > 0 m (got " + num(s.voxel) + ")");
  static const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const float lo = s.crop[a], hi = s.crop[a + 3];
    if (std::isnan(lo) || std::isnan(hi)) throw Error(std::string("perception: crop ") + names[a] + " bound is NaN");
    if (lo > hi)
      throw Error(std::string("perception: crop ") + names[a] + "min (" + num(lo) + ") is greater than " + names[a] + "max (" +
                  num(hi) + ")");
  }
  if (s.min_points < 1) throw Error("perception: min_points must be >= 1 (got " + std::to_string(s.min_points) + ")");
  if (s.persistence < 1 || s.persistence > 1000)
    throw Error("perception: persistence must be in [1, 1000] frames (got " + std::to_string(s.persistence) + ")");
  if (!(std::isfinite(s.self_margin) && s.self_margin >= 0.0f))
    throw Error("perception: self_margin must be a finite distance >= 0 m (got " + num(s.self_margin) + ")");
  if (s.threads < 0 || s.threads > 256)
    throw Error("perception: threads must be in [0, 256] (0 = one a hardware thread; got " + std::to_string(s.threads) + ")");
  if (s.device_world && s.device != PipelineDevice::cuda)
    throw Error("perception: device_world needs device cuda (the CPU pipeline's world is on the host: use world::make_snapshot)");
  if (!s.host_world && !s.device_world)
    throw Error("perception: host_world off needs device_world on (the run would return no world at all)");
  if (!(std::isfinite(s.device_cell) && s.device_cell > 0.0f))
    throw Error("perception: device_cell must be a finite size > 0 m (got " + num(s.device_cell) + ")");
}

// --- Pipeline ------------------------------------------------------------------------------------

Pipeline::Impl::Impl(const PipelineSettings& s) : settings(s) {
  validate(s);
  const int n = s.threads > 0 ? s.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (s.device == PipelineDevice::cpu && n > 1) pool = std::make_unique<exec::detail::WorkerPool>(n);
  threads = {pool.get(), pool ? pool->threads() : 1};
  if (s.device == PipelineDevice::cuda) {
    if (!exec::cuda_available()) throw Error("perception: device cuda: " + exec::cuda_unavailable_reason());
#if defined(GMAPP_WITH_CUDA)
    cuda = detail::make_cuda_perception();
#endif
  }
}

Pipeline::Pipeline(const PipelineSettings& s) : impl_(std::make_unique<Impl>(s)) {}
Pipeline::~Pipeline() = default;
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;

const std::vector<std::uint64_t>& Pipeline::last_keys() const { return impl_->out_keys; }
const PipelineSettings& Pipeline::settings() const { return impl_->settings; }

void Pipeline::reset() {
  impl_->history.clear();
  if (impl_->cuda) impl_->cuda->reset();
}

void Pipeline::set_robot_spheres(world::SphereWorld spheres) {
  Impl& m = *impl_;
  m.robot = std::move(spheres);
  m.self_grid.build(m.robot, m.settings.self_margin);
  if (m.cuda) {
    if (m.self_grid.empty())
      m.cuda->clear_self_grid();
    else
      m.cuda->set_self_grid(m.self_grid.view(), m.self_grid.cells(), m.self_grid.ids(), m.self_grid.spheres());
  }
}

PipelineResult Pipeline::run(const std::vector<SensorFrame>& frames) {
  PipelineResult res;
  run(frames, res);
  return res;
}

void Pipeline::run(const std::vector<SensorFrame>& frames, PipelineResult& res) {
  res.counts = {};
  res.timings = {};
  if (impl_->cuda)
    impl_->run_cuda(frames, res);
  else
    impl_->run_cpu(frames, res);
}

void Pipeline::Impl::run_cuda(const std::vector<SensorFrame>& frames, PipelineResult& res) {
  const auto t_run = Clock::now();
  check_frames(frames);
  std::vector<detail::CudaFrame> cf(frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const SensorFrame& fr = frames[f];
    detail::CudaFrame& c = cf[f];
    c.transform = stages::make_transform(fr.extrinsics);
    if (fr.cloud) {
      c.x = fr.cloud->x.data();
      c.y = fr.cloud->y.data();
      c.z = fr.cloud->z.data();
      c.n = static_cast<std::uint32_t>(fr.cloud->size());
    } else {
      c.depth = fr.depth->data.data();
      c.n = static_cast<std::uint32_t>(fr.depth->data.size());
      c.width = fr.depth->width;
      c.camera = detail::camera_of(fr);
    }
  }
  cuda->run(cf, settings, res, out_keys);
  res.timings.total = ms_since(t_run);
}

// transform (with the merge and the invalid drop) → crop → self-filter → voxelize → filter →
// spheres, each stage timed.
void Pipeline::Impl::run_cpu(const std::vector<SensorFrame>& frames, PipelineResult& res) {
  const auto t_run = Clock::now();
  voxel_path = "";
  PipelineCounts& c = res.counts;
  PipelineTimings& tm = res.timings;

  auto t0 = Clock::now();
  c.points_in = check_frames(frames);
  c.invalid = points.transform(frames, c.points_in, threads);
  tm.transform = ms_since(t0);

  t0 = Clock::now();
  const stages::Crop box{settings.crop[0], settings.crop[1], settings.crop[2],
                         settings.crop[3], settings.crop[4], settings.crop[5]};
  c.cropped = points.keep_if([&](float x, float y, float z) { return stages::in_crop(box, x, y, z); }, threads);
  tm.crop = ms_since(t0);

  t0 = Clock::now();
  if (!self_grid.empty()) {
    const stages::SelfGrid sg = self_grid.view();
    c.self_filtered = points.keep_if([&](float x, float y, float z) { return !stages::inside_robot(sg, x, y, z); }, threads);
  }
  tm.self_filter = ms_since(t0);

  t0 = Clock::now();
  voxelize(c);
  tm.voxelize = ms_since(t0);

  t0 = Clock::now();
  filter(c);
  tm.filter = ms_since(t0);

  t0 = Clock::now();
  spheres(res);
  tm.spheres = ms_since(t0);
  tm.total = ms_since(t_run);
}

// The voxel indices (points beyond the key's index range count as cropped), grouped into the
// occupied voxels.
void Pipeline::Impl::voxelize(PipelineCounts& c) {
  std::uint64_t out_of_range = 0;
  const detail::VoxelIndices in = points.voxel_indices(settings.voxel, threads, out_of_range);
  c.cropped += out_of_range;
  voxel_path = grouping ? grouping(in, occupied) : radix.group(in, settings.min_points, threads, occupied);
  c.voxels = occupied.keys.size();
}

// min_points, then persistence: out_keys are the voxels that pass both.
void Pipeline::Impl::filter(PipelineCounts& c) {
  const auto minp = static_cast<std::uint32_t>(settings.min_points);
  const std::size_t nv = occupied.keys.size();
  if (settings.persistence == 1) {
    // No history: the voxels with enough points are the output (with min_points 1, all of them:
    // the occupied list itself, swapped in; both buffers keep their memory for the next run).
    if (minp <= 1)
      out_keys.swap(occupied.keys);
    else
      keep_min_points(occupied.keys, occupied.counts, minp, out_keys);
    c.below_min_points = nv - out_keys.size();
    c.not_persistent = 0;
    return;
  }
  const std::size_t need = static_cast<std::size_t>(settings.persistence) - 1;  // earlier frames (>= 1 here)
  // cur: the voxels with enough points; it joins the history.
  std::vector<std::uint64_t> cur;
  keep_min_points(occupied.keys, occupied.counts, minp, cur);
  c.below_min_points = nv - cur.size();
  out_keys.clear();
  if (history.size() >= need) {
    out_keys.assign(cur.begin(), cur.end());
    for (const auto& h : history) {
      std::size_t w = 0;
      auto it = h.begin();
      for (std::uint64_t key : out_keys) {
        it = std::lower_bound(it, h.end(), key);
        if (it == h.end()) break;
        if (*it == key) out_keys[w++] = key;
      }
      out_keys.resize(w);
    }
  }
  c.not_persistent = cur.size() - out_keys.size();
  history.push_back(std::move(cur));
  while (history.size() > need) history.pop_front();
}

// Voxel centres ((i + 0.5)·voxel in double), radius voxel/2, into the result's own arrays, reused
// when the caller passes the same result again (no page faults for fresh memory once warm).
void Pipeline::Impl::spheres(PipelineResult& res) {
  const std::size_t m = out_keys.size();
  std::vector<float> sx, sy, sz, sr;
  res.world.release(sx, sy, sz, sr);
  sx.resize(m);
  sy.resize(m);
  sz.resize(m);
  sr.assign(m, settings.voxel * 0.5f);
  const double vox = settings.voxel;
  const int T = threads.count;
  threads.each([&](int t) {
    for (std::size_t j = m * t / T; j < m * (t + 1) / T; ++j) {
      const auto idx = voxel_index(out_keys[j]);
      sx[j] = stages::voxel_centre(idx[0], vox);
      sy[j] = stages::voxel_centre(idx[1], vox);
      sz[j] = stages::voxel_centre(idx[2], vox);
    }
  });
  res.world = world::SphereWorld(std::move(sx), std::move(sy), std::move(sz), std::move(sr));
  res.counts.spheres = m;
}

// --- the hooks of tests and benchmarks (pipeline_hooks.hpp) ---------------------------------------

const char* detail::last_voxel_path(const Pipeline& p) { return PipelineAccess::impl(p).voxel_path; }
void detail::set_voxel_grouping(Pipeline& p, VoxelGrouping g) { PipelineAccess::impl(p).grouping = std::move(g); }

// --- FrameSync -----------------------------------------------------------------------------------

FrameSync::FrameSync(int sensors, double tolerance, double timeout)
    : tolerance_(tolerance), timeout_(timeout), newest_(-std::numeric_limits<double>::infinity()) {
  if (sensors < 1) throw Error("FrameSync: sensors must be >= 1 (got " + std::to_string(sensors) + ")");
  if (!(tolerance >= 0.0)) throw Error("FrameSync: tolerance must be >= 0 s (got " + num(tolerance) + ")");
  if (!(timeout > 0.0)) throw Error("FrameSync: timeout must be > 0 s (got " + num(timeout) + ")");
  slots_.resize(static_cast<std::size_t>(sensors));
}

void FrameSync::check(int sensor, double stamp) const {
  if (sensor < 0 || sensor >= sensors())
    throw Error("FrameSync: sensor " + std::to_string(sensor) + " is not in [0, " + std::to_string(sensors()) + ")");
  if (!std::isfinite(stamp)) throw Error("FrameSync: sensor " + std::to_string(sensor) + ": the stamp is not finite");
}

void FrameSync::push(int sensor, const PointCloud& cloud, const Motorf& extrinsics, double stamp) {
  check(sensor, stamp);
  store(sensor, std::make_shared<const PointCloud>(cloud), extrinsics, stamp);
}

void FrameSync::push(int sensor, PointCloud&& cloud, const Motorf& extrinsics, double stamp) {
  check(sensor, stamp);
  store(sensor, std::make_shared<const PointCloud>(std::move(cloud)), extrinsics, stamp);
}

void FrameSync::push(int sensor, std::shared_ptr<const PointCloud> cloud, const Motorf& extrinsics, double stamp) {
  check(sensor, stamp);
  if (!cloud) throw Error("FrameSync: sensor " + std::to_string(sensor) + ": no cloud");
  store(sensor, std::move(cloud), extrinsics, stamp);
}

void FrameSync::store(int sensor, std::shared_ptr<const PointCloud> cloud, const Motorf& extrinsics, double stamp) {
  Slot& s = slots_[static_cast<std::size_t>(sensor)];
  newest_ = std::max(newest_, stamp);
  if (stamp < s.stamp || newest_ - stamp > timeout_) {
    ++dropped_;  // out of order (older than the sensor's last frame, fused or not), or too old on arrival
  } else {
    if (s.cloud) ++replaced_;
    s.cloud = std::move(cloud);
    s.extrinsics = extrinsics;
    s.stamp = stamp;
  }
  for (Slot& o : slots_) {
    if (o.cloud && newest_ - o.stamp > timeout_) {
      o.cloud.reset();
      ++dropped_;
    }
  }
}

bool FrameSync::pop(std::vector<SensorFrame>& out) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Slot& s : slots_) {
    if (!s.cloud) return false;
    lo = std::min(lo, s.stamp);
    hi = std::max(hi, s.stamp);
  }
  if (hi - lo > tolerance_) return false;
  out.clear();
  for (Slot& s : slots_) {
    out.emplace_back(std::move(s.cloud), s.extrinsics, s.stamp);
    s.cloud.reset();  // the stamp stays: a later frame older than it is out of order
  }
  return true;
}

}  // namespace gmapp::perception
