// The perception pipeline on the GPU (perception::Pipeline with device cuda): depth images or clouds
// are uploaded once; one kernel back-projects, transforms, drops invalid points, crops, self-filters
// and computes each point's voxel key; the voxels are then counted in a dense grid over the
// points' index box (or radix-sorted and run-length encoded where that box is too large), filtered
// by min_points and persistence and turned into spheres, all on the device; only the counts and the
// resulting spheres come back. The kernels are cuda/perception/kernels.cuh; the per-point
// arithmetic is src/perception/stages.hpp, shared with the CPU pipeline; this file is compiled
// without FMA contraction, as the host code is, so both give the same voxels bit for bit.
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_run_length_encode.cuh>
#include <cub/device/device_scan.cuh>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "common.cuh"
#include "cuda_perception.hpp"
#include "perception/kernels.cuh"

namespace gmapp::perception::detail {

namespace {

using exec::detail::cuda_check;
using exec::detail::DeviceBuffer;
using exec::detail::PinnedBuffer;
using namespace kernels;

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// The point kernel's survivors: how many, and their index box (lo x, y, z, hi x, y, z).
struct Survivors {
  std::uint32_t n = 0;
  int box[6] = {};
};
// The occupied voxels on the device: dense, entry j is cell j of the box with counts[j] points;
// sorted, entry j < *n_runs is the run of compact key uniq[j].
struct Grouped {
  Box box{};
  std::uint64_t entries = 0;  ///< dense: cells; sorted: n (runs <= n)
  const int* n_runs = nullptr;
  const std::uint64_t* uniq = nullptr;
};
// The keys that passed the filters (device), and their number (device); none: no voxel can pass
// (fewer earlier frames than persistence needs).
struct Filtered {
  const std::uint64_t* keys = nullptr;
  const std::uint32_t* n = nullptr;
  bool none = false;
};
// The voxel stages' counts and times (ms: transform, voxelize, filter, spheres).
struct VoxelResult {
  std::uint32_t n_cur = 0, n_out = 0;  ///< voxels with enough points; spheres
  std::uint64_t voxels = 0, below = 0;
  float ms[4] = {0, 0, 0, 0};
};

class Perception final : public CudaPerception {
 public:
  Perception() {
    GMAPP_CUDA(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    for (auto& e : ev_) GMAPP_CUDA(cudaEventCreate(&e));
    int dev = 0;
    GMAPP_CUDA(cudaGetDevice(&dev));
    GMAPP_CUDA(cudaDeviceGetAttribute(&sms_, cudaDevAttrMultiProcessorCount, dev));
    counters_d_.reserve(kCounters + 2);
    box_d_.reserve(6);
    small_h_.reserve(16);
    counts_out_d_.reserve(2);
    history_d_.reserve(1);
  }
  ~Perception() override {
    cudaStreamSynchronize(stream_);
    for (auto& e : ev_) cudaEventDestroy(e);
    cudaStreamDestroy(stream_);
  }

  void set_self_grid(const stages::SelfGrid& g, std::size_t cells, std::size_t ids, std::size_t spheres) override {
    self_ = g;
    upload(self_start_, g.start, cells + 1);
    upload(self_ids_, g.ids, std::max<std::size_t>(ids, 1));
    upload(self_sx_, g.sx, spheres);
    upload(self_sy_, g.sy, spheres);
    upload(self_sz_, g.sz, spheres);
    upload(self_r2_, g.r2, spheres);
    self_.start = self_start_.p;
    self_.ids = self_ids_.p;
    self_.sx = self_sx_.p;
    self_.sy = self_sy_.p;
    self_.sz = self_sz_.p;
    self_.r2 = self_r2_.p;
    has_self_ = true;
  }
  void clear_self_grid() override { has_self_ = false; }
  void reset() override { history_.clear(); }

  // upload and the point kernel → voxelize → filter → spheres, then the device world and the
  // host world.
  void run(const std::vector<CudaFrame>& frames, const PipelineSettings& s, PipelineResult& out,
           std::vector<std::uint64_t>& keys_out) override {
    check_limits(frames, s);
    PipelineCounts& c = out.counts;
    PipelineTimings& tm = out.timings;
    const auto t0 = Clock::now();
    PointArgs A{};
    std::uint32_t max_n = 0;
    const std::size_t bytes = stage(frames, A, max_n, c);
    const double staging_ms = ms_since(t0);
    const Survivors sv = run_points(frames.size(), bytes, max_n, s, A, c);

    const std::size_t need = static_cast<std::size_t>(s.persistence) - 1;
    VoxelResult v;
    if (sv.n > 0) {
      const Grouped g = group(sv);
      const Filtered f = filter(g, s, need);
      v = spheres(g, f, s, need);
    } else {
      GMAPP_CUDA(cudaEventElapsedTime(&v.ms[0], ev_[0], ev_[1]));
      if (need > 0) {  // an empty frame: nothing persists through it
        auto slot = take_history_slot(need);
        slot->n = 0;
        history_.push_back(std::move(slot));
      }
    }
    c.voxels = v.voxels;
    c.below_min_points = v.below;
    c.not_persistent = v.n_cur - v.n_out;
    c.spheres = v.n_out;
    tm.transform = staging_ms + v.ms[0];
    tm.crop = 0;
    tm.self_filter = 0;
    tm.voxelize = v.ms[1];
    tm.filter = v.ms[2];
    tm.spheres = v.ms[3];
    tm.device_world = 0;
    if (s.device_world) tm.device_world = build_device_world(s, v.n_out, out);
    if (!s.host_world) {
      out.world = world::SphereWorld{};
      keys_out.clear();
      return;
    }
    copy_host_world(v.n_out, out, keys_out);
  }

 private:
  static void check_limits(const std::vector<CudaFrame>& frames, const PipelineSettings& s) {
    if (s.persistence > 65)
      throw Error("perception (cuda): persistence over more than 65 frames is not supported on the GPU (got " +
                  std::to_string(s.persistence) + ")");
    if (frames.size() > static_cast<std::size_t>(kMaxFrames))
      throw Error("perception (cuda): at most " + std::to_string(kMaxFrames) + " sensors a fused frame (got " +
                  std::to_string(frames.size()) + ")");
  }

  // The frames' raw arrays into pinned staging memory, each frame 16-byte aligned, and their
  // device addresses after the upload into A; counts points_in. Returns the bytes staged.
  std::size_t stage(const std::vector<CudaFrame>& frames, PointArgs& A, std::uint32_t& max_n, PipelineCounts& c) {
    std::size_t bytes = 0, points = 0;
    for (const CudaFrame& f : frames) {
      bytes += f.depth ? f.n * sizeof(std::uint16_t) : 3 * f.n * sizeof(float);
      points += f.n;
    }
    if (points >= (std::size_t{1} << 32)) throw Error("perception (cuda): more than 2^32 points in one fused frame");
    c.points_in = points;
    const std::size_t slots = bytes / 16 + frames.size() + 1;  // each frame starts 16-byte aligned
    stage_h_.reserve(slots);
    input_d_.reserve(slots);
    keys_d_.reserve(std::max<std::size_t>(points, 1));
    char* hp = reinterpret_cast<char*>(stage_h_.p);
    char* dp = reinterpret_cast<char*>(input_d_.p);
    std::size_t off = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const CudaFrame& f = frames[i];
      DevFrame& d = A.f[i];
      d.n = f.n;
      d.width = f.width;
      d.camera = f.camera;
      d.transform = f.transform;
      max_n = std::max(max_n, f.n);
      if (f.depth) {
        std::memcpy(hp + off, f.depth, f.n * sizeof(std::uint16_t));
        d.depth = reinterpret_cast<const std::uint16_t*>(dp + off);
        off += f.n * sizeof(std::uint16_t);
      } else {
        const float* src[3] = {f.x, f.y, f.z};
        const float** dst[3] = {&d.x, &d.y, &d.z};
        for (int a = 0; a < 3; ++a) {
          std::memcpy(hp + off, src[a], f.n * sizeof(float));
          *dst[a] = reinterpret_cast<const float*>(dp + off);
          off += f.n * sizeof(float);
        }
      }
      off = (off + 15) & ~std::size_t{15};
    }
    return off;
  }

  // The upload and the point kernel (between events 0 and 1); the survivors' count and index box
  // back to the host (one synchronisation), with the invalid, cropped and self-filtered counts.
  Survivors run_points(std::size_t nframes, std::size_t bytes, std::uint32_t max_n, const PipelineSettings& s, PointArgs& A,
                       PipelineCounts& c) {
    GMAPP_CUDA(cudaEventRecord(ev_[0], stream_));
    if (bytes) GMAPP_CUDA(cudaMemcpyAsync(input_d_.p, stage_h_.p, bytes, cudaMemcpyHostToDevice, stream_));
    A.crop = {s.crop[0], s.crop[1], s.crop[2], s.crop[3], s.crop[4], s.crop[5]};
    A.has_self = has_self_ ? 1 : 0;
    if (has_self_) A.self = self_;
    A.voxel = s.voxel;
    A.keys = keys_d_.p;
    A.counters = counters_d_.p;
    A.box = box_d_.p;
    GMAPP_CUDA(cudaMemsetAsync(counters_d_.p, 0, (kCounters + 2) * sizeof(unsigned long long), stream_));
    const int box_init[6] = {0x7fffffff, 0x7fffffff, 0x7fffffff, -0x7fffffff - 1, -0x7fffffff - 1, -0x7fffffff - 1};
    std::memcpy(small_h_.p + 8, box_init, sizeof box_init);
    GMAPP_CUDA(cudaMemcpyAsync(box_d_.p, small_h_.p + 8, sizeof box_init, cudaMemcpyHostToDevice, stream_));
    if (nframes > 0 && max_n > 0) {
      const unsigned bx = std::max(1u, std::min((max_n + kThreads * 4 - 1) / (kThreads * 4), static_cast<unsigned>(sms_) * 8));
      points_kernel<<<dim3(bx, static_cast<unsigned>(nframes)), kThreads, 0, stream_>>>(A);
      GMAPP_CUDA_LAUNCHED("perception points_kernel");
    }
    GMAPP_CUDA(cudaEventRecord(ev_[1], stream_));
    // The survivors' count and index box decide how to count the voxels.
    unsigned long long* ch = reinterpret_cast<unsigned long long*>(small_h_.p);
    GMAPP_CUDA(cudaMemcpyAsync(ch, counters_d_.p, kCounters * sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream_));
    GMAPP_CUDA(cudaMemcpyAsync(small_h_.p + 8, box_d_.p, 6 * sizeof(int), cudaMemcpyDeviceToHost, stream_));
    GMAPP_CUDA(cudaStreamSynchronize(stream_));
    c.invalid = ch[kInvalid];
    c.cropped = ch[kCropped];
    c.self_filtered = ch[kSelf];
    Survivors sv;
    sv.n = static_cast<std::uint32_t>(ch[kValid]);
    std::memcpy(sv.box, small_h_.p + 8, sizeof sv.box);
    return sv;
  }

  // Voxelize (until event 2): a dense count where the index box has at most 2^25 cells and at most
  // 64 a point (plus 2^20), else the compact keys radix-sorted and run-length encoded.
  Grouped group(const Survivors& sv) {
    const std::uint32_t n = sv.n;
    const int* hbox = sv.box;
    Grouped g;
    Box& b = g.box;
    for (int a = 0; a < 3; ++a) b.lo[a] = hbox[a];
    const std::uint64_t nx = static_cast<std::uint64_t>(hbox[3] - hbox[0]) + 1;
    b.ny = static_cast<std::uint64_t>(hbox[4] - hbox[1]) + 1;
    b.nz = static_cast<std::uint64_t>(hbox[5] - hbox[2]) + 1;
    const std::uint64_t cells = nx * b.ny * b.nz;  // < 2^63: 21 bits an axis
    const bool dense = cells <= kDenseMaxCells && cells <= 64 * std::uint64_t{n} + (std::uint64_t{1} << 20);
    const unsigned grid = grid_blocks();
    if (dense) {
      g.entries = cells;
      counts_d_.reserve(cells);
      GMAPP_CUDA(cudaMemsetAsync(counts_d_.p, 0, cells * sizeof(std::uint32_t), stream_));
      count_dense<<<grid, kThreads, 0, stream_>>>(keys_d_.p, n, b, counts_d_.p);
      GMAPP_CUDA_LAUNCHED("perception count_dense");
    } else {
      g.entries = n;
      int bits = 0;
      while (bits < 64 && (std::uint64_t{1} << bits) < cells) ++bits;
      ckeys_d_.reserve(n);
      sorted_d_.reserve(n);
      uniq_d_.reserve(n);
      counts_d_.reserve(n);
      runs_d_.reserve(1);
      compact_keys<<<grid, kThreads, 0, stream_>>>(keys_d_.p, n, b, ckeys_d_.p);
      GMAPP_CUDA_LAUNCHED("perception compact_keys");
      std::size_t tb = 0;
      GMAPP_CUDA(cub::DeviceRadixSort::SortKeys(nullptr, tb, ckeys_d_.p, sorted_d_.p, static_cast<int>(n), 0, bits, stream_));
      temp_d_.reserve(tb);
      GMAPP_CUDA(cub::DeviceRadixSort::SortKeys(temp_d_.p, tb, ckeys_d_.p, sorted_d_.p, static_cast<int>(n), 0, bits, stream_));
      tb = 0;
      GMAPP_CUDA(cub::DeviceRunLengthEncode::Encode(nullptr, tb, sorted_d_.p, uniq_d_.p, counts_d_.p, runs_d_.p,
                                                    static_cast<int>(n), stream_));
      temp_d_.reserve(tb);
      GMAPP_CUDA(cub::DeviceRunLengthEncode::Encode(temp_d_.p, tb, sorted_d_.p, uniq_d_.p, counts_d_.p, runs_d_.p,
                                                    static_cast<int>(n), stream_));
      g.n_runs = runs_d_.p;
      g.uniq = uniq_d_.p;
    }
    GMAPP_CUDA(cudaEventRecord(ev_[2], stream_));
    return g;
  }

  // The filters (until event 3): min_points (a flag per voxel, an exclusive scan, a scatter to key
  // order), then persistence (each voxel binary-searched in the previous frames' sorted keys).
  Filtered filter(const Grouped& g, const PipelineSettings& s, std::size_t need) {
    const std::uint64_t entries = g.entries;
    const unsigned grid = grid_blocks();
    flags_d_.reserve(entries);
    pos_d_.reserve(entries);
    cur_d_.reserve(entries);
    unsigned long long* stats = counters_d_.p + kCounters;
    classify<<<grid, kThreads, 0, stream_>>>(counts_d_.p, entries, g.n_runs, static_cast<std::uint32_t>(s.min_points), flags_d_.p,
                                             stats);
    GMAPP_CUDA_LAUNCHED("perception classify");
    scan(flags_d_.p, pos_d_.p, entries);
    scatter_keys<<<grid, kThreads, 0, stream_>>>(flags_d_.p, pos_d_.p, entries, g.uniq, g.box, cur_d_.p, counts_out_d_.p);
    GMAPP_CUDA_LAUNCHED("perception scatter_keys");
    Filtered f;
    f.keys = cur_d_.p;
    f.n = counts_out_d_.p;
    if (need > 0 && history_.size() < need) {
      f.none = true;  // too few earlier frames: nothing is persistent yet
    } else if (need > 0) {
      hist_h_.reserve(1);
      History& h = *hist_h_.p;
      h.frames = static_cast<int>(std::min<std::size_t>(history_.size(), 64));
      for (int k = 0; k < h.frames; ++k) {
        h.keys[k] = history_[static_cast<std::size_t>(k)]->keys.p;
        h.size[k] = history_[static_cast<std::size_t>(k)]->n;
      }
      GMAPP_CUDA(cudaMemcpyAsync(history_d_.p, hist_h_.p, sizeof(History), cudaMemcpyHostToDevice, stream_));
      flags2_d_.reserve(entries);
      pos2_d_.reserve(entries);
      out_d_.reserve(entries);
      persistent<<<grid, kThreads, 0, stream_>>>(cur_d_.p, counts_out_d_.p, entries, history_d_.p, flags2_d_.p);
      GMAPP_CUDA_LAUNCHED("perception persistent");
      scan(flags2_d_.p, pos2_d_.p, entries);
      scatter_flagged<<<grid, kThreads, 0, stream_>>>(flags2_d_.p, pos2_d_.p, entries, cur_d_.p, out_d_.p, counts_out_d_.p + 1);
      GMAPP_CUDA_LAUNCHED("perception scatter_flagged");
      f.keys = out_d_.p;
      f.n = counts_out_d_.p + 1;
    }
    GMAPP_CUDA(cudaEventRecord(ev_[3], stream_));
    return f;
  }

  // The sphere centres (until event 4; they stay on the device), the counts back to the host, the
  // copies of the keys and spheres for the host world started, this frame's voxels with enough
  // points into the history; then every stage's time.
  VoxelResult spheres(const Grouped& g, const Filtered& f, const PipelineSettings& s, std::size_t need) {
    spheres_d_.reserve(g.entries);
    if (!f.none) {
      spheres_kernel<<<grid_blocks(), kThreads, 0, stream_>>>(f.keys, f.n, g.entries, s.voxel, spheres_d_.p);
      GMAPP_CUDA_LAUNCHED("perception spheres");
    }
    unsigned long long* ch = reinterpret_cast<unsigned long long*>(small_h_.p);
    const unsigned long long* stats = counters_d_.p + kCounters;
    GMAPP_CUDA(cudaMemcpyAsync(ch, stats, 2 * sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream_));
    // The second count exists only where the persistence filter ran (copying it otherwise read
    // memory no kernel wrote: compute-sanitizer initcheck).
    const bool persisted = need > 0 && !f.none;
    GMAPP_CUDA(cudaMemcpyAsync(small_h_.p + 8, counts_out_d_.p, (persisted ? 2 : 1) * sizeof(std::uint32_t),
                               cudaMemcpyDeviceToHost, stream_));
    GMAPP_CUDA(cudaStreamSynchronize(stream_));
    VoxelResult v;
    v.voxels = ch[0];
    v.below = ch[1];
    std::uint32_t nn[2] = {0, 0};
    std::memcpy(nn, small_h_.p + 8, (persisted ? 2 : 1) * sizeof(std::uint32_t));
    v.n_cur = nn[0];
    v.n_out = f.none ? 0u : (need > 0 ? nn[1] : nn[0]);
    keys_h_.reserve(std::max<std::uint32_t>(v.n_out, 1));
    spheres_h_.reserve(std::max<std::uint32_t>(v.n_out, 1));
    if (v.n_out && s.host_world) {
      GMAPP_CUDA(cudaMemcpyAsync(keys_h_.p, f.keys, v.n_out * sizeof(std::uint64_t), cudaMemcpyDeviceToHost, stream_));
      GMAPP_CUDA(cudaMemcpyAsync(spheres_h_.p, spheres_d_.p, v.n_out * sizeof(float4), cudaMemcpyDeviceToHost, stream_));
    }
    if (need > 0) {  // this frame's voxels with enough points join the history
      auto slot = take_history_slot(need);
      slot->keys.reserve(std::max<std::uint32_t>(v.n_cur, 1));
      if (v.n_cur)
        GMAPP_CUDA(cudaMemcpyAsync(slot->keys.p, cur_d_.p, v.n_cur * sizeof(std::uint64_t), cudaMemcpyDeviceToDevice, stream_));
      slot->n = v.n_cur;
      history_.push_back(std::move(slot));
    }
    GMAPP_CUDA(cudaEventRecord(ev_[4], stream_));
    GMAPP_CUDA(cudaStreamSynchronize(stream_));
    for (int k = 0; k < 4; ++k) GMAPP_CUDA(cudaEventElapsedTime(&v.ms[k], ev_[k], ev_[k + 1]));
    return v;
  }

  // The planner's world, built where the spheres are; returns its time, ms.
  double build_device_world(const PipelineSettings& s, std::uint32_t n_out, PipelineResult& out) {
    const auto tw = Clock::now();
    world::DeviceSnapshot& d = device_snapshot_for(out);
    world::SnapshotOptions opt;
    opt.cell_size = s.device_cell;
    world::detail::DeviceSnapshotAccess::impl(d).build(spheres_d_.p, n_out, opt, stream_);
    GMAPP_CUDA(cudaStreamSynchronize(stream_));
    return ms_since(tw);
  }

  // The spheres copied back (spheres()) into the result's own arrays, reused when the caller passes
  // the same result again (as the CPU pipeline does: no fresh memory to fault in once warm).
  void copy_host_world(std::uint32_t n_out, PipelineResult& out, std::vector<std::uint64_t>& keys_out) {
    std::vector<float> sx, sy, sz, sr;
    out.world.release(sx, sy, sz, sr);
    sx.resize(n_out);
    sy.resize(n_out);
    sz.resize(n_out);
    sr.resize(n_out);
    for (std::uint32_t j = 0; j < n_out; ++j) {
      const float4 q = spheres_h_.p[j];
      sx[j] = q.x;
      sy[j] = q.y;
      sz[j] = q.z;
      sr[j] = q.w;
    }
    out.world = world::SphereWorld(std::move(sx), std::move(sy), std::move(sz), std::move(sr));
    keys_out.assign(keys_h_.p, keys_h_.p + n_out);
  }

  struct Slot {
    DeviceBuffer<std::uint64_t> keys;
    std::uint32_t n = 0;
  };
  // The slot for this frame's keys: the oldest one once the history holds `need` frames, else a
  // new one.
  std::unique_ptr<Slot> take_history_slot(std::size_t need) {
    if (history_.size() >= need && !history_.empty()) {
      auto slot = std::move(history_.front());
      history_.pop_front();
      return slot;
    }
    return std::make_unique<Slot>();
  }

  unsigned grid_blocks() const { return static_cast<unsigned>(sms_) * 8; }

  template <class T>
  void upload(DeviceBuffer<T>& d, const T* h, std::size_t n) {
    d.reserve(std::max<std::size_t>(n, 1));
    if (n) GMAPP_CUDA(cudaMemcpy(d.p, h, n * sizeof(T), cudaMemcpyHostToDevice));
  }
  void scan(const std::uint32_t* in, std::uint32_t* out, std::uint64_t n) {
    std::size_t tb = 0;
    GMAPP_CUDA(cub::DeviceScan::ExclusiveSum(nullptr, tb, in, out, static_cast<std::int64_t>(n), stream_));
    temp_d_.reserve(tb);
    GMAPP_CUDA(cub::DeviceScan::ExclusiveSum(temp_d_.p, tb, in, out, static_cast<std::int64_t>(n), stream_));
  }

  // A device snapshot nobody but this pipeline (and the result being refilled) holds, else a new
  // one: the planner may still hold the previous frame's, and a pooled one is refilled in place.
  world::DeviceSnapshot& device_snapshot_for(PipelineResult& out) {
    for (auto& e : pool_) {
      const long users = e.use_count() - (out.device_world.get() == e.get() ? 1 : 0);
      if (users == 1) {
        out.device_world = e;
        return *e;
      }
    }
    auto e = std::make_shared<world::DeviceSnapshot>(std::make_unique<world::DeviceSnapshot::Impl>());
    if (pool_.size() < 4) pool_.push_back(e);
    out.device_world = e;
    return *e;
  }

  std::vector<std::shared_ptr<world::DeviceSnapshot>> pool_;
  cudaStream_t stream_ = nullptr;
  cudaEvent_t ev_[5] = {};
  int sms_ = 1;
  stages::SelfGrid self_{};
  bool has_self_ = false;
  DeviceBuffer<std::uint32_t> self_start_, self_ids_;
  DeviceBuffer<float> self_sx_, self_sy_, self_sz_, self_r2_;
  PinnedBuffer<float4> stage_h_;
  DeviceBuffer<float4> input_d_;
  DeviceBuffer<std::uint64_t> keys_d_, ckeys_d_, sorted_d_, uniq_d_, cur_d_, out_d_;
  DeviceBuffer<std::uint32_t> counts_d_, flags_d_, pos_d_, flags2_d_, pos2_d_, counts_out_d_;
  DeviceBuffer<int> runs_d_, box_d_;
  DeviceBuffer<unsigned long long> counters_d_;
  DeviceBuffer<unsigned char> temp_d_;
  DeviceBuffer<float4> spheres_d_;
  DeviceBuffer<History> history_d_;
  PinnedBuffer<History> hist_h_;
  PinnedBuffer<unsigned long long> small_h_;
  PinnedBuffer<std::uint64_t> keys_h_;
  PinnedBuffer<float4> spheres_h_;
  std::deque<std::unique_ptr<Slot>> history_;
};

}  // namespace

std::unique_ptr<CudaPerception> make_cuda_perception() { return std::make_unique<Perception>(); }

}  // namespace gmapp::perception::detail
