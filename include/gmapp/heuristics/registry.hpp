// gmapp/heuristics/registry.hpp — run-time names, summaries and defaults of the heuristics.
#pragma once

#include <string>
#include <vector>

#include "gmapp/heuristics/list.hpp"

namespace gmapp {

struct HeuristicInfo {
  HeuristicId id;
  const char* name;
  const char* summary;
  HeuristicParams defaults;
  bool uses_neighbour;  ///< needs the per-sphere nearest-neighbour offsets of the snapshot
  bool uses_seed;
};

/// All heuristics, in list order.
const std::vector<HeuristicInfo>& heuristic_infos();
const HeuristicInfo& heuristic_info(HeuristicId id);
/// Throws gmapp::Error naming the unknown name and listing the valid ones.
HeuristicId heuristic_from_name(const std::string& name);

/// Sets one parameter by name ("k_f", "r_d", "r_a", "eps", "f_max", "seed", "k_r"). Throws gmapp::Error
/// for an unknown name or a value out of range: k_f and k_r in [0, 1e6], r_d in (0, 1000] m,
/// r_a in [0, 1000] m, eps in [1e-9, r_d) m, f_max finite and >= 0, seed an integer in [0, 2^32);
/// every value finite.
void set_param(HeuristicParams& p, const std::string& name, double value);
/// Throws gmapp::Error if p is not valid (the same rules as set_param).
void validate(const HeuristicParams& p);
/// Parameter names in display order.
const std::vector<std::string>& param_names();

}  // namespace gmapp
