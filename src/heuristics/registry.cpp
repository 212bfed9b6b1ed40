#include "gmapp/heuristics/registry.hpp"

#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp {

const std::vector<HeuristicInfo>& heuristic_infos() {
  static const std::vector<HeuristicInfo> infos = [] {
    std::vector<HeuristicInfo> v;
#define GMAPP_X_INFO(T, id) v.push_back({HeuristicId::id, T::kName, T::kSummary, T::kDefaults, T::kUsesNeighbour, T::kUsesSeed});
    GMAPP_HEURISTICS(GMAPP_X_INFO)
#undef GMAPP_X_INFO
    return v;
  }();
  return infos;
}

const HeuristicInfo& heuristic_info(HeuristicId id) {
  const auto& v = heuristic_infos();
  const auto i = static_cast<std::size_t>(id);
  if (i >= v.size()) throw Error("unknown heuristic id " + std::to_string(i));
  return v[i];
}

HeuristicId heuristic_from_name(const std::string& name) {
  std::string valid;
  for (const auto& h : heuristic_infos()) {
    if (name == h.name) return h.id;
    valid += (valid.empty() ? "" : ", ") + std::string(h.name);
  }
  throw Error("unknown heuristic '" + name + "' (valid: " + valid + ")");
}

const std::vector<std::string>& param_names() {
  static const std::vector<std::string> names{"k_f", "r_d", "r_a", "eps", "f_max", "seed", "k_r"};
  return names;
}

namespace {
void check(bool ok, const char* name, double v, const char* rule) {
  if (!ok) throw Error(std::string("parameter ") + name + " = " + std::to_string(v) + ": " + rule);
}
}  // namespace

void validate(const HeuristicParams& p) {
  check(std::isfinite(p.k_f) && p.k_f >= 0.0f && p.k_f <= 1e6f, "k_f", p.k_f, "must be finite, in [0, 1e6]");
  check(std::isfinite(p.r_d) && p.r_d > 0.0f && p.r_d <= 1e3f, "r_d", p.r_d, "must be finite, in (0, 1000] m");
  check(std::isfinite(p.r_a) && p.r_a >= 0.0f && p.r_a <= 1e3f, "r_a", p.r_a, "must be finite, in [0, 1000] m");
  check(std::isfinite(p.eps) && p.eps >= 1e-9f && p.eps < p.r_d, "eps", p.eps, "must be finite, in [1e-9, r_d) m");
  check(std::isfinite(p.f_max) && p.f_max >= 0.0f, "f_max", p.f_max, "must be finite and >= 0 (0 = no clip)");
  check(std::isfinite(p.k_r) && p.k_r >= 0.0f && p.k_r <= 1e6f, "k_r", p.k_r, "must be finite, in [0, 1e6]");
}

void set_param(HeuristicParams& p, const std::string& name, double value) {
  if (!std::isfinite(value)) throw Error("parameter " + name + ": value is not finite");
  HeuristicParams q = p;
  if (name == "k_f")
    q.k_f = static_cast<float>(value);
  else if (name == "r_d")
    q.r_d = static_cast<float>(value);
  else if (name == "r_a")
    q.r_a = static_cast<float>(value);
  else if (name == "eps")
    q.eps = static_cast<float>(value);
  else if (name == "f_max")
    q.f_max = static_cast<float>(value);
  else if (name == "k_r")
    q.k_r = static_cast<float>(value);
  else if (name == "seed") {
    if (value < 0 || value >= 4294967296.0 || value != std::floor(value))
      throw Error("parameter seed = " + std::to_string(value) + ": must be an integer in [0, 2^32)");
    q.seed = static_cast<std::uint32_t>(value);
  } else {
    throw Error("unknown parameter '" + name + "' (valid: k_f, r_d, r_a, eps, f_max, seed, k_r)");
  }
  validate(q);
  p = q;
}

}  // namespace gmapp
