// How many blocks (a thread-block cluster) each agent of the CUDA rollout kernel gets (private).
// Host code only, so that the rule is unit-tested where there is no GPU.
#pragma once

#include <vector>

namespace gmapp::exec::detail {

/// Clusters of 16, 8, 4, 2 and 1 blocks that can be resident at once (cudaOccupancyMaxActiveClusters
/// for the kernel; the last is blocks an SM times SMs). 0 clusters of 16: no non-portable clusters.
struct ClusterSlots {
  int of[5] = {0, 0, 0, 0, 0};  ///< of[e]: clusters of 16 >> e blocks
};

/// True where the plan (blocks an agent, each 1, 2, 4, 8 or 16) can run in one wave: for every
/// cluster size s, its clusters of s blocks or more, counted in units of s, fit in the clusters of s
/// that can be resident (a cluster lives in one GPC: clusters of 16 fragment what is left for the
/// smaller ones, which a count of SMs alone would miss).
bool one_wave(const std::vector<int>& plan, const ClusterSlots& slots);

/// The blocks of each agent, from work[i] > 0 (the agent's sphere work a step, in any unit; an
/// Error for a work that is not finite and positive).
/// First the least τ such that every work[i] / blocks[i] ≤ τ, blocks a power of two up to 16 (8
/// where slots.of[0] is 0), and the plan runs in one wave; then what is left goes to the agents of
/// the most work a block, a tier of equal work (within 10 %) at a time, doubling, while a tier's
/// work a block is at least a quarter of the slowest agent's: the step's skeleton does not shrink
/// with the blocks, so a light agent given just enough blocks by τ would become the slowest; past
/// a quarter its blocks would not shorten the cycle. A tier is doubled whole or not at all
/// (promoting part of one would not shorten the cycle, which waits for its slowest agent), and a
/// tier that cannot double keeps its blocks. More agents than one-block slots: one block each.
std::vector<int> balanced_plan(const std::vector<double>& work, const ClusterSlots& slots);

}  // namespace gmapp::exec::detail
