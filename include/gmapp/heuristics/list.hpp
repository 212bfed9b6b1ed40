// gmapp/heuristics/list.hpp — the one list of heuristics. It drives the CPU instantiations, the
// CUDA translation units, the name registry and the typed tests. To add a heuristic: write its
// header (see apf.hpp for the shape), include it here and add one X(...) line.
#pragma once

#include <cstdint>

#include "gmapp/heuristics/apf.hpp"
#include "gmapp/heuristics/fixed.hpp"
#include "gmapp/heuristics/goal.hpp"
#include "gmapp/heuristics/goal_obstacle.hpp"
#include "gmapp/heuristics/mfi.hpp"
#include "gmapp/heuristics/obstacle.hpp"
#include "gmapp/heuristics/random.hpp"

// X(Type, id): id is the HeuristicId enumerator and must equal Type::kName.
#define GMAPP_HEURISTICS(X)                                  \
  X(::gmapp::heuristics::Apf, apf)                           \
  X(::gmapp::heuristics::Mfi, mfi)                           \
  X(::gmapp::heuristics::GoalCurrent, goal)                  \
  X(::gmapp::heuristics::ObstacleCurrent, obstacle)          \
  X(::gmapp::heuristics::GoalObstacleCurrent, goal_obstacle) \
  X(::gmapp::heuristics::RandomCurrent, random)              \
  X(::gmapp::heuristics::FixedCurrent, fixed)

namespace gmapp {

enum class HeuristicId : std::uint8_t {
#define GMAPP_X_ENUM(T, id) id,
  GMAPP_HEURISTICS(GMAPP_X_ENUM)
#undef GMAPP_X_ENUM
};

constexpr int kHeuristicCount = 0
#define GMAPP_X_COUNT(T, id) +1
    GMAPP_HEURISTICS(GMAPP_X_COUNT)
#undef GMAPP_X_COUNT
    ;

/// Calls f(H{}) with the heuristic type named by id; returns what f returns.
template <class F>
decltype(auto) visit_heuristic(HeuristicId id, F&& f) {
  switch (id) {
#define GMAPP_X_CASE(T, id_) \
  case HeuristicId::id_: return f(T{});
    GMAPP_HEURISTICS(GMAPP_X_CASE)
#undef GMAPP_X_CASE
  }
  return f(::gmapp::heuristics::Apf{});  // unreachable for valid ids
}

#if defined(__CUDACC__)
/// The same dispatch in device code (f a device lambda).
template <class F>
__device__ void visit_heuristic_device(HeuristicId id, F&& f) {
  switch (id) {
#define GMAPP_X_CASE(T, id_) \
  case HeuristicId::id_: f(T{}); return;
    GMAPP_HEURISTICS(GMAPP_X_CASE)
#undef GMAPP_X_CASE
  }
}
#endif

}  // namespace gmapp
