// Sensor clouds to the sphere world: the CPU pipeline and FrameSync (docs/perception.md).
#include "gmapp/perception/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <utility>

#include "cuda_perception.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/exec/policy.hpp"
#include "../exec/worker_pool.hpp"
#include "stages.hpp"

namespace gmapp::perception {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}


// Runs f(t) for t in [0, T): on the pool's threads, or inline without a pool.
template <class F>
void parallel(exec::detail::WorkerPool* pool, int T, F&& f) {
  if (!pool || T == 1) {
    for (int t = 0; t < T; ++t) f(t);
    return;
  }
  auto g = [&](std::size_t t, int) { f(static_cast<int>(t)); };
  pool->run(static_cast<std::size_t>(T), g);
}

// LSD radix sort of n keys < 2^bits, digits of at most 12 bits (as few passes as that allows, the
// digits as even as possible), ping-ponging between a and b; the result ends up in a. With T
// threads each pass counts and scatters T slices in parallel (slice t's keys of a digit go after
// slices < t's: the same stable order as one thread).
template <class K>
void radix_sort(std::vector<K>& a, std::vector<K>& b, std::size_t n, int bits, exec::detail::WorkerPool* pool, int T,
                std::vector<std::uint32_t>& count) {
  if (b.size() < n) b.resize(n);
  if (bits == 0) return;
  const int passes = (bits + 11) / 12;
  const int digit = (bits + passes - 1) / passes;
  const std::size_t buckets = std::size_t{1} << digit;
  count.resize(buckets * static_cast<std::size_t>(T));
  const auto slice = [&](int t) { return std::pair<std::size_t, std::size_t>(n * t / T, n * (t + 1) / T); };
  for (int shift = 0; shift < bits; shift += digit) {
    const K* src = a.data();
    K* dst = b.data();
    const K mask = static_cast<K>(buckets - 1);
    parallel(pool, T, [&](int t) {
      std::uint32_t* cnt = count.data() + buckets * t;
      std::fill(cnt, cnt + buckets, 0u);
      const auto [i0, i1] = slice(t);
      for (std::size_t i = i0; i < i1; ++i) ++cnt[(src[i] >> shift) & mask];
    });
    std::uint32_t sum = 0;
    for (std::size_t d = 0; d < buckets; ++d)
      for (int t = 0; t < T; ++t) {
        std::uint32_t& c = count[buckets * t + d];
        const std::uint32_t v = c;
        c = sum;
        sum += v;
      }
    parallel(pool, T, [&](int t) {
      std::uint32_t* cnt = count.data() + buckets * t;
      const auto [i0, i1] = slice(t);
      for (std::size_t i = i0; i < i1; ++i) dst[cnt[(src[i] >> shift) & mask]++] = src[i];
    });
    a.swap(b);
  }
}

// Run-length of a sorted key array into distinct keys and their counts. With T threads: slices
// aligned to run starts, each written at its slice's start (a slice has at most as many runs as
// keys), then moved down behind the slices before it — one pass over the keys either way.
template <class K>
void run_length(const K* k, std::size_t n, std::vector<std::uint64_t>& keys, std::vector<std::uint32_t>& counts,
                exec::detail::WorkerPool* pool = nullptr, int T = 1) {
  if (T <= 1 || n < (std::size_t{1} << 14)) {
    keys.clear();
    counts.clear();
    std::size_t i = 0;
    while (i < n) {
      std::size_t j = i + 1;
      while (j < n && k[j] == k[i]) ++j;
      keys.push_back(k[i]);
      counts.push_back(static_cast<std::uint32_t>(j - i));
      i = j;
    }
    return;
  }
  std::vector<std::size_t> start(static_cast<std::size_t>(T) + 1), runs(static_cast<std::size_t>(T));
  start[0] = 0;
  start[static_cast<std::size_t>(T)] = n;
  for (int t = 1; t < T; ++t) {
    std::size_t b = std::max(n * static_cast<std::size_t>(t) / static_cast<std::size_t>(T), start[static_cast<std::size_t>(t) - 1]);
    while (b > 0 && b < n && k[b] == k[b - 1]) ++b;
    start[static_cast<std::size_t>(t)] = b;
  }
  keys.resize(n);
  counts.resize(n);
  parallel(pool, T, [&](int t) {
    const std::size_t e = start[static_cast<std::size_t>(t) + 1];
    std::size_t i = start[static_cast<std::size_t>(t)], w = i;
    while (i < e) {
      std::size_t j = i + 1;
      while (j < e && k[j] == k[i]) ++j;
      keys[w] = k[i];
      counts[w] = static_cast<std::uint32_t>(j - i);
      ++w;
      i = j;
    }
    runs[static_cast<std::size_t>(t)] = w - start[static_cast<std::size_t>(t)];
  });
  std::size_t total = runs[0];
  for (int t = 1; t < T; ++t) {
    const std::size_t from = start[static_cast<std::size_t>(t)], m = runs[static_cast<std::size_t>(t)];
    std::memmove(keys.data() + total, keys.data() + from, m * sizeof(std::uint64_t));
    std::memmove(counts.data() + total, counts.data() + from, m * sizeof(std::uint32_t));
    total += m;
  }
  keys.resize(total);
  counts.resize(total);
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
      throw Error(std::string("perception: crop ") + names[a] + "min (" + num(lo) + ") is greater than " + names[a] +
                  "max (" + num(hi) + ")");
  }
  if (s.min_points < 1) throw Error("perception: min_points must be >= 1 (got " + std::to_string(s.min_points) + ")");
  if (s.persistence < 1 || s.persistence > 1000)
    throw Error("perception: persistence must be in [1, 1000] frames (got " + std::to_string(s.persistence) + ")");
  if (!(std::isfinite(s.self_margin) && s.self_margin >= 0.0f))
    throw Error("perception: self_margin must be a finite distance >= 0 m (got " + num(s.self_margin) + ")");
  if (s.voxel_method != VoxelMethod::radix && s.voxel_method != VoxelMethod::sort && s.voxel_method != VoxelMethod::hash)
    throw Error("perception: unknown voxel_method");
  if (s.threads < 0 || s.threads > 256)
    throw Error("perception: threads must be in [0, 256] (0 = one a hardware thread; got " + std::to_string(s.threads) + ")");
  if (s.device_world && s.device != PipelineDevice::cuda)
    throw Error("perception: device_world needs device cuda (the CPU pipeline's world is on the host: use world::make_snapshot)");
  if (!s.host_world && !s.device_world)
    throw Error("perception: host_world off needs device_world on (the run would return no world at all)");
  if (!(std::isfinite(s.device_cell) && s.device_cell > 0.0f))
    throw Error("perception: device_cell must be a finite size > 0 m (got " + num(s.device_cell) + ")");
}

Pipeline::Pipeline(const PipelineSettings& s) : settings_(s) {
  validate(s);
  const int threads = s.threads > 0 ? s.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (s.device == PipelineDevice::cpu && threads > 1) pool_ = std::make_unique<exec::detail::WorkerPool>(threads);
  if (s.device == PipelineDevice::cuda) {
    if (!exec::cuda_available()) throw Error("perception: device cuda: " + exec::cuda_unavailable_reason());
#if defined(GMAPP_WITH_CUDA)
    cuda_ = detail::make_cuda_perception();
#endif
  }
}
Pipeline::~Pipeline() = default;
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;

void Pipeline::reset() {
  history_.clear();
  if (cuda_) cuda_->reset();
}

void Pipeline::set_robot_spheres(world::SphereWorld spheres) {
  robot_ = std::move(spheres);
  build_self_grid();
  if (cuda_) {
    if (self_r2_.empty()) {
      cuda_->clear_self_grid();
    } else {
      stages::SelfGrid g = self_grid_view();
      cuda_->set_self_grid(g, self_start_.size() - 1, self_ids_.size(), self_r2_.size());
    }
  }
}

stages::SelfGrid Pipeline::self_grid_view() const {
  stages::SelfGrid g{};
  g.lx = self_lo_[0];
  g.ly = self_lo_[1];
  g.lz = self_lo_[2];
  g.hx = self_hi_[0];
  g.hy = self_hi_[1];
  g.hz = self_hi_[2];
  g.inv = 1.0f / self_cell_;
  g.mx = self_dims_[0] - 1;
  g.my = self_dims_[1] - 1;
  g.mz = self_dims_[2] - 1;
  g.ny = self_dims_[1];
  g.nz = self_dims_[2];
  g.start = self_start_.data();
  g.ids = self_ids_.data();
  g.sx = self_sx_.data();
  g.sy = self_sy_.data();
  g.sz = self_sz_.data();
  g.r2 = self_r2_.data();
  return g;
}

void Pipeline::build_self_grid() {
  self_start_.clear();
  self_ids_.clear();
  self_sx_ = robot_.x();
  self_sy_ = robot_.y();
  self_sz_ = robot_.z();
  self_r2_.clear();
  if (robot_.empty()) return;
  const float m = settings_.self_margin;
  std::array<float, 3> lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  std::array<float, 3> hi{-lo[0], -lo[1], -lo[2]};
  for (std::size_t i = 0; i < robot_.size(); ++i) {
    const float R = robot_.radius(i) + m;
    self_r2_.push_back(R * R);
    const float c[3] = {robot_.x()[i], robot_.y()[i], robot_.z()[i]};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], c[a] - R);
      hi[a] = std::max(hi[a], c[a] + R);
    }
  }
  self_lo_ = lo;
  self_hi_ = hi;
  // 5 cm cells, coarser when the box would need more than 2^18 of them.
  float cell = 0.05f;
  auto cells = [&](float c) {
    double n = 1;
    for (int a = 0; a < 3; ++a) n *= std::floor((hi[a] - lo[a]) / c) + 1;
    return n;
  };
  while (cells(cell) > double(1 << 18)) cell *= 2;
  self_cell_ = cell;
  for (int a = 0; a < 3; ++a) self_dims_[a] = static_cast<std::int32_t>(std::floor((hi[a] - lo[a]) / cell)) + 1;
  const std::size_t ncell = static_cast<std::size_t>(self_dims_[0]) * self_dims_[1] * self_dims_[2];
  auto range = [&](float c, float R, int a) {
    const auto clampi = [&](float v) {
      return std::clamp(static_cast<std::int32_t>(std::floor((v - lo[a]) / cell)), 0, self_dims_[a] - 1);
    };
    return std::pair<std::int32_t, std::int32_t>(clampi(c - R), clampi(c + R));
  };
  std::vector<std::uint32_t> cnt(ncell + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t i = 0; i < robot_.size(); ++i) {
      const float R = robot_.radius(i) + m;
      const auto rx = range(self_sx_[i], R, 0), ry = range(self_sy_[i], R, 1), rz = range(self_sz_[i], R, 2);
      for (std::int32_t cx = rx.first; cx <= rx.second; ++cx)
        for (std::int32_t cy = ry.first; cy <= ry.second; ++cy)
          for (std::int32_t cz = rz.first; cz <= rz.second; ++cz) {
            const std::size_t c = (static_cast<std::size_t>(cx) * self_dims_[1] + cy) * self_dims_[2] + cz;
            if (pass == 0)
              ++cnt[c + 1];
            else
              self_ids_[cnt[c]++] = static_cast<std::uint32_t>(i);
          }
    }
    if (pass == 0) {
      for (std::size_t c = 0; c < ncell; ++c) cnt[c + 1] += cnt[c];
      self_start_ = cnt;  // start of cell c = self_start_[c], end = self_start_[c + 1]
      self_ids_.resize(cnt[ncell]);
    }
  }
}

namespace {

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

stages::Camera camera_of(const SensorFrame& fr) {
  return {fr.intrinsics.fx, fr.intrinsics.fy, fr.intrinsics.cx, fr.intrinsics.cy, fr.depth_scale};
}

}  // namespace

PipelineResult Pipeline::run(const std::vector<SensorFrame>& frames) {
  PipelineResult res;
  run(frames, res);
  return res;
}

void Pipeline::run(const std::vector<SensorFrame>& frames, PipelineResult& res) {
  res.counts = {};
  res.timings = {};
  if (!cuda_) {
    run_cpu(frames, res);
    return;
  }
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
      c.camera = camera_of(fr);
    }
  }
  cuda_->run(cf, settings_, res, out_keys_);
  res.timings.total = ms_since(t_run);
}

void Pipeline::run_cpu(const std::vector<SensorFrame>& frames, PipelineResult& res) {
  const auto t_run = Clock::now();
  voxel_path_ = "";
  PipelineCounts& c = res.counts;
  PipelineTimings& tm = res.timings;
  const PipelineSettings& st = settings_;
  // With T threads the points are split into T segments, one a thread, each compacted in place by
  // every stage up to the voxel indices; the segments are then closed up (in order, so the result
  // is the one-thread result).
  const int T = pool_ ? pool_->threads() : 1;
  struct Segment {
    std::size_t begin = 0, len = 0;
    std::uint64_t dropped = 0;
    std::int32_t lo[3] = {kVoxelIndexBias, kVoxelIndexBias, kVoxelIndexBias};
    std::int32_t hi[3] = {-kVoxelIndexBias, -kVoxelIndexBias, -kVoxelIndexBias};
  };
  std::vector<Segment> seg(static_cast<std::size_t>(T));
  const auto total_len = [&]() {
    std::size_t n = 0;
    for (const Segment& g : seg) n += g.len;
    return n;
  };
  const auto total_dropped = [&]() {
    std::uint64_t n = 0;
    for (Segment& g : seg) {
      n += g.dropped;
      g.dropped = 0;
    }
    return n;
  };

  // --- back-projection + transform + merge + invalid ---------------------------------------------
  auto t0 = Clock::now();
  const std::size_t total = check_frames(frames);
  c.points_in = total;
  if (px_.size() < total) {
    px_.resize(total);
    py_.resize(total);
    pz_.resize(total);
  }
  std::vector<std::size_t> frame_start(frames.size() + 1, 0);
  std::vector<stages::Transform> tfs(frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    frame_start[f + 1] = frame_start[f] + (frames[f].cloud ? frames[f].cloud->size() : frames[f].depth->data.size());
    tfs[f] = stages::make_transform(frames[f].extrinsics);
  }
  parallel(pool_.get(), T, [&](int t) {
    Segment& g = seg[static_cast<std::size_t>(t)];
    const std::size_t a = total * t / T, b = total * (t + 1) / T;  // global point range of this thread
    g.begin = a;
    std::size_t n = a;
    float* ox = px_.data();
    float* oy = py_.data();
    float* oz = pz_.data();
    for (std::size_t f = 0; f < frames.size(); ++f) {
      const std::size_t f0 = std::max(a, frame_start[f]), f1 = std::min(b, frame_start[f + 1]);
      if (f0 >= f1) continue;
      const SensorFrame& fr = frames[f];
      const stages::Transform& tf = tfs[f];
      const std::size_t i0 = f0 - frame_start[f], i1 = f1 - frame_start[f];
      if (fr.cloud) {
        const float* xs = fr.cloud->x.data();
        const float* ys = fr.cloud->y.data();
        const float* zs = fr.cloud->z.data();
        for (std::size_t i = i0; i < i1; ++i) {
          float X, Y, Z;
          stages::apply(tf, xs[i], ys[i], zs[i], X, Y, Z);
          ox[n] = X;
          oy[n] = Y;
          oz[n] = Z;
          n += static_cast<std::size_t>(stages::finite3(X, Y, Z));
        }
      } else {
        const DepthImage& d = *fr.depth;
        const stages::Camera cam = camera_of(fr);
        const std::uint16_t* raw = d.data.data();
        auto u = static_cast<std::uint32_t>(i0 % d.width), v = static_cast<std::uint32_t>(i0 / d.width);
        for (std::size_t i = i0; i < i1; ++i) {
          const std::uint16_t r = raw[i];
          if (r != 0) {  // 0: no measurement, invalid
            float x, y, z, X, Y, Z;
            stages::back_project(cam, r, u, v, x, y, z);
            stages::apply(tf, x, y, z, X, Y, Z);
            ox[n] = X;
            oy[n] = Y;
            oz[n] = Z;
            n += static_cast<std::size_t>(stages::finite3(X, Y, Z));
          }
          if (++u == d.width) {
            u = 0;
            ++v;
          }
        }
      }
    }
    g.len = n - a;
  });
  std::size_t n = total_len();
  c.invalid = total - n;
  tm.transform = ms_since(t0);

  // Keeps, in every segment, the points where keep(x, y, z) holds (in order, in place); returns how
  // many were dropped.
  const auto compact_points = [&](auto keep) {
    parallel(pool_.get(), T, [&](int t) {
      Segment& g = seg[static_cast<std::size_t>(t)];
      float* ox = px_.data() + g.begin;
      float* oy = py_.data() + g.begin;
      float* oz = pz_.data() + g.begin;
      std::size_t k = 0;
      for (std::size_t i = 0; i < g.len; ++i) {
        const float x = ox[i], y = oy[i], z = oz[i];
        ox[k] = x;
        oy[k] = y;
        oz[k] = z;
        k += static_cast<std::size_t>(keep(x, y, z));
      }
      g.dropped = g.len - k;
      g.len = k;
    });
    return total_dropped();
  };

  // --- crop ----------------------------------------------------------------------------------------
  t0 = Clock::now();
  {
    const stages::Crop box{st.crop[0], st.crop[1], st.crop[2], st.crop[3], st.crop[4], st.crop[5]};
    c.cropped = compact_points([&](float x, float y, float z) { return stages::in_crop(box, x, y, z); });
    n = total_len();
  }
  tm.crop = ms_since(t0);

  // --- self-filter ---------------------------------------------------------------------------------
  t0 = Clock::now();
  if (!self_r2_.empty()) {
    const stages::SelfGrid sg = self_grid_view();
    c.self_filtered = compact_points([&](float x, float y, float z) { return !stages::inside_robot(sg, x, y, z); });
    n = total_len();
  }
  tm.self_filter = ms_since(t0);

  // --- voxelize ------------------------------------------------------------------------------------
  t0 = Clock::now();
  {
    if (ix_.size() < total) {
      ix_.resize(total);
      iy_.resize(total);
      iz_.resize(total);
    }
    const float vox = st.voxel;
    // floor(p / voxel), branchless so that it vectorises (stages::voxel_floor); points beyond the
    // key's index range (rare) count as cropped.
    parallel(pool_.get(), T, [&](int t) {
      Segment& g = seg[static_cast<std::size_t>(t)];
      const float* ox = px_.data() + g.begin;
      const float* oy = py_.data() + g.begin;
      const float* oz = pz_.data() + g.begin;
      std::int32_t* ix = ix_.data() + g.begin;
      std::int32_t* iy = iy_.data() + g.begin;
      std::int32_t* iz = iz_.data() + g.begin;
      const auto in_range = [](std::int32_t i) { return stages::index_in_range(i); };
      int bad = 0;
      for (std::size_t i = 0; i < g.len; ++i) {
        const std::int32_t a = stages::voxel_floor(ox[i] / vox), b = stages::voxel_floor(oy[i] / vox),
                           cc = stages::voxel_floor(oz[i] / vox);
        ix[i] = a;
        iy[i] = b;
        iz[i] = cc;
        bad |= !(in_range(a) & in_range(b) & in_range(cc));
      }
      if (bad) {
        std::size_t k = 0;
        for (std::size_t i = 0; i < g.len; ++i) {
          if (!(in_range(ix[i]) & in_range(iy[i]) & in_range(iz[i]))) continue;
          ix[k] = ix[i];
          iy[k] = iy[i];
          iz[k] = iz[i];
          ++k;
        }
        g.dropped = g.len - k;
        g.len = k;
      }
      std::int32_t* idx[3] = {ix, iy, iz};
      for (int a = 0; a < 3; ++a) {
        std::int32_t l = g.lo[a], h = g.hi[a];
        const std::int32_t* q = idx[a];
        for (std::size_t i = 0; i < g.len; ++i) {
          l = std::min(l, q[i]);
          h = std::max(h, q[i]);
        }
        g.lo[a] = l;
        g.hi[a] = h;
      }
    });
    c.cropped += total_dropped();
    // Close the segments up, in order.
    std::size_t off = seg[0].len;
    for (std::size_t t = 1; t < seg.size(); ++t) {
      const Segment& g = seg[t];
      if (g.len && g.begin != off) {
        std::memmove(ix_.data() + off, ix_.data() + g.begin, g.len * sizeof(std::int32_t));
        std::memmove(iy_.data() + off, iy_.data() + g.begin, g.len * sizeof(std::int32_t));
        std::memmove(iz_.data() + off, iz_.data() + g.begin, g.len * sizeof(std::int32_t));
      }
      off += g.len;
    }
    n = off;
    std::int32_t* ix = ix_.data();
    std::int32_t* iy = iy_.data();
    std::int32_t* iz = iz_.data();
    std::int32_t lo[3] = {kVoxelIndexBias, kVoxelIndexBias, kVoxelIndexBias};
    std::int32_t hi[3] = {-kVoxelIndexBias, -kVoxelIndexBias, -kVoxelIndexBias};
    for (const Segment& g : seg)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], g.lo[a]);
        hi[a] = std::max(hi[a], g.hi[a]);
      }
    // 64-bit keys per point only where they are needed (each new buffer costs page faults).
    if (st.voxel_method != VoxelMethod::radix && keys_.size() < n) keys_.resize(n);
    std::uint64_t* kk = keys_.data();
    if (st.voxel_method != VoxelMethod::radix)
      for (std::size_t i = 0; i < n; ++i) kk[i] = voxel_key(ix[i], iy[i], iz[i]);

    switch (st.voxel_method) {
      case VoxelMethod::sort:
        voxel_path_ = "sort";
        std::sort(keys_.begin(), keys_.begin() + static_cast<std::ptrdiff_t>(n));
        run_length(keys_.data(), n, occ_keys_, occ_counts_);
        break;
      case VoxelMethod::radix: {
        if (n == 0) {
          voxel_path_ = "none";
          occ_keys_.clear();
          occ_counts_.clear();
          break;
        }
        // Compact, order-preserving keys over the cloud's index box.
        const std::uint64_t ny = static_cast<std::uint64_t>(hi[1] - lo[1]) + 1, nz = static_cast<std::uint64_t>(hi[2] - lo[2]) + 1;
        const std::uint64_t nx = static_cast<std::uint64_t>(hi[0] - lo[0]) + 1;
        const std::uint64_t cells = nx * ny * nz;  // <= 2^63
        int bits = 0;
        while (bits < 64 && (std::uint64_t{1} << bits) < cells) ++bits;
        const std::uint64_t bx = static_cast<std::uint64_t>(lo[0] + kVoxelIndexBias);
        const std::uint64_t by = static_cast<std::uint64_t>(lo[1] + kVoxelIndexBias);
        const std::uint64_t bz = static_cast<std::uint64_t>(lo[2] + kVoxelIndexBias);
        if (cells <= 4 * static_cast<std::uint64_t>(n) && cells <= (std::uint64_t{1} << 26) && st.min_points <= 65535) {
          // Few cells for the points (a coarse voxel, a compact cloud): count into a dense grid in
          // compact-key order and read the occupied cells back in that order — the radix sort's
          // result without sorting. Counts saturate at 65535 (min_points is at most that here).
          voxel_path_ = "dense";
          dense_.assign(static_cast<std::size_t>(cells), 0);
          std::uint16_t* d = dense_.data();
          const auto ny32 = static_cast<std::uint32_t>(ny), nz32 = static_cast<std::uint32_t>(nz);
          for (std::size_t i = 0; i < n; ++i) {
            std::uint16_t& cnt = d[(static_cast<std::uint32_t>(ix[i] - lo[0]) * ny32 + static_cast<std::uint32_t>(iy[i] - lo[1])) * nz32 +
                                   static_cast<std::uint32_t>(iz[i] - lo[2])];
            cnt = static_cast<std::uint16_t>(cnt + (cnt != 0xFFFFu));
          }
          occ_keys_.clear();
          occ_counts_.clear();
          const std::size_t nc = static_cast<std::size_t>(cells);
          for (std::size_t j = 0; j < nc; ++j) {
            if (d[j] == 0) continue;
            occ_keys_.push_back(j);
            occ_counts_.push_back(d[j]);
          }
        } else if (bits <= 32) {  // half the memory traffic
          if (keys32_.size() < n) keys32_.resize(n);
          std::uint32_t* k32 = keys32_.data();
          const auto ny32 = static_cast<std::uint32_t>(ny), nz32 = static_cast<std::uint32_t>(nz);
          parallel(pool_.get(), T, [&](int t) {
            // Locals and restrict: the compiler vectorises this only when it may assume no aliasing.
            const std::int32_t* __restrict X = ix;
            const std::int32_t* __restrict Y = iy;
            const std::int32_t* __restrict Z = iz;
            std::uint32_t* __restrict K = k32;
            const std::int32_t l0 = lo[0], l1 = lo[1], l2 = lo[2];
            const std::size_t i1 = n * (t + 1) / T;
            for (std::size_t i = n * t / T; i < i1; ++i)
              K[i] = (static_cast<std::uint32_t>(X[i] - l0) * ny32 + static_cast<std::uint32_t>(Y[i] - l1)) * nz32 +
                     static_cast<std::uint32_t>(Z[i] - l2);
          });
          // Occupancy only, where min_points is 1 (a voxel's count then does not matter) and the
          // points are coherent (a depth image's neighbours fall into nearby cells; measured on
          // every 8th consecutive pair): one bit a cell in compact-key order, set by the thread
          // that owns its word range, read back in order — the sorted distinct keys without a
          // sort. Scattered points (a random cloud) miss the cache on every bit and sort faster.
          // Words are cleared as they are read, so the bitmap is all zeros between runs.
          bool bitmap = st.min_points == 1 && cells <= (std::uint64_t{1} << 31) && cells <= 128 * static_cast<std::uint64_t>(n);
          if (bitmap) {
            std::size_t pairs = 0, near = 0;
            for (std::size_t i = 8; i < n; i += 8, ++pairs) near += (k32[i] > k32[i - 1] ? k32[i] - k32[i - 1] : k32[i - 1] - k32[i]) < 512u;
            bitmap = 8 * near >= 3 * pairs;  // at least 3 in 8 (the fused rig cloud at 1 cm: 48 %; a random cloud: ~0)
          }
          voxel_path_ = bitmap ? "bitmap" : "radix32";
          if (bitmap) {
            const std::size_t words = static_cast<std::size_t>((cells + 63) / 64);
            if (occupancy_.size() < words) occupancy_.resize(words, 0);
            // Everything that allocates comes before the first bit is set: nothing may throw
            // while the bitmap holds bits (it must be all zeros for the next run).
            std::vector<std::size_t> found(static_cast<std::size_t>(T) + 1, 0);
            occ_keys_.reserve(n);
            occ_counts_.reserve(n);
            std::uint64_t* bm = occupancy_.data();
            const auto word_begin = [&](int t) { return words * static_cast<std::size_t>(t) / static_cast<std::size_t>(T); };
            // Setting bits: every thread reads all keys and keeps its own words, so at most 4 do it.
            const int Ts = std::min(T, 4);
            const auto set_begin = [&](int t) { return words * static_cast<std::size_t>(t) / static_cast<std::size_t>(Ts); };
            parallel(pool_.get(), T, [&](int t) {
              if (t >= Ts) return;
              const std::uint64_t b0 = std::uint64_t{set_begin(t)} * 64, b1 = std::uint64_t{set_begin(t + 1)} * 64;
              if (Ts == 1) {
                for (std::size_t i = 0; i < n; ++i) bm[k32[i] >> 6] |= std::uint64_t{1} << (k32[i] & 63u);
              } else {
                for (std::size_t i = 0; i < n; ++i) {
                  const std::uint32_t k = k32[i];
                  if (k >= b0 && k < b1) bm[k >> 6] |= std::uint64_t{1} << (k & 63u);
                }
              }
            });
            parallel(pool_.get(), T, [&](int t) {
              std::size_t c = 0;
              for (std::size_t w = word_begin(t); w < word_begin(t + 1); ++w) c += static_cast<std::size_t>(__builtin_popcountll(bm[w]));
              found[static_cast<std::size_t>(t) + 1] = c;
            });
            for (int t = 0; t < T; ++t) found[static_cast<std::size_t>(t) + 1] += found[static_cast<std::size_t>(t)];
            occ_keys_.resize(found[static_cast<std::size_t>(T)]);
            occ_counts_.assign(occ_keys_.size(), 1u);  // occupied (counts are not kept: min_points is 1)
            std::uint64_t* okk = occ_keys_.data();
            parallel(pool_.get(), T, [&](int t) {
              std::size_t o = found[static_cast<std::size_t>(t)];
              for (std::size_t w = word_begin(t); w < word_begin(t + 1); ++w) {
                std::uint64_t v = bm[w];
                if (v == 0) continue;
                bm[w] = 0;
                while (v) {
                  okk[o++] = std::uint64_t{w} * 64 + static_cast<std::uint64_t>(__builtin_ctzll(v));
                  v &= v - 1;
                }
              }
            });
          } else {
            radix_sort(keys32_, tmp32_, n, bits, pool_.get(), T, radix_count_);
            run_length(keys32_.data(), n, occ_keys_, occ_counts_, pool_.get(), T);
          }
        } else {
          voxel_path_ = "radix64";
          if (keys_.size() < n) keys_.resize(n);
          kk = keys_.data();
          for (std::size_t i = 0; i < n; ++i)
            kk[i] = (static_cast<std::uint64_t>(ix[i] - lo[0]) * ny + static_cast<std::uint64_t>(iy[i] - lo[1])) * nz +
                    static_cast<std::uint64_t>(iz[i] - lo[2]);
          radix_sort(keys_, tmp_, n, bits, pool_.get(), T, radix_count_);
          run_length(keys_.data(), n, occ_keys_, occ_counts_, pool_.get(), T);
        }
        // Compact keys back to voxel keys, a slice a thread (32-bit divisions where they fit).
        const std::size_t nk = occ_keys_.size();
        std::uint64_t* ok = occ_keys_.data();
        parallel(pool_.get(), T, [&](int t) {
          const std::size_t j0 = nk * t / T, j1 = nk * (t + 1) / T;
          if (cells <= (std::uint64_t{1} << 32)) {
            const auto ny32 = static_cast<std::uint32_t>(ny), nz32 = static_cast<std::uint32_t>(nz);
            for (std::size_t j = j0; j < j1; ++j) {
              const auto key = static_cast<std::uint32_t>(ok[j]);
              const std::uint32_t z = key % nz32, yx = key / nz32, y = yx % ny32, x = yx / ny32;
              ok[j] = ((x + bx) << (2 * kVoxelKeyBits)) | ((y + by) << kVoxelKeyBits) | (z + bz);
            }
          } else {
            for (std::size_t j = j0; j < j1; ++j) {
              const std::uint64_t key = ok[j];
              const std::uint64_t z = key % nz, yx = key / nz, y = yx % ny, x = yx / ny;
              ok[j] = ((x + bx) << (2 * kVoxelKeyBits)) | ((y + by) << kVoxelKeyBits) | (z + bz);
            }
          }
        });
        break;
      }
      case VoxelMethod::hash: {
        voxel_path_ = "hash";
        // Open addressing, linear probing, load <= 1/2; ~0 marks an empty slot (no real key has
        // all 64 bits set: bit 63 is always 0).
        constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
        std::size_t cap = std::max<std::size_t>(hash_keys_.size(), 1024);
        std::size_t used = 0;
        auto reset = [&](std::size_t capacity) {
          hash_keys_.assign(capacity, kEmpty);
          hash_counts_.assign(capacity, 0);
          used = 0;
        };
        reset(cap);
        int shift = 64;
        for (std::size_t b = cap; b > 1; b >>= 1) --shift;
        for (std::size_t i = 0; i < n; ++i) {
          const std::uint64_t key = kk[i];
          std::size_t h = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift);
          while (hash_keys_[h] != kEmpty && hash_keys_[h] != key) h = (h + 1) & (cap - 1);
          if (hash_keys_[h] == kEmpty) {
            hash_keys_[h] = key;
            if (++used * 2 > cap) {
              // Grow and re-insert everything so far from the key array (counts restart).
              cap *= 2;
              --shift;
              reset(cap);
              i = static_cast<std::size_t>(-1);
              continue;
            }
          }
          ++hash_counts_[h];
        }
        occ_keys_.clear();
        for (std::size_t h = 0; h < cap; ++h)
          if (hash_keys_[h] != kEmpty) occ_keys_.push_back(hash_keys_[h]);
        std::sort(occ_keys_.begin(), occ_keys_.end());
        occ_counts_.resize(occ_keys_.size());
        for (std::size_t j = 0; j < occ_keys_.size(); ++j) {
          const std::uint64_t key = occ_keys_[j];
          std::size_t h = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift);
          while (hash_keys_[h] != key) h = (h + 1) & (cap - 1);
          occ_counts_[j] = hash_counts_[h];
        }
        break;
      }
    }
    c.voxels = occ_keys_.size();
  }
  tm.voxelize = ms_since(t0);

  // --- filter: min_points, persistence -----------------------------------------------------------
  t0 = Clock::now();
  if (st.persistence == 1) {
    // No history: the voxels with enough points are the output (with min_points 1, all of them:
    // the occupied list itself, swapped in; both buffers keep their memory for the next run).
    const auto minp = static_cast<std::uint32_t>(st.min_points);
    const std::size_t nv = occ_keys_.size();
    if (minp <= 1) {
      out_keys_.swap(occ_keys_);
    } else {
      keep_min_points(occ_keys_, occ_counts_, minp, out_keys_);
    }
    c.below_min_points = nv - out_keys_.size();
    c.not_persistent = 0;
  } else {
    const std::size_t need = static_cast<std::size_t>(st.persistence) - 1;  // earlier frames (>= 1 here)
    // cur: the voxels with enough points; it joins the history.
    std::vector<std::uint64_t> cur;
    const auto minp = static_cast<std::uint32_t>(st.min_points);
    const std::size_t nv = occ_keys_.size();
    keep_min_points(occ_keys_, occ_counts_, minp, cur);
    c.below_min_points = nv - cur.size();
    out_keys_.clear();
    if (history_.size() >= need) {
      out_keys_.assign(cur.begin(), cur.end());
      for (const auto& h : history_) {
        std::size_t w = 0;
        auto it = h.begin();
        for (std::uint64_t key : out_keys_) {
          it = std::lower_bound(it, h.end(), key);
          if (it == h.end()) break;
          if (*it == key) out_keys_[w++] = key;
        }
        out_keys_.resize(w);
      }
    }
    c.not_persistent = cur.size() - out_keys_.size();
    history_.push_back(std::move(cur));
    while (history_.size() > need) history_.pop_front();
  }
  tm.filter = ms_since(t0);

  // --- voxel centres → spheres ---------------------------------------------------------------------
  t0 = Clock::now();
  {
    const std::size_t m = out_keys_.size();
    // The result's own arrays, reused when the caller passes the same result again (no page
    // faults for fresh memory once warm).
    std::vector<float> sx, sy, sz, sr;
    res.world.release(sx, sy, sz, sr);
    sx.resize(m);
    sy.resize(m);
    sz.resize(m);
    sr.assign(m, st.voxel * 0.5f);
    const double vox = st.voxel;
    parallel(pool_.get(), T, [&](int t) {
      for (std::size_t j = m * t / T; j < m * (t + 1) / T; ++j) {
        const auto idx = voxel_index(out_keys_[j]);
        sx[j] = stages::voxel_centre(idx[0], vox);
        sy[j] = stages::voxel_centre(idx[1], vox);
        sz[j] = stages::voxel_centre(idx[2], vox);
      }
    });
    res.world = world::SphereWorld(std::move(sx), std::move(sy), std::move(sz), std::move(sr));
    c.spheres = m;
  }
  tm.spheres = ms_since(t0);
  tm.total = ms_since(t_run);
}

// --- FrameSync -----------------------------------------------------------------------------------

FrameSync::FrameSync(int sensors, double tolerance, double timeout)
    : tolerance_(tolerance), timeout_(timeout), newest_(-std::numeric_limits<double>::infinity()) {
  if (sensors < 1) throw Error("FrameSync: sensors must be >= 1 (got " + std::to_string(sensors) + ")");
  if (!(tolerance >= 0.0)) throw Error("FrameSync: tolerance must be >= 0 s (got " + num(tolerance) + ")");
  if (!(timeout > 0.0)) throw Error("FrameSync: timeout must be > 0 s (got " + num(timeout) + ")");
  slots_.resize(static_cast<std::size_t>(sensors));
  taken_.resize(static_cast<std::size_t>(sensors));
}

void FrameSync::push(int sensor, const PointCloud& cloud, const Motorf& extrinsics, double stamp) {
  if (sensor < 0 || sensor >= sensors())
    throw Error("FrameSync: sensor " + std::to_string(sensor) + " is not in [0, " + std::to_string(sensors()) + ")");
  if (!std::isfinite(stamp)) throw Error("FrameSync: sensor " + std::to_string(sensor) + ": the stamp is not finite");
  store(sensor, PointCloud(cloud), extrinsics, stamp);
}

void FrameSync::push(int sensor, PointCloud&& cloud, const Motorf& extrinsics, double stamp) {
  if (sensor < 0 || sensor >= sensors())
    throw Error("FrameSync: sensor " + std::to_string(sensor) + " is not in [0, " + std::to_string(sensors()) + ")");
  if (!std::isfinite(stamp)) throw Error("FrameSync: sensor " + std::to_string(sensor) + ": the stamp is not finite");
  store(sensor, std::move(cloud), extrinsics, stamp);
}

void FrameSync::store(int sensor, PointCloud&& cloud, const Motorf& extrinsics, double stamp) {
  Slot& s = slots_[static_cast<std::size_t>(sensor)];
  newest_ = std::max(newest_, stamp);
  if ((s.valid && stamp < s.stamp) || newest_ - stamp > timeout_) {
    ++dropped_;  // out of order, or already too old on arrival
  } else {
    if (s.valid) ++replaced_;
    s.valid = true;
    s.cloud = std::move(cloud);
    s.extrinsics = extrinsics;
    s.stamp = stamp;
  }
  for (Slot& o : slots_) {
    if (o.valid && newest_ - o.stamp > timeout_) {
      o.valid = false;
      o.cloud = PointCloud();
      ++dropped_;
    }
  }
}

bool FrameSync::pop(std::vector<SensorFrame>& out) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Slot& s : slots_) {
    if (!s.valid) return false;
    lo = std::min(lo, s.stamp);
    hi = std::max(hi, s.stamp);
  }
  if (hi - lo > tolerance_) return false;
  out.clear();
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    taken_[i] = std::move(slots_[i]);
    slots_[i] = Slot();
    out.push_back(SensorFrame{&taken_[i].cloud, taken_[i].extrinsics, taken_[i].stamp});
  }
  return true;
}

}  // namespace gmapp::perception
