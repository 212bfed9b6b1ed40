// gmapp plan / scenes / scene export.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numeric>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/exec/policy.hpp"

namespace gmapp::cli {

namespace {
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}
double mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}
}  // namespace

int run_plan(int argc, char** argv) {
  CLI::App app("Closed-loop planning trials in a scene", "gmapp plan");
  std::string scene_s, planner_s = "multi", robot = "pointmass", device = "auto", trace_path;
  int agents = 0, steps = 200, trials = 1;
  unsigned seed = 0;
  float rate = 100.0f;
  bool json = false, realtime = false, no_stall = false, fast_math = false, tune = false;
  app.add_option("--scene", scene_s, "built-in scene name (gmapp scenes) or scene JSON file")->required();
  app.add_option("--planner", planner_s, "apf | mfi | multi (default multi)");
  app.add_option("--robot", robot, "pointmass | panda (default pointmass)");
  app.add_option("--agents", agents, "use the first N agents of the planner's ensemble (default all)");
  app.add_option("--steps", steps, "rollout steps N_k (default 200)");
  app.add_option("--device", device, "cpu | cuda | auto (default auto)");
  app.add_flag("--fast-math", fast_math, "CUDA rollout kernel with FMA and approximate division/sqrt (exec::Policy::fast_math)");
  app.add_flag("--tune", tune, "CUDA rollouts: time other blocks an agent and skins at the first cycle, keep the fastest (exec::Policy::tune)");
  app.add_option("--trials", trials, "seeded trials; trial 0 is the scene's own start and goal (default 1)");
  app.add_option("--seed", seed, "first variation seed (default 0)");
  app.add_option("--rate", rate, "control rate, Hz (default 100)");
  app.add_option("--trace", trace_path, "write every cycle's rollouts, costs, choice and the executed path (JSON)");
  app.add_flag("--realtime", realtime, "pace the simulation to wall time");
  app.add_flag("--json", json, "print one JSON object");
  app.add_flag("--no-stall", no_stall, "disable the stall rule (PlannerSettings::stall_penalty = 0; docs/planner.md)");
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;

  exec::Policy policy = exec::cpu_grid;
  std::vector<planner::AgentConfig> ensemble;
  eval::Scene base;
  bool builtin = false;
  try {
    if (trials < 1 || trials > 10000) throw Error("--trials must be in [1, 10000]");
    if (steps < 2 || steps > 100000) throw Error("--steps must be in [2, 100000]");
    if (!(rate >= 1.0f && rate <= 100000.0f)) throw Error("--rate must be in [1, 100000] Hz");
    if (robot != "pointmass" && robot != "panda") throw Error("--robot must be pointmass or panda");
    policy = planner_policy(device, fast_math, tune, json, exec::cpu_grid);
    ensemble = planner::ensemble(planner_s);
    if (agents < 0 || agents > static_cast<int>(ensemble.size()))
      throw Error("--agents must be in [1, " + std::to_string(ensemble.size()) + "] for planner " + planner_s);
    if (agents > 0) ensemble.resize(static_cast<std::size_t>(agents));
    const auto& names = eval::builtin_scene_names();
    builtin = std::find(names.begin(), names.end(), scene_s) != names.end();
    base = eval::load_scene(scene_s);
    if (robot == "panda" && base.robot != "panda") {
      std::string panda_scenes;
      for (const auto& n : names)
        if (eval::builtin_scene(n).robot == "panda") panda_scenes += (panda_scenes.empty() ? "" : ", ") + n;
      throw Error("--robot panda: scene '" + base.name + "' is set up for the point mass (its start and goal are not placed for the arm); Panda scenes: " +
                  panda_scenes + ", or a scene file with \"robot\": \"panda\"");
    }
  } catch (const Error& e) {
    std::cerr << "gmapp plan: " << e.what() << "\n";
    return kExitUsage;
  }

  planner::PlannerSettings ps;
  ps.steps = steps;
  if (robot == "panda") ps.robot = planner::RobotModel::panda_at(base.robot_base);
  if (no_stall) ps.stall_penalty = 0.0f;
  eval::SimSettings ss;
  ss.control_rate = rate;
  ss.realtime = realtime;
  planner::Planner pl(ensemble, ps, policy);

  std::vector<double> t_c, t_m;
  std::vector<double> switches;
  int success = 0, collisions = 0, arm_contacts = 0;
  float l_min = std::numeric_limits<float>::infinity(), arm_l_min = std::numeric_limits<float>::infinity();
  const bool panda = robot == "panda";
  auto finite_or_null = [](float v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json trials_json = nlohmann::json::array();
  std::vector<eval::CycleTrace> trace;
  eval::TrialResult last;
  if (!json)
    std::printf("scene %s (%zu spheres%s), robot %s, planner %s (%zu agents), N_k %d, device %s, control %.0f Hz, collisions: %s\n",
                base.name.c_str(), eval::sample_scene(base, 0).size(), base.dynamic() ? ", dynamic" : "", robot.c_str(),
                planner_s.c_str(), ensemble.size(), steps, exec::is_cuda(policy.backend) ? "cuda" : "cpu", rate,
                eval::collision_checker());
  for (int k = 0; k < trials; ++k) {
    const std::uint32_t var = seed + static_cast<std::uint32_t>(k);
    const eval::Scene sc = builtin ? eval::builtin_scene(scene_s, var) : base;
    eval::TrialResult r;
    try {
      r = eval::simulate(sc, pl, ss, (k == 0 && !trace_path.empty()) ? &trace : nullptr);
    } catch (const Error& e) {
      std::cerr << "gmapp plan: trial " << k << ": " << e.what() << "\n";
      return 1;
    }
    success += r.success;
    collisions += r.collided;
    arm_contacts += r.arm_contact;
    l_min = std::min(l_min, r.l_min);
    arm_l_min = std::min(arm_l_min, r.arm_clearance);
    t_c.insert(t_c.end(), r.t_c_ms.begin(), r.t_c_ms.end());
    if (r.success) t_m.push_back(r.t_m);
    switches.push_back(r.switches);
    if (!json && k == 0 && !pl.tuning().empty())
      std::printf("%s (before trial 0's first cycle, not timed)\n", pl.tuning().c_str());
    if (!json) {
      std::printf("trial %3d: %-9s t_m %6.2f s  L_min %7.4f m  switches %3d  cycles %5d  T_C mean %.2f ms", k,
                  r.success ? "success" : (r.collided ? "collision" : "timeout"), r.t_m, r.l_min, r.switches, r.cycles,
                  mean(r.t_c_ms));
      if (panda) std::printf("  arm L_min %7.4f m%s", r.arm_clearance, r.arm_contact ? " (arm contact)" : "");
      std::printf("\n");
    }
    nlohmann::json tj = {{"success", r.success}, {"collided", r.collided}, {"t_m_s", r.t_m}, {"l_min_m", finite_or_null(r.l_min)},
                         {"switches", r.switches}, {"cycles", r.cycles}};
    if (panda) {
      tj["arm_l_min_m"] = finite_or_null(r.arm_clearance);
      tj["arm_contact"] = r.arm_contact;
    }
    trials_json.push_back(tj);
    if (k == 0) last = std::move(r);
  }
  const double rate_ok = static_cast<double>(success) / trials;
  double tm_std = 0;
  for (double v : t_m) tm_std += (v - mean(t_m)) * (v - mean(t_m));
  tm_std = t_m.size() > 1 ? std::sqrt(tm_std / static_cast<double>(t_m.size() - 1)) : 0.0;
  if (json) {
    nlohmann::json j;
    j["scene"] = base.name;
    j["planner"] = planner_s;
    j["agents"] = ensemble.size();
    j["steps"] = steps;
    j["device"] = exec::is_cuda(policy.backend) ? "cuda" : "cpu";
    j["fast_math"] = policy.fast_math;
    j["tune"] = policy.tune;
    if (!pl.tuning().empty()) j["tuning"] = pl.tuning();
    j["robot"] = robot;
    j["trials"] = trials;
    j["success_rate"] = rate_ok;
    j["collisions"] = collisions;
    j["collision_checker"] = eval::collision_checker();
    j["t_c_ms"] = {{"mean", mean(t_c)}, {"p50", percentile(t_c, 0.5)}, {"p99", percentile(t_c, 0.99)}};
    j["t_c_per_step_us"] = steps > 0 ? 1e3 * mean(t_c) / steps : 0.0;
    j["t_m_s"] = {{"mean", mean(t_m)}, {"std", tm_std}};
    j["l_min_m"] = std::isfinite(l_min) ? nlohmann::json(l_min) : nlohmann::json(nullptr);
    j["switches"] = {{"mean", mean(switches)}};
    if (panda) {
      j["arm_l_min_m"] = finite_or_null(arm_l_min);
      j["arm_contacts"] = arm_contacts;
    }
    j["per_trial"] = trials_json;
    std::cout << j.dump() << "\n";
  } else {
    std::printf("success %d/%d (%.0f%%), collisions %d, T_C mean %.2f ms p50 %.2f p99 %.2f (%.1f us/step), T_M %.2f ± %.2f s, L_min %.4f m, switches %.1f\n",
                success, trials, 100 * rate_ok, collisions, mean(t_c), percentile(t_c, 0.5), percentile(t_c, 0.99),
                1e3 * mean(t_c) / steps, mean(t_m), tm_std, l_min, mean(switches));
    if (panda)
      std::printf("whole arm (collision spheres, reported, not judged): L_min %.4f m, trials with arm contact %d/%d\n", arm_l_min,
                  arm_contacts, trials);
  }
  if (!trace_path.empty()) {
    nlohmann::json tj;
    tj["scene"] = base.name;
    tj["agents"] = nlohmann::json::array();
    for (const auto& a : ensemble) tj["agents"].push_back(a.name);
    tj["cycles"] = nlohmann::json::array();
    for (const auto& c : trace) {
      nlohmann::json cj;
      cj["t"] = c.t;
      cj["wall_ms"] = c.wall_ms;
      cj["best"] = c.best;
      cj["costs"] = nlohmann::json::array();
      for (const auto& co : c.costs)
        cj["costs"].push_back({{"goal", co.goal}, {"obs", co.obs}, {"path", co.path}, {"smooth", co.smooth}, {"total", co.total}});
      cj["rollouts"] = nlohmann::json::array();
      for (const auto& r : c.rollouts) {
        nlohmann::json pts = nlohmann::json::array();
        for (const auto& p : r) pts.push_back({p.x, p.y, p.z});
        cj["rollouts"].push_back(pts);
      }
      tj["cycles"].push_back(cj);
    }
    nlohmann::json path = nlohmann::json::array();
    for (std::size_t i = 0; i < last.path.size(); ++i)
      path.push_back({last.path[i].x, last.path[i].y, last.path[i].z, last.agent[i]});
    tj["path"] = path;
    if (panda) tj["joints"] = last.joints;
    std::ofstream f(trace_path);
    if (!f) {
      std::cerr << "gmapp plan: cannot write the trace to " << trace_path << "\n";
      return kExitUsage;
    }
    f << tj.dump() << "\n";
  }
  return 0;
}

int run_scenes(int argc, char** argv) {
  (void)argc;
  (void)argv;
  std::printf("%-12s %9s %8s %-9s %s\n", "scene", "spheres", "dynamic", "robot", "start -> goal");
  for (const auto& n : eval::builtin_scene_names()) {
    const eval::Scene s = eval::builtin_scene(n);
    std::printf("%-12s %9zu %8s %-9s (%.2f, %.2f, %.2f) -> (%.2f, %.2f, %.2f)\n", n.c_str(), eval::sample_scene(s, 0).size(),
                s.dynamic() ? "yes" : "no", s.robot.c_str(), s.start.translation.x, s.start.translation.y,
                s.start.translation.z, s.goal.translation.x, s.goal.translation.y, s.goal.translation.z);
  }
  return 0;
}

int run_scene(int argc, char** argv) {
  CLI::App app("Scene files", "gmapp scene");
  auto* exp = app.add_subcommand("export", "write a built-in scene as JSON");
  std::string name, out;
  exp->add_option("name", name, "built-in scene name")->required();
  exp->add_option("--out", out, "output file (default: standard output)");
  app.require_subcommand(1);
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  try {
    const std::string text = eval::to_scene_json(eval::builtin_scene(name));
    if (out.empty()) {
      std::cout << text;
    } else {
      std::ofstream f(out);
      if (!f) throw Error("cannot write " + out);
      f << text;
    }
  } catch (const Error& e) {
    std::cerr << "gmapp scene export: " << e.what() << "\n";
    return kExitUsage;
  }
  return 0;
}

}  // namespace gmapp::cli
