// The CPU force backends: Algorithm 1's loop one sphere at a time (float, and in double: the
// reference), the SIMD loop over all spheres, and the SIMD loop over the grid cells within each
// query's cutoff, spread over a worker pool where the work pays for it.
#include <algorithm>
#include <cmath>
#include <limits>
#include <cstring>
#include <map>
#include <unordered_map>
#include <string>
#include <vector>

#include "force_backend.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/random.hpp"
#include "gmapp/heuristics/registry.hpp"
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
  CpuForces(Backend backend, SimdTarget simd, int threads, const world::FarFieldOptions& far)
      : backend_(backend),
        kernels_(kernels_for(simd)),
        pool_(threads),
        runs_(static_cast<std::size_t>(threads)),
        lists_(static_cast<std::size_t>(threads)),
        far_(far) {
    // Large enough that the threads' buffers never share a cache line (and rarely grow).
    for (auto& r : runs_) r.v.reserve(4096);
  }
  void set_world(const world::SnapshotPtr& snapshot) override {
    // The far field is built once a world (O(N log N)), when this backend uses one.
    if (far_.theta > 0.0f && (!field_ || !world_ || world_->id() != snapshot->id())) {
      field_ = std::make_unique<world::FarField>(*snapshot, far_.cell);
      for (auto& [seed, bins] : random_bins_) bins = random_bins_for(seed);
      for (ListCache& c : lists_) c.lists.clear();
    }
    world_ = snapshot;
  }

  void reduce(const PreparedQuery* q, std::size_t n, Partial* out) override {
    const world::GridIndex& grid = world_->grid();
    const WorldView wv{grid.x(), grid.y(), grid.z(), grid.r(), world_->nn_x(), world_->nn_y(), world_->nn_z(), grid.size()};
    if (field_) prepare_random_bins(q, n);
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
  /// One thread's aggregates of a query, as SoA padded to the SIMD width (weight 0 in the padding).
  /// The arrays only grow; n is the count in use.
  struct alignas(64) AggregateBuffer {
    std::vector<float> x, y, z, r, nnx, nny, nnz, w;
    std::size_t n = 0;
    void reserve(std::size_t m) {
      if (m <= x.size()) return;
      const std::size_t c = std::max<std::size_t>(m, 2 * x.size());
      for (auto* v : {&x, &y, &z, &r, &nnx, &nny, &nnz, &w}) v->resize(c);
    }
    void push(float px, float py, float pz, float pr, float ox, float oy, float oz, float pw) {
      if (n == x.size()) reserve(n + 64);
      x[n] = px;
      y[n] = py;
      z[n] = pz;
      r[n] = pr;
      nnx[n] = ox;
      nny[n] = oy;
      nnz[n] = oz;
      w[n] = pw;
      ++n;
    }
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
        if (field_ && field_->can_aggregate(q.reach, far_.exact_radius, far_.theta)) {
          run_far_field(q, thread, part);
          break;
        }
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

  /// The random heuristic's per-sphere vectors for a seed, binned by direction in every far-field
  /// node.
  std::vector<world::FarField::Bins> random_bins_for(std::uint32_t seed) const {
    const world::FarField& ff = *field_;
    std::vector<float> vx(ff.size()), vy(ff.size()), vz(ff.size());
    for (std::size_t k = 0; k < ff.size(); ++k) {
      const Vec3<float> r = heuristics::obstacle_random_vector(Vec3<float>(ff.x()[k], ff.y()[k], ff.z()[k]), seed);
      vx[k] = r.x;
      vy[k] = r.y;
      vz[k] = r.z;
    }
    return ff.bin_vectors(vx.data(), vy.data(), vz.data());
  }
  /// The bins of each seed the queries use (a new world computes those of the seeds used before
  /// when it is set).
  void prepare_random_bins(const PreparedQuery* q, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i)
      if (q[i].heuristic == HeuristicId::random && !random_bins_.count(q[i].seed))
        random_bins_.emplace(q[i].seed, random_bins_for(q[i].seed));
  }

  /// What a query of the far field sums, chosen for every point of one cell of the list grid:
  /// exact runs of the far field's sorted spheres, and the aggregates of the far nodes that act,
  /// ready for the SIMD loop; lower bounds the far nodes' clearance.
  struct InteractionList {
    std::vector<std::uint32_t> runs;
    AggregateBuffer aggregates;
    float lower = std::numeric_limits<float>::infinity();
  };
  /// Lists are keyed on the list-grid cell, the query's radii and the per-sphere vectors its
  /// heuristic turns with (none, the neighbour offsets, or the random vectors of a seed): a list is
  /// a function of its key, so two queries in one cell sum alike whatever came before them.
  struct ListKey {
    std::int32_t ix, iy, iz;
    float reach, r_cut, r_a;
    std::uint32_t vectors, seed;  ///< 0 none, 1 neighbour offsets, 2 random (seed)
    bool operator==(const ListKey& o) const {
      return ix == o.ix && iy == o.iy && iz == o.iz && reach == o.reach && r_cut == o.r_cut && r_a == o.r_a &&
             vectors == o.vectors && seed == o.seed;
    }
  };
  struct ListKeyHash {
    std::size_t operator()(const ListKey& k) const {
      std::uint64_t h = 1469598103934665603ULL;
      std::uint32_t f[3];
      std::memcpy(f, &k.reach, 4);
      std::memcpy(f + 1, &k.r_cut, 4);
      std::memcpy(f + 2, &k.r_a, 4);
      for (std::uint32_t v : {static_cast<std::uint32_t>(k.ix), static_cast<std::uint32_t>(k.iy),
                              static_cast<std::uint32_t>(k.iz), f[0], f[1], f[2], k.vectors, k.seed})
        h = (h ^ v) * 1099511628211ULL;
      return static_cast<std::size_t>(h);
    }
  };
  struct alignas(64) ListCache {
    std::unordered_map<ListKey, InteractionList, ListKeyHash> lists;
  };
  static constexpr std::size_t kMaxLists = 4096;  ///< a thread's cache is emptied when it holds more

  const InteractionList& interaction_list(const PreparedQuery& q, int thread) {
    const float cell = far_.list_cell > 0.0f ? far_.list_cell : field_->cell(), inv = 1.0f / cell;
    const bool random = q.heuristic == HeuristicId::random, nn = heuristic_info(q.heuristic).uses_neighbour;
    const ListKey key{static_cast<std::int32_t>(std::floor(q.px * inv)),
                      static_cast<std::int32_t>(std::floor(q.py * inv)),
                      static_cast<std::int32_t>(std::floor(q.pz * inv)),
                      q.reach,
                      q.r_d,
                      q.r_a,
                      random ? 2u
                      : nn   ? 1u
                             : 0u,
                      random ? q.seed : 0u};
    ListCache& cache = lists_[static_cast<std::size_t>(thread)];
    auto found = cache.lists.find(key);
    if (found != cache.lists.end()) return found->second;
    if (cache.lists.size() >= kMaxLists) cache.lists.clear();
    InteractionList& l = cache.lists[key];
    const world::FarField& ff = *field_;
    const std::vector<world::FarField::Bins>* bins = random ? &random_bins_.at(q.seed) : nn ? &ff.neighbour_bins() : nullptr;
    AggregateBuffer& agg = l.aggregates;
    // The list holds for every point of its cell: within half the diagonal of the centre.
    const Vec3<float> centre((static_cast<float>(key.ix) + 0.5f) * cell, (static_cast<float>(key.iy) + 0.5f) * cell,
                             (static_cast<float>(key.iz) + 0.5f) * cell);
    ff.for_each(
        centre, cell * 0.8660254f, q.reach, q.r_d, far_.exact_radius, q.r_a, far_.theta,
        [&](std::uint32_t b, std::uint32_t e) {
          if (!l.runs.empty() && l.runs.back() == b)  // leaves next to each other in Morton order: one run
            l.runs.back() = e;
          else
            l.runs.insert(l.runs.end(), {b, e});
        },
        [&](const world::FarField::Node& nd, bool inside, float lower) {
          l.lower = std::min(l.lower, lower);
          if (!inside) return;
          // The heuristics that turn with a per-sphere vector (has_aggregate_force: the neighbour
          // offset, the random vector) take one aggregate a direction bin of their members'
          // vectors, each carrying its bin's mean; the others one of all N members.
          if (!bins) {
            agg.push(nd.cx, nd.cy, nd.cz, nd.r_mean, 0, 0, 0, static_cast<float>(nd.count));
            return;
          }
          const world::FarField::Bins& bn = (*bins)[nd.id];
          std::uint32_t binned = 0;
          for (int b = 0; b < 6; ++b) {
            if (bn.count[b] == 0) continue;
            agg.push(nd.cx, nd.cy, nd.cz, nd.r_mean, bn.mean[b][0], bn.mean[b][1], bn.mean[b][2],
                     static_cast<float>(bn.count[b]));
            binned += bn.count[b];
          }
          if (binned < nd.count) agg.push(nd.cx, nd.cy, nd.cz, nd.r_mean, 0, 0, 0, static_cast<float>(nd.count - binned));
        });
    const std::size_t padded = (agg.n + world::GridIndex::kPad - 1) / world::GridIndex::kPad * world::GridIndex::kPad;
    while (agg.n < padded) agg.push(world::GridIndex::kFar, world::GridIndex::kFar, world::GridIndex::kFar, 0, 0, 0, 0, 0);
    return l;
  }

  /// The grid backend over the far field: the exact runs of the query's interaction list, then
  /// its aggregates. Far nodes lie beyond the exact radius; the list bounds their clearance below.
  void run_far_field(const PreparedQuery& q, int thread, Partial& part) {
    const InteractionList& list = interaction_list(q, thread);
    const world::FarField& ff = *field_;
    const WorldView fv{ff.x(), ff.y(), ff.z(), ff.r(), ff.nn_x(), ff.nn_y(), ff.nn_z(), ff.size()};
    kernels_.reduce_runs(q, fv, list.runs.data(), list.runs.size() / 2, part);
    if (list.lower <= q.reach) part.min_clearance = std::min(part.min_clearance, list.lower);
    const AggregateBuffer& agg = list.aggregates;
    if (agg.n == 0) return;
    const WorldView av{agg.x.data(),   agg.y.data(),   agg.z.data(),   agg.r.data(),
                       agg.nnx.data(), agg.nny.data(), agg.nnz.data(), agg.n};
    kernels_.reduce_weighted(q, av, agg.w.data(), agg.n, part);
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
  std::vector<ListCache> lists_;  ///< a thread's interaction lists of the current world
  world::FarFieldOptions far_;
  std::unique_ptr<world::FarField> field_;  ///< the world's far field, where far_.theta > 0
  std::map<std::uint32_t, std::vector<world::FarField::Bins>> random_bins_;  ///< seed -> bins (prepare_random_bins)
  world::SnapshotPtr world_;
  std::vector<Task> tasks_;
  std::vector<Partial> partials_;
};

}  // namespace

std::unique_ptr<ForceBackend> make_cpu_forces(Backend backend, SimdTarget simd, int threads, const world::FarFieldOptions& far) {
  switch (backend) {
    case Backend::cpu_scalar:
    case Backend::cpu_scalar_double:
    case Backend::cpu_simd:
    case Backend::cpu_grid: return std::make_unique<CpuForces>(backend, simd_target_resolved(simd), std::max(threads, 1), far);
    default: throw Error(std::string("exec policy: '") + to_string(backend) + "' is not a CPU backend");
  }
}

}  // namespace gmapp::exec::detail
