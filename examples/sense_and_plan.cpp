// sense_and_plan — a depth camera's frame to a planning cycle: the whole loop a robot runs.
//   depth image → perception::Pipeline (back-projection, crop, voxels) → sphere world →
//   planner::Planner (MULTI agents, N_k-step rollouts, the best one) → the next command.
// On a machine with a GPU (built with CUDA) the pipeline and the rollouts run there and the world
// never leaves the GPU (PipelineSettings::device_world → Planner::set_world); elsewhere, or with
// --cpu, both run on the CPU. With no arguments a synthetic frame (a box on a floor seen from
// 1.5 m) stands in for the camera:
//   sense_and_plan [--cpu] [depth.png fx fy cx cy [metres_per_unit]]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gmapp/gmapp.hpp"

namespace {

using namespace gmapp;
using Clock = std::chrono::steady_clock;

double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

// A 320×240 frame of a camera 1.5 m above a floor looking down, a 0.4 m box on the floor
// (depth in millimetres, 0 = no measurement at the image border).
perception::DepthImage synthetic_frame(perception::Intrinsics& k) {
  perception::DepthImage d;
  d.width = 320;
  d.height = 240;
  d.data.assign(static_cast<std::size_t>(d.width) * d.height, 0);
  k = perception::Intrinsics{250.0f, 250.0f, 160.0f, 120.0f};
  for (std::uint32_t v = 2; v + 2 < d.height; ++v)
    for (std::uint32_t u = 2; u + 2 < d.width; ++u) {
      const float x = (static_cast<float>(u) - k.cx) / k.fx, y = (static_cast<float>(v) - k.cy) / k.fy;
      float z = 1.5f;  // the floor
      const float bx = x * 1.1f, by = y * 1.1f;  // where the ray is at the box top (1.1 m away)
      if (bx > -0.1f && bx < 0.3f && by > -0.2f && by < 0.2f) z = 1.1f;
      d.data[static_cast<std::size_t>(v) * d.width + u] = static_cast<std::uint16_t>(z * 1000.0f);
    }
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  bool cpu = false;
  std::vector<std::string> args;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--cpu") == 0)
      cpu = true;
    else
      args.push_back(argv[i]);
  }
  try {
    perception::Intrinsics k;
    float scale = 0.001f;
    perception::DepthImage depth;
    if (args.empty()) {
      depth = synthetic_frame(k);
      std::printf("synthetic frame %ux%u (a box on a floor)\n", depth.width, depth.height);
    } else if (args.size() >= 5) {
      depth = perception::read_depth(args[0]);
      k = perception::Intrinsics{std::stof(args[1]), std::stof(args[2]), std::stof(args[3]), std::stof(args[4])};
      if (args.size() >= 6) scale = std::stof(args[5]);
      std::printf("%s: %ux%u\n", args[0].c_str(), depth.width, depth.height);
    } else {
      std::fprintf(stderr, "usage: sense_and_plan [--cpu] [depth.png fx fy cx cy [metres_per_unit]]\n");
      return 2;
    }
    const bool gpu = !cpu && exec::cuda_available();
    if (!cpu && !gpu) std::printf("no GPU (%s): the CPU runs both\n", exec::cuda_unavailable_reason().c_str());

    // The camera looks down the base frame's −z from 1.5 m: its optical axis is +z, so turn it
    // about x by π and lift it (the base frame's floor is z = 0).
    const Motorf camera(Rotor<float>::from_rotation_vector({3.14159265f, 0.0f, 0.0f}), {0.0f, 0.0f, 1.5f});
    perception::PipelineSettings ps;
    ps.voxel = 0.04f;
    ps.crop = {-2.0f, -2.0f, 0.02f, 2.0f, 2.0f, 2.0f};  // drop the floor itself
    ps.device = gpu ? perception::PipelineDevice::cuda : perception::PipelineDevice::cpu;
    ps.device_world = gpu;  // the planner's world is built on the GPU, from the spheres there
    perception::Pipeline pipeline(ps);
    const std::vector<perception::SensorFrame> frames = {
        {std::make_shared<const perception::DepthImage>(std::move(depth)), k, scale, camera}};  // shared, not copied

    std::vector<planner::AgentConfig> agents = planner::multi_ensemble();
    planner::Planner planner(agents, planner::PlannerSettings{}, gpu ? exec::cuda : exec::cpu_grid);
    planner::AgentState robot;
    robot.pose = Motorf::from_translation({-0.6f, 0.0f, 0.5f});  // 0.1 m above the box top (z = 0.4)
    const Motorf goal = Motorf::from_translation({0.8f, 0.0f, 0.5f});

    perception::PipelineResult r;
    for (int frame = 0; frame < 3; ++frame) {  // the first frame also warms the buffers up
      const auto t0 = Clock::now();
      pipeline.run(frames, r);
      const auto t1 = Clock::now();
      if (gpu)
        planner.set_world(r.device_world);
      else
        planner.set_world(world::make_snapshot(r.world));
      const auto t2 = Clock::now();
      const planner::PlanResult& plan = planner.plan(robot, goal);
      const auto t3 = Clock::now();
      const Vec3<float> next = plan.rollouts.pose(plan.best, 1).translation;  // where the controller steers
      std::printf(
          "frame %d: %llu points, %llu spheres | perceive %.2f ms, world %.2f ms, plan %.2f ms | "
          "best agent %d (%s), cost %.2f, next (%.3f, %.3f, %.3f)\n",
          frame, static_cast<unsigned long long>(r.counts.points_in), static_cast<unsigned long long>(r.counts.spheres),
          ms(t0, t1), ms(t1, t2), ms(t2, t3), plan.best, agents[static_cast<std::size_t>(plan.best)].name.c_str(),
          static_cast<double>(plan.rollouts.costs[static_cast<std::size_t>(plan.best)].total), static_cast<double>(next.x),
          static_cast<double>(next.y), static_cast<double>(next.z));
    }
    if (r.counts.spheres == 0) {
      std::fprintf(stderr, "the frame gave no spheres: nothing to plan around\n");
      return 1;
    }
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "sense_and_plan: %s\n", e.what());
    return 2;
  }
}
