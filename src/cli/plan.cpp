// gmapp plan / scenes / scene export.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/eval/stats.hpp"
#include "gmapp/exec/policy.hpp"
#include "progress.hpp"
#include "report.hpp"
#include "rollout_env.hpp"
#include "trace.hpp"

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

void add_plan_options(CLI::App& app, PlanArgs& a) {
  app.add_option("--scene", a.scene_s, "built-in scene name (gmapp scenes) or scene JSON file")->required();
  app.add_option("--planner", a.planner_s, "apf | mfi | multi (default multi)");
  app.add_option("--robot", a.robot,
                 "pointmass | panda | urdf (the scene's URDF arm) | FILE.urdf (any serial arm, with --tip; docs/robot.md) "
                 "(default: the scene's URDF arm where it names one, else pointmass)");
  app.add_option("--tip", a.tip, "--robot FILE.urdf: the arm's last link (its control point)");
  app.add_option("--base-link", a.base_link, "--robot FILE.urdf: the arm's first link (default: the URDF's root link)");
  app.add_option("--spheres", a.robot_spheres,
                 "--robot FILE.urdf: collision spheres in cuRobo's YAML layout (default: cover the URDF's collision geometry)");
  app.add_option("--package-path", a.package_paths,
                 "--robot FILE.urdf: a folder that package://NAME/... resolves in, repeatable; then ROS_PACKAGE_PATH's");
  app.add_flag("--no-whole-body", a.no_whole_body,
               "a URDF arm's link spheres are reported, not repelled (the ablation of whole-body avoidance, docs/robot.md)");
  app.add_option("--q-start", a.q_start_s,
                 "a URDF arm's start joints q1,...,qn (default: the scene's start configuration where it has one for as many "
                 "joints, else zeros clamped into the limits)");
  a.o_agents = add_agents_option(app, a.agents);
  app.add_option("--steps", a.steps, "rollout steps N_k (default 200)");
  app.add_option("--device", a.device, "cpu | cuda | auto (default auto)");
  app.add_flag("--fast-math", a.fast_math,
               "CUDA rollout kernel with FMA and approximate division/sqrt (exec::Policy::fast_math)");
  app.add_flag("--tune", a.tune,
               "CUDA rollouts: time other blocks an agent and skins at the first cycle, keep the fastest (exec::Policy::tune)");
  app.add_option("--trials", a.trials, "seeded trials; trial 0 is the scene's own start and goal (default 1)");
  app.add_option("--seed", a.seed, "first variation seed (default 0)");
  app.add_option("--rate", a.rate, "control rate, Hz (default 100)");
  app.add_option("--plan-time", a.plan_time,
                 "measured (default: each cycle is charged its wall time) | fixed:MS (charged MS ms: trials repeat bit for "
                 "bit; the JSON then leaves the wall times out)");
  app.add_option("--trace", a.trace_path,
                 "write every trial's cycles (rollouts, costs, choice), executed path and the scene's geometry (JSON, "
                 "docs/trace.md)");
  app.add_option("--trace-trial", a.trace_trial, "trace only trial K (default: every trial)");
  app.add_option("--trace-stride", a.trace_stride, "keep every K-th rollout step in the trace (default: at most 26 points)");
  app.add_option("--report", a.report_path, "write a self-contained HTML report of the trials (3D view, docs/report.md)");
  app.add_flag("--quiet", a.quiet, "no progress lines on stderr");
  app.add_flag("--realtime", a.realtime, "pace the simulation to wall time");
  app.add_flag("--json", a.json, "print one JSON object");
  app.add_flag("--no-stall", a.no_stall, "disable the stall rule (PlannerSettings::stall_penalty = 0; docs/planner.md)");
  app.add_flag("--no-memory", a.no_memory,
               "disable the memory of visited places (PlannerSettings::memory_weight = 0; docs/planner.md)");
  app.add_option("--far-field", a.far_field,
                 "CPU: distant groups of spheres act through one aggregate, opening ratio THETA in (0, 1) (dense worlds; "
                 "exec::Policy::far_theta, docs/world.md; default 0: the exact sum)");
  add_max_spheres_option(app, a.max_spheres);
}

namespace {

/// What the options name, checked: the policy, the ensemble and the scene (throws gmapp::Error).
struct PlanSetup {
  exec::Policy policy = exec::cpu_grid;
  exec::RolloutOptions gpu;  ///< the GPU rollouts' launch options (GMAPP_CUDA_* variables)
  std::vector<planner::AgentConfig> ensemble;
  eval::Scene base;
  std::size_t spheres = 0;  ///< the base scene's world at t = 0
  float fixed_plan_time = -1.0f;  ///< s, or -1 for the measured time (--plan-time)
  std::string robot;  ///< what runs: pointmass, panda or urdf (resolve_robot)
};
std::string resolve_robot(const PlanArgs& a, eval::Scene& scene);
PlanSetup check_plan_args(const PlanArgs& a) {
  PlanSetup s;
  if (a.trials < 1 || a.trials > 10000) throw Error("--trials must be in [1, 10000]");
  if (a.steps < 2 || a.steps > 100000) throw Error("--steps must be in [2, 100000]");
  if (!(a.rate >= 1.0f && a.rate <= 100000.0f)) throw Error("--rate must be in [1, 100000] Hz");
  s.fixed_plan_time = parse_plan_time(a.plan_time);
  if (a.trace_trial < -1 || a.trace_trial >= a.trials)
    throw Error("--trace-trial must be in [0, " + std::to_string(a.trials - 1) + "] (the trials run), got " +
                std::to_string(a.trace_trial));
  if (a.trace_trial >= 0 && a.trace_path.empty() && a.report_path.empty()) throw Error("--trace-trial needs --trace or --report");
  if (a.trace_stride < 0 || a.trace_stride > 100000) throw Error("--trace-stride must be in [1, 100000] (0 = default)");
  s.policy = planner_policy(a.device, a.fast_math, a.tune, a.json, exec::cpu_grid);
  if (s.policy.backend == exec::Backend::cuda) s.gpu = tools::rollout_options_from_env(s.policy);
  if (!(a.far_field >= 0.0f && a.far_field < 1.0f))
    throw Error("--far-field must be in [0, 1), got " + std::to_string(a.far_field));
  if (a.far_field > 0.0f) {
    if (s.policy.backend != exec::Backend::cpu_grid) throw Error("--far-field is a CPU option: use it with --device cpu");
    s.policy = s.policy.with_far_field(a.far_field);
  }
  s.ensemble = ensemble_of(a.planner_s, a.o_agents, a.agents);
  s.base = eval::load_scene(a.scene_s);
  s.base.max_spheres = a.max_spheres;
  s.spheres = eval::sample_scene(s.base, 0).size();  // refuses a scene too large, before the planner is built
  s.robot = resolve_robot(a, s.base);
  return s;
}

/// Which robot runs (pointmass, panda or urdf) and, for a URDF arm, the scene set up for it: its
/// arm, start configuration and start pose (throws gmapp::Error naming the option).
std::string resolve_robot(const PlanArgs& a, eval::Scene& scene) {
  const bool file = !a.robot.empty() && a.robot != "pointmass" && a.robot != "panda" && a.robot != "urdf";
  if (!file && (!a.tip.empty() || !a.base_link.empty() || !a.robot_spheres.empty() || !a.package_paths.empty()))
    throw Error("--tip, --base-link, --spheres and --package-path name the arm of --robot FILE.urdf");
  std::string kind = a.robot.empty() ? (scene.robot == "urdf" ? "urdf" : "pointmass") : file ? "urdf" : a.robot;
  if (kind != "urdf" && !a.q_start_s.empty())
    throw Error("--q-start sets a URDF arm's start joints: use it with --robot FILE.urdf");
  if (kind != "urdf" && a.no_whole_body) throw Error("--no-whole-body is an option of a URDF arm (--robot FILE.urdf)");
  const auto arm_scenes = [] {
    std::string names;
    for (const auto& n : eval::builtin_scene_names())
      if (eval::builtin_scene(n).robot == "panda") names += (names.empty() ? "" : ", ") + n;
    return names;
  };
  if (kind == "panda" && scene.robot != "panda")
    throw Error("--robot panda: scene '" + scene.name +
                "' is set up for the point mass (its start and goal are not placed for the arm); Panda scenes: " + arm_scenes() +
                ", or a scene file with \"robot\": \"panda\"");
  if (a.robot == "urdf" && scene.robot != "urdf")
    throw Error("--robot urdf: scene '" + scene.name +
                "' names no URDF arm (\"robot\": {\"urdf\": FILE, ...}); give --robot FILE.urdf");
  if (file) {
    if (scene.robot == "pointmass")
      throw Error("--robot " + a.robot + ": scene '" + scene.name +
                  "' is set up for the point mass (its start and goal are not placed for an arm); arm scenes: " + arm_scenes() +
                  ", or a scene file with \"robot\"");
    if (a.tip.empty()) throw Error("--robot " + a.robot + " needs --tip LINK (the arm's last link)");
    const std::vector<double> panda_q(scene.q_start.begin(), scene.q_start.end());
    const bool had_arm = scene.robot == "urdf";
    const std::vector<double> scene_q = had_arm ? scene.arm_q_start : panda_q;
    scene.arm = eval::load_scene_arm(a.robot, a.tip, a.base_link, a.robot_spheres, with_ros_package_path(a.package_paths),
                                     scene.robot_base);
    scene.robot = "urdf";
    const robot::Chain<double>& c = scene.arm.arm->chain();
    scene.arm_q_start.clear();
    bool fits = static_cast<int>(scene_q.size()) == c.num_joints;
    for (int i = 0; fits && i < c.num_joints; ++i)
      fits = scene_q[static_cast<std::size_t>(i)] >= c.lower[i] && scene_q[static_cast<std::size_t>(i)] <= c.upper[i];
    if (fits)
      scene.arm_q_start = scene_q;
    else
      for (int i = 0; i < c.num_joints; ++i) scene.arm_q_start.push_back(std::clamp(0.0, c.lower[i], c.upper[i]));
  }
  if (kind == "urdf") {
    if (!a.q_start_s.empty()) {
      scene.arm_q_start = parse_numbers("--q-start", a.q_start_s, {static_cast<std::size_t>(scene.arm.arm->joints())});
      scene.arm.arm->validate(scene.arm_q_start, "--q-start");
    }
    scene.start = scene.arm.arm->pose(scene.arm_q_start);
  }
  return kind;
}

/// Whether an arm runs (the Panda or a URDF arm): its whole-arm clearance is reported.
bool arm_runs(const PlanArgs& a) { return a.robot_kind == "panda" || a.robot_kind == "urdf"; }

nlohmann::json finite_or_null(float v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

/// The trials' results, summed.
struct PlanSummary {
  std::vector<double> t_c, t_m, switches;
  int success = 0, collisions = 0, arm_contacts = 0;
  float l_min = std::numeric_limits<float>::infinity(), arm_l_min = std::numeric_limits<float>::infinity();
  nlohmann::json trials_json = nlohmann::json::array();
};

const char* outcome(const eval::TrialResult& r) { return r.success ? "success" : (r.collided ? "collision" : "timeout"); }

/// Trial k's line of the JSON's per_trial.
nlohmann::json trial_json(const PlanArgs& a, const eval::Scene& sc, std::uint32_t variation, const eval::TrialResult& r) {
  const auto& p = sc.start.translation;
  const auto& g = sc.goal.translation;
  nlohmann::json tj = {{"variation", variation},
                       {"start", {p.x, p.y, p.z}},
                       {"goal", {g.x, g.y, g.z}},
                       {"success", r.success},
                       {"collided", r.collided},
                       {"t_m_s", r.t_m},
                       {"l_min_m", finite_or_null(r.l_min)},
                       {"switches", r.switches},
                       {"cycles", r.cycles}};
  if (arm_runs(a)) {
    tj["arm_l_min_m"] = finite_or_null(r.arm_clearance);
    tj["arm_contact"] = r.arm_contact;
  }
  return tj;
}

/// Adds trial k's result to the summary and prints its line.
void add_trial(const PlanArgs& a, planner::Planner& pl, int k, const eval::TrialResult& r, nlohmann::json tj, PlanSummary& sum) {
  const bool panda = arm_runs(a);
  sum.success += r.success;
  sum.collisions += r.collided;
  sum.arm_contacts += r.arm_contact;
  sum.l_min = std::min(sum.l_min, r.l_min);
  sum.arm_l_min = std::min(sum.arm_l_min, r.arm_clearance);
  sum.t_c.insert(sum.t_c.end(), r.t_c_ms.begin(), r.t_c_ms.end());
  if (r.success) sum.t_m.push_back(r.t_m);
  sum.switches.push_back(r.switches);
  if (!a.json && k == 0 && !pl.tuning().empty())
    std::printf("%s (before trial 0's first cycle, not timed)\n", pl.tuning().c_str());
  if (!a.json) {
    std::printf("trial %3d: %-9s t_m %6.2f s  L_min %7.4f m  switches %3d  cycles %5d  T_C mean %.2f ms", k, outcome(r), r.t_m,
                r.l_min, r.switches, r.cycles, mean(r.t_c_ms));
    if (panda) std::printf("  arm L_min %7.4f m%s", r.arm_clearance, r.arm_contact ? " (arm contact)" : "");
    std::printf("\n");
    std::fflush(stdout);
  }
  sum.trials_json.push_back(std::move(tj));
}

double t_m_std(const std::vector<double>& t_m) {
  double v = 0;
  for (double x : t_m) v += (x - mean(t_m)) * (x - mean(t_m));
  return t_m.size() > 1 ? std::sqrt(v / static_cast<double>(t_m.size() - 1)) : 0.0;
}

nlohmann::json plan_json(const PlanArgs& a, const PlanSetup& s, const std::string& tuning, const PlanSummary& sum) {
  const bool measured = s.fixed_plan_time < 0.0f;
  nlohmann::json j;
  j["scene"] = s.base.name;
  j["planner"] = a.planner_s;
  j["agents"] = s.ensemble.size();
  j["steps"] = a.steps;
  j["device"] = exec::is_cuda(s.policy.backend) ? "cuda" : "cpu";
  j["fast_math"] = s.policy.fast_math;
  j["far_field"] = s.policy.far_theta;
  j["tune"] = s.policy.tune;
  if (!tuning.empty() && measured) j["tuning"] = tuning;
  j["robot"] = a.robot_kind;
  if (a.robot_kind == "urdf") {
    j["urdf"] = s.base.arm.urdf;
    j["tip"] = s.base.arm.tip;
    j["joints"] = s.base.arm.arm->joints();
    j["whole_body"] = !a.no_whole_body;
  }
  j["trials"] = a.trials;
  j["seed"] = a.seed;
  j["plan_time"] = a.plan_time;
  j["success_rate"] = static_cast<double>(sum.success) / a.trials;
  const eval::Interval ci = eval::wilson_interval(sum.success, a.trials);
  j["success_ci95"] = {ci.lo, ci.hi};
  j["collisions"] = sum.collisions;
  j["collision_checker"] = eval::collision_checker();
  // Wall times only where they steer the trials: with a fixed plan time the JSON is the same on
  // every run.
  if (measured) {
    j["t_c_ms"] = {{"mean", mean(sum.t_c)}, {"p50", percentile(sum.t_c, 0.5)}, {"p99", percentile(sum.t_c, 0.99)}};
    j["t_c_per_step_us"] = a.steps > 0 ? 1e3 * mean(sum.t_c) / a.steps : 0.0;
  }
  j["t_m_s"] = {{"mean", mean(sum.t_m)}, {"std", t_m_std(sum.t_m)}};
  j["l_min_m"] = std::isfinite(sum.l_min) ? nlohmann::json(sum.l_min) : nlohmann::json(nullptr);
  j["switches"] = {{"mean", mean(sum.switches)}};
  if (arm_runs(a)) {
    j["arm_l_min_m"] = finite_or_null(sum.arm_l_min);
    j["arm_contacts"] = sum.arm_contacts;
  }
  j["per_trial"] = sum.trials_json;
  if (!a.trace_path.empty()) j["trace"] = a.trace_path;
  if (!a.report_path.empty()) j["report"] = a.report_path;
  return j;
}

void print_plan_table(const PlanArgs& a, const PlanSummary& sum) {
  const eval::Interval ci = eval::wilson_interval(sum.success, a.trials);
  std::printf(
      "success %d/%d (%.0f%%, 95%% CI %.0f–%.0f%%), collisions %d, T_C mean %.2f ms p50 %.2f p99 %.2f (%.1f us/step), T_M %.2f "
      "± %.2f s, L_min %.4f m, switches %.1f\n",
      sum.success, a.trials, 100.0 * sum.success / a.trials, 100.0 * ci.lo, 100.0 * ci.hi, sum.collisions, mean(sum.t_c),
      percentile(sum.t_c, 0.5), percentile(sum.t_c, 0.99), 1e3 * mean(sum.t_c) / a.steps, mean(sum.t_m), t_m_std(sum.t_m),
      sum.l_min, mean(sum.switches));
  if (arm_runs(a))
    std::printf("whole arm (collision spheres, reported, not judged): L_min %.4f m, trials with arm contact %d/%d\n",
                sum.arm_l_min, sum.arm_contacts, a.trials);
}

/// A file opened before the first trial, so that a path that cannot be written is refused before
/// minutes of trials; written at the end.
std::ofstream open_output(const std::string& option, const std::string& path) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(option + ": cannot write " + path);
  return f;
}

/// The trials of `a`: the setup, every trial's result and the tuning line. Prints the header and a
/// line a trial unless a.json, progress on stderr unless a.quiet. Writes --trace and --report.
/// Throws gmapp::Error (a trial's with its number).
struct PlanRun {
  PlanSetup setup;
  PlanSummary sum;
  std::string tuning;
};
PlanRun run_trials(PlanArgs& a) {
  PlanRun run;
  PlanSetup& s = run.setup;
  s = check_plan_args(a);
  a.robot_kind = s.robot;
  std::ofstream trace_file, report_file;
  if (!a.trace_path.empty()) trace_file = open_output("--trace", a.trace_path);
  if (!a.report_path.empty()) {
    check_report_available();
    report_file = open_output("--report", a.report_path);
  }
  const bool tracing = trace_file.is_open() || report_file.is_open();
  planner::PlannerSettings ps;
  ps.steps = a.steps;
  ps.gpu = s.gpu;
  if (a.robot_kind == "panda") ps.robot = planner::RobotModel::panda_at(s.base.robot_base);
  if (a.robot_kind == "urdf") {
    ps.robot = planner::RobotModel::chain_arm(s.base.arm.arm);
    ps.robot.whole_body.enabled = !a.no_whole_body;
  }
  if (a.no_stall) ps.stall_penalty = 0.0f;
  if (a.no_memory) ps.memory_weight = 0.0f;
  eval::SimSettings ss;
  ss.control_rate = a.rate;
  ss.realtime = a.realtime;
  ss.fixed_plan_time = s.fixed_plan_time;
  planner::Planner pl(s.ensemble, ps, s.policy);
  if (!a.json)
    std::printf(
        "scene %s (%zu spheres%s), robot %s, planner %s (%zu agents), N_k %d, device %s, control %.0f Hz, plan time %s, "
        "collisions: %s\n",
        s.base.name.c_str(), s.spheres, s.base.dynamic() ? ", dynamic" : "", a.robot_kind.c_str(), a.planner_s.c_str(),
        s.ensemble.size(), a.steps, exec::is_cuda(s.policy.backend) ? "cuda" : "cpu", a.rate, a.plan_time.c_str(),
        eval::collision_checker());
  // On a terminal the text lines are the progress; elsewhere (and with --json) stderr has it.
  Progress progress("gmapp plan: trial", a.trials, !a.quiet && (a.json || !isatty(STDOUT_FILENO)), !a.quiet);
  TraceRecorder rec(a.steps, a.trace_stride > 0 ? a.trace_stride : default_stride(a.steps));
  for (int k = 0; k < a.trials; ++k) {
    const std::uint32_t var = a.seed + static_cast<std::uint32_t>(k);
    const bool traced = tracing && (a.trace_trial < 0 || a.trace_trial == k);
    eval::TrialResult r;
    eval::Scene sc;
    try {
      sc = eval::varied_scene(s.base, var);
      sc.max_spheres = a.max_spheres;
      if (traced) rec.begin(k, var, sc);
      int cycles = 0;
      ss.on_cycle = [&](const planner::PlanResult& plan, float t, double wall_ms) {
        if (traced) rec.on_cycle(plan, t, wall_ms);
        char b[96];
        std::snprintf(b, sizeof b, "t = %.1f s simulated, %d cycles", static_cast<double>(t), ++cycles);
        progress.live(k, b);
      };
      r = eval::simulate(sc, pl, ss);
    } catch (const Error& e) {
      throw Error("trial " + std::to_string(k) + ": " + e.what());
    }
    nlohmann::json tj = trial_json(a, sc, var, r);
    if (traced) rec.end(r, tj);
    add_trial(a, pl, k, r, tj, run.sum);
    progress.done(k, std::string(outcome(r)) + " (variation " + std::to_string(var) + ")");
  }
  run.tuning = pl.tuning();
  if (tracing) {
    TraceHeader h;
    h.scene = &s.base;
    const world::SphereWorld w0 = eval::sample_scene(s.base, 0.0f);
    h.world = &w0;
    h.agents = s.ensemble;
    h.steps = a.steps;
    h.dt = ps.dt;
    h.control_dt = 1.0f / a.rate;
    h.plan_time = a.plan_time;
    h.wall_times = s.fixed_plan_time < 0.0f;
    nlohmann::json trace = trace_json(h, rec);
    if (trace_file.is_open()) {
      trace_file << trace.dump() << "\n";
      if (!trace_file) throw Error("--trace: writing " + a.trace_path + " failed");
    }
    if (report_file.is_open()) {
      nlohmann::json data;
      data["kind"] = "plan";
      data["title"] = "gmapp plan: " + s.base.name + ", " + a.planner_s + ", N_k " + std::to_string(a.steps);
      data["summary"] = plan_json(a, s, run.tuning, run.sum);
      data["trace"] = std::move(trace);
      report_file << report_html(data);
      if (!report_file) throw Error("--report: writing " + a.report_path + " failed");
    }
  }
  return run;
}

}  // namespace

CLI::Option* add_agents_option(CLI::App& app, int& agents) {
  return app.add_option("--agents", agents,
                        "the first N agents of the planner's ensemble: multi N in [1, " +
                            std::to_string(planner::kMaxMultiAgents) +
                            "] (the first 16 its default set, then generated agents, docs/planner.md), apf and mfi N in [1, "
                            "2] (default: multi 16, apf and mfi 2)");
}

std::vector<planner::AgentConfig> ensemble_of(const std::string& name, const CLI::Option* given, int n) {
  const int most = planner::max_agents(name);  // names the valid planners
  if (given == nullptr || given->count() == 0) return planner::ensemble(name);
  if (n < 1 || n > most)
    throw Error("--agents must be in [1, " + std::to_string(most) + "] for planner " + name + ", got " + std::to_string(n));
  return planner::ensemble(name, n);
}

float parse_plan_time(const std::string& text) {
  if (text == "measured") return -1.0f;
  if (text.rfind("fixed:", 0) == 0) {
    const double ms = parse_numbers("--plan-time", text.substr(6), {1})[0];
    if (!(ms >= 0.0 && ms <= 10000.0)) throw Error("--plan-time fixed:MS: MS must be in [0, 10000] ms, got " + text.substr(6));
    return static_cast<float>(ms * 1e-3);
  }
  throw Error("--plan-time must be measured or fixed:MS (e.g. fixed:5), got '" + text + "'");
}

nlohmann::json plan_result(PlanArgs a) {
  a.json = true;  // no lines on stdout
  const PlanRun run = run_trials(a);
  return plan_json(a, run.setup, run.tuning, run.sum);
}

int run_plan(int argc, char** argv) {
  CLI::App app("Closed-loop planning trials in a scene", "gmapp plan");
  PlanArgs a;
  add_plan_options(app, a);
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  PlanRun run;
  try {
    run = run_trials(a);
  } catch (const Error& e) {
    std::cerr << "gmapp plan: " << e.what() << "\n";
    return kExitUsage;
  }
  if (a.json)
    std::cout << plan_json(a, run.setup, run.tuning, run.sum).dump() << "\n";
  else
    print_plan_table(a, run.sum);
  if (!a.json && !a.trace_path.empty()) std::printf("wrote the trace %s\n", a.trace_path.c_str());
  if (!a.json && !a.report_path.empty()) std::printf("wrote the report %s\n", a.report_path.c_str());
  return 0;
}

nlohmann::json scenes_result() {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& n : eval::builtin_scene_names()) {
    const eval::Scene s = eval::builtin_scene(n);
    const auto& a = s.start.translation;
    const auto& b = s.goal.translation;
    j.push_back({{"name", n},
                 {"spheres", eval::sample_scene(s, 0).size()},
                 {"dynamic", s.dynamic()},
                 {"robot", s.robot},
                 {"start", {a.x, a.y, a.z}},
                 {"goal", {b.x, b.y, b.z}}});
  }
  return j;
}

int run_scenes(int argc, char** argv) {
  CLI::App app("List the built-in scenes", "gmapp scenes");
  bool json = false;
  app.add_flag("--json", json, "print JSON");
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  const nlohmann::json j = scenes_result();
  if (json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("%-12s %9s %8s %-9s %s\n", "scene", "spheres", "dynamic", "robot", "start -> goal");
  for (const auto& s : j) {
    const auto v = [&](const char* k, int i) { return s[k][i].get<double>(); };
    std::printf("%-12s %9zu %8s %-9s (%.2f, %.2f, %.2f) -> (%.2f, %.2f, %.2f)\n", s["name"].get<std::string>().c_str(),
                s["spheres"].get<std::size_t>(), s["dynamic"].get<bool>() ? "yes" : "no", s["robot"].get<std::string>().c_str(),
                v("start", 0), v("start", 1), v("start", 2), v("goal", 0), v("goal", 1), v("goal", 2));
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
