// gmapp_ablate — closed-loop ablations of the planner (docs/planner.md, "Ablations"): every variant
// of the MULTI ensemble and of the planner's settings runs the same seeded trials of every scene,
// and one line a variant and scene gives success, collisions, timeouts, T_M, L_min and switches.
//
//   gmapp_ablate --scenes trap,complex --trials 20 --plan-time-ms 20
//       --variant base --variant "kr=fixed.k_r=1e-3" --variant "more=add=fixed:k_r=1e-3:seeds=11,12"
//
// A variant is NAME or NAME=SPEC, SPEC a ';'-separated list of:
//   H.FIELD=V     an agent parameter of every agent with heuristic H (apf, mfi, goal, obstacle,
//                 goal_obstacle, random, fixed; `all`; `circ`: all but apf), FIELD one of k_f, r_d,
//                 r_a, eps, f_max, k_r, seed, v_max, w_max, mass, k_lin, d_lin
//   ps.FIELD=V    a PlannerSettings field: alpha, min_clearance, stall_penalty, stall_window,
//                 stall_speed, memory_weight, memory_cell, memory_dwell, memory_decay
//   agents=N      the ensemble multi_ensemble(N)
//   far=THETA     the CPU's far field with opening ratio THETA (exec::Policy::far_theta); also
//                 far_cell=M, far_exact=M, far_list=M (far_cell, far_exact, far_list_cell)
// Each line also gives the mean over trials of each trial's median cycle wall time (T_C p50): run
// with --jobs 1 on a quiet machine where it matters.
//   add=H:seeds=S1,S2,...[:FIELD=V]...  one more agent per seed, a copy of the ensemble's first
//                 agent of heuristic H with that seed and those fields
// Plan time is fixed (a trial is reproducible): --plan-time-ms.
// A tool for experiments, not part of the library.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/planner/planner.hpp"

using namespace gmapp;

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep))
    if (!cur.empty()) out.push_back(cur);
  return out;
}

float number(const std::string& v, const std::string& what) {
  try {
    std::size_t n = 0;
    const float x = std::stof(v, &n);
    if (n != v.size()) throw std::invalid_argument(v);
    return x;
  } catch (const std::exception&) {
    throw Error(what + ": '" + v + "' is not a number");
  }
}

void set_agent_field(planner::AgentConfig& a, const std::string& field, float v) {
  if (field == "k_f")
    a.params.k_f = v;
  else if (field == "r_d")
    a.params.r_d = v;
  else if (field == "r_a")
    a.params.r_a = v;
  else if (field == "eps")
    a.params.eps = v;
  else if (field == "f_max")
    a.params.f_max = v;
  else if (field == "k_r")
    a.params.k_r = v;
  else if (field == "seed")
    a.params.seed = static_cast<std::uint32_t>(v);
  else if (field == "v_max")
    a.inertia.v_max = v;
  else if (field == "w_max")
    a.inertia.w_max = v;
  else if (field == "mass")
    a.inertia.mass = v;
  else if (field == "k_lin")
    a.gains.k_lin = v;
  else if (field == "d_lin")
    a.gains.d_lin = v;
  else
    throw Error("unknown agent field '" + field + "'");
}

void set_planner_field(planner::PlannerSettings& ps, const std::string& field, float v) {
  if (field == "alpha")
    ps.alpha = v;
  else if (field == "min_clearance")
    ps.min_clearance = v;
  else if (field == "stall_penalty")
    ps.stall_penalty = v;
  else if (field == "stall_window")
    ps.stall_window = v;
  else if (field == "stall_speed")
    ps.stall_speed = v;
  else if (field == "memory_weight")
    ps.memory_weight = v;
  else if (field == "memory_cell")
    ps.memory_cell = v;
  else if (field == "memory_dwell")
    ps.memory_dwell = v;
  else if (field == "memory_decay")
    ps.memory_decay = v;
  else
    throw Error("unknown planner field '" + field + "'");
}

bool matches(const planner::AgentConfig& a, const std::string& h) {
  if (h == "all") return true;
  if (h == "circ") return a.heuristic != HeuristicId::apf;
  return a.heuristic == heuristic_from_name(h);
}

struct Variant {
  std::string name, spec;
  std::vector<planner::AgentConfig> agents;
  planner::PlannerSettings settings;
  float far = 0.0f;  ///< exec::Policy::far_theta
  exec::Policy far_policy = exec::Policy{}.with_far_field(0.0f);  ///< its other far-field fields
};

Variant make_variant(const std::string& arg, int steps) {
  Variant v;
  const std::size_t eq = arg.find('=');
  v.name = arg.substr(0, eq);
  v.spec = eq == std::string::npos ? "" : arg.substr(eq + 1);
  v.agents = planner::multi_ensemble();
  v.settings.steps = steps;
  for (const std::string& tok : split(v.spec, ';')) {
    const std::size_t e = tok.find('=');
    if (e == std::string::npos) throw Error("variant " + v.name + ": '" + tok + "' needs '='");
    const std::string key = tok.substr(0, e), val = tok.substr(e + 1);
    if (key == "far") {
      v.far = number(val, tok);
    } else if (key == "far_cell") {
      v.far_policy.far_cell = number(val, tok);
    } else if (key == "far_exact") {
      v.far_policy.far_exact = number(val, tok);
    } else if (key == "far_list") {
      v.far_policy.far_list_cell = number(val, tok);
    } else if (key == "agents") {
      v.agents = planner::multi_ensemble(static_cast<int>(number(val, tok)));
    } else if (key == "add") {
      const std::vector<std::string> parts = split(val, ':');
      if (parts.empty()) throw Error("variant " + v.name + ": add needs a heuristic");
      const HeuristicId h = heuristic_from_name(parts[0]);
      planner::AgentConfig proto;
      bool found = false;
      for (const auto& a : planner::multi_ensemble())
        if (a.heuristic == h && !found) proto = a, found = true;
      if (!found) throw Error("variant " + v.name + ": no " + parts[0] + " agent to copy");
      std::vector<std::uint32_t> seeds{proto.params.seed};
      for (std::size_t i = 1; i < parts.size(); ++i) {
        const std::size_t pe = parts[i].find('=');
        if (pe == std::string::npos) throw Error("variant " + v.name + ": '" + parts[i] + "' needs '='");
        const std::string f = parts[i].substr(0, pe), fv = parts[i].substr(pe + 1);
        if (f == "seeds") {
          seeds.clear();
          for (const std::string& s : split(fv, ',')) seeds.push_back(static_cast<std::uint32_t>(number(s, tok)));
        } else {
          set_agent_field(proto, f, number(fv, tok));
        }
      }
      for (std::uint32_t s : seeds) {
        planner::AgentConfig a = proto;
        a.params.seed = s;
        a.name = parts[0] + "_add_s" + std::to_string(s);
        v.agents.push_back(a);
      }
    } else if (key.rfind("ps.", 0) == 0) {
      set_planner_field(v.settings, key.substr(3), number(val, tok));
    } else {
      const std::size_t dot = key.find('.');
      if (dot == std::string::npos) throw Error("variant " + v.name + ": unknown key '" + key + "'");
      const std::string h = key.substr(0, dot), f = key.substr(dot + 1);
      const float x = number(val, tok);
      for (auto& a : v.agents)
        if (matches(a, h)) set_agent_field(a, f, x);
    }
  }
  return v;
}

struct Outcome {
  bool success = false, collided = false;
  float t_m = 0, l_min = 0;
  int switches = 0;
  double t_c50 = 0;  ///< median cycle wall time, ms
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Closed-loop ablations of the MULTI planner over the built-in scenes", "gmapp_ablate");
  std::string scenes_s = "trap,opening,cluttered,passage,opening2,mobile_trap,complex,bookshelf,tabletop", device = "cpu";
  std::vector<std::string> variant_args;
  int trials = 20, seed = 0, steps = 200, jobs = 1;
  float plan_ms = 20.0f;
  std::string json_path;
  app.add_option("--scenes", scenes_s, "comma-separated scenes (default: every built-in scene, the point mass)");
  app.add_option("--variant", variant_args, "NAME or NAME=SPEC (see the file's header); repeatable")->required();
  app.add_option("--trials", trials, "trials a scene (variations seed, seed+1, ...)");
  app.add_option("--seed", seed, "first variation");
  app.add_option("--steps", steps, "N_k");
  app.add_option("--plan-time-ms", plan_ms, "the fixed plan time charged to each cycle, ms");
  app.add_option("--device", device, "cpu | cuda");
  app.add_option("--jobs", jobs, "trials run side by side (threads, one planner each)");
  app.add_option("--json", json_path, "write every trial's outcome to this file");
  CLI11_PARSE(app, argc, argv);
  try {
    if (jobs < 1 || jobs > 256) throw Error("--jobs must be in [1, 256]");
    const exec::Policy policy = device == "cuda" ? exec::Policy(exec::cuda) : exec::Policy(exec::cpu_grid.with_threads(1));
    std::vector<Variant> variants;
    for (const std::string& a : variant_args) variants.push_back(make_variant(a, steps));
    const std::vector<std::string> scenes = split(scenes_s, ',');
    nlohmann::json out = nlohmann::json::array();
    for (const Variant& v : variants) {
      for (const std::string& name : scenes) {
        const eval::Scene base = eval::load_scene(name);
        std::vector<Outcome> res(static_cast<std::size_t>(trials));
        std::atomic<int> next{0};
        std::mutex err_mu;
        std::string err;
        const auto t0 = std::chrono::steady_clock::now();
        auto work = [&] {
          try {
            const exec::Policy pol = v.far > 0 ? policy.with_far_field(v.far, v.far_policy.far_cell, v.far_policy.far_exact,
                                                                       v.far_policy.far_list_cell)
                                               : policy;
            planner::Planner pl(v.agents, v.settings, pol);
            eval::SimSettings ss;
            ss.fixed_plan_time = plan_ms * 1e-3f;
            for (int k; (k = next++) < trials;) {
              const eval::Scene sc = eval::varied_scene(base, static_cast<std::uint32_t>(seed + k));
              const eval::TrialResult r = eval::simulate(sc, pl, ss);
              std::vector<double> tc = r.t_c_ms;
              std::sort(tc.begin(), tc.end());
              res[static_cast<std::size_t>(k)] =
                  Outcome{r.success, r.collided, r.t_m, r.l_min, r.switches, tc.empty() ? 0.0 : tc[tc.size() / 2]};
            }
          } catch (const std::exception& e) {
            std::lock_guard<std::mutex> lock(err_mu);
            err = e.what();
          }
        };
        std::vector<std::thread> pool;
        for (int j = 0; j < jobs; ++j) pool.emplace_back(work);
        for (auto& t : pool) t.join();
        if (!err.empty()) throw Error(v.name + " on " + name + ": " + err);
        int ok = 0, coll = 0, sw = 0;
        double tm = 0, tc = 0;
        float lmin = 1e9f;
        std::string fails;
        for (int k = 0; k < trials; ++k) {
          const Outcome& o = res[static_cast<std::size_t>(k)];
          ok += o.success;
          coll += o.collided;
          sw += o.switches;
          tc += o.t_c50;
          if (o.success) tm += o.t_m;
          lmin = std::min(lmin, o.l_min);
          if (!o.success) fails += (fails.empty() ? "" : ",") + std::to_string(seed + k) + (o.collided ? "c" : "t");
          out.push_back({{"variant", v.name},
                         {"spec", v.spec},
                         {"scene", name},
                         {"variation", seed + k},
                         {"success", o.success},
                         {"collided", o.collided},
                         {"t_m", o.t_m},
                         {"l_min", o.l_min},
                         {"switches", o.switches},
                         {"t_c_p50_ms", o.t_c50}});
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf(
            "%-14s %-12s %2d/%-2d coll %d  T_M %6.2f  L_min %7.4f  N_sw %5.1f  T_C50 %6.2f ms  (%zu agents, %.0f s) fails [%s]\n",
            v.name.c_str(), name.c_str(), ok, trials, coll, ok ? tm / ok : 0.0, lmin, static_cast<double>(sw) / trials,
            tc / trials, v.agents.size(), wall, fails.c_str());
        std::fflush(stdout);
        if (!json_path.empty()) {
          std::ofstream f(json_path);
          f << out.dump(1) << "\n";
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gmapp_ablate: %s\n", e.what());
    return 2;
  }
  return 0;
}
