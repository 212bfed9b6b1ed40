// Force reductions on the GPU: Algorithm 1 as published (the baseline), a warp-shuffle brute force
// and the grid kernel. All return per-query partials that the ForceEngine finishes like the CPU's.
#include <algorithm>
#include <array>
#include <type_traits>
#include <vector>

#include "common.cuh"
#include "force_backend.hpp"

namespace gmapp::exec::detail {

namespace {

constexpr int kAlg1Threads = 1024;  // the public code's block size
constexpr int kThreads = 256;

__global__ void init_partials(DevicePartial* out, int n) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i < n) out[i] = DevicePartial{0.0, 0.0, 0.0, kOrderedInf, 0u};
}

__device__ __forceinline__ void commit(const ThreadSum& r, DevicePartial& out) {
  atomicAdd(&out.fx, static_cast<double>(r.f.x));
  atomicAdd(&out.fy, static_cast<double>(r.f.y));
  atomicAdd(&out.fz, static_cast<double>(r.f.z));
  atomicMin(&out.min_c, float_to_ordered(r.min_c));
  atomicAdd(&out.count, r.count);
}

// Algorithm 1: one obstacle per thread, a shared-memory tree reduction, one atomic accumulation per
// block; one kernel per heuristic type, blockIdx.y = the agents of that type.
template <class H>
__global__ void __launch_bounds__(kAlg1Threads)
    alg1_kernel(DeviceWorldView w, const PreparedQuery* queries, const int* agents, DevicePartial* out) {
  __shared__ float sf[3][kAlg1Threads];
  __shared__ float sm[kAlg1Threads];
  __shared__ unsigned sc[kAlg1Threads];
  const int agent = agents[blockIdx.y];
  const PreparedQuery& q = queries[agent];
  const AgentView<float> a = agent_view<float>(q);
  ThreadSum t;
  const std::uint32_t i = blockIdx.x * kAlg1Threads + threadIdx.x;
  if (i < w.n) visit_sphere<H>(a, q.reach, w, i, t);
  const int tid = threadIdx.x;
  sf[0][tid] = t.f.x;
  sf[1][tid] = t.f.y;
  sf[2][tid] = t.f.z;
  sm[tid] = t.min_c;
  sc[tid] = t.count;
  __syncthreads();
  for (int s = kAlg1Threads / 2; s > 0; s >>= 1) {
    if (tid < s) {
      sf[0][tid] += sf[0][tid + s];
      sf[1][tid] += sf[1][tid + s];
      sf[2][tid] += sf[2][tid + s];
      sm[tid] = fminf(sm[tid], sm[tid + s]);
      sc[tid] += sc[tid + s];
    }
    __syncthreads();
  }
  if (tid == 0) {
    ThreadSum r;
    r.f = Vec3<float>(sf[0][0], sf[1][0], sf[2][0]);
    r.min_c = sm[0];
    r.count = sc[0];
    commit(r, out[agent]);
  }
}

// The frame of the one-launch kernels: the block's share of one agent's sum (visit(h, a, t) adds
// the spheres it is given to t for heuristic type decltype(h)), a block reduction, one commit.
template <class Visit>
__device__ __forceinline__ void reduce_agent(const PreparedQuery& q, DevicePartial& out, float* scratch, Visit&& visit) {
  ThreadSum t;
  with_heuristic(q.heuristic, [&](auto h) { visit(h, agent_view<float>(q), t); });
  const ThreadSum r = block_reduce(t, scratch);
  if (threadIdx.x == 0) commit(r, out);
}

// All spheres, all agents, one launch: blockIdx.y = agent, blocks of an agent stride over the world.
__global__ void __launch_bounds__(kThreads) brute_kernel(DeviceWorldView w, const PreparedQuery* queries, DevicePartial* out) {
  __shared__ float scratch[5 * (kThreads / 32)];
  const PreparedQuery& q = queries[blockIdx.y];
  reduce_agent(q, out[blockIdx.y], scratch, [&](auto h, const AgentView<float>& a, ThreadSum& t) {
    using H = decltype(h);
    for (std::uint32_t i = blockIdx.x * kThreads + threadIdx.x; i < w.n; i += gridDim.x * kThreads)
      visit_sphere<H>(a, q.reach, w, i, t);
  });
}

// Only the grid runs within each agent's cutoff: blockIdx.y = agent, the blockIdx.x-th of gridDim.x
// blocks takes every gridDim.x-th sphere of the runs.
__global__ void __launch_bounds__(kThreads) grid_kernel(DeviceWorldView w, const PreparedQuery* queries, DevicePartial* out) {
  __shared__ GridTile<kThreads> tile;
  __shared__ float scratch[5 * (kThreads / 32)];
  const PreparedQuery& q = queries[blockIdx.y];
  reduce_agent(q, out[blockIdx.y], scratch, [&](auto h, const AgentView<float>& a, ThreadSum& t) {
    using H = decltype(h);
    grid_walk<H, kThreads>(a, q.reach, a.p, q.reach + q.r_a + w.max_radius, w, tile, blockIdx.x, gridDim.x, t);
  });
}

static_assert(std::is_same_v<CudaStream, cudaStream_t>, "exec::CudaStream must be the runtime's cudaStream_t");

class Forces final : public ForceBackend {
 public:
  Forces(Backend backend, CudaStream stream) : backend_(backend == Backend::cuda ? Backend::cuda_grid : backend) {
    if (stream) {
      stream_ = stream;
    } else {
      GMAPP_CUDA(cudaStreamCreateWithFlags(&own_, cudaStreamNonBlocking));
      stream_ = own_;
    }
    GMAPP_CUDA(cudaEventCreateWithFlags(&ready_, cudaEventDisableTiming));
    if (backend_ == Backend::cuda_alg1) {
      for (int h = 0; h < kHeuristicCount; ++h) {
        GMAPP_CUDA(cudaStreamCreateWithFlags(&type_stream_[h], cudaStreamNonBlocking));
        GMAPP_CUDA(cudaEventCreateWithFlags(&type_done_[h], cudaEventDisableTiming));
      }
    }
  }
  ~Forces() override {
    cudaStreamSynchronize(stream_);
    for (int h = 0; h < kHeuristicCount; ++h) {
      if (type_stream_[h]) cudaStreamDestroy(type_stream_[h]);
      if (type_done_[h]) cudaEventDestroy(type_done_[h]);
    }
    cudaEventDestroy(ready_);
    if (own_) cudaStreamDestroy(own_);
  }

  void set_world(const world::SnapshotPtr& snapshot) override { world_.set(snapshot, stream_); }

  void reduce(const PreparedQuery* q, std::size_t n, Partial* out) override {
    if (!world_.has_world()) throw Error("CUDA forces: no world set");
    const int ni = static_cast<int>(n);
    queries_h_.reserve(n);
    queries_d_.reserve(n);
    out_d_.reserve(n);
    out_h_.reserve(n);
    std::copy(q, q + n, queries_h_.p);
    GMAPP_CUDA(cudaMemcpyAsync(queries_d_.p, queries_h_.p, n * sizeof(PreparedQuery), cudaMemcpyHostToDevice, stream_));
    init_partials<<<(ni + 127) / 128, 128, 0, stream_>>>(out_d_.p, ni);
    GMAPP_CUDA_LAUNCHED("init_partials");
    const DeviceWorldView& w = world_.view();
    if (w.n > 0) {
      switch (backend_) {
        case Backend::cuda_alg1: launch_alg1(q, n, w); break;
        case Backend::cuda_brute: {
          const int per_agent = std::max(1, std::min<int>(64, static_cast<int>((w.n + 4 * kThreads - 1) / (4 * kThreads))));
          brute_kernel<<<dim3(per_agent, ni), kThreads, 0, stream_>>>(w, queries_d_.p, out_d_.p);
          GMAPP_CUDA_LAUNCHED("brute_kernel");
          break;
        }
        default: {
          grid_kernel<<<dim3(grid_blocks_, ni), kThreads, 0, stream_>>>(w, queries_d_.p, out_d_.p);
          GMAPP_CUDA_LAUNCHED("grid_kernel");
          break;
        }
      }
    }
    GMAPP_CUDA(cudaMemcpyAsync(out_h_.p, out_d_.p, n * sizeof(DevicePartial), cudaMemcpyDeviceToHost, stream_));
    GMAPP_CUDA(cudaStreamSynchronize(stream_));
    for (std::size_t i = 0; i < n; ++i) {
      const DevicePartial& d = out_h_.p[i];
      out[i].fx = d.fx;
      out[i].fy = d.fy;
      out[i].fz = d.fz;
      out[i].min_clearance = ordered_to_float(d.min_c);
      out[i].count = d.count;
    }
  }

 private:
  void launch_alg1(const PreparedQuery* q, std::size_t n, const DeviceWorldView& w) {
    // Agents grouped by heuristic type; each type's kernel on its own stream, after the upload.
    std::array<int, kHeuristicCount> count{};
    for (std::size_t i = 0; i < n; ++i) ++count[static_cast<int>(q[i].heuristic)];
    index_h_.reserve(n);
    index_d_.reserve(n);
    std::array<int, kHeuristicCount> start{};
    for (int h = 1; h < kHeuristicCount; ++h) start[h] = start[h - 1] + count[h - 1];
    std::array<int, kHeuristicCount> fill = start;
    for (std::size_t i = 0; i < n; ++i) index_h_.p[fill[static_cast<int>(q[i].heuristic)]++] = static_cast<int>(i);
    GMAPP_CUDA(cudaMemcpyAsync(index_d_.p, index_h_.p, n * sizeof(int), cudaMemcpyHostToDevice, stream_));
    GMAPP_CUDA(cudaEventRecord(ready_, stream_));
    const unsigned blocks = (w.n + kAlg1Threads - 1) / kAlg1Threads;
    for (int h = 0; h < kHeuristicCount; ++h) {
      if (count[h] == 0) continue;
      cudaStream_t s = type_stream_[h];
      GMAPP_CUDA(cudaStreamWaitEvent(s, ready_, 0));
      const dim3 grid(blocks, static_cast<unsigned>(count[h]));
      visit_heuristic(static_cast<HeuristicId>(h), [&](auto hh) {
        alg1_kernel<decltype(hh)><<<grid, kAlg1Threads, 0, s>>>(w, queries_d_.p, index_d_.p + start[h], out_d_.p);
      });
      GMAPP_CUDA_LAUNCHED("alg1_kernel");
      GMAPP_CUDA(cudaEventRecord(type_done_[h], s));
      GMAPP_CUDA(cudaStreamWaitEvent(stream_, type_done_[h], 0));
    }
  }

  Backend backend_;
  cudaStream_t stream_ = nullptr, own_ = nullptr;
  cudaEvent_t ready_ = nullptr;
  std::array<cudaStream_t, kHeuristicCount> type_stream_{};
  std::array<cudaEvent_t, kHeuristicCount> type_done_{};
  DeviceWorld world_;
  PinnedBuffer<PreparedQuery> queries_h_;
  DeviceBuffer<PreparedQuery> queries_d_;
  DeviceBuffer<DevicePartial> out_d_;
  PinnedBuffer<DevicePartial> out_h_;
  PinnedBuffer<int> index_h_;
  DeviceBuffer<int> index_d_;
  int grid_blocks_ = 2;
};

}  // namespace

std::unique_ptr<ForceBackend> make_cuda_forces(Backend backend, CudaStream stream) {
  return std::make_unique<Forces>(backend, stream);
}

}  // namespace gmapp::exec::detail
