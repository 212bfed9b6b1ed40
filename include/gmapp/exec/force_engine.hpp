// gmapp/exec/force_engine.hpp — the one batched entry point of the force computation.
//
//   exec::ForceEngine engine(exec::cpu_grid);
//   engine.set_world(world::make_snapshot(world));      // once per world snapshot
//   engine.reduce(queries, results);                    // N agents -> N wrenches, one call
//
// The engine never allocates in reduce() once its buffers have grown to the batch size.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "gmapp/exec/policy.hpp"
#include "gmapp/exec/query.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::exec {

class ForceEngine {
 public:
  /// Throws gmapp::Error if the policy names a backend this build or machine cannot run
  /// (cuda without GMAPP_WITH_CUDA or without a device; a SIMD target the CPU lacks).
  explicit ForceEngine(const Policy& policy = cpu_simd);
  ~ForceEngine();
  ForceEngine(ForceEngine&&) noexcept;
  ForceEngine& operator=(ForceEngine&&) noexcept;

  const Policy& policy() const { return policy_; }
  /// The SIMD target actually used by cpu_simd / cpu_grid.
  SimdTarget simd_target() const { return target_; }

  /// Sets the world all following queries run against. Must not be null.
  void set_world(world::SnapshotPtr snapshot);
  const world::SnapshotPtr& world() const { return world_; }

  /// One result per query, in order. Throws gmapp::Error (before touching `out`) if no world is
  /// set, out.size() != queries.size(), a heuristic's parameters are invalid, a query holds a
  /// non-finite number, or a neighbour-based heuristic is asked of a snapshot built without
  /// neighbours.
  void reduce(const AgentQuery* queries, std::size_t n, ForceResult* out);
  void reduce(const std::vector<AgentQuery>& queries, std::vector<ForceResult>& out);
  ForceResult reduce_one(const AgentQuery& q);

 private:
  struct Impl;
  Policy policy_;
  SimdTarget target_ = SimdTarget::sse2;
  world::SnapshotPtr world_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gmapp::exec
