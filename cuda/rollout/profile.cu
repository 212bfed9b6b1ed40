// The tools' phase profile of the rollout kernel (profiler.hpp): its IEEE kernels and the report.
#include <cstdio>
#include <string>
#include <vector>

#include "gmapp/heuristics/registry.hpp"
#include "kernels.cuh"
#include "phase_profile.cuh"
#include "profiler.cuh"

namespace gmapp::exec::detail {

const RolloutKernels& profile_kernels_ieee() {
  static const RolloutKernels k = KernelsOf<PhaseProfile>::table();
  return k;
}

namespace {

class PhaseProfiler final : public RolloutProfiler {
 public:
  explicit PhaseProfiler(unsigned ablate) : ablate_(ablate) {
    if (ablate > 31u) throw Error("rollout profiler: ablate must be a mask of 1, 2, 4, 8, 16 (0 to 31)");
  }
  const RolloutKernels& kernels(bool fast_math) const override {
    return fast_math ? profile_kernels_fast() : profile_kernels_ieee();
  }
  const void* begin(int agents, cudaStream_t stream) override {
    const std::size_t n = profile_at(agents, agents);
    slots_.reserve(n);
    GMAPP_CUDA(cudaMemsetAsync(slots_.p, 0, n * sizeof(unsigned long long), stream));
    args_ = PhaseProfile::Args{slots_.p, agents, ablate_};
    return &args_;
  }
  /// Where agent 0's steps go, the slowest agent, the SM clock and the kernel's time; then a line
  /// an agent: its phases, list gathers and steps walked.
  void report(const ProfileContext& c, cudaStream_t stream) override {
    const int n = args_.n_agents;
    std::vector<unsigned long long> h(profile_at(n, n));
    GMAPP_CUDA(cudaMemcpyAsync(h.data(), slots_.p, h.size() * sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream));
    GMAPP_CUDA(cudaStreamSynchronize(stream));
    const double steps = c.steps;
    int slowest = 0;
    for (int a = 1; a < n; ++a)
      if (h[8 + a] > h[8 + slowest]) slowest = a;
    std::string plan;
    for (int b : c.plan) plan += (plan.empty() ? "" : ",") + std::to_string(b);
    std::fprintf(
        stderr,
        "rollout profile (agent 0, blocks %s x %d threads, clusters of 16/8/4 at once %d/%d/%d, cycles per step): walk %.0f "
        "reduce %.0f attractor+barrier %.0f sum %.0f step %.0f | loop %.0f; slowest agent %d: %.0f | SM clock %.2f GHz | "
        "kernel %.1f us | ablate %u\n",
        plan.c_str(), c.threads, c.clusters[0], c.clusters[1], c.clusters[2], double(h[0]) / steps, double(h[1]) / steps,
        double(h[2]) / steps, double(h[3]) / steps, double(h[4]) / steps, double(h[5]) / steps, slowest,
        double(h[8 + slowest]) / steps, h[6] ? double(h[5]) / double(h[6]) : 0.0, double(c.kernel_ms) * 1e3, ablate_);
    for (int a = 0; a < n; ++a) {
      const unsigned long long* m = h.data() + profile_at(n, a);
      const RolloutAgent& ag = c.agents[static_cast<std::size_t>(a)];
      std::fprintf(stderr,
                   "rollout profile agent %2d %-13s reach %.2f m, cycles per step: walk %.0f reduce %.0f attractor+barrier %.0f "
                   "sum %.0f step %.0f | loop %.0f | gathers %llu (%.0f cycles each) | steps walking the grid %llu | "
                   "list entries a thread a step %.2f | cycles before the loop %llu, after it %llu\n",
                   a, heuristic_info(ag.query.heuristic).name, double(ag.query.reach), double(m[0]) / steps, double(m[1]) / steps,
                   double(m[2]) / steps, double(m[3]) / steps, double(m[4]) / steps, double(h[8 + a]) / steps, m[5],
                   m[5] ? double(m[6]) / double(m[5]) : 0.0, m[7], double(m[10]) / steps, m[8], m[9]);
    }
  }

 private:
  unsigned ablate_;
  DeviceBuffer<unsigned long long> slots_;
  PhaseProfile::Args args_;
};

}  // namespace

std::shared_ptr<RolloutProfiler> make_rollout_profiler(unsigned ablate) { return std::make_shared<PhaseProfiler>(ablate); }

}  // namespace gmapp::exec::detail
