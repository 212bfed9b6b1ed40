// The shared memory of a rollout block and the exchange between the blocks of an agent's
// thread-block cluster (sm_90: distributed shared memory, st.async and transaction barriers).
#pragma once

#include <cooperative_groups.h>
#include <cuda/ptx>

#include <cstdint>

#include "common.cuh"
#include "gmapp/planner/agent.hpp"

namespace gmapp::exec::detail {
namespace {

namespace cg = cooperative_groups;
/// A block's Verlet list: `slots` spheres (float4) and as many extras beside them (list_extra:
/// neighbour offsets or sphere terms); a heuristic without extras lists spheres in both halves.
/// RolloutArgs::list_slots, from the device's shared memory (list_slots_for).
constexpr int kListSlotsQuantum = 128;
constexpr int kMinListSlots = 512;
constexpr int kMaxRanks = 16;  // blocks an agent at most (a cluster of 16: non-portable, sm_90)

/// A block's shared memory besides the lists, in the dynamic allocation after them: one copy for
/// the kernel (declared __shared__ in agent_rollout, each heuristic's instantiation would have its
/// own, seven copies of ~7-13 KB taken from the L1 carve-out).
template <int kThreads>
struct StepShared {
  GridTile<kThreads> tile;
  float4 thread_part[kThreads];  // (f_x, f_y, f_z, min clearance) of each thread's spheres this step
  planner::AgentState next;  // the state after this step, from warp 0
  float next_min_c;  // this step's summed minimum clearance
  int next_bad;  // this step's summed force was not finite
  /// Clusters: the blocks' partials of a step (slot r from rank r, by step parity), written by the
  /// other blocks with st.async, and the transaction barrier of each parity that counts their bytes.
  float4 inbox[2][kMaxRanks];
  std::uint64_t inbox_full[2];
};
template <int kThreads>
constexpr std::size_t dynamic_shared(int slots) {
  return 2 * static_cast<std::size_t>(slots) * sizeof(float4) + sizeof(StepShared<kThreads>);
}
/// The most list slots a block of any thread count has beside its step's shared memory within
/// `bytes` of dynamic shared memory (a multiple of kListSlotsQuantum; 0 where not even
/// kMinListSlots fit).
inline int list_slots_for(std::size_t bytes) {
  const std::size_t step = sizeof(StepShared<512>) > sizeof(StepShared<256>) ? sizeof(StepShared<512>) : sizeof(StepShared<256>);
  if (bytes <= step) return 0;
  const int slots = static_cast<int>((bytes - step) / (2 * sizeof(float4))) / kListSlotsQuantum * kListSlotsQuantum;
  return slots >= kMinListSlots ? slots : 0;
}

struct Cluster {
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ >= 900
  cg::cluster_group g = cg::this_cluster();
  __device__ unsigned rank() const { return g.block_rank(); }
  __device__ unsigned size() const { return g.num_blocks(); }
  __device__ void sync() { g.sync(); }
  template <class T>
  __device__ T* map(T* p, unsigned r) {
    return g.map_shared_rank(p, r);
  }
  /// The exchange of partial sums without a cluster barrier: push writes v into rank r's copy of
  /// `slot` (st.async: no round trip, no wait), completing 16 bytes on r's copy of `bar`; a block
  /// expects n · 16 bytes on its own `bar` a step (expect), and wait returns once they have landed.
  __device__ void push(float4* slot, std::uint64_t* bar, unsigned r, const float4& v) {
    const float vals[4] = {v.x, v.y, v.z, v.w};
    cuda::ptx::st_async(reinterpret_cast<float*>(map(slot, r)), vals, map(bar, r));
  }
  __device__ static void init(std::uint64_t* bar) { cuda::ptx::mbarrier_init(bar, 1); }
  __device__ static void publish_init() { cuda::ptx::fence_mbarrier_init(cuda::ptx::sem_release, cuda::ptx::scope_cluster); }
  __device__ static void expect(std::uint64_t* bar, unsigned bytes) {
    (void)cuda::ptx::mbarrier_arrive_expect_tx(cuda::ptx::sem_release, cuda::ptx::scope_cta, cuda::ptx::space_shared, bar, bytes);
  }
  /// Acquire at CTA scope: the partials land in this block's own shared memory, which no L1
  /// caches, so a cluster-scope acquire's L1 invalidation (a `CCTL.IVALL` after every step's
  /// wait, seen in the SASS) buys nothing; the transaction barriers of TMA multicast are waited on
  /// the same way.
  __device__ static void wait(std::uint64_t* bar, unsigned parity) {
    while (!cuda::ptx::mbarrier_try_wait_parity(cuda::ptx::sem_acquire, cuda::ptx::scope_cta, bar, parity)) {
    }
  }
#else
  __device__ unsigned rank() const { return 0; }
  __device__ unsigned size() const { return 1; }
  __device__ void sync() { __syncthreads(); }
  template <class T>
  __device__ T* map(T* p, unsigned) {
    return p;
  }
  __device__ void push(float4* slot, std::uint64_t*, unsigned, const float4& v) { *slot = v; }
  __device__ static void init(std::uint64_t*) {}
  __device__ static void publish_init() {}
  __device__ static void expect(std::uint64_t*, unsigned) {}
  __device__ static void wait(std::uint64_t*, unsigned) { __syncwarp(); }  // warp 0 alone waits; one block: its own push
#endif
};

}  // namespace
}  // namespace gmapp::exec::detail
