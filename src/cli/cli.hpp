// Shared pieces of the gmapp command-line tool (not installed).
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gmapp/eval/scene.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/math/motor.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/planner/ensemble.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace gmapp::cli {

/// Exit codes: 0 ok, 1 internal failure, 2 bad arguments or input files.
constexpr int kExitUsage = 2;

/// Parses "a,b,c" into exactly one of the allowed counts of finite numbers; throws gmapp::Error
/// naming the option.
std::vector<double> parse_numbers(const std::string& option, const std::string& text, std::vector<std::size_t> counts);
/// x,y,z or x,y,z,qw,qx,qy,qz (the quaternion is normalised; zero is rejected).
Motorf parse_pose(const std::string& option, const std::string& text);

/// The planner's policy for --device cpu|cuda|auto and --fast-math: `cpu` for cpu (and for auto
/// without a GPU, saying so on stdout unless quiet), exec::cuda for cuda (an error without a GPU)
/// and for auto with one. --fast-math (exec::Policy::fast_math) is an error with --device cpu and
/// ignored, saying so unless quiet, where auto falls back to the CPU; --tune (exec::Policy::tune)
/// likewise.
exec::Policy planner_policy(const std::string& device, bool fast_math, bool tune, bool quiet, const exec::Policy& cpu);

/// --max-spheres N: the spheres a scene may sample to (eval::Scene::max_spheres), N >= 1.
void add_max_spheres_option(CLI::App& app, std::size_t& max_spheres);

/// --agents N (plan, control): the first N agents of --planner's ensemble; returns the option (its
/// count says whether it was given).
CLI::Option* add_agents_option(CLI::App& app, int& agents);
/// The ensemble --planner and --agents name: planner `name`'s default where --agents was not given
/// (`given` null or not counted), else planner::ensemble(name, n) for n in [1,
/// planner::max_agents(name)] (0 is not "all"). Throws gmapp::Error naming the range, or the
/// valid planners.
std::vector<planner::AgentConfig> ensemble_of(const std::string& name, const CLI::Option* given, int n);

/// Parses argv into app. On --help prints the help; on a bad argument prints the error. Sets done
/// and returns the exit code when the command should stop there (0 for help, 2 for an error).
int parse_or_exit(CLI::App& app, int argc, char** argv, bool& done);

/// Parses args (as on the command line, without the command's name) into app; throws gmapp::Error
/// with CLI11's message (the Python module's way in: the same options, the same checks).
void parse_args(CLI::App& app, std::vector<std::string> args);

/// The commands as functions: each returns the object `gmapp <command> --json` prints, and throws
/// gmapp::Error on bad input. The CLI prints them; the Python module returns them.
struct ForcesArgs {
  std::string world, heuristic, pose, twist = "0,0,0,0,0,0", goal, backend = "grid";
  std::vector<std::string> params;
  bool json = false;
  std::size_t max_spheres = eval::kDefaultMaxSpheres;
};
void add_forces_options(CLI::App& app, ForcesArgs& a);
/// `world`: spheres given directly (then --world must be empty), or null.
nlohmann::json forces_result(const ForcesArgs& a, const world::SphereWorld* world);
/// gmapp plan's options.
struct PlanArgs {
  /// --robot: pointmass | panda | urdf (the scene's URDF arm) | FILE.urdf; empty: the scene's URDF
  /// arm where it names one, else the point mass.
  std::string scene_s, planner_s = "multi", robot, device = "auto", trace_path, report_path;
  /// --tip, --base-link, --spheres, --package-path and --q-start: the arm of --robot FILE.urdf.
  std::string tip, base_link, robot_spheres, q_start_s;
  std::vector<std::string> package_paths;
  std::string robot_kind;  ///< what runs, resolved from --robot and the scene: pointmass, panda or urdf
  std::string plan_time = "measured";
  int agents = 0, steps = 200, trials = 1, trace_trial = -1, trace_stride = 0;
  unsigned seed = 0;
  float rate = 100.0f;
  float far_field = 0.0f;  ///< --far-field THETA (exec::Policy::far_theta; 0: exact)
  bool json = false, realtime = false, no_stall = false, no_memory = false, fast_math = false, tune = false, quiet = false;
  bool no_whole_body = false;  ///< --no-whole-body: a URDF arm's links reported, not repelled
  std::size_t max_spheres = eval::kDefaultMaxSpheres;
  CLI::Option* o_agents = nullptr;  ///< whether --agents was given
};
void add_plan_options(CLI::App& app, PlanArgs& a);
/// `paths` followed by ROS_PACKAGE_PATH's folders (the command line is where the environment is read).
std::vector<std::string> with_ros_package_path(std::vector<std::string> paths);
/// The trials; what `gmapp plan --json` prints (progress on stderr unless a.quiet; --trace and
/// --report written).
nlohmann::json plan_result(PlanArgs a);
/// --plan-time measured | fixed:MS: -1 for measured, else the fixed time in s. Throws gmapp::Error.
float parse_plan_time(const std::string& text);
/// gmapp perceive's options.
struct PerceiveArgs {
  std::vector<std::string> depth_files, cloud_files, intrinsics_s, scale_s, extrinsics_s;
  std::string crop_s, robot = "none", joints_s, device = "auto", out_path, start_s, goal_s;
  float voxel = 0.04f, margin = 0.02f;
  int min_points = 1, threads = 1;
  bool json = false, quiet = false;
};
void add_perceive_options(CLI::App& app, PerceiveArgs& a);
/// One input of the pipeline, read from a file or given in memory: exactly one of depth and cloud.
struct PerceiveInput {
  std::string name;  ///< the file, or how the caller names it
  std::shared_ptr<const perception::DepthImage> depth;
  std::shared_ptr<const perception::PointCloud> cloud;
};
struct PerceiveRun {
  nlohmann::json json;  ///< what `gmapp perceive --json` prints
  perception::PipelineSettings settings;
  perception::PipelineResult result;  ///< the world and the counts
};
/// The pipeline over `inputs` in order (a's depth and cloud files are not read: the caller read
/// them into inputs, read_ms long); the i-th depth input takes the i-th --intrinsics and
/// --depth-scale, the i-th input the i-th --extrinsics. Writes --out. Throws gmapp::Error.
PerceiveRun perceive_result(const PerceiveArgs& a, const std::vector<PerceiveInput>& inputs, double read_ms, bool quiet);
/// gmapp control's options.
struct ControlArgs {
  std::string scene_s, planner_s = "multi", device = "cpu";
  float rate = 1000.0f;
  long ticks = 100000;
  int steps = 200, cpu = -1, agents = 0;
  double spin_us = 100.0, max_plan_age = 0.5, plan_budget = 0.1, max_world_age = -1.0;
  bool json = false, no_fifo = false, fast_math = false, tune = false, quiet = false;
  std::size_t max_spheres = eval::kDefaultMaxSpheres;
  CLI::Option* o_agents = nullptr;  ///< whether --agents was given
};
void add_control_options(CLI::App& app, ControlArgs& a);
/// The real-time loop's run; progress on stdout unless quiet. Throws gmapp::Error on bad input,
/// std::runtime_error when the loop itself fails.
nlohmann::json control_result(const ControlArgs& a, bool quiet);
/// gmapp bench's options.
struct BenchArgs {
  std::string what, scenes_s, devices_s = "cpu,cuda", steps_s = "50,100,200", planners_s = "apf,mfi,multi", json_path,
                              report_path, plan_time = "measured";
  int agents = 0, trials = 0, jobs = 1;
  unsigned seed = 0;
  bool quiet = false;
  CLI::Option* o_agents = nullptr;
};
void add_bench_options(CLI::App& app, BenchArgs& a);
/// The bench: prints its tables on stdout and progress on stderr (unless a.quiet), writes --json
/// and --report; returns the JSON. Throws gmapp::Error on bad options or a failed trial.
nlohmann::json bench_result(const BenchArgs& a);
/// gmapp robot's options.
struct RobotArgs {
  std::string urdf, tip, base, spheres, joints;
  std::vector<std::string> package_paths;  ///< --package-path, then (the tool only) ROS_PACKAGE_PATH's entries
  double max_bulge = 0.02;
  bool json = false;
};
void add_robot_options(CLI::App& app, RobotArgs& a);
/// The robot at --joints: what `gmapp robot --json` prints. Throws gmapp::Error.
nlohmann::json robot_result(const RobotArgs& a);
nlohmann::json heuristics_result();
nlohmann::json scenes_result();

int run_forces(int argc, char** argv);
int run_heuristics(int argc, char** argv);
int run_plan(int argc, char** argv);
int run_scenes(int argc, char** argv);
int run_scene(int argc, char** argv);
int run_control(int argc, char** argv);
int run_perceive(int argc, char** argv);
int run_bench(int argc, char** argv);
int run_robot(int argc, char** argv);

}  // namespace gmapp::cli
