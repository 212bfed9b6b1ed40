// gmapp perceive: depth images and point clouds → the sphere world (docs/perception.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/robot/panda.hpp"
#include "progress.hpp"

namespace gmapp::cli {

void add_perceive_options(CLI::App& app, PerceiveArgs& a) {
  app.add_option("--depth", a.depth_files, "16-bit depth image (PNG or TIFF), repeatable");
  app.add_option("--intrinsics", a.intrinsics_s, "fx,fy,cx,cy (pixels) per --depth in order, or one for all");
  app.add_option("--depth-scale", a.scale_s, "metres per raw depth unit per --depth in order, or one for all (default 0.001)");
  app.add_option("--cloud", a.cloud_files, "point cloud (.ply or .pcd), repeatable");
  app.add_option("--extrinsics", a.extrinsics_s,
                 "sensor pose in the robot base frame x,y,z[,qw,qx,qy,qz], one per input (--depth/--cloud) in "
                 "command-line order; inputs without one are in the base frame");
  app.add_option("--crop", a.crop_s, "workspace box xmin,ymin,zmin,xmax,ymax,zmax (base frame, m; default none)");
  app.add_option("--voxel", a.voxel, "voxel edge = 2 r_O, m (default 0.04)");
  app.add_option("--min-points", a.min_points, "points a voxel needs (default 1)");
  app.add_option("--threads", a.threads, "CPU threads for the pipeline (default 1; 0 = all)");
  app.add_option("--self-margin", a.margin, "self-filter margin added to each robot sphere, m (default 0.02)");
  app.add_option("--robot", a.robot, "none | panda: remove the robot's collision spheres (default none)");
  app.add_option("--joints", a.joints_s, "the Panda's joint angles q1,...,q7 (rad; default the ready pose)");
  app.add_option("--device", a.device, "cpu | cuda | auto (default auto)");
  app.add_option("--out", a.out_path, "write the sphere world as a scene file (docs/scenes.md) for gmapp plan --scene");
  app.add_option("--start", a.start_s,
                 "the scene's start pose x,y,z[,qw,qx,qy,qz] (default: the TCP with --robot panda, else 0,-2,0)");
  app.add_option("--goal", a.goal_s,
                 "the scene's goal pose x,y,z[,qw,qx,qy,qz] (default: the start with --robot panda, else 0,2,0)");
  app.add_flag("--json", a.json, "print one JSON object");
  app.add_flag("--quiet", a.quiet, "no progress lines on stderr (a line a file where there are more than 4)");
}

namespace {

// Checks what needs no pixel; returns the pipeline's settings (device cpu) and sets the Panda's
// joints. Throws gmapp::Error naming the option.
perception::PipelineSettings check_args(const PerceiveArgs& a, std::size_t nd, std::size_t nc, robot::JointVector& q) {
  if (a.device != "cpu" && a.device != "cuda" && a.device != "auto") throw Error("--device must be cpu, cuda or auto");
  if (a.device == "cuda" && !exec::cuda_available()) throw Error("--device cuda: " + exec::cuda_unavailable_reason());
  if (a.robot != "none" && a.robot != "panda") throw Error("--robot must be none or panda");
  if (!a.joints_s.empty() && a.robot != "panda") throw Error("--joints needs --robot panda");
  if (nd == 0 && nc == 0) throw Error("no input: give at least one --depth or --cloud");
  if (nd == 0 && (!a.intrinsics_s.empty() || !a.scale_s.empty())) throw Error("--intrinsics and --depth-scale need --depth");
  if (nd > 0 && a.intrinsics_s.empty()) throw Error("--depth needs --intrinsics fx,fy,cx,cy");
  if (a.intrinsics_s.size() != 1 && a.intrinsics_s.size() != nd && nd > 0)
    throw Error("--intrinsics: give one for all --depth images or one per image (" + std::to_string(nd) + "), got " +
                std::to_string(a.intrinsics_s.size()));
  if (a.scale_s.size() > 1 && a.scale_s.size() != nd)
    throw Error("--depth-scale: give one for all --depth images or one per image (" + std::to_string(nd) + "), got " +
                std::to_string(a.scale_s.size()));
  const std::size_t ninputs = nd + nc;
  if (a.extrinsics_s.size() > ninputs)
    throw Error("--extrinsics: " + std::to_string(a.extrinsics_s.size()) + " given for " + std::to_string(ninputs) + " input(s)");
  perception::PipelineSettings ps;
  if (!a.crop_s.empty()) {
    const auto v = parse_numbers("--crop", a.crop_s, {6});
    for (int i = 0; i < 6; ++i) ps.crop[i] = static_cast<float>(v[i]);
  }
  ps.voxel = a.voxel;
  ps.min_points = a.min_points;
  ps.threads = a.threads;
  ps.self_margin = a.margin;
  perception::validate(ps);
  if (a.robot == "panda" && !a.joints_s.empty()) {
    const auto v = parse_numbers("--joints", a.joints_s, {7});
    for (int i = 0; i < 7; ++i) q[i] = v[i];
    robot::validate_joints(q, "--joints");
  }
  return ps;
}

// The inputs as the pipeline's frames: the i-th depth image gets the i-th (or the only)
// --intrinsics and --depth-scale, the i-th input the i-th --extrinsics. Throws gmapp::Error naming
// the option.
std::vector<perception::SensorFrame> frames_of(const PerceiveArgs& a, const std::vector<PerceiveInput>& inputs) {
  std::vector<perception::SensorFrame> frames;
  std::size_t di = 0;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const PerceiveInput& in = inputs[i];
    if (!in.depth == !in.cloud) throw Error("input " + in.name + ": needs exactly one of a depth image and a cloud");
    const Motorf e = i < a.extrinsics_s.size() ? parse_pose("--extrinsics", a.extrinsics_s[i]) : Motorf();
    if (in.cloud) {
      frames.emplace_back(in.cloud, e);
      continue;
    }
    const perception::Intrinsics k = perception::parse_intrinsics(a.intrinsics_s[a.intrinsics_s.size() == 1 ? 0 : di]);
    float scale = 0.001f;
    if (!a.scale_s.empty())
      scale = static_cast<float>(parse_numbers("--depth-scale", a.scale_s[a.scale_s.size() == 1 ? 0 : di], {1})[0]);
    if (!(scale > 0)) throw Error("--depth-scale must be > 0");
    // The pipeline back-projects depth frames itself (on the device for --device cuda).
    frames.emplace_back(in.depth, k, scale, e);
    ++di;
  }
  return frames;
}

// The files in command-line order (CLI11 records the order the options were parsed in).
std::vector<PerceiveInput> read_inputs(const CLI::App& app, const PerceiveArgs& a, double& read_ms) {
  using Clock = std::chrono::steady_clock;
  const CLI::Option* o_depth = app.get_option("--depth");
  const CLI::Option* o_cloud = app.get_option("--cloud");
  std::vector<PerceiveInput> in;
  std::size_t di = 0, ci = 0;
  const int files = static_cast<int>(a.depth_files.size() + a.cloud_files.size());
  Progress progress("gmapp perceive: read", files, !a.quiet && files > 4, false);
  const auto t_read = Clock::now();
  for (const CLI::Option* o : app.parse_order()) {
    if (o == o_depth) {
      const std::string& f = a.depth_files[di++];
      in.push_back({f, std::make_shared<const perception::DepthImage>(perception::read_depth(f)), nullptr});
    } else if (o == o_cloud) {
      const std::string& f = a.cloud_files[ci++];
      in.push_back({f, nullptr, std::make_shared<const perception::PointCloud>(perception::read_cloud(f))});
    } else {
      continue;
    }
    progress.done(static_cast<int>(in.size()) - 1, in.back().name);
  }
  read_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_read).count();
  return in;
}

// A scene (docs/scenes.md) holding the spheres, for gmapp plan --scene. Throws gmapp::Error.
void write_scene(const PerceiveArgs& a, const perception::PipelineSettings& ps, const robot::JointVector& q,
                 const perception::PipelineResult& r) {
  eval::Scene s;
  s.name = "perceived";
  s.raw = r.world;
  s.r_o = ps.voxel * 0.5f;
  if (a.robot == "panda") {
    s.robot = "panda";
    s.q_start = q;
    s.start = robot::panda_fk(q);
    s.goal = s.start;
  }
  if (!a.start_s.empty()) s.start = parse_pose("--start", a.start_s);
  if (!a.goal_s.empty()) s.goal = parse_pose("--goal", a.goal_s);
  std::ofstream f(a.out_path);
  if (!f) throw Error("--out: cannot write " + a.out_path);
  f << eval::to_scene_json(s);
  if (!f) throw Error("--out: writing " + a.out_path + " failed");
}

nlohmann::json result_json(const PerceiveArgs& a, const std::vector<PerceiveInput>& inputs, double read_ms, bool use_cuda,
                           const perception::PipelineSettings& ps, const perception::PipelineResult& r) {
  const auto& c = r.counts;
  const auto& t = r.timings;
  nlohmann::json j;
  std::vector<std::string> names;
  for (const PerceiveInput& in : inputs) names.push_back(in.name);
  j["inputs"] = names;
  j["device"] = use_cuda ? "cuda" : "cpu";
  j["voxel"] = std::round(static_cast<double>(ps.voxel) * 1e9) / 1e9;
  j["points_in"] = c.points_in;
  j["invalid"] = c.invalid;
  j["cropped"] = c.cropped;
  j["self_filtered"] = c.self_filtered;
  j["voxels"] = c.voxels;
  j["below_min_points"] = c.below_min_points;
  j["spheres"] = c.spheres;
  j["timings_ms"] = {{"read", read_ms},        {"transform", t.transform}, {"crop", t.crop},       {"self_filter", t.self_filter},
                     {"voxelize", t.voxelize}, {"filter", t.filter},       {"spheres", t.spheres}, {"total", t.total}};
  j["out"] = a.out_path.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.out_path);
  return j;
}

// Per stage: the points (or voxels) left, removed, and ms.
void print_table(const PerceiveArgs& a, const std::vector<PerceiveInput>& inputs, double read_ms,
                 const perception::PipelineSettings& ps, const perception::PipelineResult& r) {
  const auto& c = r.counts;
  const auto& t = r.timings;
  const std::uint64_t after_transform = c.points_in - c.invalid, after_crop = after_transform - c.cropped,
                      after_self = after_crop - c.self_filtered;
  std::printf("inputs: %zu (%zu depth, %zu cloud), voxel %g m, min points %d, robot %s\n", inputs.size(), a.depth_files.size(),
              a.cloud_files.size(), static_cast<double>(ps.voxel), ps.min_points, a.robot.c_str());
  std::printf("%-12s %12s %12s %10s\n", "stage", "left", "removed", "ms");
  std::printf("%-12s %12llu %12s %10.3f\n", "read", static_cast<unsigned long long>(c.points_in), "", read_ms);
  std::printf("%-12s %12llu %12llu %10.3f  (invalid)\n", "transform", static_cast<unsigned long long>(after_transform),
              static_cast<unsigned long long>(c.invalid), t.transform);
  std::printf("%-12s %12llu %12llu %10.3f\n", "crop", static_cast<unsigned long long>(after_crop),
              static_cast<unsigned long long>(c.cropped), t.crop);
  std::printf("%-12s %12llu %12llu %10.3f\n", "self_filter", static_cast<unsigned long long>(after_self),
              static_cast<unsigned long long>(c.self_filtered), t.self_filter);
  std::printf("%-12s %12llu %12s %10.3f  (voxels)\n", "voxelize", static_cast<unsigned long long>(c.voxels), "", t.voxelize);
  std::printf("%-12s %12llu %12llu %10.3f\n", "filter",
              static_cast<unsigned long long>(c.voxels - c.below_min_points - c.not_persistent),
              static_cast<unsigned long long>(c.below_min_points + c.not_persistent), t.filter);
  std::printf("%-12s %12llu %12s %10.3f  (spheres, r = %g m)\n", "spheres", static_cast<unsigned long long>(c.spheres), "",
              t.spheres, static_cast<double>(ps.voxel * 0.5f));
  std::printf("%-12s %12s %12s %10.3f  (pipeline, without read)\n", "total", "", "", t.total);
  if (!a.out_path.empty()) std::printf("wrote %s\n", a.out_path.c_str());
}

}  // namespace

PerceiveRun perceive_result(const PerceiveArgs& a, const std::vector<PerceiveInput>& inputs, double read_ms, bool quiet) {
  std::size_t nd = 0;
  for (const PerceiveInput& in : inputs) nd += in.depth ? 1 : 0;
  robot::JointVector q = robot::kPandaReady;
  PerceiveRun run;
  run.settings = check_args(a, nd, inputs.size() - nd, q);
  const std::vector<perception::SensorFrame> frames = frames_of(a, inputs);
  const bool use_cuda = a.device == "cuda" || (a.device == "auto" && exec::cuda_available());
  if (a.device == "auto" && !quiet)
    (a.json ? std::cerr : std::cout) << "device: auto -> "
                                     << (use_cuda ? std::string("cuda") : "cpu (" + exec::cuda_unavailable_reason() + ")")
                                     << "\n";
  run.settings.device = use_cuda ? perception::PipelineDevice::cuda : perception::PipelineDevice::cpu;
  perception::Pipeline pipe(run.settings);
  if (a.robot == "panda") {
    world::SphereWorld w;
    for (const auto& s : robot::posed_spheres(q)) w.add(s.centre.x, s.centre.y, s.centre.z, s.radius);
    pipe.set_robot_spheres(std::move(w));
  }
  run.result = pipe.run(frames);
  if (!a.out_path.empty()) write_scene(a, run.settings, q, run.result);
  run.json = result_json(a, inputs, read_ms, use_cuda, run.settings, run.result);
  return run;
}

int run_perceive(int argc, char** argv) {
  CLI::App app("Depth images and point clouds to the sphere world (CPU pipeline)", "gmapp perceive");
  PerceiveArgs a;
  add_perceive_options(app, a);
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  try {
    double read_ms = 0;
    robot::JointVector q = robot::kPandaReady;
    check_args(a, a.depth_files.size(), a.cloud_files.size(), q);  // before reading any file
    const std::vector<PerceiveInput> inputs = read_inputs(app, a, read_ms);
    const PerceiveRun r = perceive_result(a, inputs, read_ms, false);
    if (a.json)
      std::cout << r.json.dump() << "\n";
    else
      print_table(a, inputs, read_ms, r.settings, r.result);
  } catch (const Error& e) {
    std::cerr << "gmapp perceive: " << e.what() << "\n";
    return kExitUsage;
  }
  return 0;
}

}  // namespace gmapp::cli
