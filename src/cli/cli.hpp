// Shared pieces of the gmapp command-line tool (not installed).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "gmapp/exec/policy.hpp"
#include "gmapp/math/motor.hpp"

namespace CLI {
class App;
}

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

/// Parses argv into app. On --help prints the help; on a bad argument prints the error. Sets done
/// and returns the exit code when the command should stop there (0 for help, 2 for an error).
int parse_or_exit(CLI::App& app, int argc, char** argv, bool& done);

int run_forces(int argc, char** argv);
int run_heuristics(int argc, char** argv);
int run_plan(int argc, char** argv);
int run_scenes(int argc, char** argv);
int run_scene(int argc, char** argv);
int run_control(int argc, char** argv);
int run_perceive(int argc, char** argv);

}  // namespace gmapp::cli
