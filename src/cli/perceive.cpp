// gmapp perceive: depth images and point clouds → the sphere world (docs/perception.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <utility>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/robot/panda.hpp"

namespace gmapp::cli {

int run_perceive(int argc, char** argv) {
  CLI::App app("Depth images and point clouds to the sphere world (CPU pipeline)", "gmapp perceive");
  std::vector<std::string> depth_files, cloud_files, intrinsics_s, scale_s, extrinsics_s;
  std::string crop_s, robot = "none", joints_s, device = "auto", out_path, start_s, goal_s;
  float voxel = 0.04f, margin = 0.02f;
  int min_points = 1, threads = 1;
  bool json = false;
  auto* o_depth = app.add_option("--depth", depth_files, "16-bit depth image (PNG or TIFF), repeatable");
  app.add_option("--intrinsics", intrinsics_s, "fx,fy,cx,cy (pixels) per --depth in order, or one for all");
  app.add_option("--depth-scale", scale_s, "metres per raw depth unit per --depth in order, or one for all (default 0.001)");
  auto* o_cloud = app.add_option("--cloud", cloud_files, "point cloud (.ply or .pcd), repeatable");
  app.add_option("--extrinsics", extrinsics_s,
                 "sensor pose in the robot base frame x,y,z[,qw,qx,qy,qz], one per input (--depth/--cloud) in "
                 "command-line order; inputs without one are in the base frame");
  app.add_option("--crop", crop_s, "workspace box xmin,ymin,zmin,xmax,ymax,zmax (base frame, m; default none)");
  app.add_option("--voxel", voxel, "voxel edge = 2 r_O, m (default 0.04)");
  app.add_option("--min-points", min_points, "points a voxel needs (default 1)");
  app.add_option("--threads", threads, "CPU threads for the pipeline (default 1; 0 = all)");
  app.add_option("--self-margin", margin, "self-filter margin added to each robot sphere, m (default 0.02)");
  app.add_option("--robot", robot, "none | panda: remove the robot's collision spheres (default none)");
  app.add_option("--joints", joints_s, "the Panda's joint angles q1,...,q7 (rad; default the ready pose)");
  app.add_option("--device", device, "cpu | cuda | auto (default auto)");
  app.add_option("--out", out_path, "write the sphere world as a scene file (docs/scenes.md) for gmapp plan --scene");
  app.add_option("--start", start_s, "the scene's start pose x,y,z[,qw,qx,qy,qz] (default: the TCP with --robot panda, else 0,-2,0)");
  app.add_option("--goal", goal_s, "the scene's goal pose x,y,z[,qw,qx,qy,qz] (default: the start with --robot panda, else 0,2,0)");
  app.add_flag("--json", json, "print one JSON object");
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;

  using Clock = std::chrono::steady_clock;
  perception::PipelineSettings ps;
  std::vector<perception::PointCloud> clouds;
  std::vector<perception::DepthImage> images;
  std::vector<std::pair<perception::Intrinsics, float>> cameras;
  std::vector<char> is_depth;
  std::vector<perception::SensorFrame> frames;
  std::vector<std::string> names;
  robot::JointVector q = robot::kPandaReady;
  double read_ms = 0;
  try {
    if (device != "cpu" && device != "cuda" && device != "auto") throw Error("--device must be cpu, cuda or auto");
    if (device == "cuda" && !exec::cuda_available()) throw Error("--device cuda: " + exec::cuda_unavailable_reason());
    if (robot != "none" && robot != "panda") throw Error("--robot must be none or panda");
    if (!joints_s.empty() && robot != "panda") throw Error("--joints needs --robot panda");
    if (depth_files.empty() && cloud_files.empty()) throw Error("no input: give at least one --depth or --cloud");
    const std::size_t nd = depth_files.size();
    if (nd == 0 && (!intrinsics_s.empty() || !scale_s.empty())) throw Error("--intrinsics and --depth-scale need --depth");
    if (nd > 0 && intrinsics_s.empty()) throw Error("--depth needs --intrinsics fx,fy,cx,cy");
    if (intrinsics_s.size() != 1 && intrinsics_s.size() != nd && nd > 0)
      throw Error("--intrinsics: give one for all --depth images or one per image (" + std::to_string(nd) + "), got " +
                  std::to_string(intrinsics_s.size()));
    if (scale_s.size() > 1 && scale_s.size() != nd)
      throw Error("--depth-scale: give one for all --depth images or one per image (" + std::to_string(nd) + "), got " +
                  std::to_string(scale_s.size()));
    const std::size_t ninputs = nd + cloud_files.size();
    if (extrinsics_s.size() > ninputs)
      throw Error("--extrinsics: " + std::to_string(extrinsics_s.size()) + " given for " + std::to_string(ninputs) + " input(s)");
    if (!crop_s.empty()) {
      const auto v = parse_numbers("--crop", crop_s, {6});
      for (int i = 0; i < 6; ++i) ps.crop[i] = static_cast<float>(v[i]);
    }
    ps.voxel = voxel;
    ps.min_points = min_points;
    ps.threads = threads;
    ps.self_margin = margin;
    perception::validate(ps);
    if (robot == "panda" && !joints_s.empty()) {
      const auto v = parse_numbers("--joints", joints_s, {7});
      for (int i = 0; i < 7; ++i) q[i] = v[i];
      robot::validate_joints(q, "--joints");
    }
    // Inputs in command-line order: CLI11 records the order the options were parsed in.
    std::size_t di = 0, ci = 0;
    const auto t_read = Clock::now();
    for (const CLI::Option* o : app.parse_order()) {
      if (o != o_depth && o != o_cloud) continue;
      if (o == o_depth) {
        const std::string& f = depth_files[di];
        const perception::Intrinsics k = perception::parse_intrinsics(intrinsics_s[intrinsics_s.size() == 1 ? 0 : di]);
        float scale = 0.001f;
        if (!scale_s.empty())
          scale = static_cast<float>(parse_numbers("--depth-scale", scale_s[scale_s.size() == 1 ? 0 : di], {1})[0]);
        if (!(scale > 0)) throw Error("--depth-scale must be > 0");
        // The pipeline back-projects depth frames itself (on the device for --device cuda).
        images.push_back(perception::read_depth(f));
        cameras.emplace_back(k, scale);
        is_depth.push_back(1);
        names.push_back(f);
        ++di;
      } else {
        clouds.push_back(perception::read_cloud(cloud_files[ci]));
        is_depth.push_back(0);
        names.push_back(cloud_files[ci]);
        ++ci;
      }
    }
    read_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_read).count();
    std::size_t nc = 0, ni = 0;
    for (std::size_t i = 0; i < is_depth.size(); ++i) {
      Motorf e;
      if (i < extrinsics_s.size()) e = parse_pose("--extrinsics", extrinsics_s[i]);
      if (is_depth[i]) {
        frames.emplace_back(&images[ni], cameras[ni].first, cameras[ni].second, e);
        ++ni;
      } else {
        frames.emplace_back(&clouds[nc++], e);
      }
    }
  } catch (const Error& e) {
    std::cerr << "gmapp perceive: " << e.what() << "\n";
    return kExitUsage;
  }
  const bool use_cuda = device == "cuda" || (device == "auto" && exec::cuda_available());
  if (device == "auto")
    (json ? std::cerr : std::cout) << "device: auto -> "
                                   << (use_cuda ? std::string("cuda") : "cpu (" + exec::cuda_unavailable_reason() + ")") << "\n";
  ps.device = use_cuda ? perception::PipelineDevice::cuda : perception::PipelineDevice::cpu;
  std::unique_ptr<perception::Pipeline> pipe_ptr;
  try {
    pipe_ptr = std::make_unique<perception::Pipeline>(ps);
  } catch (const Error& e) {
    std::cerr << "gmapp perceive: " << e.what() << "\n";
    return kExitUsage;
  }
  perception::Pipeline& pipe = *pipe_ptr;
  std::vector<world::Sphere> arm;
  if (robot == "panda") {
    arm = robot::posed_spheres(q);
    world::SphereWorld w;
    for (const auto& s : arm) w.add(s.centre.x, s.centre.y, s.centre.z, s.radius);
    pipe.set_robot_spheres(std::move(w));
  }
  perception::PipelineResult r;
  try {
    r = pipe.run(frames);
  } catch (const Error& e) {
    std::cerr << "gmapp perceive: " << e.what() << "\n";
    return kExitUsage;
  }
  const auto& c = r.counts;
  const auto& t = r.timings;

  if (!out_path.empty()) {
    try {
      eval::Scene s;
      s.name = "perceived";
      s.raw = r.world;
      s.r_o = ps.voxel * 0.5f;
      if (robot == "panda") {
        s.robot = "panda";
        s.q_start = q;
        s.start = robot::panda_fk(q);
        s.goal = s.start;
      }
      if (!start_s.empty()) s.start = parse_pose("--start", start_s);
      if (!goal_s.empty()) s.goal = parse_pose("--goal", goal_s);
      std::ofstream f(out_path);
      if (!f) throw Error("--out: cannot write " + out_path);
      f << eval::to_scene_json(s);
      if (!f) throw Error("--out: writing " + out_path + " failed");
    } catch (const Error& e) {
      std::cerr << "gmapp perceive: " << e.what() << "\n";
      return kExitUsage;
    }
  }

  if (json) {
    nlohmann::json j;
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
    j["timings_ms"] = {{"read", read_ms},           {"transform", t.transform}, {"crop", t.crop},
                       {"self_filter", t.self_filter}, {"voxelize", t.voxelize}, {"filter", t.filter},
                       {"spheres", t.spheres},      {"total", t.total}};
    j["out"] = out_path.empty() ? nlohmann::json(nullptr) : nlohmann::json(out_path);
    std::cout << j.dump() << "\n";
    return 0;
  }
  const std::uint64_t after_transform = c.points_in - c.invalid, after_crop = after_transform - c.cropped,
                      after_self = after_crop - c.self_filtered;
  std::printf("inputs: %zu (%zu depth, %zu cloud), voxel %g m, min points %d, robot %s\n", names.size(), depth_files.size(),
              cloud_files.size(), static_cast<double>(ps.voxel), ps.min_points, robot.c_str());
  std::printf("%-12s %12s %12s %10s\n", "stage", "left", "removed", "ms");
  std::printf("%-12s %12llu %12s %10.3f\n", "read", static_cast<unsigned long long>(c.points_in), "", read_ms);
  std::printf("%-12s %12llu %12llu %10.3f  (invalid)\n", "transform", static_cast<unsigned long long>(after_transform),
              static_cast<unsigned long long>(c.invalid), t.transform);
  std::printf("%-12s %12llu %12llu %10.3f\n", "crop", static_cast<unsigned long long>(after_crop),
              static_cast<unsigned long long>(c.cropped), t.crop);
  std::printf("%-12s %12llu %12llu %10.3f\n", "self_filter", static_cast<unsigned long long>(after_self),
              static_cast<unsigned long long>(c.self_filtered), t.self_filter);
  std::printf("%-12s %12llu %12s %10.3f  (voxels)\n", "voxelize", static_cast<unsigned long long>(c.voxels), "", t.voxelize);
  std::printf("%-12s %12llu %12llu %10.3f\n", "filter", static_cast<unsigned long long>(c.voxels - c.below_min_points - c.not_persistent),
              static_cast<unsigned long long>(c.below_min_points + c.not_persistent), t.filter);
  std::printf("%-12s %12llu %12s %10.3f  (spheres, r = %g m)\n", "spheres", static_cast<unsigned long long>(c.spheres), "",
              t.spheres, static_cast<double>(ps.voxel * 0.5f));
  std::printf("%-12s %12s %12s %10.3f  (pipeline, without read)\n", "total", "", "", t.total);
  if (!out_path.empty()) std::printf("wrote %s\n", out_path.c_str());
  return 0;
}

}  // namespace gmapp::cli
