#include "gmapp/exec/force_engine.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include <thread>

#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "kernels.hpp"
#if defined(GMAPP_WITH_CUDA)
#include "cuda_backend.hpp"
#endif
#include "worker_pool.hpp"

namespace gmapp::exec {

namespace {
constexpr std::uint32_t kChunk = 16384;            // spheres per brute-force task (multiple of 16)
constexpr std::size_t kParallelPairs = 1u << 16;   // below this much work, threads cost more than they save

bool finite3(const Vec3<float>& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Messages are built only on failure: this runs for every query of every call.
void check_motor(const Motorf& m, std::size_t i, const char* what) {
  if (!finite3(m.translation) || !std::isfinite(m.rotor.w) || !std::isfinite(m.rotor.x) || !std::isfinite(m.rotor.y) ||
      !std::isfinite(m.rotor.z))
    throw Error("query " + std::to_string(i) + ": " + what + " is not finite");
  if (std::fabs(m.rotor.squared_norm() - 1.0f) > 1e-3f)
    throw Error("query " + std::to_string(i) + ": " + what + " rotor is not a unit quaternion");
}

detail::PreparedQuery prepare(const AgentQuery& q, std::size_t i, bool have_nn) {
  if (static_cast<int>(q.heuristic) >= kHeuristicCount)
    throw Error("query " + std::to_string(i) + ": unknown heuristic id " + std::to_string(static_cast<int>(q.heuristic)));
  check_motor(q.pose, i, "pose");
  check_motor(q.goal, i, "goal");
  if (!finite3(q.twist.angular) || !finite3(q.twist.linear)) throw Error("query " + std::to_string(i) + ": twist is not finite");
  if (!std::isfinite(q.distance_cutoff) || q.distance_cutoff < 0.0f || q.distance_cutoff > 1e3f)
    throw Error("query " + std::to_string(i) + ": distance_cutoff must be finite, in [0, 1000] m");
  try {
    validate(q.params);
  } catch (const Error& e) {
    throw Error("query " + std::to_string(i) + " (" + heuristic_info(q.heuristic).name + "): " + e.what());
  }
  if (heuristic_info(q.heuristic).uses_neighbour && !have_nn)
    throw Error("query " + std::to_string(i) + ": heuristic '" + heuristic_info(q.heuristic).name +
                "' needs nearest-neighbour offsets, but the world snapshot was built without them");
  detail::PreparedQuery p{};
  detail::set_motion(p, q.pose, q.twist);
  p.gx = q.goal.translation.x;
  p.gy = q.goal.translation.y;
  p.gz = q.goal.translation.z;
  detail::set_agent(p, q.heuristic, q.params, q.distance_cutoff);
  return p;
}

detail::Partial empty_partial() {
  detail::Partial p;
  p.min_clearance = std::numeric_limits<float>::infinity();
  return p;
}

const detail::SimdKernels& kernels_for(SimdTarget t) {
  switch (t) {
#if defined(GMAPP_HAVE_AVX512_TARGET)
    case SimdTarget::avx512:
      return detail::avx512::kernels();
#endif
#if defined(GMAPP_HAVE_AVX2_TARGET)
    case SimdTarget::avx2:
      return detail::avx2::kernels();
#endif
    default:
      return detail::sse2::kernels();
  }
}

int hardware_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}
}  // namespace

struct ForceEngine::Impl {
  std::vector<detail::PreparedQuery> prepared;
  struct Task {
    std::uint32_t query, begin, end;
  };
  std::vector<Task> tasks;
  std::vector<detail::Partial> partials;
  // One run buffer per thread (grid path), each on its own cache lines so that threads appending
  // runs do not share a line.
  struct alignas(64) RunBuffer {
    std::vector<std::uint32_t> v;
  };
  std::vector<RunBuffer> runs;
  std::vector<detail::Partial> totals;
  std::vector<ForceResult> staged;
  std::unique_ptr<detail::WorkerPool> pool;
#if defined(GMAPP_WITH_CUDA)
  std::unique_ptr<detail::CudaForces> gpu;
#endif
};

ForceEngine::ForceEngine(const Policy& policy) : policy_(policy), impl_(std::make_unique<Impl>()) {
  if (policy.threads < 0) throw Error("exec policy: threads must be >= 0 (0 = all hardware threads)");
  switch (policy.backend) {
    case Backend::cpu_scalar:
    case Backend::cpu_scalar_double:
      break;
    case Backend::cpu_simd:
    case Backend::cpu_grid: {
      const auto avail = simd_targets_available();
      if (policy.simd != SimdTarget::best && std::find(avail.begin(), avail.end(), policy.simd) == avail.end())
        throw Error(std::string("exec policy: SIMD target '") + to_string(policy.simd) +
                    "' is not available on this CPU or in this build");
      target_ = simd_target_resolved(policy.simd);
      break;
    }
    case Backend::cuda:
    case Backend::cuda_alg1:
    case Backend::cuda_brute:
    case Backend::cuda_grid:
      if (!cuda_available()) throw Error(std::string("exec::") + to_string(policy.backend) + ": " + cuda_unavailable_reason());
#if defined(GMAPP_WITH_CUDA)
      impl_->gpu = detail::make_cuda_forces(policy.backend, policy.stream);
#endif
      break;
    default:
      throw Error("exec policy: unknown backend");
  }
  const int nt = std::max(policy.threads > 0 ? policy.threads : hardware_threads(), 1);
  impl_->runs.resize(static_cast<std::size_t>(nt));
  // Large enough that the threads' buffers never share a cache line (and rarely grow).
  for (auto& r : impl_->runs) r.v.reserve(4096);
  impl_->pool = std::make_unique<detail::WorkerPool>(nt);
}

ForceEngine::~ForceEngine() = default;
ForceEngine::ForceEngine(ForceEngine&&) noexcept = default;
ForceEngine& ForceEngine::operator=(ForceEngine&&) noexcept = default;

void ForceEngine::set_world(world::SnapshotPtr snapshot) {
  if (!snapshot) throw Error("ForceEngine::set_world: the snapshot is null");
#if defined(GMAPP_WITH_CUDA)
  if (impl_->gpu) impl_->gpu->set_world(snapshot);
#endif
  world_ = std::move(snapshot);
}

void ForceEngine::reduce(const std::vector<AgentQuery>& queries, std::vector<ForceResult>& out) {
  if (out.size() != queries.size())
    throw Error("ForceEngine::reduce: " + std::to_string(queries.size()) + " queries but " + std::to_string(out.size()) +
                " result slots");
  reduce(queries.data(), queries.size(), out.data());
}

ForceResult ForceEngine::reduce_one(const AgentQuery& q) {
  ForceResult r;
  reduce(&q, 1, &r);
  return r;
}

void ForceEngine::reduce(const AgentQuery* queries, std::size_t n, ForceResult* out) {
  if (!world_) throw Error("ForceEngine::reduce: no world set (call set_world first)");
  if (n > 0 && (queries == nullptr || out == nullptr)) throw Error("ForceEngine::reduce: null query or result array");
  Impl& m = *impl_;
  const world::GridIndex& grid = world_->grid();
  m.prepared.resize(n);
  for (std::size_t i = 0; i < n; ++i) m.prepared[i] = prepare(queries[i], i, world_->has_neighbours());

  const detail::WorldView wv{grid.x(),        grid.y(),        grid.z(),        grid.r(),
                             world_->nn_x(), world_->nn_y(), world_->nn_z(), grid.size()};
  const std::size_t n_o = grid.size();
  const int nt = static_cast<int>(m.runs.size());

  // Tasks: brute force splits each query into fixed chunks of spheres (fixed boundaries, combined in
  // order, so the sum does not depend on the thread count); the grid path takes one task a query.
  m.tasks.clear();
  const bool brute = policy_.backend != Backend::cpu_grid;
  const bool chunked = policy_.backend == Backend::cpu_simd;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (chunked && n_o > kChunk) {
      for (std::uint32_t b = 0; b < n_o; b += kChunk)
        m.tasks.push_back({i, b, static_cast<std::uint32_t>(std::min<std::size_t>(n_o, b + kChunk))});
    } else {
      m.tasks.push_back({i, 0, static_cast<std::uint32_t>(n_o)});
    }
  }
  m.partials.assign(m.tasks.size(), empty_partial());
#if defined(GMAPP_WITH_CUDA)
  const bool on_gpu = m.gpu != nullptr;
  if (on_gpu && n > 0) m.gpu->reduce(m.prepared.data(), n, m.partials.data());  // one task a query
#else
  const bool on_gpu = false;
#endif
  const detail::SimdKernels& kern = kernels_for(target_);
  const Backend backend = policy_.backend;

  auto run_task = [&](std::size_t t, int thread) {
    const Impl::Task& task = m.tasks[t];
    const detail::PreparedQuery& q = m.prepared[task.query];
    detail::Partial part = m.partials[t];  // accumulate locally: neighbouring tasks share cache lines
    switch (backend) {
      case Backend::cpu_scalar:
        detail::reduce_scalar_float(q, wv, part);
        break;
      case Backend::cpu_scalar_double:
        detail::reduce_scalar_double(q, wv, part);
        break;
      case Backend::cpu_simd: {
        const std::uint32_t run[2] = {task.begin, task.end};
        kern.reduce_runs(q, wv, run, 1, part);
        break;
      }
      case Backend::cpu_grid: {
        std::vector<std::uint32_t>& runs = m.runs[static_cast<std::size_t>(thread)].v;
        runs.clear();
        const float reach = q.reach + q.r_a + grid.max_radius();
        grid.for_each_run({q.px, q.py, q.pz}, reach, [&](std::uint32_t b, std::uint32_t e) {
          runs.push_back(b);
          runs.push_back(e);
        });
        kern.reduce_runs(q, wv, runs.data(), runs.size() / 2, part);
        break;
      }
      default:
        break;
    }
    m.partials[t] = part;
  };

  // A fork/join costs a few core-to-core round trips (0.65 µs each measured on the 2-core CI VM),
  // and a late worker arrives with cold caches. Brute-force chunks (16384 spheres, ~2 µs) pay for
  // it. Grid work is estimated from the mean sphere density and each query's reach: 11 queries of
  // ~1000 spheres measured slower on two cores than on one, the planner's large-shell agents
  // (~10^4 spheres each) faster.
  std::size_t work = 0;
  if (brute) {
    work = n * n_o;
  } else {
    const double volume = static_cast<double>(grid.nx()) * grid.ny() * grid.nz() * std::pow(double(grid.cell_size()), 3.0);
    const double density = volume > 0 ? static_cast<double>(n_o) / volume : 0.0;
    double est = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = double(m.prepared[i].reach) + m.prepared[i].r_a + grid.max_radius();
      est += density * 4.18879 * r * r * r;
    }
    work = static_cast<std::size_t>(std::min(est, 1e15));
  }
  const bool parallel = nt > 1 && m.tasks.size() > 1 && work >= kParallelPairs;
  if (on_gpu) {
    // done above
  } else if (parallel) {
    m.pool->run(m.tasks.size(), run_task);
  } else {
    for (std::size_t t = 0; t < m.tasks.size(); ++t) run_task(t, 0);
  }

  // Combine partials in task order, clip, and check before writing anything out.
  m.staged.assign(n, ForceResult{});
  std::vector<detail::Partial>& total = m.totals;
  total.assign(n, empty_partial());
  for (std::size_t t = 0; t < m.tasks.size(); ++t) {
    detail::Partial& dst = total[m.tasks[t].query];
    const detail::Partial& src = m.partials[t];
    dst.fx += src.fx;
    dst.fy += src.fy;
    dst.fz += src.fz;
    dst.count += src.count;
    dst.min_clearance = std::min(dst.min_clearance, src.min_clearance);
  }
  for (std::size_t i = 0; i < n; ++i) {
    double fx = total[i].fx, fy = total[i].fy, fz = total[i].fz;
    detail::clip_force(fx, fy, fz, m.prepared[i].f_max);
    const Vec3<float> f(static_cast<float>(fx), static_cast<float>(fy), static_cast<float>(fz));
    if (!finite3(f))
      throw Error("query " + std::to_string(i) +
                  ": the repulsive force overflowed float (agent within eps of many spheres with a large k_f?); "
                  "set f_max to clip it");
    ForceResult& r = m.staged[i];
    r.wrench = Wrench<float>(Vec3<float>(), f);
    r.min_distance = total[i].min_clearance;
    r.contributing = total[i].count;
  }
  std::copy(m.staged.begin(), m.staged.end(), out);
}

}  // namespace gmapp::exec
