// The perception half of the bindings: gmapp.perceive's way in (_perceive) and the Pipeline object.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cli.hpp"
#include "convert.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/robot/panda.hpp"

namespace gmapp::python {

namespace {

// A 16-bit depth image from an (H, W) array of integers in [0, 65535] (copied: the library owns
// its pixels).
std::shared_ptr<const perception::DepthImage> depth_of(const py::handle& h, const std::string& name) {
  if (!py::isinstance<py::array>(h)) throw Error(name + ": expected an (H, W) array of 16-bit depth values");
  const py::array a = py::reinterpret_borrow<py::array>(h);
  const char kind = a.dtype().kind();
  if (kind != 'u' && kind != 'i')
    throw Error(name + ": expected integer depth values (raw sensor units, e.g. uint16), got dtype " +
                std::string(py::str(a.dtype())) + " (scale metres with depth_scale)");
  if (a.ndim() != 2 || a.shape(0) == 0 || a.shape(1) == 0)
    throw Error(name + ": expected shape (H, W), got " + std::to_string(a.ndim()) + " dimensions");
  const auto v = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  auto d = std::make_shared<perception::DepthImage>();
  d->height = static_cast<std::uint32_t>(a.shape(0));
  d->width = static_cast<std::uint32_t>(a.shape(1));
  d->data.resize(static_cast<std::size_t>(a.size()));
  const std::int64_t* p = v.data();
  for (std::size_t i = 0; i < d->data.size(); ++i) {
    if (p[i] < 0 || p[i] > 65535)
      throw Error(name + "[" + std::to_string(i / d->width) + "][" + std::to_string(i % d->width) +
                  "] = " + std::to_string(p[i]) + ": outside [0, 65535]");
    d->data[i] = static_cast<std::uint16_t>(p[i]);
  }
  return d;
}

// A cloud from an (M, 3) array, or an organised (H, W, 3) one; NaN marks an invalid point, as in
// the files (the pipeline counts it).
std::shared_ptr<const perception::PointCloud> cloud_of(const py::handle& h, const std::string& name) {
  FloatArray m;
  try {
    m = FloatArray::ensure(h);
  } catch (const py::error_already_set&) {
    m = FloatArray();
  }
  if (!m) throw Error(name + ": expected an (M, 3) array of points");
  if (!((m.ndim() == 2 && m.shape(1) == 3) || (m.ndim() == 3 && m.shape(2) == 3)))
    throw Error(name + ": expected shape (M, 3) or (H, W, 3), got " + std::to_string(m.ndim()) + " dimensions");
  auto c = std::make_shared<perception::PointCloud>();
  const py::ssize_t n = m.size() / 3;
  c->reserve(static_cast<std::size_t>(n));
  const float* p = m.data();
  for (py::ssize_t i = 0; i < n; ++i) c->push_back(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  c->width = static_cast<std::uint32_t>(m.ndim() == 3 ? m.shape(1) : n);
  c->height = static_cast<std::uint32_t>(m.ndim() == 3 ? m.shape(0) : 1);
  return c;
}

py::dict counts_dict(const perception::PipelineCounts& c) {
  py::dict d;
  d["points_in"] = c.points_in;
  d["invalid"] = c.invalid;
  d["cropped"] = c.cropped;
  d["self_filtered"] = c.self_filtered;
  d["voxels"] = c.voxels;
  d["below_min_points"] = c.below_min_points;
  d["not_persistent"] = c.not_persistent;
  d["spheres"] = c.spheres;
  return d;
}

py::dict timings_dict(const perception::PipelineTimings& t) {
  py::dict d;
  d["transform"] = t.transform;
  d["crop"] = t.crop;
  d["self_filter"] = t.self_filter;
  d["voxelize"] = t.voxelize;
  d["filter"] = t.filter;
  d["spheres"] = t.spheres;
  d["total"] = t.total;
  return d;
}

// gmapp.perceive: the CLI's options (args) over depth inputs then cloud inputs, each a file path or
// an array. Returns (the CLI's JSON, the world).
py::tuple perceive(const std::vector<std::string>& args, const py::list& depths, const py::list& clouds) {
  CLI::App app("Depth images and point clouds to the sphere world", "gmapp.perceive");
  cli::PerceiveArgs a;
  cli::add_perceive_options(app, a);
  cli::parse_args(app, args);
  if (!a.depth_files.empty() || !a.cloud_files.empty()) throw Error("gmapp.perceive: give files as depth=... and cloud=...");
  std::vector<cli::PerceiveInput> inputs;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < depths.size(); ++i) {
    const std::string name = "depth[" + std::to_string(i) + "]";
    if (py::isinstance<py::str>(depths[i])) {
      const std::string f = depths[i].cast<std::string>();
      py::gil_scoped_release unlocked;
      inputs.push_back({f, std::make_shared<const perception::DepthImage>(perception::read_depth(f)), nullptr});
    } else {
      inputs.push_back({name, depth_of(depths[i], name), nullptr});
    }
  }
  for (std::size_t i = 0; i < clouds.size(); ++i) {
    const std::string name = "cloud[" + std::to_string(i) + "]";
    if (py::isinstance<py::str>(clouds[i])) {
      const std::string f = clouds[i].cast<std::string>();
      py::gil_scoped_release unlocked;
      inputs.push_back({f, nullptr, std::make_shared<const perception::PointCloud>(perception::read_cloud(f))});
    } else {
      inputs.push_back({name, nullptr, cloud_of(clouds[i], name)});
    }
  }
  const double read_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  cli::PerceiveRun r;
  {
    py::gil_scoped_release unlocked;
    r = cli::perceive_result(a, inputs, read_ms, true);
  }
  return py::make_tuple(r.json.dump(), std::make_shared<world::SphereWorld>(std::move(r.result.world)));
}

// One frame of Pipeline.run: a dict with "depth" (and "intrinsics", "depth_scale") or "cloud", and
// optionally "extrinsics" and "stamp".
perception::SensorFrame frame_of(const py::handle& h, std::size_t i) {
  const std::string name = "frames[" + std::to_string(i) + "]";
  if (!py::isinstance<py::dict>(h)) throw Error(name + ": expected a dict with \"depth\" or \"cloud\"");
  const py::dict d = py::reinterpret_borrow<py::dict>(h);
  for (const auto& kv : d) {
    const std::string k = py::str(kv.first);
    if (k != "depth" && k != "cloud" && k != "intrinsics" && k != "depth_scale" && k != "extrinsics" && k != "stamp")
      throw Error(name + ": unknown key '" + k + "' (depth, cloud, intrinsics, depth_scale, extrinsics, stamp)");
  }
  if (d.contains("depth") == d.contains("cloud")) throw Error(name + ": needs exactly one of \"depth\" and \"cloud\"");
  const Motorf e = d.contains("extrinsics") ? pose_of(d["extrinsics"], name + "[\"extrinsics\"]") : Motorf();
  const double stamp = d.contains("stamp") ? d["stamp"].cast<double>() : 0.0;
  if (!std::isfinite(stamp)) throw Error(name + "[\"stamp\"] is not finite");
  if (d.contains("cloud")) return perception::SensorFrame(cloud_of(d["cloud"], name + "[\"cloud\"]"), e, stamp);
  if (!d.contains("intrinsics")) throw Error(name + ": a depth frame needs \"intrinsics\" (fx, fy, cx, cy)");
  const FloatArray k = matrix(d["intrinsics"], 4, (name + "[\"intrinsics\"]").c_str(), false);
  if (k.shape(0) != 1) throw Error(name + "[\"intrinsics\"]: expected (fx, fy, cx, cy)");
  const float scale = d.contains("depth_scale") ? d["depth_scale"].cast<float>() : 0.001f;
  if (!(scale > 0.0f) || !std::isfinite(scale)) throw Error(name + "[\"depth_scale\"] must be finite and > 0");
  return perception::SensorFrame(depth_of(d["depth"], name + "[\"depth\"]"),
                                 perception::Intrinsics{k.data()[0], k.data()[1], k.data()[2], k.data()[3]}, scale, e, stamp);
}

perception::PipelineSettings pipeline_settings(float voxel, const py::object& crop, int min_points, int persistence,
                                               float self_margin, const std::string& device, int threads) {
  perception::PipelineSettings s;
  s.voxel = voxel;
  if (!crop.is_none()) {
    const FloatArray c = matrix(crop, 6, "crop", false);
    if (c.shape(0) != 1) throw Error("crop: expected (xmin, ymin, zmin, xmax, ymax, zmax)");
    for (int i = 0; i < 6; ++i) s.crop[i] = c.data()[i];
  }
  s.min_points = min_points;
  s.persistence = persistence;
  s.self_margin = self_margin;
  s.threads = threads;
  if (device == "cuda" || (device == "auto" && exec::cuda_available()))
    s.device = perception::PipelineDevice::cuda;
  else if (device != "cpu" && device != "auto")
    throw Error("device must be cpu, cuda or auto");
  perception::validate(s);
  return s;
}

}  // namespace

void bind_perception(py::module_& m) {
  m.def(
      "read_depth",
      [](const std::string& path) {
        perception::DepthImage d;
        {
          py::gil_scoped_release unlocked;
          d = perception::read_depth(path);
        }
        py::array_t<std::uint16_t> a({static_cast<py::ssize_t>(d.height), static_cast<py::ssize_t>(d.width)});
        std::copy(d.data.begin(), d.data.end(), a.mutable_data());
        return a;
      },
      py::arg("path"), "A 16-bit depth image (PNG or TIFF) as an (H, W) uint16 array of raw values.");
  m.def(
      "read_cloud",
      [](const std::string& path) {
        perception::PointCloud c;
        {
          py::gil_scoped_release unlocked;
          c = perception::read_cloud(path);
        }
        const bool organised = c.organised();
        std::vector<py::ssize_t> shape = organised ? std::vector<py::ssize_t>{c.height, c.width, 3}
                                                   : std::vector<py::ssize_t>{static_cast<py::ssize_t>(c.size()), 3};
        py::array_t<float> a(shape);
        float* p = a.mutable_data();
        for (std::size_t i = 0; i < c.size(); ++i) {
          p[3 * i] = c.x[i];
          p[3 * i + 1] = c.y[i];
          p[3 * i + 2] = c.z[i];
        }
        return a;
      },
      py::arg("path"),
      "A point cloud (.ply or .pcd) as an (M, 3) float32 array, (H, W, 3) where the file is organised; NaN = invalid.");
  m.def("_perceive", &perceive, py::arg("args"), py::arg("depths"), py::arg("clouds"));

  py::class_<perception::Pipeline>(m, "Pipeline", R"doc(
The perception pipeline (docs/perception.md) for loops over frames. Pipeline(voxel=0.04, crop=None,
min_points=1, persistence=1, self_margin=0.02, device="cpu", threads=1). run(frames): frames is a
list of dicts, {"depth": (H, W) uint16, "intrinsics": (fx, fy, cx, cy), "depth_scale": 0.001} or
{"cloud": (M, 3)}, each with an optional "extrinsics" (x, y, z[, qw, qx, qy, qz]) and "stamp";
returns {world: SphereWorld, counts: {...}, timings_ms: {...}}.)doc")
      .def(py::init([](float voxel, const py::object& crop, int min_points, int persistence, float self_margin,
                       const std::string& device, int threads) {
             return perception::Pipeline(pipeline_settings(voxel, crop, min_points, persistence, self_margin, device, threads));
           }),
           py::arg("voxel") = 0.04f, py::arg("crop") = py::none(), py::arg("min_points") = 1, py::arg("persistence") = 1,
           py::arg("self_margin") = 0.02f, py::arg("device") = "cpu", py::arg("threads") = 1)
      .def(
          "set_robot_spheres",
          [](perception::Pipeline& p, const py::handle& w) -> perception::Pipeline& {
            p.set_robot_spheres(*as_world(w));
            return p;
          },
          py::arg("spheres"), py::return_value_policy::reference_internal,
          "The robot's collision spheres (a SphereWorld or an (N, 4) array, base frame) for the self-filter; returns self.")
      .def(
          "set_panda",
          [](perception::Pipeline& p, const std::vector<double>& joints) -> perception::Pipeline& {
            robot::JointVector q = robot::kPandaReady;
            if (!joints.empty()) {
              if (joints.size() != q.size()) throw Error("joints: expected the Panda's 7 joint angles");
              for (std::size_t i = 0; i < q.size(); ++i) q[i] = joints[i];
            }
            robot::validate_joints(q, "joints");
            world::SphereWorld w;
            for (const auto& s : robot::posed_spheres(q)) w.add(s.centre.x, s.centre.y, s.centre.z, s.radius);
            p.set_robot_spheres(std::move(w));
            return p;
          },
          py::arg("joints") = std::vector<double>{}, py::return_value_policy::reference_internal,
          "Self-filter the Panda posed at joints (default the ready pose); returns self.")
      .def(
          "run",
          [](perception::Pipeline& p, const py::list& frames) {
            std::vector<perception::SensorFrame> fs;
            for (std::size_t i = 0; i < frames.size(); ++i) fs.push_back(frame_of(frames[i], i));
            perception::PipelineResult r;
            {
              py::gil_scoped_release unlocked;
              r = p.run(fs);
            }
            py::dict out;
            out["counts"] = counts_dict(r.counts);
            out["timings_ms"] = timings_dict(r.timings);
            out["world"] = std::make_shared<world::SphereWorld>(std::move(r.world));
            return out;
          },
          py::arg("frames"), "One fused frame through every stage.")
      .def("reset", &perception::Pipeline::reset, "Forgets the persistence history.")
      .def_property_readonly("device", [](const perception::Pipeline& p) {
        return p.settings().device == perception::PipelineDevice::cuda ? "cuda" : "cpu";
      });
}

}  // namespace gmapp::python
