// The scalar reference: Algorithm 1 over all spheres, one sphere at a time, literally branching on
// the detection test (line 8). Instantiated in float (the cpu_scalar backend) and in double (the
// oracle every other backend is tested against).
#include <algorithm>
#include <limits>

#include "gmapp/heuristics/list.hpp"
#include "kernels.hpp"

namespace gmapp::exec::detail {
namespace {

template <class H, class T>
void reduce_scalar_impl(const PreparedQuery& q, const WorldView& w, Partial& out) {
  const AgentView<T> a = agent_view<T>(q);
  const T reach = T(q.reach);
  Vec3<T> f;
  T min_c = std::numeric_limits<T>::infinity();
  std::uint32_t count = 0;
  for (std::size_t i = 0; i < w.n; ++i) {
    SphereView<T> s;
    s.c = Vec3<T>(T(w.x[i]), T(w.y[i]), T(w.z[i]));
    s.r = T(w.r[i]);
    if constexpr (H::kUsesNeighbour) s.nn = Vec3<T>(T(w.nnx[i]), T(w.nny[i]), T(w.nnz[i]));
    accumulate_sphere<H>(a, reach, s, f, min_c, count);
  }
  out.fx += static_cast<double>(f.x);
  out.fy += static_cast<double>(f.y);
  out.fz += static_cast<double>(f.z);
  out.min_clearance = std::min(out.min_clearance, static_cast<float>(min_c));
  out.count += count;
}

}  // namespace

Vec3<float> sphere_in_double(const PreparedQuery& q, const WorldView& w, std::size_t i) {
  SphereView<float> s;
  s.c = Vec3<float>(w.x[i], w.y[i], w.z[i]);
  s.r = w.r[i];
  if (w.nnx) s.nn = Vec3<float>(w.nnx[i], w.nny[i], w.nnz[i]);
  const AgentView<float> a = agent_view<float>(q);
  Vec3<float> f;
  visit_heuristic(q.heuristic, [&](auto h) { f = contribution_in_double<decltype(h)>(a.p, a.v, a.g, params_of(a), s); });
  return f;
}

void reduce_scalar_float(const PreparedQuery& q, const WorldView& w, Partial& out) {
  visit_heuristic(q.heuristic, [&](auto h) { reduce_scalar_impl<decltype(h), float>(q, w, out); });
}
void reduce_scalar_double(const PreparedQuery& q, const WorldView& w, Partial& out) {
  visit_heuristic(q.heuristic, [&](auto h) { reduce_scalar_impl<decltype(h), double>(q, w, out); });
}

}  // namespace gmapp::exec::detail
