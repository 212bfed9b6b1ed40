// gmapp/heuristics/common.hpp — what every heuristic sees, and the shared per-pair geometry of
// Algorithm 1 (lines 5-8), written once for all backends.
#pragma once

#include <cstdint>
#include <type_traits>

#include "gmapp/core/config.hpp"
#include "gmapp/core/scalar_ops.hpp"
#include "gmapp/core/vec3.hpp"

namespace gmapp {

/// Parameters shared by all heuristics. Units: metres, the gain k_f in the heuristic's own units.
struct HeuristicParams {
  float k_f = 1e-3f;  ///< repulsion gain k_f (Algorithm 1, line 10)
  float r_d = 0.3f;  ///< detection radius r_d: spheres whose surface distance d_O > r_d are ignored
  float r_a = 0.02f;  ///< agent radius r_a
  float eps = 1e-5f;  ///< clamp ε of the surface distance (Algorithm 1, line 6)
  float f_max = 0.0f;  ///< clip of the summed force magnitude, N; 0 = no clip
  std::uint32_t seed = 0;  ///< seed of the random heuristic's per-obstacle vectors
  float k_r = 0.0f;  ///< gain of the APF repulsion the circular-field agents add (the framework's repelForce); 0 = none
};

/// The agent as the formulas see it (world frame). T is float, double or a SIMD pack.
/// Build it with make_agent_view, which also fills the per-agent derived terms.
template <class T>
struct AgentView {
  Vec3<T> p;  ///< control-point position, m
  Vec3<T> v;  ///< linear velocity relative to the (static) obstacles, m/s (ḋ of eq. 2)
  Vec3<T> g;  ///< goal position, m
  T k_f, r_d, r_a, eps, k_r;
  typename ScalarOps<T>::uint_type seed;
  // Derived once per agent, not per sphere:
  Vec3<T> v_hat;  ///< v / ‖v‖ (zero when the agent does not move)
  Vec3<T> g_hat;  ///< (g − p) / ‖g − p‖ (zero at the goal)
  T g_norm;  ///< ‖g − p‖
  T inv_r_d;  ///< 1 / r_d
};

/// Smallest length treated as non-zero when normalising.
template <class T>
GMAPP_HD GMAPP_INLINE T tiny() {
  return T(1e-12f);
}

/// An AgentView from plain numbers (each broadcast to T).
template <class T, class S>
GMAPP_HD GMAPP_INLINE AgentView<T> make_agent_view(const Vec3<S>& p, const Vec3<S>& v, const Vec3<S>& g, S k_f, S r_d, S r_a,
                                                   S eps, std::uint32_t seed, S k_r = S(0)) {
  AgentView<T> a;
  a.p = Vec3<T>(T(p.x), T(p.y), T(p.z));
  a.v = Vec3<T>(T(v.x), T(v.y), T(v.z));
  a.g = Vec3<T>(T(g.x), T(g.y), T(g.z));
  a.k_f = T(k_f);
  a.r_d = T(r_d);
  a.r_a = T(r_a);
  a.eps = T(eps);
  a.k_r = T(k_r);
  a.seed = typename ScalarOps<T>::uint_type(seed);
  a.v_hat = normalize_or_zero(a.v, tiny<T>());
  a.g_hat = normalize_or_zero(a.g - a.p, tiny<T>());
  a.g_norm = norm(a.g - a.p);
  a.inv_r_d = T(1) / a.r_d;
  return a;
}

/// One obstacle sphere as the formulas see it.
template <class T>
struct SphereView {
  Vec3<T> c;  ///< centre p_O, m
  T r;  ///< radius r_O, m
  Vec3<T> nn;  ///< p_nn − p_O: offset to the nearest other sphere centre (zero when none or unused)
};

/// Geometry of one agent–sphere pair (Algorithm 1, lines 5-8).
template <class T>
struct PairGeometry {
  Vec3<T> d;  ///< p − p_O, from the obstacle centre to the agent
  T dist;  ///< ‖d‖
  T clearance;  ///< ‖d‖ − (r_a + r_O), signed surface distance (negative when penetrating)
  T d_o;  ///< max(clearance, ε), line 6
  T inv_d_o;  ///< 1 / d_o
  Vec3<T> n;  ///< unit vector from the agent to the obstacle centre; zero when coincident
  typename ScalarOps<T>::mask_type active;  ///< d_o <= r_d, line 8
};

template <class T>
GMAPP_HD GMAPP_INLINE PairGeometry<T> pair_geometry(const AgentView<T>& a, const SphereView<T>& s) {
  PairGeometry<T> g;
  g.d = a.p - s.c;
  g.dist = norm(g.d);
  g.clearance = ScalarOps<T>::clearance(g.d.x, g.d.y, g.d.z, g.dist, a.r_a, s.r);
  g.d_o = ops::max(g.clearance, a.eps);
  // Both reciprocals from one division: t = 1/(‖d‖·d_o) (d_o >= ε > 0; ‖d‖ clamped so the
  // product stays > 0); a zero ‖d‖ (agent at the centre) gives n = 0.
  const T dist_c = ops::max(g.dist, tiny<T>());
  const T t = T(1) / (dist_c * g.d_o);
  g.inv_d_o = dist_c * t;
  const T inv_dist = ops::select(g.dist > tiny<T>(), g.d_o * t, T(0));
  g.n = g.d * (-inv_dist);
  g.active = g.d_o <= a.r_d;
  return g;
}

/// A soft unit vector: v / max(‖v‖, δ·scale) with δ = kSoftUnit. It is v̂ where ‖v‖ ≥ δ·scale and
/// shrinks linearly to 0 below. The circular fields normalise small differences of larger vectors
/// (a current nearly along n̂, two currents nearly opposite); a hard normalisation there is
/// discontinuous (the direction flips through 0) and carries float's rounding amplified by 1/‖v‖.
/// The soft one is continuous and bounds that amplification by 1/δ (docs/heuristics.md).
constexpr float kSoftUnit = 0.05f;
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> soft_unit(const Vec3<T>& v, const T& scale) {
  const T n = norm(v);
  return v * (T(1) / ops::max(n, ops::max(T(kSoftUnit) * scale, tiny<T>())));
}

/// A heuristic whose field has a part that depends on the sphere and the agent's constants only
/// (random: r_i from the centre and the seed) declares kSphereTerm = true and splits force() into
/// sphere_term(a, s) and force_with(a, g, term), force() being their composition. A backend that
/// visits the same spheres at many steps (the rollout kernel's Verlet list) computes the term once
/// when it gathers them: the same function of the same inputs, so the same bits.
template <class H, class = void>
struct has_sphere_term : std::false_type {};
template <class H>
struct has_sphere_term<H, std::void_t<decltype(H::kSphereTerm)>> : std::bool_constant<H::kSphereTerm> {};

/// A heuristic whose members act unlike one another when many spheres are summed as one far-field
/// aggregate (world/far_field.hpp) declares aggregate_force(a, s, g): the mean contribution of the
/// members of an aggregate sphere s whose s.nn carries the mean of the members' unit vectors that
/// the heuristic turns with (neighbour offsets; the random heuristic's vectors). Its norm, the
/// members' coherence (1 when they all agree), scales what they do not share; at coherence 1 it
/// equals force(). Others' aggregates act as one sphere of the members' mean: force().
template <class H, class = void>
struct has_aggregate_force : std::false_type {};
template <class H>
struct has_aggregate_force<H, std::void_t<decltype(&H::template aggregate_force<float>)>> : std::true_type {};

/// One sphere's repulsive contribution, k_f · CALC_HEURISTIC (Algorithm 1, lines 9-10): each
/// heuristic's force() applies its own gains. Valid where g.active; callers mask (SIMD, CUDA) or
/// branch (scalar reference) on it.
template <class H, class T>
GMAPP_HD GMAPP_INLINE Vec3<T> contribution(const AgentView<T>& a, const SphereView<T>& s, const PairGeometry<T>& g) {
  return H::force(a, s, g);
}

/// The circular-field force of the multi-agent framework for a unit current ĉ:
/// (1/d_O²) · v̂ × (ĉ × v̂), zero when the agent does not move, and skipped for an obstacle behind
/// the agent (relative to the goal) while the agent moves away from it.
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> circular_field(const AgentView<T>& a, const PairGeometry<T>& g, const Vec3<T>& c_hat) {
  const auto behind = (dot(g.n, a.g_hat) < T(-0.01f)) && (dot(g.n, a.v) * g.dist < T(-0.01f));
  const Vec3<T> f = cross(a.v_hat, cross(c_hat, a.v_hat)) * (g.inv_d_o * g.inv_d_o);
  return select(behind, Vec3<T>(), f);
}

/// The APF term of eq. (1), without its gain: (1/d_O − 1/r_d)(1/d_O²) d̂ (docs/heuristics.md).
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> apf_term(const AgentView<T>& a, const PairGeometry<T>& g) {
  const T mag = (g.inv_d_o - a.inv_r_d) * g.inv_d_o * g.inv_d_o;
  return g.n * (-mag);
}

/// A circular-field force with the framework's repulsion: k_f·cf + k_r·apf. With scalars and
/// k_r = 0 (every agent of the MULTI ensemble) the APF term is not evaluated: it is finite (d_O >= ε),
/// so k_r·apf is a zero and adding it changes no bit of a sum (a zero of either sign added to a
/// non-zero leaves it; a sum of forces starting at +0 is never −0, so −0 and +0 add the same).
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> with_repulsion(const AgentView<T>& a, const PairGeometry<T>& g, const Vec3<T>& cf) {
  if constexpr (std::is_floating_point_v<T>) {
    if (a.k_r == T(0)) return cf * a.k_f;
  }
  return cf * a.k_f + apf_term(a, g) * a.k_r;
}

/// Component of u tangent to the sphere seen along unit n: u − n (n·u).
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> tangential(const Vec3<T>& u, const Vec3<T>& n) {
  return u - n * dot(n, u);
}

/// The framework's rotation-vector construction r = normalize(c × n̂), ĉ = normalize(n̂ × r), with
/// the soft unit (scale: the size of the inputs c was computed from). r ⊥ n̂, so ‖n̂ × r‖ = ‖r‖ and
/// the second normalisation is the identity on unit r.
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> current_from(const Vec3<T>& c, const Vec3<T>& n, const T& scale) {
  const Vec3<T> r = soft_unit(cross(c, n), scale);
  return cross(n, r);
}

}  // namespace gmapp
