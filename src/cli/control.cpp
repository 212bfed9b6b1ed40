// gmapp control: the planning and control threads in real time on a scene, with tick statistics.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/planner/realtime.hpp"
#include "rollout_env.hpp"

namespace gmapp::cli {

void add_control_options(CLI::App& app, ControlArgs& a) {
  app.add_option("--scene", a.scene_s, "built-in scene name or scene JSON file")->required();
  app.add_option("--planner", a.planner_s, "apf | mfi | multi (default multi)");
  a.o_agents = add_agents_option(app, a.agents);
  app.add_option("--rate", a.rate, "control rate, Hz (default 1000)");
  app.add_option("--ticks", a.ticks, "control ticks to run (default 100000)");
  app.add_option("--steps", a.steps, "rollout steps N_k (default 200)");
  app.add_option("--device", a.device, "planner device: cpu | cuda | auto (default cpu)");
  app.add_flag("--fast-math", a.fast_math,
               "CUDA rollout kernel with FMA and approximate division/sqrt (exec::Policy::fast_math)");
  app.add_flag("--tune", a.tune,
               "CUDA rollouts: time other blocks an agent and skins at the first cycle, keep the fastest (exec::Policy::tune)");
  app.add_option("--cpu", a.cpu, "pin the control thread to this CPU (default: none)");
  app.add_option("--spin-us", a.spin_us,
                 "spin this long before each deadline instead of sleeping, us (default 100; one period = never sleep)");
  app.add_flag("--no-fifo", a.no_fifo, "do not ask for SCHED_FIFO");
  app.add_option("--max-plan-age", a.max_plan_age, "s: an older plan no longer steers, the robot brakes to a stop (default 0.5)");
  app.add_option("--plan-budget", a.plan_budget, "s: a planning cycle running longer is reported (default 0.1)");
  app.add_option("--max-world-age", a.max_world_age,
                 "s: no new world for this long brakes the robot (default 0.25 for dynamic scenes, 0 = never for static ones)");
  app.add_flag("--json", a.json, "print one JSON object");
  app.add_flag("--quiet", a.quiet, "no progress lines on stderr (one every 10 s)");
  add_max_spheres_option(app, a.max_spheres);
}

nlohmann::json control_result(const ControlArgs& a, bool quiet) {
  if (!(a.rate >= 1.0f && a.rate <= 20000.0f)) throw Error("--rate must be in [1, 20000] Hz");
  if (a.ticks < 1 || a.ticks > 100000000) throw Error("--ticks must be in [1, 1e8]");
  if (a.steps < 2 || a.steps > 100000) throw Error("--steps must be in [2, 100000]");
  if (!(a.spin_us >= 0.0) || a.spin_us * 1e-6 > 1.0 / a.rate) throw Error("--spin-us must be in [0, one control period]");
  // The other core stays with the control thread.
  exec::Policy policy = planner_policy(a.device, a.fast_math, a.tune, quiet, exec::cpu_grid.with_threads(1));
  exec::RolloutOptions gpu;  // the GPU rollouts' launch options (GMAPP_CUDA_*)
  if (policy.backend == exec::Backend::cuda) gpu = tools::rollout_options_from_env(policy);
  const std::vector<planner::AgentConfig> ens = ensemble_of(a.planner_s, a.o_agents, a.agents);
  eval::Scene scene = eval::load_scene(a.scene_s);
  scene.max_spheres = a.max_spheres;

  planner::PlannerSettings ps;
  ps.steps = a.steps;
  ps.gpu = gpu;
  planner::Planner pl(ens, ps, policy);
  planner::RealtimeSettings rs;
  rs.control_rate = a.rate;
  rs.realtime_priority = !a.no_fifo;
  rs.control_cpu = a.cpu;
  rs.spin = a.spin_us * 1e-6;
  rs.max_recorded_ticks = static_cast<std::size_t>(a.ticks);
  rs.max_plan_age = a.max_plan_age;
  rs.plan_budget = a.plan_budget;
  rs.max_world_age = a.max_world_age >= 0.0 ? a.max_world_age : (scene.dynamic() ? 0.25 : 0.0);
  // A GPU that fails mid-run: after three failed cycles the planner goes on on the CPU.
  if (exec::is_cuda(policy.backend)) rs.fallback = exec::cpu_grid.with_threads(1);
  const world::SnapshotPtr first = world::make_snapshot(eval::sample_scene(scene, 0.0f));
  planner::AgentState s;
  s.pose = scene.start;
  if (pl.tune_pending()) {  // --tune: before the loop, so that its cycle statistics do not carry it
    pl.set_world(first);
    pl.tune(s, scene.goal);
    if (!quiet) std::printf("%s\n", pl.tuning().c_str());
  }
  planner::RealtimeLoop loop(pl, rs);
  loop.set_world(first);
  if (!quiet)
    std::printf("scene %s, planner %s (%zu agents x %d steps, %s), control %.0f Hz for %ld ticks...\n", scene.name.c_str(),
                a.planner_s.c_str(), ens.size(), a.steps, exec::is_cuda(policy.backend) ? "cuda" : "cpu", a.rate, a.ticks);
  const auto t0 = std::chrono::steady_clock::now();
  loop.start(s, scene.goal);
  double next_sense = 1.0 / 30.0, next_report = 10.0;
  std::size_t faults_shown = 0;
  const auto show_faults = [&] {
    if (quiet) return;
    const std::vector<planner::FaultEvent> ev = loop.faults();
    for (; faults_shown < ev.size(); ++faults_shown) {
      const planner::FaultEvent& e = ev[faults_shown];
      std::printf("  %.3f s: %s %s%s%s\n", e.t, planner::to_string(e.fault), e.raised ? "raised" : "ended",
                  e.message.empty() ? "" : ": ", e.message.c_str());
    }
    std::fflush(stdout);
  };
  while (loop.ticks() < static_cast<std::size_t>(a.ticks) && loop.error().empty()) {
    show_faults();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (scene.dynamic() && t >= next_sense) {  // a 30 FPS camera
      loop.set_world(world::make_snapshot(eval::sample_scene(scene, static_cast<float>(t))));
      next_sense += 1.0 / 30.0;
    }
    if (!a.quiet && t >= next_report) {  // progress on stderr, also with --json
      const double done = static_cast<double>(loop.ticks()) / static_cast<double>(a.ticks);
      std::fprintf(stderr, "gmapp control: %zu/%ld ticks, %.0f s elapsed, about %.0f s left\n", loop.ticks(), a.ticks, t,
                   done > 0 ? t / done - t : 0.0);
      std::fflush(stderr);
      next_report += 10.0;
    }
  }
  const planner::TickStats st = loop.stop();
  show_faults();
  if (!loop.error().empty()) throw std::runtime_error(loop.error());
  nlohmann::json j;
  j["scene"] = scene.name;
  j["planner"] = a.planner_s;
  j["agents"] = ens.size();
  j["device"] = exec::is_cuda(policy.backend) ? "cuda" : "cpu";
  j["fast_math"] = policy.fast_math;
  j["tune"] = policy.tune;
  if (!pl.tuning().empty()) j["tuning"] = pl.tuning();
  j["rate_hz"] = a.rate;
  j["ticks"] = st.ticks;
  j["missed"] = st.missed;
  j["late_us"] = {{"p50", st.late_p50_us}, {"p99", st.late_p99_us}, {"max", st.late_max_us}};
  j["tick_us"] = {{"p50", st.work_p50_us}, {"p99", st.work_p99_us}, {"max", st.work_max_us}};
  j["planning_cycles"] = st.cycles;
  j["t_c_ms_mean"] = st.cycle_mean_ms;
  j["sched_fifo"] = st.fifo;
  j["spin_us"] = a.spin_us;
  j["control_cpu"] = a.cpu;
  j["goal_distance_m"] = norm(loop.state().pose.translation - scene.goal.translation);
  j["braked_ticks"] = st.braked;
  j["failed_cycles"] = st.failed_cycles;
  j["plan_age_max_ms"] = st.plan_age_max_ms;
  j["faults_count"] = st.faults;
  nlohmann::json faults = nlohmann::json::array();
  for (const planner::FaultEvent& e : loop.faults())
    faults.push_back({{"fault", planner::to_string(e.fault)}, {"raised", e.raised}, {"t", e.t}, {"message", e.message}});
  j["faults"] = faults;
  return j;
}

int run_control(int argc, char** argv) {
  CLI::App app("Planning and control threads in real time; prints control-tick jitter", "gmapp control");
  ControlArgs a;
  add_control_options(app, a);
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  nlohmann::json j;
  try {
    j = control_result(a, a.json);
  } catch (const Error& e) {
    std::cerr << "gmapp control: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::runtime_error& e) {  // the loop's own failure
    std::cerr << "gmapp control: " << e.what() << "\n";
    return 1;
  }
  if (a.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  const auto d = [&](const char* k, const char* q) { return j[k][q].get<double>(); };
  std::printf("ticks %zu, missed deadlines %zu, SCHED_FIFO %s\n", j["ticks"].get<std::size_t>(), j["missed"].get<std::size_t>(),
              j["sched_fifo"].get<bool>() ? "yes" : "no (not permitted)");
  std::printf("lateness  p50 %.1f us  p99 %.1f us  max %.1f us\n", d("late_us", "p50"), d("late_us", "p99"), d("late_us", "max"));
  std::printf("tick work p50 %.1f us  p99 %.1f us  max %.1f us\n", d("tick_us", "p50"), d("tick_us", "p99"), d("tick_us", "max"));
  std::printf("planning cycles %zu, T_C mean %.2f ms; robot %.3f m from the goal\n", j["planning_cycles"].get<std::size_t>(),
              j["t_c_ms_mean"].get<double>(), j["goal_distance_m"].get<double>());
  std::printf("faults %zu, failed cycles %zu, braked ticks %zu, oldest plan %.1f ms\n", j["faults_count"].get<std::size_t>(),
              j["failed_cycles"].get<std::size_t>(), j["braked_ticks"].get<std::size_t>(), j["plan_age_max_ms"].get<double>());
  return 0;
}

}  // namespace gmapp::cli
