// The one place that decides which implementation runs a policy: the force backends and the
// rollout engines. A new device is one more implementation of each interface and a line here.
#include <algorithm>
#include <string>
#include <thread>

#include "force_backend.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/world/far_field.hpp"
#include "rollout_engine.hpp"

namespace gmapp::exec::detail {

std::unique_ptr<ForceBackend> make_force_backend(const Policy& policy, SimdTarget simd) {
  if (policy.threads < 0) throw Error("exec policy: threads must be >= 0 (0 = all hardware threads)");
  if (is_cuda(policy.backend)) {
    if (!cuda_available()) throw Error(std::string("exec::") + to_string(policy.backend) + ": " + cuda_unavailable_reason());
#if defined(GMAPP_WITH_CUDA)
    return make_cuda_forces(policy.backend, policy.stream);
#endif
  }
  const unsigned hw = std::thread::hardware_concurrency();
  const int threads = policy.threads > 0 ? policy.threads : std::max(1, static_cast<int>(hw));
  world::FarFieldOptions far;
  far.theta = policy.far_theta;
  far.cell = policy.far_cell;
  far.exact_radius = policy.far_exact;
  far.list_cell = policy.far_list_cell;
  world::validate(far);
  if (far.theta > 0.0f && policy.backend != Backend::cpu_grid)
    throw Error(std::string("exec policy: the far field (far_theta > 0) needs the grid backend, not '") +
                to_string(policy.backend) + "'");
  return make_cpu_forces(policy.backend, simd, threads, far);
}

std::unique_ptr<RolloutEngine> make_rollout_engine(const Policy& policy, const std::vector<planner::AgentConfig>& agents,
                                                   const RolloutSpec& spec, const RolloutOptions& gpu, ForceEngine& forces) {
  // The rollout kernel drives the point mass; the Panda's rollouts step the arm on the host and
  // query the force engine (on the GPU: the grid kernel) once per step.
#if defined(GMAPP_WITH_CUDA)
  if (policy.backend == Backend::cuda && !spec.robot.is_arm()) return make_cuda_rollouts(policy, agents, spec, gpu);
#else
  (void)policy;
#endif
  return make_cpu_rollouts(agents, spec, forces, gpu);
}

}  // namespace gmapp::exec::detail
