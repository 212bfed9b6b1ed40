// The rollout kernels of one probe (probe.cuh) and their entry points (RolloutKernels): a kernel
// an instantiation of thread count and cluster or not, dispatching on the agent's heuristic. A
// translation unit that includes this file makes its own copies (internal linkage), so the IEEE
// and fast-math units (and the tools' profile) may each compile them with their own flags.
#pragma once

#include "agent_loop.cuh"

namespace gmapp::exec::detail {
namespace {

template <int kThreads, bool kCluster, class Probe>
__global__ void __launch_bounds__(kThreads, 1)
    rollout_kernel(const __grid_constant__ RolloutArgs P, const __grid_constant__ typename Probe::Args probe_args) {
  const unsigned n_ranks = kCluster ? Cluster{}.size() : 1u;
  with_heuristic(P.agents[P.order[P.first + static_cast<int>(blockIdx.x / n_ranks)]].query.heuristic,
                 [&](auto h) { agent_rollout<decltype(h), kThreads, kCluster, Probe>(P, probe_args); });
}

/// The cluster dimension attribute of a launch in clusters of `blocks`.
inline cudaLaunchAttribute cluster_attribute(int blocks) {
  cudaLaunchAttribute attr{};
  attr.id = cudaLaunchAttributeClusterDimension;
  attr.val.clusterDim.x = static_cast<unsigned>(blocks);
  attr.val.clusterDim.y = 1;
  attr.val.clusterDim.z = 1;
  return attr;
}

template <class Probe>
struct KernelsOf {
  template <int kThreads, bool kCluster>
  static void prepare_one(bool clusters, int slots) {
    GMAPP_CUDA(cudaFuncSetAttribute(rollout_kernel<kThreads, kCluster, Probe>, cudaFuncAttributeMaxDynamicSharedMemorySize,
                                    int(dynamic_shared<kThreads>(slots))));
    // Clusters of 16 blocks (more than the portable 8) for the agents with the most spheres.
    if (kCluster && clusters)
      GMAPP_CUDA(
          cudaFuncSetAttribute(rollout_kernel<kThreads, kCluster, Probe>, cudaFuncAttributeNonPortableClusterSizeAllowed, 1));
  }
  template <int kThreads>
  static void prepare_threads(bool clusters, int slots) {
    prepare_one<kThreads, false>(clusters, slots);
    prepare_one<kThreads, true>(clusters, slots);
  }
  static void prepare(bool clusters, int slots) {
    prepare_threads<256>(clusters, slots);
    prepare_threads<384>(clusters, slots);
    prepare_threads<512>(clusters, slots);
  }

  template <int kThreads>
  static int clusters_of(int blocks, int slots) {
    cudaLaunchConfig_t cfg = {};
    cfg.gridDim = dim3(static_cast<unsigned>(blocks));
    cfg.blockDim = dim3(kThreads);
    cfg.dynamicSmemBytes = dynamic_shared<kThreads>(slots);
    cudaLaunchAttribute attr = cluster_attribute(blocks);
    cfg.attrs = &attr;
    cfg.numAttrs = 1;
    int n = 0;
    if (cudaOccupancyMaxActiveClusters(&n, rollout_kernel<kThreads, true, Probe>, &cfg) != cudaSuccess) {
      (void)cudaGetLastError();
      return 0;
    }
    return n;
  }
  static int max_active_clusters(int threads, int blocks, int slots) {
    return threads == 512   ? clusters_of<512>(blocks, slots)
           : threads == 384 ? clusters_of<384>(blocks, slots)
                            : clusters_of<256>(blocks, slots);
  }

  template <int kThreads>
  static void launch_threads(int agents, int blocks, cudaStream_t stream, const RolloutArgs& a, const typename Probe::Args& p) {
    cudaLaunchConfig_t cfg = {};
    cfg.gridDim = dim3(static_cast<unsigned>(agents * blocks));
    cfg.blockDim = dim3(kThreads);
    cfg.stream = stream;
    cfg.dynamicSmemBytes = dynamic_shared<kThreads>(a.list_slots);
    cudaLaunchAttribute attr = cluster_attribute(blocks);
    cfg.attrs = &attr;
    const bool clustered = blocks > 1;  // one block an agent: no cluster, block barriers only
    cfg.numAttrs = clustered ? 1 : 0;
    GMAPP_CUDA(cudaLaunchKernelEx(
        &cfg, clustered ? rollout_kernel<kThreads, true, Probe> : rollout_kernel<kThreads, false, Probe>, a, p));
  }
  static void launch(int threads, int agents, int blocks, cudaStream_t stream, const RolloutArgs& a, const void* probe) {
    const typename Probe::Args p = probe ? *static_cast<const typename Probe::Args*>(probe) : typename Probe::Args{};
    if (threads == 512)
      launch_threads<512>(agents, blocks, stream, a, p);
    else if (threads == 384)
      launch_threads<384>(agents, blocks, stream, a, p);
    else
      launch_threads<256>(agents, blocks, stream, a, p);
  }
  static RolloutKernels table() { return RolloutKernels{&prepare, &launch, &max_active_clusters}; }
};

}  // namespace
}  // namespace gmapp::exec::detail
