// One agent's rollout in a block (or a thread-block cluster): N_k steps of the force over its
// Verlet list or the grid cells within its cutoff, the attractor, the point-mass integration, the
// sample stores and the four costs. Instantiated by kernels.cuh for every heuristic, thread
// count, cluster or not, and probe (probe.cuh).
#pragma once

#include "launch.cuh"
#include "probe.cuh"
#include "shared.cuh"
#include "tree_sum.cuh"

namespace gmapp::exec::detail {
namespace {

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
/// over the warps and the block. Summed by one thread after the loop, 200 samples took ~2.2·10⁵
/// cycles (profiled: ~111 µs of a 0.9 ms cycle); this takes a few thousand. scratch: kThreads / 32 accumulators of shared memory no other block reads any more.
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

template <class H, int kThreads, bool kCluster, class Probe>
__device__ __noinline__ void agent_rollout(const RolloutArgs& P, const typename Probe::Args& probe_args) {
  constexpr int kWarps = kThreads / 32;
  constexpr int kListUnroll = kThreads == 512 ? 1 : 2;
  // The agent's neighbourhood, gathered into shared memory (a Verlet list with a skin): rebuilt
  // when the agent has moved more than the skin since the last gather, so every step visits a
  // superset of the spheres within its cutoff from shared memory instead of walking the grid.
  // Beside each sphere, its neighbour offset or its sphere term (list_extra).
  // A heuristic without extras lists spheres in the extras' half too: twice the entries.
  extern __shared__ float4 dyn[];
  const int slots = P.list_slots;
  const int cap_iters = (kListExtra<H> ? slots : 2 * slots) / kThreads;
  float4* list = dyn;
  float4* extra_list = dyn + slots;
  StepShared<kThreads>& sh = *reinterpret_cast<StepShared<kThreads>*>(dyn + 2 * slots);
  GridTile<kThreads>& tile = sh.tile;
  Cluster cluster;
  const unsigned rank = kCluster ? cluster.rank() : 0u, n_ranks = kCluster ? cluster.size() : 1u;
  const int agent = P.order[P.first + static_cast<int>(blockIdx.x / n_ranks)];
  const RolloutAgent& ag = P.agents[agent];
  const int lane = static_cast<int>(threadIdx.x & 31u), warp = static_cast<int>(threadIdx.x >> 5);
  const bool leader = rank == 0 && threadIdx.x == 0;
  Probe probe(probe_args, agent, leader);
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
    // ag.x left in the loop is a load on the step's chain (ncu showed a generic load of P.skin at
    // the top of every step, and of the inertia in the translation step).
    const float skin = ag.skin, dt = P.dt;  // the agent's Verlet-list skin, m (0 = walk the grid every step)
    // How far ahead of the agent its list is gathered, m (read at the rebuilds instead, through
    // `ag`, it cost 8 more bytes of spill at 384 threads, `-Xptxas -v`).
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
    // The parts of the step the probe keeps (all but in a profile's ablations).
    const bool rebuild_each = probe.keeps(StepPart::rebuilds), do_spheres = probe.keeps(StepPart::spheres),
               exchange = probe.keeps(StepPart::exchange), do_step = probe.keeps(StepPart::step),
               store = probe.keeps(StepPart::stores);
    probe.loop_begin();
    for (int k = 0; k < steps; ++k) {
      probe.mark(StepMark::begin);
      set_motion(q, s.pose, s.twist);
      const AgentView<float> a = agent_view<float>(q);
      ThreadSum t;
      const Vec3<float> moved = a.p - built;
      if (skin > 0.0f && !(dot(moved, moved) <= skin2) && (rebuild_each || k == 0)) {  // alike in every thread
        probe.gather_begin();
        // The agent view goes by value (captured into the closure here, on rebuild steps only): by
        // reference its address would be taken and it would live in local memory on every step.
        // Around a centre ahead of the agent along its velocity (RolloutAgent::lead; with no lead
        // a.p + 0 = a.p, the same bits); a non-finite velocity falls back to the agent itself.
        Vec3<float> centre = a.p + a.v_hat * ahead;
        if (!(isfinite(centre.x) && isfinite(centre.y) && isfinite(centre.z))) centre = a.p;
        iters =
            grid_gather<kThreads>(centre, radius + skin, P.w, tile, rank, n_ranks, list, kListExtra<H> ? extra_list : nullptr,
                                  cap_iters, [a, &P](std::uint32_t i, const float4& c) { return list_extra<H>(a, P.w, i, c); });
        built = centre;
        probe.gather_end();
      }
      const bool from_list = iters >= 0 && !((walk_ranks >> rank) & 1u);
      probe.sphere_work(!from_list, iters);
      if (!do_spheres) {
      } else if (from_list) {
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
      probe.mark(StepMark::spheres);
      // The block's sum: every thread's share to shared memory, then warp 0 alone (lane l the
      // threads l, l + 32, ...: conflict-free, in a fixed order) and its shuffles; the other warps
      // run no shuffle. Read before the second barrier, written after it: one buffer.
      sh.thread_part[threadIdx.x] = make_float4(t.f.x, t.f.y, t.f.z, t.min_c);
      __syncthreads();
      // Warp 0 alone from here to the next state, which it hands to the other warps through shared
      // memory after a second block barrier: had every warp summed the partials and integrated (the
      // same bits in each), the twelve copies of the butterfly's double shuffles and of the
      // translation step would have shared the SM's issue slots and shuffle unit with the one copy
      // the step waits for (profiled: sum ~800 and step ~520 cycles a step at 16 blocks).
      if (warp == 0) {
        // Lane l's threads l, l + 32, ... summed by a pairwise tree (4 levels at 12 warps, not 11
        // dependent adds), in a fixed order.
        float4 u[kWarps];
#pragma unroll
        for (int w = 0; w < kWarps; ++w) u[w] = sh.thread_part[w * 32 + lane];
        float4 b = tree_sum(u);
        b = make_float4(warp_sum(b.x), warp_sum(b.y), warp_sum(b.z), warp_min(b.w));
        if constexpr (kCluster) {  // the block's partial, pushed by lane r to rank r's inbox (slot `rank`)
          if (exchange) {
            if (static_cast<unsigned>(lane) < n_ranks)
              cluster.push(&sh.inbox[k & 1][rank], &inbox_full[k & 1], static_cast<unsigned>(lane), b);
            if (lane == 0) Cluster::expect(&inbox_full[k & 1], n_ranks * static_cast<unsigned>(sizeof(float4)));
          }
        }
        probe.mark(StepMark::reduced);
        // What needs no obstacle, while the other blocks' partials land.
        Vec3<float> fa = planner::attractor_force(gains, s, goal);
        // Computed here, before the wait: unpinned, the compiler sinks it past the wait loop, onto
        // the step's chain (seen in the SASS).
        asm volatile("" : "+f"(fa.x), "+f"(fa.y), "+f"(fa.z));
        const planner::PointMassHalfStep half = half_next;  // loaded a step ahead: its latency is off the chain
        if (k + 2 < steps) half_next = halves[k + 1];
        if constexpr (kCluster) {
          if (exchange)
            Cluster::wait(&inbox_full[k & 1], static_cast<unsigned>(k >> 1) & 1u);  // the (k/2)-th phase of this parity's barrier
        }
        probe.mark(StepMark::attractor);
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
            const bool in = static_cast<unsigned>(r) < n_ranks && (exchange || r == 0);
            v[r] = in ? (exchange ? sh.inbox[k & 1][r] : b) : make_float4(0.0f, 0.0f, 0.0f, kInf);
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
        probe.mark(StepMark::summed);
        if (k + 1 < steps && do_step) s = planner::translate_point_mass(inertia, s, half, fa, f, dt);
        if (lane == 0) {
          sh.next = s;
          sh.next_min_c = min_c;
          sh.next_bad = !isfinite(f.x) || !isfinite(f.y) || !isfinite(f.z);
        }
      }
      __syncthreads();  // the next state, from warp 0
      // The writer (not in warp 0) still holds this step's state.
      if (writer && store) {
        if (sh.next_bad) P.out_bad[agent] = 1;
        const float c = sh.next_min_c;
        poses[k] = s.pose;
        clearance[k] = c;
        out_poses[k] = s.pose;
        out_twists[k] = s.twist;
        out_clearance[k] = c;
      }
      if (warp != 0) s = sh.next;
      probe.mark(StepMark::end);
    }
    probe.loop_end();
  }
  probe.tail_begin();
  // No block may exit while another can still read its shared memory; the barrier also makes the
  // writer's samples visible to the cluster (release and acquire at cluster scope).
  if constexpr (kCluster) cluster.sync();
  if (rank == 0) rollout_costs<kThreads>(P, agent, reinterpret_cast<CostAccumulator*>(dyn));
  probe.tail_end();
}

}  // namespace
}  // namespace gmapp::exec::detail
