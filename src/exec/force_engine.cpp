#include "gmapp/exec/force_engine.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "force_backend.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/registry.hpp"

namespace gmapp::exec {

namespace {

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

}  // namespace

struct ForceEngine::Impl {
  std::vector<detail::PreparedQuery> prepared;
  std::vector<detail::Partial> totals;
  std::vector<ForceResult> staged;
  std::unique_ptr<detail::ForceBackend> backend;
};

ForceEngine::ForceEngine(const Policy& policy) : policy_(policy), impl_(std::make_unique<Impl>()) {
  if (policy.backend == Backend::cpu_simd || policy.backend == Backend::cpu_grid) {
    const auto avail = simd_targets_available();
    if (policy.simd != SimdTarget::best && std::find(avail.begin(), avail.end(), policy.simd) == avail.end())
      throw Error(std::string("exec policy: SIMD target '") + to_string(policy.simd) +
                  "' is not available on this CPU or in this build");
    target_ = simd_target_resolved(policy.simd);
  }
  impl_->backend = detail::make_force_backend(policy, target_);
}

ForceEngine::~ForceEngine() = default;
ForceEngine::ForceEngine(ForceEngine&&) noexcept = default;
ForceEngine& ForceEngine::operator=(ForceEngine&&) noexcept = default;

void ForceEngine::set_world(world::SnapshotPtr snapshot) {
  if (!snapshot) throw Error("ForceEngine::set_world: the snapshot is null");
  impl_->backend->set_world(snapshot);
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
  m.prepared.resize(n);
  for (std::size_t i = 0; i < n; ++i) m.prepared[i] = prepare(queries[i], i, world_->has_neighbours());

  // The backend's sums, each combined with an empty partial (+0, +inf) as the CPU backends
  // combine their chunks: every backend returns the same zero and the same clearance.
  m.totals.resize(n);
  if (n > 0) m.backend->reduce(m.prepared.data(), n, m.totals.data());
  m.staged.assign(n, ForceResult{});
  std::vector<detail::Partial>& total = m.totals;
  for (detail::Partial& t : total) {
    t.fx += 0.0;
    t.fy += 0.0;
    t.fz += 0.0;
    t.min_clearance = std::min(std::numeric_limits<float>::infinity(), t.min_clearance);  // as the chunks' combine
  }
  // Clip and check before writing anything out.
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
