// The whole planning cycle's rollouts in one launch per cluster size: for every agent, N_k steps of the force over
// the grid cells within its cutoff, the attractor, the point-mass integration and the four costs.
// One agent per thread-block cluster (sm_90) or per block: the blocks of a cluster share the agent's
// spheres and push their partial sums into each other's distributed shared memory, so a step needs
// no cluster barrier, no grid-wide synchronisation and no host round trip.
#include <cooperative_groups.h>
#include <cuda/ptx>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "common.cuh"
#include "tree_sum.cuh"
#include "cluster_plan.hpp"
#include "cuda_backend.hpp"
#include "gmapp/planner/agent.hpp"
#include "gmapp/planner/cost_terms.hpp"
#include "gmapp/heuristics/registry.hpp"

namespace gmapp::exec::detail {

namespace {

namespace cg = cooperative_groups;
constexpr int kListSlots = 4096;  // spheres a block can hold in its list (64 KB, + 64 KB of neighbour offsets)
constexpr int kMaxRanks = 16;     // blocks an agent at most (a cluster of 16: non-portable, sm_90)

/// A block's shared memory besides the lists, in the dynamic allocation after them: one copy for
/// the kernel (declared __shared__ in agent_rollout, each heuristic's instantiation would have its
/// own, seven copies of ~7-13 KB taken from the L1 carve-out).
template <int kThreads>
struct StepShared {
  GridTile<kThreads> tile;
  float4 thread_part[kThreads];        // (f_x, f_y, f_z, min clearance) of each thread's spheres this step
  planner::AgentState next;            // the state after this step, from warp 0
  float next_min_c;                    // this step's summed minimum clearance
  int next_bad;                        // this step's summed force was not finite
  /// Clusters: the blocks' partials of a step (slot r from rank r, by step parity), written by the
  /// other blocks with st.async, and the transaction barrier of each parity that counts their bytes.
  float4 inbox[2][kMaxRanks];
  std::uint64_t inbox_full[2];
};
template <int kThreads>
constexpr std::size_t dynamic_shared() {
  return 2 * kListSlots * sizeof(float4) + sizeof(StepShared<kThreads>);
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
  __device__ static void init(std::uint64_t* bar) {
    cuda::ptx::mbarrier_init(bar, 1);
  }
  __device__ static void publish_init() { cuda::ptx::fence_mbarrier_init(cuda::ptx::sem_release, cuda::ptx::scope_cluster); }
  __device__ static void expect(std::uint64_t* bar, unsigned bytes) {
    (void)cuda::ptx::mbarrier_arrive_expect_tx(cuda::ptx::sem_release, cuda::ptx::scope_cta, cuda::ptx::space_shared, bar, bytes);
  }
  /// Acquire at CTA scope: the partials land in this block's own shared memory, which no L1
  /// caches, so the cluster-scope acquire's L1 invalidation (`CCTL.IVALL` after every step's wait,
  /// in the SASS of ad8d561) bought nothing; the transaction barriers of TMA multicast are waited
  /// on the same way.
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

constexpr int kProfileSlots = 11;
/// Where agent a's profile slots begin, for n agents.
__host__ __device__ constexpr std::size_t kProfileAt(int n, int a) {
  return 8 + static_cast<std::size_t>(n) + static_cast<std::size_t>(kProfileSlots) * a;
}

struct RolloutArgs {
  DeviceWorldView w;
  const RolloutAgent* __restrict__ agents;
  /// The agents of this launch (one launch per cluster size): cluster c runs agent order[first + c].
  const int* __restrict__ order;
  int first;
  int steps;
  int n_agents;
  float dt;
  planner::CostParams cost;
  planner::CostWeights weights;
  float min_clearance;
  planner::AgentState start;
  Motorf goal;
  Motorf* poses;     ///< device memory: the samples the cost pass reads back
  float* clearance;  ///< device memory, likewise
  /// What run() returns, in pinned host memory the kernel writes over the bus (mapped): the
  /// samples and the costs need no copy back after the launch, which had cost one copy each (five
  /// with the error flag) between the kernel's end and the host's wake-up.
  Motorf* out_poses;
  Twist<float>* out_twists;
  float* out_clearance;
  planner::Costs* out_costs;
  int* out_bad;  ///< out_bad[a] = 1 where agent a's force was not finite (plain stores: no atomics over the bus)
  /// Null, or (GMAPP_CUDA_PROFILE=1) [0, 5): agent 0's per-phase cycle sums; 5, 6: agent 0's loop
  /// in cycles and in globaltimer ns; [8, 8 + agents): every agent's loop in cycles; then
  /// kProfileSlots a agent (kProfileAt): its five phase sums, list gathers, their cycles, the
  /// steps its leader's block walked the grid (the five phases as the leader thread saw them), the
  /// cycles before the loop (leader: barrier set-up, parameters) and after it (leader: the final
  /// cluster barrier and the first block's cost summation), and the sum over the steps of the list entries a thread visited
  /// (uniform in a block; the leader's).
  unsigned long long* profile;
  /// The rotor half of every step, computed ahead on the host (the rotation never sees an
  /// obstacle): agent class c, step k at c·steps + k (planner::point_mass_rotor_halves).
  const planner::PointMassHalfStep* __restrict__ halves;
  /// For tests (GMAPP_CUDA_WALK_RANKS): the cluster ranks (bit r) that walk the grid every step
  /// even where their list holds their share, as a block whose list overflowed does.
  unsigned walk_ranks;
  /// Profile kernels only (GMAPP_CUDA_ABLATE with GMAPP_CUDA_PROFILE=1): parts of the step left
  /// out to time what they cost; the rollouts are then wrong by design. kAblate* bits.
  unsigned ablate;
};
constexpr unsigned kAblateSpheres = 1;   ///< no sphere work (no list loop, no grid walk)
constexpr unsigned kAblateExchange = 2;  ///< no cluster exchange: each block integrates its own partial
constexpr unsigned kAblateStores = 4;    ///< no per-step sample stores
constexpr unsigned kAblateRebuilds = 8;  ///< the list gathered at the first step only
constexpr unsigned kAblateStep = 16;     ///< no integration: the state stays the start

// Every block of the agent's cluster integrates the agent's state itself from the same summed force
// (the arithmetic is deterministic, so all copies agree): no broadcast between blocks. A step's
// force: each thread's partial sum goes to shared memory; after a block barrier warp 0 alone goes
// on: it sums them into the block's partial; with a cluster its lane r pushes that into rank r's inbox (st.async into distributed shared
// memory, counted by a transaction barrier there), and it waits on its own block's barrier for the
// n partials, then sums them from its own shared memory. It integrates, and hands the new state to
// its block's other warps through shared memory behind a second block barrier. No cluster barrier
// a step: the measured one (arrive with release semantics, whose memory barrier waited for the
// leader's sample stores, then a remote read after the wait) was ~2k cycles of a ~7k-cycle step
// at 100k spheres (docs/benchmarks.md). While the partials land, warp 0 computes the attractor's
// force (it needs no obstacle) and loads the next step's rotor half. Inboxes and barriers are
// double-buffered by step parity: a block can be at most one step ahead of the slowest (its next
// push needs every block's partial of this step), so a push never lands in a phase still being
// waited on or in a slot still being read. Every block's warp 0 sums in the same order, so every
// block gets the same bits. The rotor halves come from the host: the in-kernel rotor (motor log,
// exp, atan2, sin, cos) was 2.5k cycles of the step's chain and, with the variants that measured
// no better (docs/benchmarks.md), pushed the 512-thread kernel past its 128 registers.
// One agent's rollout, for heuristic H: a function of its own (not inlined into the kernel), so
// that each heuristic's loop gets the registers it needs alone rather than the union of all
// seven (measured with `-Xptxas -v`: 436 bytes of spill stores in the 512-thread cluster kernel
// with all heuristics inlined, 0–60 bytes with one).
using planner::CostAccumulator;

/// One lane's sums merged with those of lane ^ o (every lane ends with the same bits).
__device__ __forceinline__ void merge_lanes(CostAccumulator& a, int o) {
  CostAccumulator b;
  b.goal = __shfl_xor_sync(0xffffffffu, a.goal, o);
  b.obs = __shfl_xor_sync(0xffffffffu, a.obs, o);
  b.len = __shfl_xor_sync(0xffffffffu, a.len, o);
  b.jerk = __shfl_xor_sync(0xffffffffu, a.jerk, o);
  b.worst = __shfl_xor_sync(0xffffffffu, a.worst, o);
  a.merge(b);
}

/// The four costs of one agent's rollout from the samples its writer stored, by all threads of one
/// block: a sample a thread (CostAccumulator::add_sample, the one definition), then the sums merged
/// over the warps and the block. Summed by one thread after the loop, 200 samples had taken ~2.2·10⁵
/// cycles (the profile on the card, 2026-12-12: ~111 µs of a 0.9 ms cycle); this takes a few
/// thousand. scratch: kThreads / 32 accumulators of shared memory no other block reads any more.
template <int kThreads>
__device__ __noinline__ void rollout_costs(const RolloutArgs& P, int agent, CostAccumulator* scratch) {
  constexpr int kWarps = kThreads / 32;
  const int steps = P.steps;
  const std::size_t at = static_cast<std::size_t>(agent) * steps;
  const Motorf* poses = P.poses + at;
  const float* clearance = P.clearance + at;
  const Vec3<float> g = P.goal.translation;
  __syncthreads();  // with one block an agent: the writer's samples, visible to the block
  CostAccumulator acc;
  for (int k = static_cast<int>(threadIdx.x); k < steps; k += kThreads) {
    const Vec3<float> p = poses[k].translation;
    const Vec3<float> b1 = k >= 1 ? poses[k - 1].translation : p, b2 = k >= 2 ? poses[k - 2].translation : p,
                      b3 = k >= 3 ? poses[k - 3].translation : p;
    acc.add_sample(static_cast<std::size_t>(k), p, b1, b2, b3, clearance[k], g, P.cost);
  }
  for (int o = 16; o > 0; o >>= 1) merge_lanes(acc, o);
  const int lane = static_cast<int>(threadIdx.x & 31u), warp = static_cast<int>(threadIdx.x >> 5);
  if (lane == 0) scratch[warp] = acc;
  __syncthreads();
  if (warp == 0) {
    CostAccumulator b;
    if (lane < kWarps) b = scratch[lane];
    for (int o = 16; o > 0; o >>= 1) merge_lanes(b, o);
    if (lane == 0) {
      b.n = static_cast<std::size_t>(steps);
      if (steps > 0) b.p1 = Vec3<double>::cast(poses[0].translation - g);
      P.out_costs[agent] = b.finish(P.cost, P.weights, P.min_clearance);
    }
  }
}

template <class H, int kThreads, bool kCluster, bool kProfile>
__device__ __noinline__ void agent_rollout(const RolloutArgs& P) {
  constexpr int kWarps = kThreads / 32;
  constexpr int kCapIters = kListSlots / kThreads;
  constexpr int kListUnroll = kThreads == 512 ? 1 : 2;
  // The agent's neighbourhood, gathered into shared memory (a Verlet list with a skin): rebuilt
  // when the agent has moved more than the skin since the last gather, so every step visits a
  // superset of the spheres within its cutoff from shared memory instead of walking the grid.
  // Beside each sphere, its neighbour offset or its sphere term (list_extra).
  extern __shared__ float4 dyn[];
  float4* list = dyn;
  float4* extra_list = dyn + kListSlots;
  StepShared<kThreads>& sh = *reinterpret_cast<StepShared<kThreads>*>(dyn + 2 * kListSlots);
  GridTile<kThreads>& tile = sh.tile;
  Cluster cluster;
  const unsigned rank = kCluster ? cluster.rank() : 0u, n_ranks = kCluster ? cluster.size() : 1u;
  const int agent = P.order[P.first + static_cast<int>(blockIdx.x / n_ranks)];
  const RolloutAgent& ag = P.agents[agent];
  const int lane = static_cast<int>(threadIdx.x & 31u), warp = static_cast<int>(threadIdx.x >> 5);
  const bool leader = rank == 0 && threadIdx.x == 0;
  [[maybe_unused]] const long long entry_c = kProfile ? clock64() : 0;
  // The thread that stores the samples and sums the costs: not in warp 0, whose lane 0 announces
  // the step's partials to the block's transaction barrier (a release: it would wait for the
  // stores).
  const bool writer = rank == 0 && threadIdx.x == kThreads - 32;
  const planner::PointMassHalfStep* halves = P.halves + static_cast<std::size_t>(ag.angular_class) * P.steps;
  std::uint64_t* const inbox_full = sh.inbox_full;
  if constexpr (kCluster) {
    if (threadIdx.x == 0) {
      Cluster::init(&inbox_full[0]);
      Cluster::init(&inbox_full[1]);
      Cluster::publish_init();
    }
    cluster.sync();  // every block's barriers are set up before any block pushes to them
  }
  planner::AgentState s = P.start;
  {
    // What the loop reads of the parameters and of the agent, in registers: P refers to the
    // kernel's parameters (this function is out of line) and ag to global memory, so each P.x or
    // ag.x left in the loop is a load on the step's chain (ncu on the card, 2026-12-12: a generic
    // load of P.skin at the top of every step, the inertia's in the translation step).
    const float skin = ag.skin, dt = P.dt;  // the agent's Verlet-list skin, m (0 = walk the grid every step)
    // How far ahead of the agent its list is gathered, m (read at the rebuilds instead, through
    // `ag`, it cost 8 more bytes of spill at 384 threads: `-Xptxas -v`, 2026-12-13).
    const float ahead = ag.lead * skin;
    const int steps = P.steps;
    const unsigned walk_ranks = P.walk_ranks;
    const Motorf goal = P.goal;
    const planner::AttractorGains gains = ag.gains;
    const planner::Inertia inertia = ag.inertia;
    const std::size_t at = static_cast<std::size_t>(agent) * steps;
    Motorf* const poses = P.poses + at;
    float* const clearance = P.clearance + at;
    Motorf* const out_poses = P.out_poses + at;
    Twist<float>* const out_twists = P.out_twists + at;
    float* const out_clearance = P.out_clearance + at;
    planner::PointMassHalfStep half_next{};  // the rotor half of the step after this one
    if (steps > 1) half_next = halves[0];
    PreparedQuery q = ag.query;
    q.gx = goal.translation.x;
    q.gy = goal.translation.y;
    q.gz = goal.translation.z;
    const float radius = q.reach + q.r_a + P.w.max_radius;
    const float far = kListFar;  // a value: Vec3 takes references, which device code cannot bind to a host constant
    Vec3<float> built(far, far, far);
    // The rebuild test squared (no square root on the step's chain), with a margin that keeps it
    // conservative: a rounded square at most skin2 means a distance below the skin.
    const float skin2 = skin * skin * (1.0f - 1e-5f);
    int iters = -1;  // entries a thread has in the list; -1: walk the grid this step
    [[maybe_unused]] long long c0 = 0, c1 = 0, c2 = 0, c3 = 0, c4 = 0;
    [[maybe_unused]] unsigned long long acc_p[5] = {0, 0, 0, 0, 0}, loop_t0 = 0;
    [[maybe_unused]] long long loop_c0 = 0;
    [[maybe_unused]] unsigned long long gathers = 0, gather_cycles = 0, walks = 0, trips = 0;
    if constexpr (kProfile) {
      if (leader) {
        loop_c0 = clock64();
        loop_t0 = cuda::ptx::get_sreg_globaltimer();  // ns
      }
    }
    const unsigned ablate = kProfile ? P.ablate : 0u;  // 0 in every kernel but the profile's
    for (int k = 0; k < steps; ++k) {
      if constexpr (kProfile) c0 = clock64();
      set_motion(q, s.pose, s.twist);
      const AgentView<float> a = agent_view<float>(q);
      ThreadSum t;
      const Vec3<float> moved = a.p - built;
      if (skin > 0.0f && !(dot(moved, moved) <= skin2) && !((ablate & kAblateRebuilds) && k > 0)) {  // alike in every thread
        [[maybe_unused]] long long g0 = 0;
        if constexpr (kProfile) g0 = clock64();
        // The agent view goes by value (captured into the closure here, on rebuild steps only): by
        // reference its address would be taken and it would live in local memory on every step.
        // Around a centre ahead of the agent along its velocity (RolloutAgent::lead; with no lead
        // a.p + 0 = a.p, the same bits); a non-finite velocity falls back to the agent itself.
        Vec3<float> centre = a.p + a.v_hat * ahead;
        if (!(isfinite(centre.x) && isfinite(centre.y) && isfinite(centre.z))) centre = a.p;
        iters = grid_gather<kThreads>(centre, radius + skin, P.w, tile, rank, n_ranks, list, kListExtra<H> ? extra_list : nullptr,
                                      kCapIters, [a, &P](std::uint32_t i, const float4& c) { return list_extra<H>(a, P.w, i, c); });
        built = centre;
        if constexpr (kProfile) {
          ++gathers;
          gather_cycles += static_cast<unsigned long long>(clock64() - g0);
        }
      }
      if constexpr (kProfile) {
        walks += !(iters >= 0 && !((walk_ranks >> rank) & 1u));
        trips += iters > 0 ? static_cast<unsigned long long>(iters) : 0ull;
      }
      if (ablate & kAblateSpheres) {
      } else if (iters >= 0 && !((walk_ranks >> rank) & 1u)) {
        // Two spheres a trip at 256 and 384 threads (their chains overlap; the sums still run in
        // list order, so the bits are the same): those kernels have the registers (up to 255 and
        // 168 a thread; `-Xptxas -v`: no spill), the 512-thread ones do not (128, and unrolled
        // their spill stores grew, e.g. obstacle 28 → 44 bytes).
#pragma unroll(kListUnroll)
        for (int j = 0; j < iters; ++j) {
          const float4 c = list[j * kThreads + threadIdx.x];
          const float4 d = kListExtra<H> ? extra_list[j * kThreads + threadIdx.x] : make_float4(0.0f, 0.0f, 0.0f, 0.0f);
          visit_listed_sphere<H>(a, q.reach, c, d, t);
        }
      } else if (skin > 0.0f) {
        // This block's list overflowed (another's may not have): the walk over the box the lists
        // were gathered in, so that the blocks' shares still partition it (grid_walk).
        grid_walk<H, kThreads>(a, q.reach, built, radius + skin, P.w, tile, rank, n_ranks, t);
      } else {
        grid_walk<H, kThreads>(a, q.reach, a.p, radius, P.w, tile, rank, n_ranks, t);
      }
      if constexpr (kProfile) c1 = clock64();
      // The block's sum: every thread's share to shared memory, then warp 0 alone (lane l the
      // threads l, l + 32, ...: conflict-free, in a fixed order) and its shuffles; the other warps
      // run no shuffle. Read before the second barrier, written after it: one buffer.
      sh.thread_part[threadIdx.x] = make_float4(t.f.x, t.f.y, t.f.z, t.min_c);
      __syncthreads();
      // Warp 0 alone from here to the next state, which it hands to the other warps through shared
      // memory after a second block barrier: had every warp summed the partials and integrated (the
      // same bits in each), the twelve copies of the butterfly's double shuffles and of the
      // translation step would have shared the SM's issue slots and shuffle unit with the one copy
      // the step waits for (profile, 2026-12-13: sum ~800 and step ~520 cycles a step at 16 blocks).
      if (warp == 0) {
        // Lane l's threads l, l + 32, ... summed by a pairwise tree (4 levels at 12 warps, not 11
        // dependent adds), in a fixed order.
        float4 u[kWarps];
#pragma unroll
        for (int w = 0; w < kWarps; ++w) u[w] = sh.thread_part[w * 32 + lane];
        float4 b = tree_sum(u);
        b = make_float4(warp_sum(b.x), warp_sum(b.y), warp_sum(b.z), warp_min(b.w));
        if constexpr (kCluster) {  // the block's partial, pushed by lane r to rank r's inbox (slot `rank`)
          if (!(ablate & kAblateExchange)) {
            if (static_cast<unsigned>(lane) < n_ranks) cluster.push(&sh.inbox[k & 1][rank], &inbox_full[k & 1], static_cast<unsigned>(lane), b);
            if (lane == 0) Cluster::expect(&inbox_full[k & 1], n_ranks * static_cast<unsigned>(sizeof(float4)));
          }
        }
        if constexpr (kProfile) c2 = clock64();
        // What needs no obstacle, while the other blocks' partials land.
        Vec3<float> fa = planner::attractor_force(gains, s, goal);
        // Computed here, before the wait: unpinned, the compiler sank it past the wait loop, onto
        // the chain (the SASS of ad8d561, 2026-12-13).
        asm volatile("" : "+f"(fa.x), "+f"(fa.y), "+f"(fa.z));
        const planner::PointMassHalfStep half = half_next;  // loaded a step ahead: its latency is off the chain
        if (k + 2 < steps) half_next = halves[k + 1];
        if constexpr (kCluster) {
          if (!(ablate & kAblateExchange))
            Cluster::wait(&inbox_full[k & 1], static_cast<unsigned>(k >> 1) & 1u);  // the (k/2)-th phase of this parity's barrier
        }
        if constexpr (kProfile) c3 = clock64();
        // With a cluster, the n block partials from this block's inbox, every lane of warp 0 all of
        // them (broadcast reads), summed by a fixed pairwise tree in registers: every block gets the
        // same bits. Levels at or above n add zeros (slots r >= n are zero). A butterfly of shuffles
        // over lanes holding one partial each had put log2(n) shuffle round trips on the step's chain.
        // With one block an agent, its partial.
        float4 sum = b;
        if constexpr (kCluster) {
          float4 v[kMaxRanks];
#pragma unroll
          for (int r = 0; r < kMaxRanks; ++r) {
            const bool in = static_cast<unsigned>(r) < n_ranks && !((ablate & kAblateExchange) && r > 0);
            v[r] = in ? ((ablate & kAblateExchange) ? b : sh.inbox[k & 1][r]) : make_float4(0.0f, 0.0f, 0.0f, kInf);
          }
          sum = tree_sum(v, n_ranks);
        }
        const float min_c = sum.w;
        Vec3<float> f(sum.x, sum.y, sum.z);
        if (!clip_cannot_scale(f.x, f.y, f.z, q.f_max)) {  // near or past f_max: the double clip, as every backend does
          double fx = sum.x, fy = sum.y, fz = sum.z;
          clip_force(fx, fy, fz, q.f_max);
          f = Vec3<float>(static_cast<float>(fx), static_cast<float>(fy), static_cast<float>(fz));
        }
        if constexpr (kProfile) c4 = clock64();
        if (k + 1 < steps && !(ablate & kAblateStep)) s = planner::translate_point_mass(inertia, s, half, fa, f, dt);
        if (lane == 0) {
          sh.next = s;
          sh.next_min_c = min_c;
          sh.next_bad = !isfinite(f.x) || !isfinite(f.y) || !isfinite(f.z);
        }
      }
      __syncthreads();  // the next state, from warp 0
      // The writer (not in warp 0) still holds this step's state.
      if (writer && !(ablate & kAblateStores)) {
        if (sh.next_bad) P.out_bad[agent] = 1;
        const float c = sh.next_min_c;
        poses[k] = s.pose;
        clearance[k] = c;
        out_poses[k] = s.pose;
        out_twists[k] = s.twist;
        out_clearance[k] = c;
      }
      if (warp != 0) s = sh.next;
      if constexpr (kProfile) {
        const long long c5 = clock64();
        acc_p[0] += c1 - c0;  // state -> query, list or grid walk
        acc_p[1] += c2 - c1;  // warp (and block) reduction
        acc_p[2] += c3 - c2;  // attractor and rotor half load, inside the step's barrier
        acc_p[3] += c4 - c3;  // summing the partials, clip
        acc_p[4] += c5 - c4;  // translation step, the hand-over barrier (and the writer's sample stores, in another warp)
      }
    }
    if constexpr (kProfile) {
      if (leader) {
        P.profile[8 + agent] = static_cast<unsigned long long>(clock64() - loop_c0);
        unsigned long long* slots = P.profile + kProfileAt(P.n_agents, agent);
        for (int i = 0; i < 5; ++i) slots[i] = acc_p[i];
        slots[5] = gathers;
        slots[6] = gather_cycles;
        slots[7] = walks;
        slots[8] = static_cast<unsigned long long>(loop_c0 - entry_c);
        slots[10] = trips;
        if (agent == 0) {
          for (int i = 0; i < 5; ++i) P.profile[i] = acc_p[i];
          P.profile[5] = P.profile[8];
          P.profile[6] = cuda::ptx::get_sreg_globaltimer() - loop_t0;
        }
      }
    }
  }
  [[maybe_unused]] const long long tail_c = kProfile ? clock64() : 0;
  // No block may exit while another can still read its shared memory; the barrier also makes the
  // writer's samples visible to the cluster (release and acquire at cluster scope).
  if constexpr (kCluster) cluster.sync();
  if (rank == 0) rollout_costs<kThreads>(P, agent, reinterpret_cast<CostAccumulator*>(dyn));
  if constexpr (kProfile) {
    if (leader) P.profile[kProfileAt(P.n_agents, agent) + 9] = static_cast<unsigned long long>(clock64() - tail_c);
  }
}

template <int kThreads, bool kCluster, bool kProfile>
__global__ void __launch_bounds__(kThreads, 1) rollout_kernel(const __grid_constant__ RolloutArgs P) {
  const unsigned n_ranks = kCluster ? Cluster{}.size() : 1u;
  with_heuristic(P.agents[P.order[P.first + static_cast<int>(blockIdx.x / n_ranks)]].query.heuristic,
                 [&](auto h) { agent_rollout<decltype(h), kThreads, kCluster, kProfile>(P); });
}

template <int kThreads, bool kCluster, bool kProfile>
void prepare_kernel(bool clusters) {
  GMAPP_CUDA(cudaFuncSetAttribute(rollout_kernel<kThreads, kCluster, kProfile>, cudaFuncAttributeMaxDynamicSharedMemorySize,
                                  int(dynamic_shared<kThreads>())));
  // Clusters of 16 blocks (more than the portable 8) for the agents with the most spheres.
  if (kCluster && clusters)
    GMAPP_CUDA(cudaFuncSetAttribute(rollout_kernel<kThreads, kCluster, kProfile>, cudaFuncAttributeNonPortableClusterSizeAllowed, 1));
}
template <int kThreads>
void prepare_kernels(bool clusters) {
  prepare_kernel<kThreads, false, false>(clusters);
  prepare_kernel<kThreads, true, false>(clusters);
  prepare_kernel<kThreads, false, true>(clusters);
  prepare_kernel<kThreads, true, true>(clusters);
}
/// How many clusters of `blocks` blocks of the default (non-profile) kernel can run at once.
template <int kThreads>
int max_active_clusters(int blocks) {
  cudaLaunchConfig_t cfg = {};
  cfg.gridDim = dim3(static_cast<unsigned>(blocks));
  cfg.blockDim = dim3(kThreads);
  cfg.dynamicSmemBytes = dynamic_shared<kThreads>();
  cudaLaunchAttribute attr[1];
  attr[0].id = cudaLaunchAttributeClusterDimension;
  attr[0].val.clusterDim.x = static_cast<unsigned>(blocks);
  attr[0].val.clusterDim.y = 1;
  attr[0].val.clusterDim.z = 1;
  cfg.attrs = attr;
  cfg.numAttrs = 1;
  int n = 0;
  if (cudaOccupancyMaxActiveClusters(&n, rollout_kernel<kThreads, true, false>, &cfg) != cudaSuccess) {
    (void)cudaGetLastError();
    return 0;
  }
  return n;
}
template <int kThreads>
void launch(const cudaLaunchConfig_t& cfg, bool clustered, bool profile, const RolloutArgs& a) {
  if (profile)
    GMAPP_CUDA(cudaLaunchKernelEx(&cfg, clustered ? rollout_kernel<kThreads, true, true> : rollout_kernel<kThreads, false, true>, a));
  else
    GMAPP_CUDA(cudaLaunchKernelEx(&cfg, clustered ? rollout_kernel<kThreads, true, false> : rollout_kernel<kThreads, false, false>, a));
}

/// Host time of consecutive phases (GMAPP_CUDA_HOST_TIMES): lap(sum) adds the time since the
/// last lap, in µs; nothing when off.
struct HostClock {
  explicit HostClock(bool on) : on(on) {
    if (on) t = std::chrono::steady_clock::now();
  }
  void lap(double& sum) {
    if (!on) return;
    const auto now = std::chrono::steady_clock::now();
    sum += std::chrono::duration<double, std::micro>(now - t).count();
    t = now;
  }
  bool on;
  std::chrono::steady_clock::time_point t;
};

/// A caller's host array that the kernels write into directly (mapped over the bus): registered
/// (cudaHostRegisterMapped) at its first use, unregistered when another array takes its place or
/// the rollouts go. bind returns its device address, or null where it cannot be registered (the
/// driver refuses, e.g. memory pinned already): then the kernels write this object's pinned
/// outputs and run() copies. A refused array is not tried again until another takes its place.
struct HostTarget {
  void* bind(void* p, std::size_t n) {
    if (p == host && n == bytes) return dev;
    release();
    host = p;
    bytes = n;
    if (p == nullptr || n == 0) return nullptr;
    if (cudaHostRegister(p, n, cudaHostRegisterMapped) != cudaSuccess) {
      (void)cudaGetLastError();  // not sticky: clear it, the copies take over
      return nullptr;
    }
    registered = true;
    if (cudaHostGetDevicePointer(&dev, p, 0) != cudaSuccess) {
      (void)cudaGetLastError();
      dev = nullptr;
    }
    return dev;
  }
  void release() {
    if (registered && cudaHostUnregister(host) != cudaSuccess) (void)cudaGetLastError();  // not left for a later check
    registered = false;
    host = dev = nullptr;
    bytes = 0;
  }
  void* host = nullptr;
  void* dev = nullptr;
  std::size_t bytes = 0;
  bool registered = false;
};

/// The bit mask in environment variable `name` (decimal, 0x hex or 0 octal), 0 where unset; an
/// error naming the variable and `what` it must be for anything else or above `max`.
unsigned env_mask(const char* name, unsigned max, const char* what) {
  const char* e = std::getenv(name);
  if (!e) return 0;
  char* end = nullptr;
  const unsigned long m = std::strtoul(e, &end, 0);
  if (end == e || *end != '\0' || m > max) throw Error(std::string(name) + " must be " + what);
  return static_cast<unsigned>(m);
}

class Rollouts final : public CudaRollouts {
 public:
  Rollouts(void* stream, int blocks) : forced_(blocks) {
    if (!valid_blocks(blocks) && blocks != 0) throw Error("CUDA rollouts: blocks per agent must be 0 (automatic), 1, 2, 4, 8 or 16");
    if (stream) {
      stream_ = static_cast<cudaStream_t>(stream);
    } else {
      GMAPP_CUDA(cudaStreamCreateWithFlags(&own_, cudaStreamNonBlocking));
      stream_ = own_;
    }
    int dev = 0;
    GMAPP_CUDA(cudaGetDevice(&dev));
    GMAPP_CUDA(cudaDeviceGetAttribute(&cc_major_, cudaDevAttrComputeCapabilityMajor, dev));
    GMAPP_CUDA(cudaDeviceGetAttribute(&sms_, cudaDevAttrMultiProcessorCount, dev));
    if (const char* e = std::getenv("GMAPP_CUDA_PROFILE")) profile_ = std::atoi(e) != 0;
    // For benchmarks: GMAPP_CUDA_HOST_TIMES=1 prints, when the object goes, the mean host time of
    // run()'s phases.
    if (const char* e = std::getenv("GMAPP_CUDA_HOST_TIMES")) host_times_.on = std::atoi(e) != 0;
    // For tests: GMAPP_CUDA_NO_REGISTER=1 never registers the caller's arrays, so the kernels write
    // this object's pinned outputs and run() copies them: the path taken where the driver refuses.
    if (const char* e = std::getenv("GMAPP_CUDA_NO_REGISTER")) no_register_ = std::atoi(e) != 0;
    // Variables of removed variants: refused, so that a script setting them does not label the
    // default kernel's numbers with them.
    for (const char* gone : {"GMAPP_CUDA_EXCHANGE", "GMAPP_CUDA_ANGULAR", "GMAPP_CUDA_FMA"})
      if (std::getenv(gone))
        throw Error(std::string(gone) + " is no longer read (that variant was removed; docs/benchmarks.md); unset it");
    // For tuning: GMAPP_CUDA_SKIN=metres (0 = walk the grid every step).
    if (const char* e = std::getenv("GMAPP_CUDA_SKIN")) {
      skin_ = static_cast<float>(std::atof(e));
      if (!(skin_ >= 0.0f && skin_ <= 1.0f)) throw Error("GMAPP_CUDA_SKIN must be in [0, 1] m");
      skin_fixed_ = true;
    }
    // For tuning and tests: GMAPP_CUDA_LEAD=skins (every agent's list gathered that far ahead; fixes it for tune).
    if (const char* e = std::getenv("GMAPP_CUDA_LEAD")) {
      lead_ = static_cast<float>(std::atof(e));
      if (!(lead_ >= 0.0f && lead_ <= 1.0f)) throw Error("GMAPP_CUDA_LEAD must be in [0, 1] skins");
      lead_fixed_ = true;
    }
    // For tests: GMAPP_CUDA_WALK_RANKS=mask of cluster ranks that walk the grid beside the others' lists.
    walk_ranks_ = env_mask("GMAPP_CUDA_WALK_RANKS", 0xffffu, "a mask of ranks 0-15 (0 to 0xffff)");
    // For profiling: GMAPP_CUDA_ABLATE=mask of parts of the step to leave out (kAblate*), in the
    // profile kernels only: the rollouts are then wrong, the timings say what the parts cost.
    ablate_ = env_mask("GMAPP_CUDA_ABLATE", 31u, "a mask of 1, 2, 4, 8, 16 (0 to 31)");
    if (ablate_ != 0 && !profile_) throw Error("GMAPP_CUDA_ABLATE needs GMAPP_CUDA_PROFILE=1 (it changes the results)");
    prepare_kernels<256>(cc_major_ >= 9);
    prepare_kernels<384>(cc_major_ >= 9);
    prepare_kernels<512>(cc_major_ >= 9);
    // For tuning and benchmarks: GMAPP_CUDA_THREADS=256|384|512 threads per block (one block an
    // SM: 255, 168 and 128 registers a thread).
    if (const char* e = std::getenv("GMAPP_CUDA_THREADS")) {
      threads_ = std::atoi(e);
      if (threads_ != 256 && threads_ != 384 && threads_ != 512) throw Error("GMAPP_CUDA_THREADS must be 256, 384 or 512");
    }
  }
  ~Rollouts() override {
    if (host_times_.cycles > 0) {
      const double n = double(host_times_.cycles);
      std::fprintf(stderr,
                   "rollout host phases (GMAPP_CUDA_HOST_TIMES, mean of %llu cycles, us): prepare %.2f (rotor halves %.2f, "
                   "computed in %llu cycles), launches %.2f, wait %.2f, copies %.2f; in place %d of 3 arrays\n",
                   static_cast<unsigned long long>(host_times_.cycles), host_times_.prepare / n, host_times_.halves / n,
                   static_cast<unsigned long long>(host_times_.halves_computed), host_times_.launch / n, host_times_.wait / n,
                   host_times_.copy / n, host_times_.in_place);
    }
    cudaStreamSynchronize(stream_);
    for (cudaStream_t st : side_) cudaStreamSynchronize(st);
    for (HostTarget& t : targets_) t.release();  // nothing of this object's writes into them any more
    for (cudaEvent_t e : ev_)
      if (e) cudaEventDestroy(e);
    for (cudaStream_t st : side_) cudaStreamDestroy(st);
    for (cudaEvent_t e : join_) cudaEventDestroy(e);
    if (fork_) cudaEventDestroy(fork_);
    if (own_) cudaStreamDestroy(own_);
  }
  void set_world(const world::SnapshotPtr& snapshot) override { world_.set(snapshot, stream_); }
  void set_world(const world::DeviceSnapshotPtr& snapshot) override { world_.set(snapshot, stream_); }
  void set_agents(const std::vector<RolloutAgent>& agents, const RolloutSpec& spec) override {
    if (agents.empty() || spec.steps < 1) throw Error("CUDA rollouts: no agents or no steps");
    bool fixed = false;
    std::vector<int> plan = plan_blocks(agents, fixed);  // before any state changes: it may throw
    blocks_fixed_ = fixed;
    n_ = static_cast<int>(agents.size());
    spec_ = spec;
    halves_key_valid_ = false;  // computed again for these agents (and their buffers may move)
    out_ = {};                  // taken again below, once the outputs are sized (a failed reserve leaves none)
    // Classes of agents with bitwise equal gains and inertia: one rotor trajectory each.
    std::vector<RolloutAgent> with_class = agents;
    classes_.clear();
    for (RolloutAgent& a : with_class) {
      std::size_t c = 0;
      while (c < classes_.size() && !(std::memcmp(&classes_[c].gains, &a.gains, sizeof a.gains) == 0 &&
                                      std::memcmp(&classes_[c].inertia, &a.inertia, sizeof a.inertia) == 0))
        ++c;
      if (c == classes_.size()) classes_.push_back(a);
      a.angular_class = static_cast<int>(c);
      a.skin = skin_;
      a.lead = lead_;
    }
    agents_h_ = with_class;
    const std::size_t halves = classes_.size() * static_cast<std::size_t>(spec.steps);
    halves_h_.reserve(halves);
    halves_d_.reserve(halves);
    agents_d_.reserve(agents.size());
    // On the rollouts' stream, which the launches follow (a plain cudaMemcpy goes on the legacy
    // stream, which a non-blocking stream does not wait for; a pageable source is staged at once).
    GMAPP_CUDA(cudaMemcpyAsync(agents_d_.p, with_class.data(), agents.size() * sizeof(RolloutAgent), cudaMemcpyHostToDevice, stream_));
    const std::size_t samples = agents.size() * static_cast<std::size_t>(spec.steps);
    poses_d_.reserve(samples);
    clear_d_.reserve(samples);
    poses_h_.reserve(samples);
    twists_h_.reserve(samples);
    clear_h_.reserve(samples);
    costs_h_.reserve(agents.size());
    bad_h_.reserve(agents.size());
    // The device's addresses of the pinned outputs, once (a driver call each).
    out_.poses = mapped(poses_h_.p);
    out_.twists = mapped(twists_h_.p);
    out_.clearance = mapped(clear_h_.p);
    out_.costs = mapped(costs_h_.p);
    out_.bad = mapped(bad_h_.p);
    if (profile_) profile_d_.reserve(kProfileAt(n_, n_));
    commit_plan(std::move(plan));
  }
  const std::vector<int>& blocks_per_agent() const override { return plan_; }

  void run(const planner::AgentState& start, const Motorf& goal, Motorf* poses, Twist<float>* twists, float* clearance,
           planner::Costs* costs) override {
    HostClock clock(host_times_.on);
    RolloutArgs a = prepare(start, goal);
    const std::size_t samples = static_cast<std::size_t>(n_) * spec_.steps;
    // The caller's arrays, where they can be registered: the kernels write the samples into them
    // and nothing is copied after the launch (else into this object's pinned outputs).
    auto direct = [&](int i, auto* p) { return no_register_ ? nullptr : static_cast<decltype(p)>(targets_[i].bind(p, samples * sizeof *p)); };
    Motorf* const direct_poses = direct(0, poses);
    Twist<float>* const direct_twists = direct(1, twists);
    float* const direct_clearance = direct(2, clearance);
    host_times_.in_place = (direct_poses != nullptr) + (direct_twists != nullptr) + (direct_clearance != nullptr);
    if (direct_poses) a.out_poses = direct_poses;
    if (direct_twists) a.out_twists = direct_twists;
    if (direct_clearance) a.out_clearance = direct_clearance;
    clock.lap(host_times_.prepare);
    a.profile = profile_ ? profile_d_.p : nullptr;
    if (profile_) {
      make_events();
      GMAPP_CUDA(cudaEventRecord(ev_[0], stream_));
    }
    try {
      launch_all(a);
      if (profile_) GMAPP_CUDA(cudaEventRecord(ev_[1], stream_));
    } catch (...) {
      wait_all();  // nothing launched may still write into the caller's arrays after the throw
      throw;
    }
    clock.lap(host_times_.launch);
    GMAPP_CUDA(cudaStreamSynchronize(stream_));  // the kernels' writes to the pinned outputs are visible from here
    clock.lap(host_times_.wait);
    float kernel_ms = 0.0f;
    if (profile_) {
      GMAPP_CUDA(cudaEventElapsedTime(&kernel_ms, ev_[0], ev_[1]));
      print_profile(kernel_ms);
    }
    const int bad = static_cast<int>(std::find(bad_h_.p, bad_h_.p + n_, 1) - bad_h_.p);
    if (bad < n_)
      throw Error("CUDA rollouts: agent " + std::to_string(bad) +
                  ": the repulsive force overflowed float (agent within eps of many spheres with a large k_f?); set f_max to clip it");
    if (!direct_poses) std::copy(poses_h_.p, poses_h_.p + samples, poses);
    if (!direct_twists) std::copy(twists_h_.p, twists_h_.p + samples, twists);
    if (!direct_clearance) std::copy(clear_h_.p, clear_h_.p + samples, clearance);
    std::copy(costs_h_.p, costs_h_.p + n_, costs);
    clock.lap(host_times_.copy);
    host_times_.cycles += host_times_.on ? 1 : 0;
  }

  std::string tune(const planner::AgentState& start, const Motorf& goal) override {
    TuneOptions opt;
    opt.blocks = !blocks_fixed_ && cc_major_ >= 9;
    opt.skin = !skin_fixed_;
    opt.lead = !lead_fixed_ && !skin_fixed_;  // a lead is a fraction of the skin: with the skin fixed, the lead is left too
    RolloutConfig first;
    first.blocks = plan_;
    for (const RolloutAgent& ag : agents_h_) {
      first.skin.push_back(ag.skin);
      first.lead.push_back(ag.lead);
    }
    if (!opt.blocks && !opt.skin)  // (opt.lead needs opt.skin)
      return std::string("tuning: nothing to tune (") +
             (cc_major_ >= 9 ? "blocks fixed by the variables or the constructor" : "one block an agent before sm_90") +
             ", skin fixed by GMAPP_CUDA_SKIN, and so the lead)";
    const auto t0 = std::chrono::steady_clock::now();
    RolloutArgs a = prepare(start, goal);
    profile_d_.reserve(kProfileAt(n_, n_));
    std::vector<unsigned long long> prof(8 + static_cast<std::size_t>(n_));
    make_events();
    // A configuration's time: the fastest of three launches (events on the rollouts' stream, the
    // side streams joined back); its agents' loops: one launch of the profile kernel.
    auto measure = [&](const RolloutConfig& c) {
      apply(c);
      RolloutTiming t;
      t.time = 1e30;
      for (int rep = 0; rep < 3; ++rep) {
        a.profile = profile_ ? profile_d_.p : nullptr;  // GMAPP_CUDA_PROFILE=1: every launch is the profile kernel
        GMAPP_CUDA(cudaEventRecord(ev_[0], stream_));
        launch_all(a);
        GMAPP_CUDA(cudaEventRecord(ev_[1], stream_));
        GMAPP_CUDA(cudaEventSynchronize(ev_[1]));
        float ms = 0.0f;
        GMAPP_CUDA(cudaEventElapsedTime(&ms, ev_[0], ev_[1]));
        t.time = std::min(t.time, double(ms));
      }
      a.profile = profile_d_.p;
      launch_all(a, true);
      GMAPP_CUDA(cudaMemcpyAsync(prof.data(), profile_d_.p, prof.size() * sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream_));
      GMAPP_CUDA(cudaStreamSynchronize(stream_));
      for (int i = 0; i < n_; ++i) t.agent.push_back(double(prof[8 + static_cast<std::size_t>(i)]));
      return t;
    };
    TuneResult r;
    try {
      r = tune_rollouts(first, cluster_slots(), opt, measure);
    } catch (...) {
      // A failed measurement: nothing of this object's may still run when the next prepare()
      // writes the pinned inputs, and the search's start is restored (quietly: the first error
      // is the one to report).
      wait_all();
      try {
        apply(first);
        GMAPP_CUDA(cudaStreamSynchronize(stream_));
      } catch (...) {
      }
      throw;
    }
    apply(r.config);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    char line[160];
    std::snprintf(line, sizeof line, ": kernel %.1f -> %.1f us (fastest of 3), %d configurations measured, %d moves kept, %.0f ms",
                  r.start.time * 1e3, r.best.time * 1e3, r.trials, r.accepted, ms);
    return "tuning: blocks " + describe(r.config) + line;
  }

 private:
  /// The launch arguments of a cycle from (start, goal), with the rotor trajectories uploaded on
  /// the rollouts' stream and the agents' error flags cleared.
  RolloutArgs prepare(const planner::AgentState& start, const Motorf& goal) {
    if (!world_.has_world()) throw Error("CUDA rollouts: no world set");
    if (n_ == 0) throw Error("CUDA rollouts: no agents set");
    if (!out_.poses) throw Error("CUDA rollouts: no outputs (the last set_agents failed)");
    RolloutArgs a;
    a.w = world_.view();
    a.agents = agents_d_.p;
    a.order = order_d_.p;
    a.first = 0;
    a.steps = spec_.steps;
    a.n_agents = n_;
    a.dt = spec_.dt;
    a.cost = spec_.cost;
    a.weights = spec_.weights;
    a.min_clearance = spec_.min_clearance;
    a.start = start;
    a.goal = goal;
    a.poses = poses_d_.p;
    a.clearance = clear_d_.p;
    a.out_poses = out_.poses;
    a.out_twists = out_.twists;
    a.out_clearance = out_.clearance;
    a.out_costs = out_.costs;
    a.out_bad = out_.bad;
    a.profile = nullptr;
    a.halves = halves_d_.p;
    a.walk_ranks = walk_ranks_;
    a.ablate = ablate_;
    // The rotor trajectories, one per class of agents: they follow from the start's rotor and
    // angular velocity and the goal's rotor alone (point_mass_rotor_halves), so where those are
    // the bits of the last upload (a robot that does not turn, every cycle) the device has them.
    const HalvesKey key{start.pose.rotor, start.twist.angular, goal.rotor};
    if (spec_.steps > 1 && !(halves_key_valid_ && std::memcmp(&key, &halves_key_, sizeof key) == 0)) {
      HostClock clock(host_times_.on);
      halves_key_valid_ = false;  // until the upload is queued
      const std::size_t per = static_cast<std::size_t>(spec_.steps);
      for (std::size_t c = 0; c < classes_.size(); ++c)
        planner::point_mass_rotor_halves(classes_[c].gains, classes_[c].inertia, start, goal, spec_.dt, spec_.steps,
                                         halves_h_.p + c * per);
      GMAPP_CUDA(cudaMemcpyAsync(halves_d_.p, halves_h_.p, classes_.size() * per * sizeof(planner::PointMassHalfStep),
                                 cudaMemcpyHostToDevice, stream_));
      halves_key_ = key;
      halves_key_valid_ = true;
      clock.lap(host_times_.halves);
      ++host_times_.halves_computed;
    }
    // No launch of this object's is in flight (run and tune wait for theirs), so the host may
    // clear the flags the next launch sets.
    std::fill(bad_h_.p, bad_h_.p + n_, 0);
    return a;
  }
  /// Waits for every stream of this object's, quietly (on an error path: the first error is the
  /// one to report).
  void wait_all() noexcept {
    (void)cudaStreamSynchronize(stream_);
    for (cudaStream_t st : side_) (void)cudaStreamSynchronize(st);
    (void)cudaGetLastError();
  }
  void make_events() {
    if (ev_[0]) return;
    GMAPP_CUDA(cudaEventCreate(&ev_[0]));
    GMAPP_CUDA(cudaEventCreate(&ev_[1]));
  }
  /// The device's address of pinned host memory.
  template <class T>
  static T* mapped(T* host) {
    void* d = nullptr;
    GMAPP_CUDA(cudaHostGetDevicePointer(&d, host, 0));
    return static_cast<T*>(d);
  }
  /// The launches of a cycle (profile: the profile kernels, which need a.profile).
  void launch_all(RolloutArgs a, bool profile = false) {
    profile = profile || profile_;
    // One launch per cluster size, each on its own stream (forked from and joined back to the
    // rollouts' stream): a launch's clusters are all of one size.
    if (groups_.size() > 1) GMAPP_CUDA(cudaEventRecord(fork_, stream_));
    for (std::size_t g = 0; g < groups_.size(); ++g) {
      const Group& grp = groups_[g];
      cudaStream_t st = g == 0 ? stream_ : side_[g - 1];
      if (g > 0) GMAPP_CUDA(cudaStreamWaitEvent(st, fork_, 0));
      a.first = grp.first;
      cudaLaunchConfig_t cfg = {};
      cfg.gridDim = dim3(static_cast<unsigned>(grp.agents * grp.blocks));
      cfg.blockDim = dim3(static_cast<unsigned>(threads_));
      cfg.stream = st;
      cfg.dynamicSmemBytes = threads_ == 512 ? dynamic_shared<512>() : threads_ == 384 ? dynamic_shared<384>() : dynamic_shared<256>();
      cudaLaunchAttribute attr[1];
      attr[0].id = cudaLaunchAttributeClusterDimension;
      attr[0].val.clusterDim.x = static_cast<unsigned>(grp.blocks);
      attr[0].val.clusterDim.y = 1;
      attr[0].val.clusterDim.z = 1;
      cfg.attrs = attr;
      const bool clustered = grp.blocks > 1;  // one block an agent: no cluster, block barriers only
      cfg.numAttrs = clustered ? 1 : 0;
      if (threads_ == 512)
        launch<512>(cfg, clustered, profile, a);
      else if (threads_ == 384)
        launch<384>(cfg, clustered, profile, a);
      else
        launch<256>(cfg, clustered, profile, a);
      if (g > 0) {
        GMAPP_CUDA(cudaEventRecord(join_[g - 1], st));
        GMAPP_CUDA(cudaStreamWaitEvent(stream_, join_[g - 1], 0));
      }
    }
  }
  /// Makes c the launches' configuration: its plan (commit_plan), the agents' skins and leads (no
  /// leads in c: GMAPP_CUDA_LEAD's, or none). A lead outside [0, 1] skins is an error: beyond one
  /// skin a fresh list would not cover the reach behind the agent.
  void apply(const RolloutConfig& c) {
    if (!c.lead.empty() && c.lead.size() != agents_h_.size()) throw Error("CUDA rollouts: a lead for every agent, or none");
    for (float l : c.lead)
      if (!(l >= 0.0f && l <= 1.0f)) throw Error("CUDA rollouts: a list's lead must be in [0, 1] skins");
    if (c.blocks != plan_) commit_plan(c.blocks);
    bool changed = false;
    for (std::size_t i = 0; i < agents_h_.size(); ++i) {
      const float lead = c.lead.empty() ? lead_ : c.lead[i];
      changed = changed || agents_h_[i].skin != c.skin[i] || agents_h_[i].lead != lead;
      agents_h_[i].skin = c.skin[i];
      agents_h_[i].lead = lead;
    }
    if (changed)
      GMAPP_CUDA(cudaMemcpyAsync(agents_d_.p, agents_h_.data(), agents_h_.size() * sizeof(RolloutAgent), cudaMemcpyHostToDevice, stream_));
  }

  struct Group {
    int blocks, first, agents;  ///< cluster size, where its agents begin in order_, how many
  };
  static bool valid_blocks(int b) { return b == 1 || b == 2 || b == 4 || b == 8 || b == 16; }
  int max_clusters(int blocks) const {
    return threads_ == 512 ? max_active_clusters<512>(blocks) : threads_ == 384 ? max_active_clusters<384>(blocks)
                                                                                : max_active_clusters<256>(blocks);
  }

  /// The automatic plan (balanced_plan, src/exec/cluster_plan.hpp). An agent's sphere work a step
  /// is modelled by the volume its list is gathered in, (reach + r_a + skin)³: the trajectories,
  /// which decide the true counts, are not known before the launch. Measured on the H100
  /// (docs/benchmarks.md, 2026-12-13): the benchmark's 11 agents, 6 of reach 1 m and 5 of 0.3 m,
  /// get 16 and 4 or 8 blocks (120 SMs), and their cycle at 100k spheres went from 759 to 667 µs
  /// (8 blocks each, 88 SMs); 16 and 8 blocks (136 blocks, more than the 132 SMs) were slower than
  /// either, and so were plans of 124 and 128 blocks (H200), which one_wave refuses (the H100 and
  /// the H200 both run 7, 15 and 30 clusters of 16, 8 and 4 at once: after six of 16, room for 24
  /// blocks in clusters of 4 or 8).
  std::vector<int> automatic_plan(const std::vector<RolloutAgent>& agents) const {
    std::vector<double> w(agents.size());
    for (std::size_t i = 0; i < w.size(); ++i) {
      const double r = double(agents[i].query.reach) + agents[i].query.r_a + skin_;
      w[i] = r * r * r;
    }
    return balanced_plan(w, cluster_slots());
  }
  ClusterSlots cluster_slots() const {
    ClusterSlots slots;
    for (int e = 0, s = 16; e < 4; ++e, s /= 2) slots.of[e] = max_clusters(s);
    slots.of[4] = sms_;  // one block an SM (the kernels' launch bounds and shared memory)
    return slots;
  }

  /// Blocks an agent (plan_), and the launches (groups_: one a cluster size, largest first). Without
  /// clusters (before sm_90) one block an agent; else, unless forced (the constructor's argument,
  /// GMAPP_CUDA_BLOCKS_PER_AGENT, or GMAPP_CUDA_BLOCKS_PLAN=b0,b1,... one an agent), automatic_plan.
  /// "1", "2", "4", "8" or "16" as a number, else 0.
  static int blocks_of(const std::string& s) {
    return s == "1" ? 1 : s == "2" ? 2 : s == "4" ? 4 : s == "8" ? 8 : s == "16" ? 16 : 0;
  }
  std::vector<int> plan_blocks(const std::vector<RolloutAgent>& agents, bool& fixed) const {
    const std::size_t n = agents.size();
    // The variables are checked on every card (a bad value is an error, not the automatic plan),
    // and may not both be set (one would be dropped and the numbers labelled with it).
    int forced = forced_;
    const char* per_agent = std::getenv("GMAPP_CUDA_BLOCKS_PER_AGENT");
    if (per_agent && std::string(per_agent) != "0") {
      forced = blocks_of(per_agent);
      if (forced == 0) throw Error("GMAPP_CUDA_BLOCKS_PER_AGENT must be 0 (automatic), 1, 2, 4, 8 or 16");
    }
    std::vector<int> listed;
    if (const char* e = std::getenv("GMAPP_CUDA_BLOCKS_PLAN")) {
      const std::string list = e;
      bool ok = !list.empty() && list.back() != ',';
      for (std::size_t at = 0; ok && at < list.size();) {
        std::size_t comma = list.find(',', at);
        if (comma == std::string::npos) comma = list.size();
        const int b = blocks_of(list.substr(at, comma - at));
        ok = b > 0;
        listed.push_back(b);
        at = comma + 1;
      }
      if (!ok || listed.size() != n)
        throw Error("GMAPP_CUDA_BLOCKS_PLAN must list " + std::to_string(n) + " block counts (1, 2, 4, 8 or 16), one an agent, comma-separated");
      if (forced > 0) throw Error("GMAPP_CUDA_BLOCKS_PLAN and GMAPP_CUDA_BLOCKS_PER_AGENT (or a forced count) exclude each other");
    }
    std::vector<int> plan(n, 1);
    fixed = !listed.empty() || forced > 0;
    if (!listed.empty())
      plan = listed;
    else if (forced > 0)
      plan.assign(n, forced);
    else if (cc_major_ >= 9)
      plan = automatic_plan(agents);
    if (cc_major_ < 9 && *std::max_element(plan.begin(), plan.end()) > 1)
      throw Error("CUDA rollouts: thread-block clusters need compute capability 9.0 or newer");
    return plan;
  }
  /// Makes `plan` the launches' (plan_, groups_, the agent order on the device, the side streams).
  void commit_plan(std::vector<int> plan) {
    // The launches: agents grouped by cluster size, the largest first (placed while the chip is free).
    std::vector<int> order;
    std::vector<Group> groups;
    for (int b = 16; b >= 1; b /= 2) {
      Group g{b, static_cast<int>(order.size()), 0};
      for (std::size_t i = 0; i < plan.size(); ++i)
        if (plan[i] == b) {
          order.push_back(static_cast<int>(i));
          ++g.agents;
        }
      if (g.agents > 0) groups.push_back(g);
    }
    if (!fork_) GMAPP_CUDA(cudaEventCreateWithFlags(&fork_, cudaEventDisableTiming));
    while (side_.size() + 1 < groups.size()) {
      cudaStream_t st = nullptr;
      GMAPP_CUDA(cudaStreamCreateWithFlags(&st, cudaStreamNonBlocking));
      side_.push_back(st);
      cudaEvent_t e = nullptr;
      GMAPP_CUDA(cudaEventCreateWithFlags(&e, cudaEventDisableTiming));
      join_.push_back(e);
    }
    order_d_.reserve(order.size());
    // On the rollouts' stream, which every launch follows (a pageable source is staged before the
    // call returns, so the vector may go).
    GMAPP_CUDA(cudaMemcpyAsync(order_d_.p, order.data(), order.size() * sizeof(int), cudaMemcpyHostToDevice, stream_));
    plan_ = std::move(plan);
    groups_ = std::move(groups);
  }

  // GMAPP_CUDA_PROFILE=1: where agent 0's steps go, the slowest agent, the SM clock and the
  // kernel's time; then a line an agent: its phases, list gathers and steps walked.
  void print_profile(float kernel_ms) const {
    std::vector<unsigned long long> h(kProfileAt(n_, n_));
    GMAPP_CUDA(cudaMemcpy(h.data(), profile_d_.p, h.size() * sizeof(unsigned long long), cudaMemcpyDeviceToHost));
    const double steps = spec_.steps;
    int slowest = 0;
    for (int a = 1; a < n_; ++a)
      if (h[8 + a] > h[8 + slowest]) slowest = a;
    std::string plan;
    for (int b : plan_) plan += (plan.empty() ? "" : ",") + std::to_string(b);
    std::fprintf(stderr,
                 "rollout profile (agent 0, blocks %s x %d threads, clusters of 16/8/4 at once %d/%d/%d, cycles per step): walk %.0f reduce %.0f attractor+barrier %.0f "
                 "sum %.0f step %.0f | loop %.0f; slowest agent %d: %.0f | SM clock %.2f GHz | kernel %.1f us | ablate %u\n",
                 plan.c_str(), threads_, max_clusters(16), max_clusters(8), max_clusters(4), double(h[0]) / steps, double(h[1]) / steps, double(h[2]) / steps, double(h[3]) / steps,
                 double(h[4]) / steps, double(h[5]) / steps, slowest, double(h[8 + slowest]) / steps,
                 h[6] ? double(h[5]) / double(h[6]) : 0.0, double(kernel_ms) * 1e3, ablate_);
    for (int a = 0; a < n_; ++a) {
      const unsigned long long* m = h.data() + kProfileAt(n_, a);
      std::fprintf(stderr,
                   "rollout profile agent %2d %-13s reach %.2f m, cycles per step: walk %.0f reduce %.0f attractor+barrier %.0f "
                   "sum %.0f step %.0f | loop %.0f | gathers %llu (%.0f cycles each) | steps walking the grid %llu | "
                   "list entries a thread a step %.2f | cycles before the loop %llu, after it %llu\n",
                   a, heuristic_info(agents_h_[static_cast<std::size_t>(a)].query.heuristic).name,
                   double(agents_h_[static_cast<std::size_t>(a)].query.reach), double(m[0]) / steps, double(m[1]) / steps,
                   double(m[2]) / steps, double(m[3]) / steps, double(m[4]) / steps, double(h[8 + a]) / steps, m[5],
                   m[5] ? double(m[6]) / double(m[5]) : 0.0, m[7], double(m[10]) / steps, m[8], m[9]);
    }
  }

  cudaEvent_t ev_[2] = {nullptr, nullptr};
  int threads_ = 384;
  bool profile_ = false;
  bool blocks_fixed_ = false;  ///< the plan was forced (the constructor, GMAPP_CUDA_BLOCKS_*): tune leaves it
  bool skin_fixed_ = false;    ///< GMAPP_CUDA_SKIN is set: tune leaves the skins
  float lead_ = 0.0f;  // RolloutAgent::lead before tuning (GMAPP_CUDA_LEAD)
  bool lead_fixed_ = false;  ///< GMAPP_CUDA_LEAD is set: tune leaves the leads
  float skin_ = 0.2f;  // Verlet skin, m: 0.2 beat 0.1 from 1k to 100k, by 1.7 % lost at 1M exact (docs/benchmarks.md, 2026-12-12)
  unsigned walk_ranks_ = 0;
  unsigned ablate_ = 0;
  std::vector<RolloutAgent> classes_;  ///< one agent of each (gains, inertia) class
  std::vector<RolloutAgent> agents_h_;  ///< the agents as uploaded (the profile names them)
  PinnedBuffer<planner::PointMassHalfStep> halves_h_;
  DeviceBuffer<planner::PointMassHalfStep> halves_d_;
  /// What the uploaded rotor halves were computed from (set_agents clears it).
  struct HalvesKey {
    Rotor<float> start;
    Vec3<float> angular;
    Rotor<float> goal;
  };
  HalvesKey halves_key_{};
  bool halves_key_valid_ = false;
  struct HostTimes {  ///< GMAPP_CUDA_HOST_TIMES: run()'s phases, summed (us)
    bool on = false;
    std::uint64_t cycles = 0, halves_computed = 0;
    int in_place = 0;  ///< of the three sample arrays, those the last cycle's kernels wrote in place
    double prepare = 0, halves = 0, launch = 0, wait = 0, copy = 0;
  } host_times_;
  DeviceBuffer<unsigned long long> profile_d_;
  int forced_ = 0, cc_major_ = 0, sms_ = 1, n_ = 0;
  std::vector<int> plan_;      ///< blocks an agent
  std::vector<Group> groups_;  ///< one launch each
  DeviceBuffer<int> order_d_;  ///< the agents, grouped as groups_
  std::vector<cudaStream_t> side_;  ///< the streams of groups 1, 2, ...
  std::vector<cudaEvent_t> join_;   ///< their completion
  cudaEvent_t fork_ = nullptr;
  RolloutSpec spec_;
  cudaStream_t stream_ = nullptr, own_ = nullptr;
  DeviceWorld world_;
  DeviceBuffer<RolloutAgent> agents_d_;
  DeviceBuffer<Motorf> poses_d_;  ///< the samples the cost pass reads (poses, clearances)
  DeviceBuffer<float> clear_d_;
  PinnedBuffer<Motorf> poses_h_;  ///< what the kernels write for run() to return (mapped: RolloutArgs::out_*)
  PinnedBuffer<Twist<float>> twists_h_;
  PinnedBuffer<float> clear_h_;
  PinnedBuffer<planner::Costs> costs_h_;
  PinnedBuffer<int> bad_h_;
  HostTarget targets_[3];  ///< the caller's poses, twists and clearances, where registered
  bool no_register_ = false;  ///< GMAPP_CUDA_NO_REGISTER: targets_ unused, the pinned outputs copied
  struct {  ///< their device addresses (set_agents)
    Motorf* poses = nullptr;
    Twist<float>* twists = nullptr;
    float* clearance = nullptr;
    planner::Costs* costs = nullptr;
    int* bad = nullptr;
  } out_;
};

}  // namespace

#if defined(GMAPP_ROLLOUT_FAST)
std::unique_ptr<CudaRollouts> make_cuda_rollouts_fast(void* stream, int blocks_per_agent) {
  return std::make_unique<Rollouts>(stream, blocks_per_agent);
}
#else
std::unique_ptr<CudaRollouts> make_cuda_rollouts_fast(void* stream, int blocks_per_agent);
std::unique_ptr<CudaRollouts> make_cuda_rollouts(void* stream, int blocks_per_agent, bool fast_math) {
  // fast_math: this kernel as compiled with FMA contraction and the approximate float division
  // and square root (cuda/rollout_fast.cu). For tuning, GMAPP_CUDA_FAST=0|1 overrides the choice.
  if (const char* e = std::getenv("GMAPP_CUDA_FAST")) {
    const std::string v = e;
    if (v != "0" && v != "1") throw Error("GMAPP_CUDA_FAST must be 0 or 1");
    fast_math = v == "1";
  }
  if (fast_math) return make_cuda_rollouts_fast(stream, blocks_per_agent);
  return std::make_unique<Rollouts>(stream, blocks_per_agent);
}
#endif

}  // namespace gmapp::exec::detail
