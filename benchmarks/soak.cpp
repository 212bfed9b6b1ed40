// gmapp_soak: the planner, the control loop and the perception pipeline together for a long time
// on a dynamic scene (docs/reliability.md, "Soak"). Not part of CI's default run.
//
//   gmapp_soak [--scene mobile_trap] [--ticks 1000000] [--rate 1000] [--clock wall|sim]
//              [--plan-time-ms 10] [--seed 1] [--json FILE]
//
// A camera of two sensors at 30 Hz sees the scene's true geometry (the surface samples of its
// primitives at that instant, with 2 mm of seeded noise); FrameSync pairs their frames, the
// pipeline voxelizes them into the sphere world the planner and the tick use. The robot patrols:
// each time it reaches its goal, start and goal swap.
//
// --clock wall: RealtimeLoop's two threads at the control rate, perception on the main thread.
// Samples the resident memory every second, counts the faults and the deadline misses (split into
// late wake-ups and long ticks) and exits 1 on any fault or a resident-memory growth above 16 MiB
// after the first 10 % of the run.
// --clock sim: one thread on a simulated clock, each planning cycle charged --plan-time-ms: a run
// is a function of the seed. Prints a digest of every plan and state; --repeat runs it twice and
// exits 1 unless both digests agree.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/planner/realtime.hpp"

#if defined(__linux__)
#include <unistd.h>
#endif

using namespace gmapp;

namespace {

double resident_mib() {
#if defined(__linux__)
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
#else
  return 0.0;
#endif
}

// The two sensors' frames of the scene at time t: its sampled surfaces, every point moved by
// N(0, 2 mm), alternately to sensor 0 and 1; a function of (seed, frame).
struct Camera {
  Camera(const eval::Scene& sc, std::uint64_t sd) : scene(sc), seed(sd) {}
  const eval::Scene& scene;
  std::uint64_t seed;
  perception::FrameSync sync{2, 0.005, 0.2};
  perception::Pipeline pipeline;
  std::vector<perception::SensorFrame> frames;
  std::uint64_t frames_made = 0, fused = 0;
  std::size_t truth_spheres = 0, world_spheres = 0;  ///< of the last frame

  // A new world when the pair fused, else null.
  world::SnapshotPtr sense(double t) {
    const world::SphereWorld truth = eval::sample_scene(scene, static_cast<float>(t));
    truth_spheres = truth.size();
    std::mt19937_64 rng(seed * 1000003u + frames_made++);
    std::normal_distribution<float> noise(0.0f, 0.002f);
    auto a = std::make_shared<perception::PointCloud>(), b = std::make_shared<perception::PointCloud>();
    for (std::size_t i = 0; i < truth.size(); ++i) {
      perception::PointCloud& c = i % 2 ? *b : *a;
      c.push_back(truth.x()[i] + noise(rng), truth.y()[i] + noise(rng), truth.z()[i] + noise(rng));
    }
    sync.push(0, std::shared_ptr<const perception::PointCloud>(a), Motorf(), t);
    sync.push(1, std::shared_ptr<const perception::PointCloud>(b), Motorf(), t + 0.001);
    if (!sync.pop(frames)) return nullptr;
    ++fused;
    world::SphereWorld w = pipeline.run(frames).world;
    world_spheres = w.size();
    return world::make_snapshot(std::move(w));
  }
};

struct Patrol {
  Motorf a, b;
  bool to_b = true;
  std::uint64_t legs = 0;
  const Motorf& goal() const { return to_b ? b : a; }
  // True when the robot at p reached its goal and the goal swapped.
  bool update(const Vec3<float>& p) {
    if (norm(p - goal().translation) > 0.1f) return false;
    to_b = !to_b;
    ++legs;
    return true;
  }
};

struct Digest {
  std::uint64_t h = 1469598103934665603ull;
  void add(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  }
  void add(const planner::AgentState& s) {
    add(&s.pose, sizeof s.pose);
    add(&s.twist, sizeof s.twist);
  }
};

nlohmann::json run_sim(const eval::Scene& scene, const std::vector<planner::AgentConfig>& ens, const planner::PlannerSettings& ps,
                       long ticks, float rate, double plan_time, std::uint64_t seed) {
  planner::Planner pl(ens, ps, exec::cpu_grid.with_threads(1));
  exec::ForceEngine control(exec::cpu_grid.with_threads(1));
  Camera cam(scene, seed);
  Patrol patrol{scene.start, scene.goal};
  planner::AgentState s;
  s.pose = scene.start;
  world::SnapshotPtr seen = cam.sense(0.0);
  if (!seen) throw Error("soak: the first frames did not fuse");
  pl.set_world(seen);
  control.set_world(seen);
  const double dt = 1.0 / rate;
  double next_sense = 1.0 / 30.0, next_plan = 0.0, ready = -1.0;
  int agent = -1, pending = -1;
  world::SnapshotPtr pending_world;
  Digest d;
  std::uint64_t plans = 0, switches = 0;
  for (long k = 0; k < ticks; ++k) {
    const double t = static_cast<double>(k) * dt;
    if (t >= next_sense) {
      if (world::SnapshotPtr w = cam.sense(t)) seen = std::move(w);
      next_sense += 1.0 / 30.0;
    }
    if (ready >= 0.0 && t >= ready) {  // the cycle's choice reaches the controller after its plan time
      switches += agent >= 0 && pending != agent;
      agent = pending;
      control.set_world(pending_world);
      ready = -1.0;
    }
    if (ready < 0.0 && t >= next_plan) {
      if (seen != pl.world()) pl.set_world(seen);
      pending = pl.plan(s, patrol.goal(), t).best;
      pending_world = seen;
      d.add(&pending, sizeof pending);
      ++plans;
      ready = t + plan_time;
      next_plan = ready;
    }
    if (agent >= 0) {
      const exec::ForceResult f = control.reduce_one(planner::make_query(ens[agent], s, patrol.goal()));
      s = planner::step_point_mass(ens[agent], s, patrol.goal(), f.wrench, static_cast<float>(dt));
    }
    patrol.update(s.pose.translation);
    if (k % 1000 == 0) d.add(s);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(d.h));
  return {{"clock", "sim"},
          {"ticks", ticks},
          {"plan_time_ms", plan_time * 1e3},
          {"plans", plans},
          {"switches", switches},
          {"legs", patrol.legs},
          {"frames_fused", cam.fused},
          {"spheres", {{"truth", cam.truth_spheres}, {"perceived", cam.world_spheres}}},
          {"dropped_frames", cam.sync.dropped()},
          {"digest", std::string(hex)}};
}

nlohmann::json run_wall(const eval::Scene& scene, const std::vector<planner::AgentConfig>& ens,
                        const planner::PlannerSettings& ps, long ticks, float rate, std::uint64_t seed, bool& ok) {
  planner::Planner pl(ens, ps, exec::cpu_grid.with_threads(1));
  planner::RealtimeSettings rs;
  rs.control_rate = rate;
  rs.max_recorded_ticks = static_cast<std::size_t>(ticks);
  rs.max_world_age = 0.25;
  planner::RealtimeLoop loop(pl, rs);
  Camera cam(scene, seed);
  Patrol patrol{scene.start, scene.goal};
  world::SnapshotPtr first = cam.sense(0.0);
  if (!first) throw Error("soak: the first frames did not fuse");
  loop.set_world(first);
  planner::AgentState s;
  s.pose = scene.start;
  std::vector<double> rss;  // one a second
  const auto t0 = std::chrono::steady_clock::now();
  loop.start(s, patrol.goal());
  double next_sense = 1.0 / 30.0, next_sample = 0.0, next_report = 10.0;
  std::size_t shown = 0;
  while (loop.ticks() < static_cast<std::size_t>(ticks) && loop.error().empty()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t >= next_sense) {
      if (world::SnapshotPtr w = cam.sense(t)) loop.set_world(std::move(w));
      next_sense += 1.0 / 30.0;
      if (next_sense < t) next_sense = t + 1.0 / 30.0;  // perception fell behind: skip, do not burst
    }
    if (patrol.update(loop.state().pose.translation)) loop.set_goal(patrol.goal());
    if (t >= next_sample) {
      rss.push_back(resident_mib());
      next_sample += 1.0;
    }
    const std::vector<planner::FaultEvent> ev = loop.faults();
    for (; shown < ev.size(); ++shown)
      std::fprintf(stderr, "  %.3f s: %s %s %s\n", ev[shown].t, planner::to_string(ev[shown].fault),
                   ev[shown].raised ? "raised" : "ended", ev[shown].message.c_str());
    if (t >= next_report) {
      const double left = t / static_cast<double>(std::max<std::size_t>(loop.ticks(), 1)) *
                          static_cast<double>(static_cast<std::size_t>(ticks) - std::min<std::size_t>(loop.ticks(), ticks));
      std::fprintf(stderr, "soak: %.0f s, %zu ticks, %zu cycles, %llu worlds, %.1f MiB resident, about %.0f s left\n", t,
                   loop.ticks(), loop.planning_cycles(), static_cast<unsigned long long>(cam.fused), rss.back(), left);
      next_report += 10.0;
    }
  }
  const planner::TickStats st = loop.stop();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rss.push_back(resident_mib());
  const std::size_t warm = rss.size() / 10;
  double warm_max = 0.0, late_max = 0.0;  // over the first 10 % of the samples, and after them
  for (std::size_t i = 0; i < rss.size(); ++i) {
    double& m = i <= warm ? warm_max : late_max;
    m = std::max(m, rss[i]);
  }
  const double growth = late_max - warm_max;
  ok = loop.error().empty() && st.faults == 0 && growth <= 16.0;
  // Stalls: ticks that woke 20 ms or more late (the control thread runs SCHED_FIFO where granted:
  // only the machine under it delays it that much). Each fault is set beside the nearest stall.
  const std::vector<std::int64_t> late = loop.lateness_ns();
  nlohmann::json stalls = nlohmann::json::array();
  std::vector<double> stall_t;
  for (std::size_t k = 0; k < late.size(); ++k)
    if (late[k] >= 20000000) {
      stall_t.push_back(static_cast<double>(k) / rate);
      if (stalls.size() < 100) stalls.push_back({{"t", stall_t.back()}, {"late_ms", static_cast<double>(late[k]) * 1e-6}});
    }
  nlohmann::json faults = nlohmann::json::array();
  for (const planner::FaultEvent& e : loop.faults()) {
    nlohmann::json f = {{"fault", planner::to_string(e.fault)}, {"raised", e.raised}, {"t", e.t}, {"message", e.message}};
    double nearest = 1e300;
    for (double t : stall_t) nearest = std::min(nearest, std::fabs(t - e.t));
    if (e.raised && !stall_t.empty()) f["nearest_stall_s"] = nearest;
    faults.push_back(f);
  }
  std::size_t late_1ms = 0;
  for (std::int64_t l : late) late_1ms += l >= 1000000;
  return {{"clock", "wall"},
          {"stalls_20ms", stall_t.size()},
          {"stall_list", stalls},
          {"ticks_1ms_late", late_1ms},
          {"ticks", st.ticks},
          {"wall_s", wall},
          {"missed", st.missed},
          {"missed_late_wakeup", st.missed_late},
          {"missed_long_tick", st.missed - st.missed_late},
          {"late_us", {{"p50", st.late_p50_us}, {"p99", st.late_p99_us}, {"max", st.late_max_us}}},
          {"tick_us", {{"p50", st.work_p50_us}, {"p99", st.work_p99_us}, {"max", st.work_max_us}}},
          {"sched_fifo", st.fifo},
          {"planning_cycles", st.cycles},
          {"t_c_ms_mean", st.cycle_mean_ms},
          {"plan_age_max_ms", st.plan_age_max_ms},
          {"braked_ticks", st.braked},
          {"worlds", cam.fused},
          {"spheres", {{"truth", cam.truth_spheres}, {"perceived", cam.world_spheres}}},
          {"dropped_frames", cam.sync.dropped()},
          {"legs", patrol.legs},
          {"rss_mib",
           {{"first", rss.front()},
            {"max_first_10pct", warm_max},
            {"max_after", late_max},
            {"last", rss.back()},
            {"growth", growth},
            {"samples", rss.size()}}},
          {"faults", faults},
          {"error", loop.error()}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("The planner, 1 kHz control and perception on a dynamic scene for a long time", "gmapp_soak");
  std::string scene_s = "mobile_trap", clock = "wall", json_path;
  long ticks = 1000000;
  float rate = 1000.0f;
  double plan_ms = 10.0;
  std::uint64_t seed = 1;
  int steps = 200;
  bool repeat = false;
  app.add_option("--scene", scene_s, "a dynamic built-in scene or scene file (default mobile_trap)");
  app.add_option("--ticks", ticks, "control ticks (default 10^6)");
  app.add_option("--rate", rate, "control rate, Hz (default 1000)");
  app.add_option("--clock", clock, "wall (threads, real time) | sim (one thread, simulated clock)");
  app.add_option("--plan-time-ms", plan_ms, "sim: the plan time charged to each cycle, ms (default 10)");
  app.add_option("--seed", seed, "the sensor noise's seed (default 1)");
  app.add_option("--steps", steps, "rollout steps N_k (default 200)");
  app.add_flag("--repeat", repeat, "sim: run twice and fail unless both digests agree");
  app.add_option("--json", json_path, "write the result to this file too");
  CLI11_PARSE(app, argc, argv);
  try {
    if (clock != "wall" && clock != "sim") throw Error("--clock must be wall or sim, got " + clock);
    if (ticks < 1 || ticks > 100000000) throw Error("--ticks must be in [1, 1e8]");
    if (!(rate >= 1.0f && rate <= 20000.0f)) throw Error("--rate must be in [1, 20000] Hz");
    if (!(plan_ms >= 0.0 && plan_ms <= 10000.0)) throw Error("--plan-time-ms must be in [0, 10000]");
    const eval::Scene scene = eval::load_scene(scene_s);
    if (!scene.dynamic())
      std::fprintf(stderr, "gmapp_soak: %s is not dynamic; its world is re-sensed all the same\n", scene_s.c_str());
    if (scene.robot == "panda") throw Error("soak: the point-mass scenes only (" + scene_s + " drives the Panda)");
    const std::vector<planner::AgentConfig> ens = planner::multi_ensemble();
    planner::PlannerSettings ps;
    ps.steps = steps;
    nlohmann::json j;
    bool ok = true;
    if (clock == "sim") {
      j = run_sim(scene, ens, ps, ticks, rate, plan_ms * 1e-3, seed);
      if (repeat) {
        const nlohmann::json again = run_sim(scene, ens, ps, ticks, rate, plan_ms * 1e-3, seed);
        j["repeat_digest"] = again["digest"];
        ok = again["digest"] == j["digest"];
      }
    } else {
      j = run_wall(scene, ens, ps, ticks, rate, seed, ok);
    }
    j["scene"] = scene.name;
    j["seed"] = seed;
    j["ok"] = ok;
    std::printf("%s\n", j.dump(2).c_str());
    if (!json_path.empty()) std::ofstream(json_path) << j.dump(2) << "\n";
    return ok ? 0 : 1;
  } catch (const Error& e) {
    std::fprintf(stderr, "gmapp_soak: %s\n", e.what());
    return 2;
  }
}
