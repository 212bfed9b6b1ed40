#include "gmapp/planner/ensemble.hpp"

#include <cstdint>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/registry.hpp"

namespace gmapp::planner {

namespace {
AgentConfig make(const char* name, HeuristicId h, float k_f, float r_d) {
  AgentConfig a;
  a.name = name;
  a.heuristic = h;
  a.params = heuristic_info(h).defaults;
  a.params.k_f = k_f;
  a.params.r_d = r_d;
  a.params.r_a = 0.02f;
  a.params.f_max = 100.0f;  // the public evaluation's force clip
  a.params.seed = 7;
  a.params.k_r = 0.0f;  // measured: the repulsion lowered MULTI's success in trap and opening2 (docs/planner.md)
  a.gains = AttractorGains{1.0f, 1.0f, 2.5f, 2.5f};
  a.inertia = Inertia{0.5f, 0.5f, 1.0f, 3.0f};
  return a;
}
}  // namespace

std::vector<AgentConfig> apf_pair() {
  return {make("apf_large", HeuristicId::apf, 2.5e-3f, 1.0f), make("apf_small", HeuristicId::apf, 1.0e-3f, 0.33f)};
}
std::vector<AgentConfig> mfi_pair() {
  return {make("mfi_large", HeuristicId::mfi, 2.0e-2f, 1.0f), make("mfi_small", HeuristicId::mfi, 1.0e-2f, 0.3f)};
}
std::vector<AgentConfig> multi_ensemble() {
  std::vector<AgentConfig> v = apf_pair();
  for (const auto& a : mfi_pair()) v.push_back(a);
  v.push_back(make("goal_large", HeuristicId::goal, 2.0e-2f, 1.0f));
  v.push_back(make("goal_small", HeuristicId::goal, 1.0e-2f, 0.3f));
  v.push_back(make("obstacle_large", HeuristicId::obstacle, 2.0e-2f, 1.0f));
  v.push_back(make("obstacle_small", HeuristicId::obstacle, 1.0e-2f, 0.3f));
  v.push_back(make("goal_obstacle_large", HeuristicId::goal_obstacle, 2.0e-2f, 1.0f));
  v.push_back(make("goal_obstacle_small", HeuristicId::goal_obstacle, 1.0e-2f, 0.3f));
  v.push_back(make("random_large", HeuristicId::random, 2.0e-2f, 1.0f));
  v.push_back(make("random_small", HeuristicId::random, 1.0e-2f, 0.3f));
  const struct {
    const char* name;
    std::uint32_t seed;
  } fixed[] = {{"fixed_mx", 5}, {"fixed_px", 6}, {"fixed_pz", 1}, {"fixed_mz", 28}};
  for (const auto& f : fixed) {
    v.push_back(make(f.name, HeuristicId::fixed, 2.0e-2f, 1.0f));
    v.back().params.seed = f.seed;
  }
  return v;
}
std::vector<AgentConfig> ensemble(const std::string& name) {
  if (name == "multi") return multi_ensemble();
  if (name == "apf") return apf_pair();
  if (name == "mfi") return mfi_pair();
  throw Error("unknown planner '" + name + "' (valid: apf, mfi, multi)");
}

}  // namespace gmapp::planner
