#include "gmapp/planner/ensemble.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <set>
#include <string>
#include <utility>

#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/fixed.hpp"
#include "gmapp/heuristics/registry.hpp"

namespace gmapp::planner {

namespace {
AgentConfig make(const std::string& name, HeuristicId h, float k_f, float r_d) {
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

/// The radical inverse of i in base b (van der Corput): 0.5, 0.25, 0.75, 0.125, ... for b = 2.
double radical_inverse(std::uint64_t i, std::uint64_t b) {
  double f = 1.0, r = 0.0;
  for (; i > 0; i /= b) {
    f /= static_cast<double>(b);
    r += f * static_cast<double>(i % b);
  }
  return r;
}

// The generated agents' parameter grid: r_d = 0.25 + 0.01·i m (i in [0, 100]) and k_f = k_ref ·
// 2^((q − 12)/8) (q in [0, 16]: 0.35 to 1.41 times the heuristic's large k_f).
constexpr int kRdLevels = 101, kKfLevels = 17, kKfRef = 12;
float grid_r_d(int i) { return static_cast<float>(0.25 + 0.01 * i); }
float grid_k_f(float k_ref, int q) { return static_cast<float>(k_ref * std::exp2((q - kKfRef) / 8.0)); }

/// The first `count` points (q, i) of the parameter grid in the order of the Halton sequence
/// (bases 3 for k_f and 2 for r_d, from index 1): every prefix spreads over the grid. Points
/// already taken (the base ensemble's large and small parameters) and repeats are skipped.
std::vector<std::pair<int, int>> parameter_points(std::size_t count) {
  std::set<std::pair<int, int>> used = {{kKfRef, 75}, {4, 5}};  // (2e-2, 1.0 m) and (1e-2, 0.3 m)
  std::vector<std::pair<int, int>> out;
  for (std::uint64_t t = 1; out.size() < count; ++t) {
    if (t > 1000000) throw Error("multi_ensemble: the parameter grid ran out");  // not reached: the grid has 1717 points
    const std::pair<int, int> p{static_cast<int>(radical_inverse(t, 3) * kKfLevels),
                                static_cast<int>(radical_inverse(t, 2) * kRdLevels)};
    if (used.insert(p).second) out.push_back(p);
  }
  return out;
}

/// The seeds of `count` more fixed agents: in front of a wall normal to the goal direction
/// ĝ = +y, a fixed agent slides along −(u − ĝ(ĝ·u)) (u its seed's vector); the base ensemble's
/// four slide towards −x, +x, +z and −z. The m-th more one aims at the angle 2π·vdc₂(m + 4) in
/// the x-z plane from +x towards +z (45°, 225°, 135°, 315°, 22.5°, ...: every prefix fills the
/// widest gaps) and takes the unused seed in [0, 2¹⁶) whose slide is nearest to it among those
/// with |u − ĝ(ĝ·u)| ≥ 0.8 (u nearly across ĝ: the current stays strong for a tilted wall), the
/// smaller seed on a tie.
std::vector<std::uint32_t> fixed_seeds(std::size_t count) {
  constexpr double kPi = 3.14159265358979323846;
  struct Candidate {
    double angle;  ///< [0, 2π)
    std::uint32_t seed;
  };
  std::vector<Candidate> c;
  for (std::uint32_t s = 0; s < (1u << 16); ++s) {
    if (s == 5 || s == 6 || s == 1 || s == 28) continue;  // the base ensemble's
    const Vec3<float> u = heuristics::FixedCurrent::agent_vector<float>(s);
    const double x = -static_cast<double>(u.x), z = -static_cast<double>(u.z);
    if (x * x + z * z < 0.64) continue;
    double a = std::atan2(z, x);
    if (a < 0.0) a += 2.0 * kPi;
    c.push_back({a, s});
  }
  std::vector<bool> taken(c.size(), false);
  std::vector<std::uint32_t> out;
  for (std::size_t m = 0; m < count; ++m) {
    const double target = 2.0 * kPi * radical_inverse(m + 4, 2);
    std::size_t best = c.size();
    double best_d = 1e300;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (taken[i]) continue;
      double d = std::fabs(c[i].angle - target);
      d = std::min(d, 2.0 * kPi - d);
      if (d < best_d || (d == best_d && c[i].seed < c[best].seed)) {
        best_d = d;
        best = i;
      }
    }
    if (best == c.size()) throw Error("multi_ensemble: out of fixed-agent seeds");
    taken[best] = true;
    out.push_back(c[best].seed);
  }
  return out;
}

/// k_f as in a name: three significant digits, the exponent without padding ("1.77e-3").
std::string kf_text(float k_f) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2e", static_cast<double>(k_f));
  const std::string s(b);
  const std::size_t e = s.find('e');
  return s.substr(0, e) + "e" + std::to_string(std::stoi(s.substr(e + 1)));
}
std::string rd_text(float r_d) {
  char b[16];
  std::snprintf(b, sizeof b, "%.2f", static_cast<double>(r_d));
  return b;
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

std::vector<AgentConfig> multi_ensemble(int n) {
  if (n < 1 || n > kMaxMultiAgents)
    throw Error("planner multi: agents must be in [1, " + std::to_string(kMaxMultiAgents) + "], got " + std::to_string(n));
  std::vector<AgentConfig> v = multi_ensemble();
  const std::size_t want = static_cast<std::size_t>(n);
  if (want <= v.size()) {
    v.resize(want);
    return v;
  }
  // Rounds of seven: one agent of each of the paper's heuristics, in its order, then a fixed one.
  constexpr HeuristicId kRound[] = {HeuristicId::apf,           HeuristicId::mfi,    HeuristicId::goal, HeuristicId::obstacle,
                                    HeuristicId::goal_obstacle, HeuristicId::random, HeuristicId::fixed};
  constexpr std::size_t kPerRound = sizeof kRound / sizeof kRound[0];
  const std::size_t extra = want - v.size(), rounds = (extra + kPerRound - 1) / kPerRound;
  const std::vector<std::pair<int, int>> points = parameter_points(rounds);
  const std::vector<std::uint32_t> seeds = fixed_seeds(rounds);
  for (std::size_t j = 0; j < rounds && v.size() < want; ++j) {
    for (HeuristicId h : kRound) {
      if (v.size() == want) break;
      const std::string base = heuristic_info(h).name;
      if (h == HeuristicId::fixed) {
        v.push_back(make(base + "_s" + std::to_string(seeds[j]), h, 2.0e-2f, 1.0f));
        v.back().params.seed = seeds[j];
        continue;
      }
      const float k_f = grid_k_f(h == HeuristicId::apf ? 2.5e-3f : 2.0e-2f, points[j].first);
      const float r_d = grid_r_d(points[j].second);
      std::string name = base + "_kf" + kf_text(k_f) + "_rd" + rd_text(r_d);
      const std::uint32_t seed = static_cast<std::uint32_t>(8 + j);  // the random agents' per-obstacle vectors
      if (h == HeuristicId::random) name += "_s" + std::to_string(seed);
      v.push_back(make(name, h, k_f, r_d));
      if (h == HeuristicId::random) v.back().params.seed = seed;
    }
  }
  return v;
}

int max_agents(const std::string& name) {
  if (name == "multi") return kMaxMultiAgents;
  if (name == "apf" || name == "mfi") return 2;
  throw Error("unknown planner '" + name + "' (valid: apf, mfi, multi)");
}

std::vector<AgentConfig> ensemble(const std::string& name) {
  if (name == "multi") return multi_ensemble();
  if (name == "apf") return apf_pair();
  if (name == "mfi") return mfi_pair();
  throw Error("unknown planner '" + name + "' (valid: apf, mfi, multi)");
}

std::vector<AgentConfig> ensemble(const std::string& name, int n) {
  if (n == 0) return ensemble(name);
  const int most = max_agents(name);
  if (n < 1 || n > most)
    throw Error("planner " + name + ": agents must be in [1, " + std::to_string(most) + "], got " + std::to_string(n));
  if (name == "multi") return multi_ensemble(n);
  std::vector<AgentConfig> v = ensemble(name);
  v.resize(static_cast<std::size_t>(n));
  return v;
}

}  // namespace gmapp::planner
