// The SIMD force loops. This file is compiled once per instruction set (CMake sets
// GMAPP_SIMD_NS and the target flags), and everything it instantiates is templated on that
// target's pack type, so no code compiled for a wide target can be picked by the linker for a
// narrow one.
#include <cmath>
#include <experimental/simd>
#include <limits>

#include "simd_ops.hpp"
#include "gmapp/heuristics/list.hpp"
#include "kernels.hpp"

#ifndef GMAPP_SIMD_NS
#error "GMAPP_SIMD_NS must name the target namespace"
#endif

namespace gmapp::exec::detail::GMAPP_SIMD_NS {
namespace {

namespace stdx = std::experimental;
using V = stdx::native_simd<float>;
using M = V::mask_type;
constexpr int L = static_cast<int>(V::size());
// Lane sums are flushed to double after a run once kFlush spheres have accumulated (a brute-force
// chunk is one run of at most 16384 spheres: at most 4096 terms per lane at 4 lanes).
constexpr std::uint32_t kFlush = 2048;

V load(const float* p) { return V(p, stdx::element_aligned); }

template <class H, bool kPrefilter, bool kWeighted = false>
void reduce_runs_impl(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs, Partial& out,
                      const float* weight = nullptr) {
  const AgentView<V> a = make_agent_view<V>(Vec3<float>(q.px, q.py, q.pz), Vec3<float>(q.vx, q.vy, q.vz),
                                            Vec3<float>(q.gx, q.gy, q.gz), q.k_f, q.r_d, q.r_a, q.eps, q.seed, q.k_r);
  // Conservative pre-test on squared centre distance, so packs with no sphere in range skip the
  // heuristic entirely; the exact test is pair_geometry's, shared with every backend.
  const V reach = V(q.reach + q.r_a);
  const V dist_reach = V(q.reach);
  const V slack = V(1.0f + 1e-4f);
  const V lane([](int i) { return static_cast<float>(i); });
  const V inf = V(std::numeric_limits<float>::infinity());

  Vec3<V> acc_f;
  V acc_min = inf, acc_count = V(0.0f);  // counts are exact in float up to 2^24 per lane
  std::uint32_t since_flush = 0;
  auto flush = [&] {
    out.fx += static_cast<double>(stdx::reduce(acc_f.x));
    out.fy += static_cast<double>(stdx::reduce(acc_f.y));
    out.fz += static_cast<double>(stdx::reduce(acc_f.z));
    acc_f = Vec3<V>();
    since_flush = 0;
  };
  // One pack of spheres starting at i; `valid` masks the lanes past a run's end.
  auto step = [&](std::uint32_t i, const M& valid) __attribute__((always_inline)) {
    SphereView<V> s;
    s.c = Vec3<V>(load(w.x + i), load(w.y + i), load(w.z + i));
    s.r = load(w.r + i);
    M near = valid;
    if constexpr (kPrefilter) {
      const Vec3<V> d = a.p - s.c;
      const V lim = (reach + s.r) * (reach + s.r) * slack;
      near = near && (squared_norm(d) <= lim);
      if (!stdx::any_of(near)) return;
    }
    // An aggregate (kWeighted) of a heuristic with its own aggregate rule carries, in nn, the mean
    // of the members' unit vectors that rule needs.
    constexpr bool kAggregateRule = kWeighted && has_aggregate_force<H>::value;
    if constexpr (H::kUsesNeighbour || kAggregateRule) s.nn = Vec3<V>(load(w.nnx + i), load(w.nny + i), load(w.nnz + i));
    const PairGeometry<V> g = pair_geometry(a, s);
    const M active = g.active && near;
    Vec3<V> f;
    if constexpr (kAggregateRule)
      f = H::aggregate_force(a, s, g);
    else
      f = contribution<H>(a, s, g);
    if constexpr (!kWeighted) {  // aggregates lie beyond the exact radius: never this close in practice
      const M close = active && (g.d_o < V(kDoubleBelow));  // rare: those lanes again, in double
      if (stdx::any_of(close)) [[unlikely]] {
        for (int j = 0; j < L; ++j) {
          if (!close[j]) continue;
          const Vec3<float> fd = sphere_in_double(q, w, i + static_cast<std::uint32_t>(j));
          f.x[j] = fd.x;
          f.y[j] = fd.y;
          f.z[j] = fd.z;
        }
      }
    }
    if constexpr (kWeighted) {
      const V wt = load(weight + i);
      acc_f += select(active, f * wt, Vec3<V>());
      stdx::where(active, acc_count) += wt;
    } else {
      acc_f += select(active, f, Vec3<V>());
      stdx::where((g.d_o <= dist_reach) && near, acc_min) = stdx::min(acc_min, g.clearance);
      stdx::where(active, acc_count) += V(1.0f);
    }
  };

  const M all(true);
  for (std::size_t k = 0; k < n_runs; ++k) {
    const std::uint32_t b = runs[2 * k], e = runs[2 * k + 1];
    std::uint32_t i = b;
    for (; i + L <= e; i += L) step(i, all);
    if (i < e) step(i, lane < V(static_cast<float>(e - i)));
    since_flush += e - b;
    if (since_flush >= kFlush) flush();
  }
  flush();
  const float m = stdx::hmin(acc_min);  // plain compare: no non-template inline code in this file
  if (m < out.min_clearance) out.min_clearance = m;
  out.count += static_cast<std::uint32_t>(stdx::reduce(acc_count));
}

// Most packs of a brute-force chunk hold no sphere in range, and a grid run's packs straddle its
// cutoff sphere: the pre-test pays for itself in both (measured: the grid loop without it is slower).
void reduce_runs(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs, Partial& out) {
  visit_heuristic(q.heuristic, [&](auto h) { reduce_runs_impl<decltype(h), true>(q, w, runs, n_runs, out); });
}

void reduce_weighted(const PreparedQuery& q, const WorldView& w, const float* weight, std::size_t n, Partial& out) {
  const std::uint32_t run[2] = {0, static_cast<std::uint32_t>(n)};
  visit_heuristic(q.heuristic, [&](auto h) { reduce_runs_impl<decltype(h), false, true>(q, w, run, 1, out, weight); });
}

const SimdKernels kKernels{L, &reduce_runs, &reduce_weighted};

}  // namespace

const SimdKernels& kernels() { return kKernels; }

}  // namespace gmapp::exec::detail::GMAPP_SIMD_NS
