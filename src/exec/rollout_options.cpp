#include "gmapp/exec/rollout_options.hpp"

#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp::exec {

namespace {
bool cluster_size(int b) { return b == 1 || b == 2 || b == 4 || b == 8 || b == 16; }
}  // namespace

void validate(const RolloutOptions& o, std::size_t agents) {
  const std::string at = "GPU rollout options: ";
  if (o.threads != 256 && o.threads != 384 && o.threads != 512)
    throw Error(at + "threads must be 256, 384 or 512, got " + std::to_string(o.threads));
  if (o.skin && !(*o.skin >= 0.0f && *o.skin <= 1.0f))
    throw Error(at + "skin must be in [0, 1] m, got " + std::to_string(*o.skin));
  if (o.lead && !(*o.lead >= 0.0f && *o.lead <= 1.0f))
    throw Error(at + "lead must be in [0, 1] skins, got " + std::to_string(*o.lead));
  if (o.blocks_per_agent != 0 && !cluster_size(o.blocks_per_agent))
    throw Error(at + "blocks_per_agent must be 0 (planned), 1, 2, 4, 8 or 16, got " + std::to_string(o.blocks_per_agent));
  if (!o.blocks_plan.empty()) {
    if (o.blocks_per_agent != 0) throw Error(at + "blocks_plan and blocks_per_agent exclude each other");
    if (agents != 0 && o.blocks_plan.size() != agents)
      throw Error(at + "blocks_plan must list " + std::to_string(agents) + " block counts, one an agent, got " +
                  std::to_string(o.blocks_plan.size()));
    for (std::size_t i = 0; i < o.blocks_plan.size(); ++i)
      if (!cluster_size(o.blocks_plan[i]))
        throw Error(at + "blocks_plan[" + std::to_string(i) + "] must be 1, 2, 4, 8 or 16, got " +
                    std::to_string(o.blocks_plan[i]));
  }
  if (o.list_slots != 0 && (o.list_slots < 512 || o.list_slots > 65536))
    throw Error(at + "list_slots must be 0 (as the device allows) or in [512, 65536], got " + std::to_string(o.list_slots));
  if (o.walk_ranks > 0xffffu) throw Error(at + "walk_ranks must be a mask of ranks 0-15 (0 to 0xffff)");
}

bool detail::take_injected_failure(const RolloutOptions& o) {
  if (!o.inject_failures) return false;
  int n = o.inject_failures->load();
  while (n > 0)
    if (o.inject_failures->compare_exchange_weak(n, n - 1)) return true;
  return false;
}

}  // namespace gmapp::exec
