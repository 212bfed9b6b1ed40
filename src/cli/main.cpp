// gmapp — the command-line tool. Subcommands: forces, heuristics, plan, scenes, control, scene, perceive.
#include <cstdio>
#include <cstring>
#include <string>

#include "cli.hpp"
#include "gmapp/core/config.hpp"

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
               "  version      print the version\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return gmapp::cli::kExitUsage;
  }
  const std::string cmd = argv[1];
  if (cmd == "forces") return gmapp::cli::run_forces(argc - 1, argv + 1);
  if (cmd == "heuristics") return gmapp::cli::run_heuristics(argc - 1, argv + 1);
  if (cmd == "plan") return gmapp::cli::run_plan(argc - 1, argv + 1);
  if (cmd == "control") return gmapp::cli::run_control(argc - 1, argv + 1);
  if (cmd == "scenes") return gmapp::cli::run_scenes(argc - 1, argv + 1);
  if (cmd == "scene") return gmapp::cli::run_scene(argc - 1, argv + 1);
  if (cmd == "perceive") return gmapp::cli::run_perceive(argc - 1, argv + 1);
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
