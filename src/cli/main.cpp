// gmapp — the command-line tool. Subcommands: forces, heuristics, plan, scenes, control, scene, perceive, bench,
// robot.
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>

#include "cli.hpp"
#include "gmapp/core/config.hpp"
#include "gmapp/core/error.hpp"

namespace {
void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: gmapp <command> [options]\n\n"
               "commands:\n"
               "  forces       repulsive force on one agent in a sphere world (gmapp forces --help)\n"
               "  heuristics   list the heuristics with their parameters and defaults\n"
               "  plan         closed-loop planning trials in a scene (gmapp plan --help)\n"
               "  scenes       list the built-in scenes\n"
               "  control      planning + control threads in real time, tick jitter (gmapp control --help)\n"
               "  scene        scene files: gmapp scene export NAME [--out FILE]\n"
               "  perceive     depth images / point clouds to a sphere world (gmapp perceive --help)\n"
               "  bench        the paper's Table I, Table II and Fig. 6 beside gmapp's (gmapp bench --help)\n"
               "  robot        a robot from its URDF: chain, frames, collision spheres (gmapp robot --help)\n"
               "  version      print the version\n");
}

int dispatch(const std::string& cmd, int argc, char** argv) {
  if (cmd == "forces") return gmapp::cli::run_forces(argc - 1, argv + 1);
  if (cmd == "heuristics") return gmapp::cli::run_heuristics(argc - 1, argv + 1);
  if (cmd == "plan") return gmapp::cli::run_plan(argc - 1, argv + 1);
  if (cmd == "control") return gmapp::cli::run_control(argc - 1, argv + 1);
  if (cmd == "scenes") return gmapp::cli::run_scenes(argc - 1, argv + 1);
  if (cmd == "scene") return gmapp::cli::run_scene(argc - 1, argv + 1);
  if (cmd == "perceive") return gmapp::cli::run_perceive(argc - 1, argv + 1);
  if (cmd == "bench") return gmapp::cli::run_bench(argc - 1, argv + 1);
  if (cmd == "robot") return gmapp::cli::run_robot(argc - 1, argv + 1);
  if (cmd == "version" || cmd == "--version") {
    std::printf("gmapp %d.%d.%d\n", GMAPP_VERSION_MAJOR, GMAPP_VERSION_MINOR, GMAPP_VERSION_PATCH);
    return 0;
  }
  if (cmd == "help" || cmd == "--help" || cmd == "-h") {
    usage(stdout);
    return 0;
  }
  std::fprintf(stderr, "gmapp: unknown command '%s'\n\n", cmd.c_str());
  usage(stderr);
  return gmapp::cli::kExitUsage;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return gmapp::cli::kExitUsage;
  }
  const std::string cmd = argv[1];
  // The last guard: whatever a command does not catch still ends as a message and an exit code,
  // never as std::terminate. gmapp::Error and running out of memory come from the input (2).
  try {
    return dispatch(cmd, argc, argv);
  } catch (const gmapp::Error& e) {
    std::fprintf(stderr, "gmapp %s: %s\n", cmd.c_str(), e.what());
    return gmapp::cli::kExitUsage;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "gmapp %s: out of memory: the input is too large for this machine\n", cmd.c_str());
    return gmapp::cli::kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gmapp %s: internal error: %s\n", cmd.c_str(), e.what());
    return 1;
  }
}
