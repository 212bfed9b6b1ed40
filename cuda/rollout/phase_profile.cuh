// The tools' probe of the rollout kernel (probe.cuh): every phase of every step in SM cycles,
// the list gathers, the steps that walked the grid, and the parts of the step a mask leaves out.
// Compiled only into the tools' profile (profile.cu, profile_fast.cu).
#pragma once

#include "launch.cuh"
#include "probe.cuh"

namespace gmapp::exec::detail {

constexpr int kProfileSlots = 11;
/// Where agent a's slots begin in a profile of n agents: [0, 5) agent 0's phase sums; 5, 6: agent
/// 0's loop in cycles and in globaltimer ns; [8, 8 + n) every agent's loop in cycles; then
/// kProfileSlots an agent: its five phase sums, list gathers, their cycles, the steps its leader's
/// block walked the grid, the cycles before the loop (barrier set-up, parameters) and after it
/// (the final cluster barrier and the cost summation), and the sum over the steps of the list
/// entries a thread visited (uniform in a block; the leader's).
__host__ __device__ constexpr std::size_t profile_at(int n, int a) {
  return 8 + static_cast<std::size_t>(n) + static_cast<std::size_t>(kProfileSlots) * a;
}

struct PhaseProfile {
  struct Args {
    unsigned long long* slots = nullptr;  ///< profile_at(n, n) of them, device memory
    int n_agents = 0;
    unsigned ablate = 0;  ///< StepPart bits left out
  };
  __device__ PhaseProfile(const Args& a, int agent, bool leader) : a_(a), agent_(agent), leader_(leader), entry_(sm_clock()) {}
  __device__ bool keeps(StepPart p) const { return (a_.ablate & static_cast<unsigned>(p)) == 0u; }
  __device__ void loop_begin() {
    if (!leader_) return;
    loop_c0_ = sm_clock();
    loop_t0_ = global_ns();  // ns
  }
  __device__ void mark(StepMark m) {
    const int i = static_cast<int>(m);
    c_[i] = sm_clock();
    if (m == StepMark::end)
      for (int p = 0; p < 5; ++p) phase_[p] += static_cast<unsigned long long>(c_[p + 1] - c_[p]);
  }
  __device__ void gather_begin() { g0_ = sm_clock(); }
  __device__ void gather_end() {
    ++gathers_;
    gather_cycles_ += static_cast<unsigned long long>(sm_clock() - g0_);
  }
  __device__ void sphere_work(bool walked, int iters) {
    walks_ += walked ? 1u : 0u;
    trips_ += iters > 0 ? static_cast<unsigned long long>(iters) : 0ull;
  }
  __device__ void loop_end() {
    if (!leader_) return;
    unsigned long long* const p = a_.slots;
    p[8 + agent_] = static_cast<unsigned long long>(sm_clock() - loop_c0_);
    unsigned long long* const s = p + profile_at(a_.n_agents, agent_);
    for (int i = 0; i < 5; ++i) s[i] = phase_[i];
    s[5] = gathers_;
    s[6] = gather_cycles_;
    s[7] = walks_;
    s[8] = static_cast<unsigned long long>(loop_c0_ - entry_);
    s[10] = trips_;
    if (agent_ == 0) {
      for (int i = 0; i < 5; ++i) p[i] = phase_[i];
      p[5] = p[8];
      p[6] = global_ns() - loop_t0_;
    }
  }
  __device__ void tail_begin() { tail_c_ = sm_clock(); }
  __device__ void tail_end() {
    if (leader_) a_.slots[profile_at(a_.n_agents, agent_) + 9] = static_cast<unsigned long long>(sm_clock() - tail_c_);
  }

 private:
  Args a_;
  int agent_;
  bool leader_;
  long long entry_, loop_c0_ = 0, g0_ = 0, tail_c_ = 0;
  long long c_[6] = {0, 0, 0, 0, 0, 0};
  unsigned long long loop_t0_ = 0, phase_[5] = {0, 0, 0, 0, 0};
  unsigned long long gathers_ = 0, gather_cycles_ = 0, walks_ = 0, trips_ = 0;
};

/// The profile's kernel sets (profile.cu: IEEE; profile_fast.cu: fast math).
const RolloutKernels& profile_kernels_ieee();
const RolloutKernels& profile_kernels_fast();

}  // namespace gmapp::exec::detail
