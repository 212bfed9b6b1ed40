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

struct Acc {
  Vec3<V> f;
  V min_c;
  int count;
};

V load(const float* p) { return V(p, stdx::element_aligned); }

template <class H>
void reduce_runs_impl(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs,
                      Partial& out) {
  AgentView<V> a;
  a.p = Vec3<V>(V(q.px), V(q.py), V(q.pz));
  a.v = Vec3<V>(V(q.vx), V(q.vy), V(q.vz));
  a.g = Vec3<V>(V(q.gx), V(q.gy), V(q.gz));
  a.k_f = V(q.k_f);
  a.r_d = V(q.r_d);
  a.r_a = V(q.r_a);
  a.eps = V(q.eps);
  a.seed = typename ScalarOps<V>::uint_type(q.seed);
  // Conservative pre-test on squared centre distance, so packs with no sphere in range skip the
  // heuristic entirely; the exact test is pair_geometry's, shared with every backend.
  const V reach = V(q.r_d + q.r_a);
  const V slack = V(1.0f + 1e-4f);
  const V lane([](int i) { return static_cast<float>(i); });
  const V inf = V(std::numeric_limits<float>::infinity());

  Acc acc{Vec3<V>(), inf, 0};
  std::uint32_t since_flush = 0;
  auto flush = [&] {
    out.fx += static_cast<double>(stdx::reduce(acc.f.x));
    out.fy += static_cast<double>(stdx::reduce(acc.f.y));
    out.fz += static_cast<double>(stdx::reduce(acc.f.z));
    acc.f = Vec3<V>();
    since_flush = 0;
  };

  for (std::size_t k = 0; k < n_runs; ++k) {
    const std::uint32_t b = runs[2 * k], e = runs[2 * k + 1];
    for (std::uint32_t i = b; i < e; i += L) {
      SphereView<V> s;
      s.c = Vec3<V>(load(w.x + i), load(w.y + i), load(w.z + i));
      s.r = load(w.r + i);
      const Vec3<V> d = a.p - s.c;
      const V lim = (reach + s.r) * (reach + s.r) * slack;
      M near = squared_norm(d) <= lim;
      if (e - i < static_cast<std::uint32_t>(L)) near = near && (lane < V(static_cast<float>(e - i)));
      if (!stdx::any_of(near)) continue;
      if constexpr (H::kUsesNeighbour) s.nn = Vec3<V>(load(w.nnx + i), load(w.nny + i), load(w.nnz + i));
      const PairGeometry<V> g = pair_geometry(a, s);
      const M active = g.active && near;
      const Vec3<V> f = contribution<H>(a, s, g);
      acc.f += select(active, f, Vec3<V>());
      acc.min_c = stdx::min(acc.min_c, ScalarOps<V>::select(active, g.clearance, inf));
      acc.count += stdx::popcount(active);
      since_flush += L;
      if (since_flush >= kFlush) flush();
    }
  }
  flush();
  const float m = stdx::hmin(acc.min_c);  // plain compare: no non-template inline code in this file
  if (m < out.min_clearance) out.min_clearance = m;
  out.count += static_cast<std::uint32_t>(acc.count);
}

void reduce_runs(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs,
                 Partial& out) {
  visit_heuristic(q.heuristic, [&](auto h) { reduce_runs_impl<decltype(h)>(q, w, runs, n_runs, out); });
}

const SimdKernels kKernels{L, &reduce_runs};

}  // namespace

const SimdKernels& kernels() { return kKernels; }

}  // namespace gmapp::exec::detail::GMAPP_SIMD_NS
