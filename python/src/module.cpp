// _gmapp: the Python bindings (pybind11). The package python/gmapp wraps it (docs/python.md).
//
// Objects for loops that must not re-parse (SphereWorld, ForceEngine, Planner) and the commands as
// functions (_command: the same options and the same JSON as the CLI, from src/cli). Every
// gmapp::Error becomes a ValueError with the C++ message; arrays are checked for shape and
// finiteness before any work; the GIL is released while the library computes.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "cli.hpp"
#include "convert.hpp"
#include "gmapp/core/config.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/planner/planner.hpp"

namespace py = pybind11;
using namespace gmapp;
using namespace gmapp::python;

namespace {

exec::Policy policy_from(const std::string& name, int threads) {
  if (threads < 0) throw Error("threads must be >= 0 (0 = all hardware threads)");
  exec::Policy p;
  p.backend = exec::backend_from_name(name);
  return p.with_threads(threads);
}

HeuristicParams params_from(HeuristicId id, const py::dict& params) {
  HeuristicParams p = heuristic_info(id).defaults;
  for (const auto& kv : params) set_param(p, py::str(kv.first), kv.second.cast<double>());
  validate(p);
  return p;
}

Motorf pose_from(const py::handle& position, const py::handle& orientation, const char* name) {
  const FloatArray t = matrix(position, 3, name, false);
  const FloatArray q = matrix(orientation, 4, (std::string(name) + " orientation").c_str(), false);
  if (t.shape(0) != 1 || q.shape(0) != 1) throw Error(std::string(name) + ": one pose expected");
  const float* a = t.data();
  const float* b = q.data();
  const double n = std::sqrt(double(b[0]) * b[0] + double(b[1]) * b[1] + double(b[2]) * b[2] + double(b[3]) * b[3]);
  if (!(n > 1e-9)) throw Error(std::string(name) + ": the quaternion (qw, qx, qy, qz) must not be zero");
  return Motorf(Rotor<float>(float(b[0] / n), float(b[1] / n), float(b[2] / n), float(b[3] / n)), Vec3<float>(a[0], a[1], a[2]));
}

// ForceEngine.reduce's queries: one a row.
std::vector<exec::AgentQuery> queries(const exec::ForceEngine& engine, const py::handle& positions, const std::string& heuristic,
                                      const py::dict& params, const py::handle& velocities, const py::handle& goals,
                                      const py::handle& orientations, float distance_cutoff) {
  if (!engine.world()) throw Error("ForceEngine.reduce: no world set (call set_world first)");
  const FloatArray p = matrix(positions, 3, "positions");
  const py::ssize_t n = p.shape(0);
  const auto same_rows = [&](const FloatArray& a, const char* name) {
    if (a.shape(0) != n && a.shape(0) != 1)
      throw Error(std::string(name) + ": " + std::to_string(a.shape(0)) + " rows for " + std::to_string(n) + " positions");
  };
  FloatArray v, g, q;
  const bool has_v = !velocities.is_none(), has_g = !goals.is_none(), has_q = !orientations.is_none();
  if (has_v) same_rows(v = matrix(velocities, 3, "velocities"), "velocities");
  if (has_g) same_rows(g = matrix(goals, 3, "goals"), "goals");
  if (has_q) same_rows(q = matrix(orientations, 4, "orientations"), "orientations");
  if (!(distance_cutoff >= 0.0f) || !std::isfinite(distance_cutoff)) throw Error("distance_cutoff must be finite and >= 0");
  const HeuristicId id = heuristic_from_name(heuristic);
  const HeuristicParams hp = params_from(id, params);
  std::vector<exec::AgentQuery> qs(static_cast<std::size_t>(n));
  const auto row = [](const FloatArray& a, py::ssize_t i) { return a.data() + (a.shape(0) == 1 ? 0 : i) * a.shape(1); };
  for (py::ssize_t i = 0; i < n; ++i) {
    exec::AgentQuery& e = qs[i];
    const float* t = row(p, i);
    Rotor<float> r;
    if (has_q) {
      const float* b = row(q, i);
      const float m = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3]);
      if (!(m > 1e-9f)) throw Error("orientations[" + std::to_string(i) + "]: the quaternion must not be zero");
      r = Rotor<float>(b[0] / m, b[1] / m, b[2] / m, b[3] / m);
    }
    e.pose = Motorf(r, Vec3<float>(t[0], t[1], t[2]));
    if (has_v) {
      // World-frame velocity to the body twist the heuristics read.
      const float* w = row(v, i);
      e.twist = Twist<float>(Vec3<float>(), r.reverse().rotate(Vec3<float>(w[0], w[1], w[2])));
    }
    e.goal = has_g ? Motorf(r, Vec3<float>(row(g, i)[0], row(g, i)[1], row(g, i)[2])) : e.pose;
    e.heuristic = id;
    e.params = hp;
    e.distance_cutoff = distance_cutoff;
  }
  return qs;
}

py::dict reduce(exec::ForceEngine& engine, const py::handle& positions, const std::string& heuristic, const py::dict& params,
                const py::handle& velocities, const py::handle& goals, const py::handle& orientations, float distance_cutoff) {
  const std::vector<exec::AgentQuery> qs =
      queries(engine, positions, heuristic, params, velocities, goals, orientations, distance_cutoff);
  const py::ssize_t n = static_cast<py::ssize_t>(qs.size());
  std::vector<exec::ForceResult> out(qs.size());
  {
    py::gil_scoped_release unlocked;
    engine.reduce(qs, out);
  }
  py::array_t<float> force({n, py::ssize_t(3)}), min_distance(n);
  py::array_t<std::uint32_t> contributing(n);
  auto f = force.mutable_unchecked<2>();
  auto d = min_distance.mutable_unchecked<1>();
  auto c = contributing.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < n; ++i) {
    f(i, 0) = out[i].wrench.force.x;
    f(i, 1) = out[i].wrench.force.y;
    f(i, 2) = out[i].wrench.force.z;
    d(i) = out[i].min_distance;
    c(i) = out[i].contributing;
  }
  py::dict r;
  r["force"] = force;
  r["min_distance"] = min_distance;
  r["contributing"] = contributing;
  return r;
}

planner::AgentState state_from(const py::handle& position, const py::handle& orientation, const py::handle& velocity,
                               const py::handle& angular_velocity) {
  planner::AgentState s;
  s.pose = pose_from(position, orientation, "position");
  const FloatArray v = matrix(velocity, 3, "velocity", false), w = matrix(angular_velocity, 3, "angular_velocity", false);
  s.twist = Twist<float>(Vec3<float>(w.data()[0], w.data()[1], w.data()[2]), Vec3<float>(v.data()[0], v.data()[1], v.data()[2]));
  return s;
}

// Planner.plan: one cycle from (position, orientation, velocity, angular velocity) towards goal.
py::dict plan(planner::Planner& pl, const py::handle& position, const py::handle& goal, const py::handle& orientation,
              const py::handle& velocity, const py::handle& angular_velocity, const py::handle& goal_orientation,
              const py::object& time) {
  const planner::AgentState s = state_from(position, orientation, velocity, angular_velocity);
  const Motorf g = pose_from(goal, goal_orientation, "goal");
  const bool timed = !time.is_none();
  const double t = timed ? time.cast<double>() : 0.0;
  const planner::PlanResult* r = nullptr;
  {
    py::gil_scoped_release unlocked;
    r = timed ? &pl.plan(s, g, t) : &pl.plan(s, g);
  }
  const planner::Rollouts& ro = r->rollouts;
  const py::ssize_t a = ro.agents, k = ro.steps;
  py::array_t<float> pos({a, k, py::ssize_t(3)}), clearance({a, k});
  auto p = pos.mutable_unchecked<3>();
  auto c = clearance.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < a; ++i)
    for (py::ssize_t j = 0; j < k; ++j) {
      const Vec3<float>& t = ro.pose(int(i), int(j)).translation;
      p(i, j, 0) = t.x;
      p(i, j, 1) = t.y;
      p(i, j, 2) = t.z;
      c(i, j) = ro.clearance[static_cast<std::size_t>(i * k + j)];
    }
  py::array_t<float> goal_c(a), obs_c(a), path_c(a), smooth_c(a), total_c(a);
  py::array_t<bool> stalled(a);
  for (py::ssize_t i = 0; i < a; ++i) {
    const planner::Costs& co = ro.costs[i];
    goal_c.mutable_at(i) = co.goal;
    obs_c.mutable_at(i) = co.obs;
    path_c.mutable_at(i) = co.path;
    smooth_c.mutable_at(i) = co.smooth;
    total_c.mutable_at(i) = co.total;
    stalled.mutable_at(i) = ro.stalled[i] != 0;
  }
  py::dict costs;
  costs["goal"] = goal_c;
  costs["obstacle"] = obs_c;
  costs["path"] = path_c;
  costs["smooth"] = smooth_c;
  costs["total"] = total_c;
  py::dict out;
  out["best"] = r->best;
  out["previous"] = r->previous;
  out["switched"] = r->switched;
  out["positions"] = pos;
  out["clearance"] = clearance;
  out["costs"] = costs;
  out["stalled"] = stalled;
  return out;
}

// The overhead benchmark's C++ side (python/benchmarks/overhead.py): the same call as
// ForceEngine.reduce / Planner.plan, its inputs converted once, timed in C++ `repeats` times; the
// seconds of each call.
// The seconds of each of `repeats` calls of f, the GIL released.
template <class F>
std::vector<double> seconds_of(int repeats, F&& f) {
  std::vector<double> t;
  py::gil_scoped_release unlocked;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return t;
}

std::vector<double> cpp_reduce_seconds(exec::ForceEngine& engine, const py::handle& positions, const std::string& heuristic,
                                       int repeats) {
  const std::vector<exec::AgentQuery> qs =
      queries(engine, positions, heuristic, py::dict(), py::none(), py::none(), py::none(), 0.0f);
  std::vector<exec::ForceResult> out(qs.size());
  return seconds_of(repeats, [&] { engine.reduce(qs, out); });
}

std::vector<double> cpp_plan_seconds(planner::Planner& pl, const py::handle& position, const py::handle& goal, int repeats) {
  const std::vector<float> identity{1, 0, 0, 0}, zero{0, 0, 0};
  const planner::AgentState s = state_from(position, py::cast(identity), py::cast(zero), py::cast(zero));
  const Motorf g = pose_from(goal, py::cast(identity), "goal");
  return seconds_of(repeats, [&] { pl.plan(s, g); });
}

// The commands: the CLI's options parsed by the CLI's own definitions, the CLI's JSON.
std::string command(const std::string& name, const std::vector<std::string>& args, const py::object& world) {
  std::shared_ptr<world::SphereWorld> w;
  if (!world.is_none()) w = as_world(world);
  nlohmann::json j;
  py::gil_scoped_release unlocked;
  if (name == "forces") {
    CLI::App app("Repulsive force on one agent in a sphere world", "gmapp.forces");
    cli::ForcesArgs a;
    cli::add_forces_options(app, a);
    cli::parse_args(app, args);
    j = cli::forces_result(a, w.get());
  } else if (name == "plan") {
    CLI::App app("Closed-loop planning trials in a scene", "gmapp.plan");
    cli::PlanArgs a;
    cli::add_plan_options(app, a);
    cli::parse_args(app, args);
    if (w) throw Error("gmapp.plan: the scene names its world (a built-in scene or a scene file)");
    j = cli::plan_result(a);
  } else if (name == "control") {
    CLI::App app("Planning and control threads in real time", "gmapp.control");
    cli::ControlArgs a;
    cli::add_control_options(app, a);
    cli::parse_args(app, args);
    if (w) throw Error("gmapp.control: the scene names its world (a built-in scene or a scene file)");
    j = cli::control_result(a, true);
  } else if (name == "robot") {
    CLI::App app("A robot from its URDF", "gmapp.robot");
    cli::RobotArgs a;
    cli::add_robot_options(app, a);
    cli::parse_args(app, args);
    if (w) throw Error("gmapp.robot: takes no world");
    j = cli::robot_result(a);
  } else if (name == "heuristics") {
    j = cli::heuristics_result();
  } else if (name == "scenes") {
    j = cli::scenes_result();
  } else {
    throw Error("gmapp: unknown command '" + name + "'");
  }
  return j.dump();
}

}  // namespace

PYBIND11_MODULE(_gmapp, m) {
  m.doc() = "gmapp: GPU-accelerated multi-agent reactive motion planning (the C++ library's bindings)";
  m.attr("__version__") =
      std::to_string(GMAPP_VERSION_MAJOR) + "." + std::to_string(GMAPP_VERSION_MINOR) + "." + std::to_string(GMAPP_VERSION_PATCH);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  py::class_<world::SphereWorld, std::shared_ptr<world::SphereWorld>>(m, "SphereWorld", R"doc(
Spheres (x, y, z, r). SphereWorld(spheres): from an (N, 4) array (copied into the library's
column layout). x, y, z, r: read-only views of the columns, no copy. spheres(): an (N, 4) copy.)doc")
      .def(py::init([](const py::handle& a) { return std::make_shared<world::SphereWorld>(world_from_array(a)); }),
           py::arg("spheres"))
      .def(py::init([]() { return std::make_shared<world::SphereWorld>(); }))
      .def("__len__", &world::SphereWorld::size)
      .def_property_readonly("x", [](const py::object& self) { return view(self.cast<world::SphereWorld&>().x(), self); })
      .def_property_readonly("y", [](const py::object& self) { return view(self.cast<world::SphereWorld&>().y(), self); })
      .def_property_readonly("z", [](const py::object& self) { return view(self.cast<world::SphereWorld&>().z(), self); })
      .def_property_readonly("r", [](const py::object& self) { return view(self.cast<world::SphereWorld&>().r(), self); })
      .def("spheres",
           [](const world::SphereWorld& w) {
             const py::ssize_t n = static_cast<py::ssize_t>(w.size());
             py::array_t<float> a({n, py::ssize_t(4)});
             auto v = a.mutable_unchecked<2>();
             for (py::ssize_t i = 0; i < n; ++i) {
               v(i, 0) = w.x()[i];
               v(i, 1) = w.y()[i];
               v(i, 2) = w.z()[i];
               v(i, 3) = w.r()[i];
             }
             return a;
           })
      .def_static(
          "from_scene",
          [](const std::string& name, float t) {
            const eval::Scene s = eval::load_scene(name);
            if (!std::isfinite(t)) throw Error("t must be finite");
            return std::make_shared<world::SphereWorld>(eval::sample_scene(s, t));
          },
          py::arg("scene"), py::arg("t") = 0.0f, "A built-in scene (or scene file) sampled to spheres at time t.");

  py::class_<exec::ForceEngine>(m, "ForceEngine", R"doc(
The batched force computation. ForceEngine(policy="grid", threads=0): policy is a backend name
(scalar, scalar_double, simd, grid, cuda, cuda_alg1, cuda_brute, cuda_grid); threads 0 = all.)doc")
      .def(py::init([](const std::string& policy, int threads) { return exec::ForceEngine(policy_from(policy, threads)); }),
           py::arg("policy") = "grid", py::arg("threads") = 0)
      .def(
          "set_world",
          [](exec::ForceEngine& e, const py::handle& w, bool neighbours) -> exec::ForceEngine& {
            const std::shared_ptr<world::SphereWorld> sw = as_world(w);
            world::SnapshotOptions opt;
            opt.nearest_neighbours = neighbours;
            py::gil_scoped_release unlocked;
            e.set_world(world::make_snapshot(*sw, opt));
            return e;
          },
          py::arg("world"), py::arg("neighbours") = true, py::return_value_policy::reference_internal,
          "The world the following reductions run against (a SphereWorld or an (N, 4) array); returns self.")
      .def("reduce", &reduce, py::arg("positions"), py::arg("heuristic") = "apf", py::arg("params") = py::dict(),
           py::arg("velocities") = py::none(), py::arg("goals") = py::none(), py::arg("orientations") = py::none(),
           py::arg("distance_cutoff") = 0.0f,
           "One query a row of positions (N, 3): returns {force (N, 3), min_distance (N,), contributing (N,)}.")
      .def_property_readonly("policy", [](const exec::ForceEngine& e) { return exec::to_string(e.policy().backend); });

  py::class_<planner::Planner>(m, "Planner", R"doc(
The multi-agent planner. Planner(planner="multi", steps=200, dt=0.02, policy="grid", threads=0,
agents=0, memory=True, far_field=0.0): planner is apf, mfi or multi; agents the first N of its
ensemble (multi 1 to 4096, the first 16 its default set, then generated agents; apf and mfi 1 or
2; 0: the default, multi 16); policy a backend name as for ForceEngine ("cuda": the whole rollouts
on the GPU); memory the memory of visited places (docs/planner.md; False: memory_weight 0);
far_field the opening ratio θ of the grid policy's far field for dense worlds (docs/world.md; 0:
the exact sums).)doc")
      .def(py::init([](const std::string& name, int steps, float dt, const std::string& policy, int threads, int agents,
                       bool memory, float far_field) {
             planner::PlannerSettings ps;
             ps.steps = steps;
             ps.dt = dt;
             if (!memory) ps.memory_weight = 0.0f;
             exec::Policy pol = policy_from(policy, threads);
             if (far_field != 0.0f) pol = pol.with_far_field(far_field);
             return planner::Planner(planner::ensemble(name, agents), ps, pol);
           }),
           py::arg("planner") = "multi", py::arg("steps") = 200, py::arg("dt") = 0.02f, py::arg("policy") = "grid",
           py::arg("threads") = 0, py::arg("agents") = 0, py::arg("memory") = true, py::arg("far_field") = 0.0f)
      .def(
          "set_world",
          [](planner::Planner& p, const py::handle& w) -> planner::Planner& {
            const std::shared_ptr<world::SphereWorld> sw = as_world(w);
            py::gil_scoped_release unlocked;
            p.set_world(world::make_snapshot(*sw));
            return p;
          },
          py::arg("world"), py::return_value_policy::reference_internal)
      .def("plan", &plan, py::arg("position"), py::arg("goal"), py::arg("orientation") = std::vector<float>{1, 0, 0, 0},
           py::arg("velocity") = std::vector<float>{0, 0, 0}, py::arg("angular_velocity") = std::vector<float>{0, 0, 0},
           py::arg("goal_orientation") = std::vector<float>{1, 0, 0, 0}, py::arg("time") = py::none(),
           "One planning cycle; returns {best, previous, switched, positions (agents, steps, 3), clearance, costs, stalled}. "
           "time: the state's time, s (the memory of visited places reads it; default the steady clock).")
      .def("reset", &planner::Planner::reset)
      .def_property_readonly("agents", [](const planner::Planner& p) { return p.agents().size(); })
      .def_property_readonly("gpu_rollouts", &planner::Planner::gpu_rollouts);

  bind_perception(m);
  bind_scenes(m);

  // gmapp bench: its tables on stdout and progress on stderr as the command line's; the JSON back.
  m.def(
      "_bench",
      [](const std::vector<std::string>& args) {
        CLI::App app("The paper's evaluation", "gmapp.bench");
        cli::BenchArgs a;
        cli::add_bench_options(app, a);
        cli::parse_args(app, args);
        py::gil_scoped_release unlocked;
        return cli::bench_result(a).dump();
      },
      py::arg("args"));
  m.def("_command", &command, py::arg("name"), py::arg("args"), py::arg("world") = py::none());
  m.def("cuda_available", &exec::cuda_available);
  m.def("_cpp_reduce_seconds", &cpp_reduce_seconds, py::arg("engine"), py::arg("positions"), py::arg("heuristic"),
        py::arg("repeats"));
  m.def("_cpp_plan_seconds", &cpp_plan_seconds, py::arg("planner"), py::arg("position"), py::arg("goal"), py::arg("repeats"));
}
