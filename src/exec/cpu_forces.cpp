// The CPU force backends: Algorithm 1's loop one sphere at a time (float, and in double: the
// reference), the SIMD loop over all spheres, and the SIMD loop over the grid cells within each
// query's cutoff, spread over a worker pool where the work pays for it.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "force_backend.hpp"
#include "gmapp/core/error.hpp"
#include "worker_pool.hpp"

namespace gmapp::exec::detail {

namespace {

constexpr std::uint32_t kChunk = 16384;  // spheres per brute-force task (multiple of 16)
constexpr std::size_t kParallelPairs = 1u << 16;  // below this much work, threads cost more than they save

Partial empty_partial() {
  Partial p;
  p.min_clearance = std::numeric_limits<float>::infinity();
  return p;
}

const SimdKernels& kernels_for(SimdTarget t) {
  switch (t) {
#if defined(GMAPP_HAVE_AVX512_TARGET)
    case SimdTarget::avx512: return avx512::kernels();
#endif
#if defined(GMAPP_HAVE_AVX2_TARGET)
    case SimdTarget::avx2: return avx2::kernels();
#endif
    default: return sse2::kernels();
  }
}

class CpuForces final : public ForceBackend {
 public:
  CpuForces(Backend backend, SimdTarget simd, int threads)
      : backend_(backend), kernels_(kernels_for(simd)), pool_(threads), runs_(static_cast<std::size_t>(threads)) {
    // Large enough that the threads' buffers never share a cache line (and rarely grow).
    for (auto& r : runs_) r.v.reserve(4096);
  }
  void set_world(const world::SnapshotPtr& snapshot) override { world_ = snapshot; }

  void reduce(const PreparedQuery* q, std::size_t n, Partial* out) override {
    const world::GridIndex& grid = world_->grid();
    const WorldView wv{grid.x(), grid.y(), grid.z(), grid.r(), world_->nn_x(), world_->nn_y(), world_->nn_z(), grid.size()};
    make_tasks(n, grid.size());
    partials_.assign(tasks_.size(), empty_partial());
    auto run_task = [&](std::size_t t, int thread) {
      const Task& task = tasks_[t];
      Partial part = partials_[t];  // accumulate locally: neighbouring tasks share cache lines
      run(q[task.query], wv, task, thread, part);
      partials_[t] = part;
    };
    if (parallel(q, n, grid))
      pool_.run(tasks_.size(), run_task);
    else
      for (std::size_t t = 0; t < tasks_.size(); ++t) run_task(t, 0);
    // Combined in task order: the sum does not depend on the thread count.
    std::fill(out, out + n, empty_partial());
    for (std::size_t t = 0; t < tasks_.size(); ++t) {
      Partial& dst = out[tasks_[t].query];
      const Partial& src = partials_[t];
      dst.fx += src.fx;
      dst.fy += src.fy;
      dst.fz += src.fz;
      dst.count += src.count;
      dst.min_clearance = std::min(dst.min_clearance, src.min_clearance);
    }
  }

 private:
  struct Task {
    std::uint32_t query, begin, end;
  };
  // One run buffer per thread (grid path), each on its own cache lines so that threads appending
  // runs do not share a line.
  struct alignas(64) RunBuffer {
    std::vector<std::uint32_t> v;
  };

  /// Brute force splits each query into fixed chunks of spheres (fixed boundaries, combined in
  /// order); the grid path takes one task a query.
  void make_tasks(std::size_t n, std::size_t n_o) {
    tasks_.clear();
    const bool chunked = backend_ == Backend::cpu_simd;
    for (std::uint32_t i = 0; i < n; ++i) {
      if (chunked && n_o > kChunk) {
        for (std::uint32_t b = 0; b < n_o; b += kChunk)
          tasks_.push_back({i, b, static_cast<std::uint32_t>(std::min<std::size_t>(n_o, b + kChunk))});
      } else {
        tasks_.push_back({i, 0, static_cast<std::uint32_t>(n_o)});
      }
    }
  }

  void run(const PreparedQuery& q, const WorldView& wv, const Task& task, int thread, Partial& part) {
    switch (backend_) {
      case Backend::cpu_scalar: reduce_scalar_float(q, wv, part); break;
      case Backend::cpu_scalar_double: reduce_scalar_double(q, wv, part); break;
      case Backend::cpu_simd: {
        const std::uint32_t run[2] = {task.begin, task.end};
        kernels_.reduce_runs(q, wv, run, 1, part);
        break;
      }
      case Backend::cpu_grid: {
        std::vector<std::uint32_t>& runs = runs_[static_cast<std::size_t>(thread)].v;
        runs.clear();
        const world::GridIndex& grid = world_->grid();
        const float reach = q.reach + q.r_a + grid.max_radius();
        grid.for_each_run({q.px, q.py, q.pz}, reach, [&](std::uint32_t b, std::uint32_t e) {
          runs.push_back(b);
          runs.push_back(e);
        });
        kernels_.reduce_runs(q, wv, runs.data(), runs.size() / 2, part);
        break;
      }
      default: break;
    }
  }

  /// A fork/join costs a few core-to-core round trips (0.65 µs each measured on the 2-core CI VM),
  /// and a late worker arrives with cold caches. Brute-force chunks (16384 spheres, ~2 µs) pay for
  /// it. Grid work is estimated from the mean sphere density and each query's reach: 11 queries of
  /// ~1000 spheres measured slower on two cores than on one, the planner's large-shell agents
  /// (~10^4 spheres each) faster.
  bool parallel(const PreparedQuery* q, std::size_t n, const world::GridIndex& grid) const {
    const std::size_t n_o = grid.size();
    std::size_t work = 0;
    if (backend_ != Backend::cpu_grid) {
      work = n * n_o;
    } else {
      const double volume = static_cast<double>(grid.nx()) * grid.ny() * grid.nz() * std::pow(double(grid.cell_size()), 3.0);
      const double density = volume > 0 ? static_cast<double>(n_o) / volume : 0.0;
      double est = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const double r = double(q[i].reach) + q[i].r_a + grid.max_radius();
        est += density * 4.18879 * r * r * r;
      }
      work = static_cast<std::size_t>(std::min(est, 1e15));
    }
    return runs_.size() > 1 && tasks_.size() > 1 && work >= kParallelPairs;
  }

  Backend backend_;
  const SimdKernels& kernels_;
  WorkerPool pool_;
  std::vector<RunBuffer> runs_;
  world::SnapshotPtr world_;
  std::vector<Task> tasks_;
  std::vector<Partial> partials_;
};

}  // namespace

std::unique_ptr<ForceBackend> make_cpu_forces(Backend backend, SimdTarget simd, int threads) {
  switch (backend) {
    case Backend::cpu_scalar:
    case Backend::cpu_scalar_double:
    case Backend::cpu_simd:
    case Backend::cpu_grid: return std::make_unique<CpuForces>(backend, simd_target_resolved(simd), std::max(threads, 1));
    default: throw Error(std::string("exec policy: '") + to_string(backend) + "' is not a CPU backend");
  }
}

}  // namespace gmapp::exec::detail
