// The SIMD force loops. This file is compiled once per instruction set (CMake sets
// GMAPP_SIMD_NS and the target flags), and everything it instantiates is templated on that
// target's pack type, so no code compiled for a wide target can be picked by the linker for a
// narrow one.
#include <cmath>
#include <experimental/simd>
#include <limits>

#include "gmapp/exec/detail/simd_ops.hpp"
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
// Lane sums are flushed to double every kFlush spheres to bound float accumulation error.
constexpr std::uint32_t kFlush = 2048;

V load(const float* p) { return V(p, stdx::element_aligned); }

// Cold path: a pack with lanes whose float evaluation was ill-conditioned is evaluated again in
// double packs (the same formula; double packs are types of this target, so nothing here can be
// shared with code built for another instruction set), and those lanes take the double result.
using D = stdx::rebind_simd_t<double, V>;

template <class H>
__attribute__((noinline, cold)) Vec3<V> redo_in_double(const PreparedQuery& q, const WorldView& w, std::uint32_t i,
                                                       M ill, Vec3<V> f) {
  const AgentView<D> a = make_agent_view<D>(Vec3<double>(q.px, q.py, q.pz), Vec3<double>(q.vx, q.vy, q.vz),
                                            Vec3<double>(q.gx, q.gy, q.gz), double(q.k_f), double(q.r_d),
                                            double(q.r_a), double(q.eps), q.seed, double(q.k_r));
  auto widen = [](const float* p) { return stdx::static_simd_cast<D>(load(p)); };
  SphereView<D> s;
  s.c = Vec3<D>(widen(w.x + i), widen(w.y + i), widen(w.z + i));
  s.r = widen(w.r + i);
  if constexpr (H::kUsesNeighbour) s.nn = Vec3<D>(widen(w.nnx + i), widen(w.nny + i), widen(w.nnz + i));
  const PairGeometry<D> g = pair_geometry(a, s);
  const Vec3<D> fd = contribution<H>(a, s, g);
  stdx::where(ill, f.x) = stdx::static_simd_cast<V>(fd.x);
  stdx::where(ill, f.y) = stdx::static_simd_cast<V>(fd.y);
  stdx::where(ill, f.z) = stdx::static_simd_cast<V>(fd.z);
  return f;
}

template <class H, bool kPrefilter>
void reduce_runs_impl(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs,
                      Partial& out) {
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
    if constexpr (H::kUsesNeighbour) s.nn = Vec3<V>(load(w.nnx + i), load(w.nny + i), load(w.nnz + i));
    const PairGeometry<V> g = pair_geometry(a, s);
    const M active = g.active && near;
    Conditioning<V> cond;
    Vec3<V> f = contribution<H>(a, s, g, cond);
    const M ill = active && (cond.worst2 < V(kIllConditioned2));
    if (stdx::any_of(ill)) f = redo_in_double<H>(q, w, i, ill, f);
    acc_f += select(active, f, Vec3<V>());
    stdx::where((g.d_o <= dist_reach) && near, acc_min) = stdx::min(acc_min, g.clearance);
    stdx::where(active, acc_count) += V(1.0f);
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

// Brute force: most packs hold no sphere in range, so a cheap squared-distance test skips them.
void reduce_all(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs,
                Partial& out) {
  visit_heuristic(q.heuristic, [&](auto h) { reduce_runs_impl<decltype(h), true>(q, w, runs, n_runs, out); });
}
// Grid runs hold spheres near the query already: no pre-test.
void reduce_near(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs,
                 Partial& out) {
  visit_heuristic(q.heuristic, [&](auto h) { reduce_runs_impl<decltype(h), false>(q, w, runs, n_runs, out); });
}

const SimdKernels kKernels{L, &reduce_all, &reduce_near};

}  // namespace

const SimdKernels& kernels() { return kKernels; }

}  // namespace gmapp::exec::detail::GMAPP_SIMD_NS
