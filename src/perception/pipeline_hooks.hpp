// What the tests and benchmarks see of the CPU pipeline beyond its public API: the voxelize path
// it took and a seam for alternative groupings (benchmarks/voxel_methods.hpp: the methods that
// exist only to be compared with the library's). Not installed.
#pragma once

#include "gmapp/perception/pipeline.hpp"
#include "voxelize.hpp"

namespace gmapp::perception::detail {

/// How the CPU pipeline's last run found the occupied voxels: "dense" (counts in a grid over a
/// compact index box), "bitmap" (occupancy bits; min_points 1 and coherent points), "radix32" or
/// "radix64" (the key width sorted), "none" (no point left), or the name an alternative grouping
/// returned; "" before a run, on the CUDA pipeline and after a run that threw. Every path gives the
/// same voxels; this says which one paid.
const char* last_voxel_path(const Pipeline& p);

/// Groups the CPU pipeline's voxels with g instead of the library's radix grouping from the next
/// run on (an empty g restores the library's).
void set_voxel_grouping(Pipeline& p, VoxelGrouping g);

}  // namespace gmapp::perception::detail
