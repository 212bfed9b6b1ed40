// The evaluation half of the bindings: Scene (built-in scenes and scene files) and simulate (one
// closed-loop trial of a Planner in a Scene).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "convert.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/planner/planner.hpp"

namespace gmapp::python {

namespace {

eval::Scene scene_of(const std::string& name_or_path, int variation) {
  if (variation < 0) throw Error("variation must be >= 0");
  return eval::varied_scene(eval::load_scene(name_or_path), static_cast<std::uint32_t>(variation));
}

void check_time(float t) {
  if (!std::isfinite(t)) throw Error("t must be finite");
}

py::array_t<float> points_array(const std::vector<Vec3<float>>& v) {
  py::array_t<float> a({static_cast<py::ssize_t>(v.size()), py::ssize_t(3)});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i) {
    m(i, 0) = v[i].x;
    m(i, 1) = v[i].y;
    m(i, 2) = v[i].z;
  }
  return a;
}

py::object finite_or_none(float v) { return std::isfinite(v) ? py::object(py::float_(v)) : py::object(py::none()); }

py::dict simulate(const eval::Scene& scene, planner::Planner& planner, float control_rate, float plan_period,
                  float goal_tolerance, const py::object& fixed_plan_time, float sense_period) {
  eval::SimSettings s;
  s.control_rate = control_rate;
  s.plan_period = plan_period;
  s.goal_tolerance = goal_tolerance;
  s.sense_period = sense_period;
  if (!fixed_plan_time.is_none()) {
    s.fixed_plan_time = fixed_plan_time.cast<float>();
    if (!(s.fixed_plan_time >= 0.0f) || !std::isfinite(s.fixed_plan_time))
      throw Error("fixed_plan_time must be finite and >= 0 (s), or None for the measured time");
  }
  eval::TrialResult r;
  {
    py::gil_scoped_release unlocked;
    r = eval::simulate(scene, planner, s);
  }
  py::dict d;
  d["success"] = r.success;
  d["collided"] = r.collided;
  d["timed_out"] = r.timed_out;
  d["t_m_s"] = r.t_m;
  d["l_min_m"] = finite_or_none(r.l_min);
  d["switches"] = r.switches;
  d["cycles"] = r.cycles;
  d["t_c_ms"] = py::array_t<double>(static_cast<py::ssize_t>(r.t_c_ms.size()), r.t_c_ms.data());
  d["path"] = points_array(r.path);
  d["agent"] = py::array_t<int>(static_cast<py::ssize_t>(r.agent.size()), r.agent.data());
  return d;
}

}  // namespace

void bind_scenes(py::module_& m) {
  py::class_<eval::Scene>(m, "Scene", R"doc(
An evaluation scene (docs/scenes.md). Scene(name_or_path, variation=0): a built-in scene or a scene
file; variation k > 0 moves start and goal (seeded by k, kept clear of the obstacles). start, goal: (x, y, z, qw, qx, qy, qz).
sample(t): the sphere world at time t; distance(points, t): signed distances to the true geometry.)doc")
      .def(py::init(&scene_of), py::arg("scene"), py::arg("variation") = 0)
      .def_static(
          "from_json", [](const std::string& text) { return eval::parse_scene_json(text, "<json>", true); }, py::arg("text"))
      .def("to_json", [](const eval::Scene& s) { return eval::to_scene_json(s); })
      .def_readonly("name", &eval::Scene::name)
      .def_readonly("robot", &eval::Scene::robot)
      .def_readonly("r_o", &eval::Scene::r_o)
      .def_readonly("time_limit", &eval::Scene::time_limit)
      .def_property_readonly("dynamic", &eval::Scene::dynamic)
      .def_property_readonly("start", [](const eval::Scene& s) { return pose_array(s.start); })
      .def_property_readonly("goal", [](const eval::Scene& s) { return pose_array(s.goal); })
      .def_property_readonly("estimated_spheres", [](const eval::Scene& s) { return eval::estimated_spheres(s); })
      .def(
          "sample",
          [](const eval::Scene& s, float t) {
            check_time(t);
            py::gil_scoped_release unlocked;
            return std::make_shared<world::SphereWorld>(eval::sample_scene(s, t));
          },
          py::arg("t") = 0.0f, "The sphere world the planner sees at time t (a SphereWorld).")
      .def(
          "distance",
          [](const eval::Scene& s, const py::handle& points, float t) {
            check_time(t);
            const FloatArray p = matrix(points, 3, "points");
            const py::ssize_t n = p.shape(0);
            py::array_t<float> d(n);
            auto v = d.mutable_unchecked<1>();
            for (py::ssize_t i = 0; i < n; ++i)
              v(i) = eval::distance_to_scene(s, t, Vec3<float>(p.data()[3 * i], p.data()[3 * i + 1], p.data()[3 * i + 2]));
            return d;
          },
          py::arg("points"), py::arg("t") = 0.0f,
          "Signed distance (m) of each row of points (N, 3) to the true geometry at t (negative inside).")
      .def("__repr__", [](const eval::Scene& s) { return "<gmapp.Scene '" + s.name + "'>"; });

  m.def("simulate", &simulate, py::arg("scene"), py::arg("planner"), py::arg("control_rate") = 100.0f,
        py::arg("plan_period") = 0.02f, py::arg("goal_tolerance") = 0.10f, py::arg("fixed_plan_time") = py::none(),
        py::arg("sense_period") = 1.0f / 30.0f, R"doc(
One closed-loop trial (eval::simulate): the planner plans, the controller steers at control_rate,
collisions are judged against the true geometry. fixed_plan_time (s) charges that planning time to
the simulated clock instead of the measured one, so the trial repeats bit for bit. Returns
{success, collided, timed_out, t_m_s, l_min_m, switches, cycles, t_c_ms, path (T, 3), agent (T,)}.)doc");
}

}  // namespace gmapp::python
