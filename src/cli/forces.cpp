#include <algorithm>
#include <chrono>
#include <fstream>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/eval/scene.hpp"

namespace gmapp::cli {

std::vector<double> parse_numbers(const std::string& option, const std::string& text, std::vector<std::size_t> counts) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double d = 0;
    try {
      d = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (item.empty() || used != item.size()) throw Error(option + ": '" + item + "' is not a number (in '" + text + "')");
    if (!std::isfinite(d)) throw Error(option + ": '" + item + "' is not finite");
    v.push_back(d);
  }
  if (!text.empty() && text.back() == ',') throw Error(option + ": trailing comma in '" + text + "'");
  for (std::size_t c : counts)
    if (v.size() == c) return v;
  std::string want;
  for (std::size_t i = 0; i < counts.size(); ++i) want += (i ? " or " : "") + std::to_string(counts[i]);
  throw Error(option + ": expected " + want + " comma-separated numbers, got " + std::to_string(v.size()) + " ('" + text + "')");
}

exec::Policy planner_policy(const std::string& device, bool fast_math, bool tune, bool quiet, const exec::Policy& cpu) {
  exec::Policy policy = cpu;
  if (device == "cuda") {
    if (!exec::cuda_available()) throw Error("--device cuda: " + exec::cuda_unavailable_reason());
    policy = exec::cuda;
  } else if (device == "auto") {
    if (exec::cuda_available())
      policy = exec::cuda;
    else if (!quiet)
      std::printf("device: auto -> cpu (%s)\n", exec::cuda_unavailable_reason().c_str());
  } else if (device != "cpu") {
    throw Error("--device must be cpu, cuda or auto");
  }
  // A switch of the CUDA rollout kernel: an error with --device cpu, ignored (said so) on the fallback.
  auto cuda_switch = [&](bool on, const char* flag, exec::Policy (exec::Policy::*with)(bool) const) {
    if (!on) return;
    if (device == "cpu") throw Error(std::string(flag) + " applies to the CUDA rollout kernel only, not to --device cpu");
    if (exec::is_cuda(policy.backend))
      policy = (policy.*with)(true);
    else if (!quiet)
      std::printf("%s ignored: the planner runs on the CPU\n", flag);
  };
  cuda_switch(fast_math, "--fast-math", &exec::Policy::with_fast_math);
  cuda_switch(tune, "--tune", &exec::Policy::with_tuning);
  return policy;
}

Motorf parse_pose(const std::string& option, const std::string& text) {
  const auto v = parse_numbers(option, text, {3, 7});
  const Vec3<float> t(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
  if (v.size() == 3) return Motorf::from_translation(t);
  const double n = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  if (!(n > 1e-9)) throw Error(option + ": the quaternion (qw,qx,qy,qz) must not be zero");
  return Motor<double>(Rotor<double>(v[3] / n, v[4] / n, v[5] / n, v[6] / n), Vec3<double>(v[0], v[1], v[2])).cast<float>();
}

namespace {
// The shortest decimal that reads back as the same float, so JSON shows 0.3, not 0.30000001192.
double shortest(float f) {
  char buf[32];
  for (int prec = 6; prec <= 9; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, static_cast<double>(f));
    if (std::strtof(buf, nullptr) == f) break;
  }
  return std::strtod(buf, nullptr);
}

// Every --param applied, then all checked together (heuristics' validate): a rule between two of
// them (eps < r_d) holds for the values given, in whatever order they come. A name given twice
// keeps its last value.
HeuristicParams apply_params(HeuristicParams p, const std::vector<std::string>& params) {
  for (const std::string& s : params) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--param: expected NAME=VALUE, got '" + s + "'");
    const std::string name = s.substr(0, eq);
    const double v = parse_numbers("--param " + name, s.substr(eq + 1), {1})[0];
    if (name == "seed") {
      if (v < 0 || v >= 4294967296.0 || v != std::floor(v))
        throw Error("parameter seed = " + std::to_string(v) + ": must be an integer in [0, 2^32)");
      p.seed = static_cast<std::uint32_t>(v);
      continue;
    }
    float* field = name == "k_f"     ? &p.k_f
                   : name == "r_d"   ? &p.r_d
                   : name == "r_a"   ? &p.r_a
                   : name == "eps"   ? &p.eps
                   : name == "f_max" ? &p.f_max
                   : name == "k_r"   ? &p.k_r
                                     : nullptr;
    if (field == nullptr) {
      HeuristicParams scratch = p;
      set_param(scratch, name, v);  // throws "unknown parameter", listing the valid ones
      throw Error("--param: unknown parameter '" + name + "'");
    }
    if (std::fabs(v) > 3.4e38) throw Error("parameter " + name + " = " + s.substr(eq + 1) + " is outside float's range");
    *field = static_cast<float>(v);
  }
  validate(p);
  return p;
}

nlohmann::json params_json(const HeuristicParams& p) {
  return {{"k_f", shortest(p.k_f)},     {"r_d", shortest(p.r_d)}, {"r_a", shortest(p.r_a)}, {"eps", shortest(p.eps)},
          {"f_max", shortest(p.f_max)}, {"seed", p.seed},         {"k_r", shortest(p.k_r)}};
}

}  // namespace

void add_max_spheres_option(CLI::App& app, std::size_t& max_spheres) {
  app.add_option("--max-spheres", max_spheres,
                 "refuse a scene estimated to sample to more spheres than this (default " +
                     std::to_string(eval::kDefaultMaxSpheres) + ")")
      ->check(CLI::Range(std::size_t(1), std::size_t(1) << 31));
}

int parse_or_exit(CLI::App& app, int argc, char** argv, bool& done) {
  done = false;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    done = true;
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n";
    done = true;
    return kExitUsage;
  }
  return 0;
}

void parse_args(CLI::App& app, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());  // CLI11 takes a vector in reverse order
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    throw Error(app.get_name() + ": " + e.what());
  }
}

void add_forces_options(CLI::App& app, ForcesArgs& a) {
  app.add_option("--world", a.world,
                 "world or scene file (JSON: {\"spheres\": [[x,y,z,r],...]}, boxes, ...) or a built-in scene name (required)");
  app.add_option("--heuristic", a.heuristic, "heuristic name (gmapp heuristics lists them)")->required();
  app.add_option("--param", a.params, "NAME=VALUE, repeatable (k_f, r_d, r_a, eps, f_max, seed, k_r)");
  app.add_option("--pose", a.pose, "agent pose x,y,z[,qw,qx,qy,qz]")->required();
  app.add_option("--twist", a.twist, "body twist wx,wy,wz,vx,vy,vz (default 0)");
  app.add_option("--goal", a.goal, "goal pose x,y,z[,qw,qx,qy,qz] (default: the agent's pose)");
  app.add_option("--backend", a.backend, "scalar | scalar_double | simd | grid | cuda (default grid)");
  app.add_flag("--json", a.json, "print one JSON object");
  add_max_spheres_option(app, a.max_spheres);
}

nlohmann::json forces_result(const ForcesArgs& a, const world::SphereWorld* given) {
  exec::AgentQuery q;
  q.heuristic = heuristic_from_name(a.heuristic);
  q.params = apply_params(heuristic_info(q.heuristic).defaults, a.params);
  q.pose = parse_pose("--pose", a.pose);
  const auto tw = parse_numbers("--twist", a.twist, {6});
  q.twist =
      Twist<float>(Vec3<float>(float(tw[0]), float(tw[1]), float(tw[2])), Vec3<float>(float(tw[3]), float(tw[4]), float(tw[5])));
  q.goal = a.goal.empty() ? q.pose : parse_pose("--goal", a.goal);
  exec::Policy policy;
  policy.backend = exec::backend_from_name(a.backend);
  world::SnapshotOptions opt;
  opt.nearest_neighbours = heuristic_info(q.heuristic).uses_neighbour;
  world::SnapshotPtr snap;
  if (given) {
    if (!a.world.empty()) throw Error("--world: give a world file or scene name, or the spheres, not both");
    snap = world::make_snapshot(*given, opt);
  } else {
    if (a.world.empty()) throw Error("--world is required");
    // A world file, or any scene file (its primitives sampled at t = 0), or a built-in scene name.
    const auto& names = eval::builtin_scene_names();
    eval::Scene scene;
    if (std::find(names.begin(), names.end(), a.world) != names.end()) {
      scene = eval::builtin_scene(a.world);
    } else {
      std::ifstream f(a.world, std::ios::binary);
      if (!f) throw Error(a.world + ": cannot open the world file");
      std::stringstream text;
      text << f.rdbuf();
      if (f.bad()) throw Error(a.world + ": read error");
      scene = eval::parse_scene_json(text.str(), a.world, true);
    }
    scene.max_spheres = a.max_spheres;
    snap = world::make_snapshot(eval::sample_scene(scene, 0.0f), opt);
  }
  exec::ForceEngine engine(policy);
  engine.set_world(snap);
  const auto t0 = std::chrono::steady_clock::now();
  const exec::ForceResult r = engine.reduce_one(q);
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  const Vec3<float>& f = r.wrench.force;
  const bool simd = policy.backend == exec::Backend::cpu_simd || policy.backend == exec::Backend::cpu_grid;
  nlohmann::json j;
  j["force"] = {shortest(f.x), shortest(f.y), shortest(f.z)};
  j["min_distance"] = std::isfinite(r.min_distance) ? nlohmann::json(shortest(r.min_distance)) : nlohmann::json(nullptr);
  j["contributing"] = r.contributing;
  j["heuristic"] = heuristic_info(q.heuristic).name;
  j["params"] = params_json(q.params);
  j["backend"] = exec::to_string(policy.backend);
  if (simd) j["simd_target"] = exec::to_string(engine.simd_target());
  j["spheres"] = snap->size();
  j["time_us"] = us;
  return j;
}

int run_forces(int argc, char** argv) {
  CLI::App app("Repulsive force on one agent in a sphere world", "gmapp forces");
  ForcesArgs a;
  add_forces_options(app, a);
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  nlohmann::json j;
  try {
    j = forces_result(a, nullptr);
  } catch (const Error& e) {
    std::cerr << "gmapp forces: " << e.what() << "\n";
    return kExitUsage;
  }
  if (a.json) {
    std::cout << j.dump() << "\n";
    return 0;
  }
  const auto num = [](const nlohmann::json& v) { return v.get<double>(); };
  std::printf("heuristic     %s\n", j["heuristic"].get<std::string>().c_str());
  std::printf("backend       %s%s%s\n", j["backend"].get<std::string>().c_str(), j.contains("simd_target") ? " / " : "",
              j.contains("simd_target") ? j["simd_target"].get<std::string>().c_str() : "");
  std::printf("spheres       %zu\n", j["spheres"].get<std::size_t>());
  std::printf("force         [%.9g, %.9g, %.9g] N\n", num(j["force"][0]), num(j["force"][1]), num(j["force"][2]));
  if (!j["min_distance"].is_null())
    std::printf("min_distance  %.9g m\n", num(j["min_distance"]));
  else
    std::printf("min_distance  none within r_d = %g m\n", num(j["params"]["r_d"]));
  std::printf("contributing  %u\n", j["contributing"].get<unsigned>());
  std::printf("time          %.1f us\n", num(j["time_us"]));
  return 0;
}

nlohmann::json heuristics_result() {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& h : heuristic_infos()) {
    j.push_back({{"name", h.name},
                 {"summary", h.summary},
                 {"defaults", params_json(h.defaults)},
                 {"uses_neighbour", h.uses_neighbour},
                 {"uses_seed", h.uses_seed}});
  }
  return j;
}

int run_heuristics(int argc, char** argv) {
  CLI::App app("List the heuristics with their parameters and defaults", "gmapp heuristics");
  bool json = false;
  app.add_flag("--json", json, "print JSON");
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  if (json) {
    std::cout << heuristics_result().dump(2) << "\n";
    return 0;
  }
  for (const auto& h : heuristic_infos()) {
    const HeuristicParams& d = h.defaults;
    std::printf("%-14s %s\n", h.name, h.summary);
    std::printf("%-14s k_f=%g r_d=%g r_a=%g eps=%g f_max=%g k_r=%g%s\n", "", d.k_f, d.r_d, d.r_a, d.eps, d.f_max, d.k_r,
                h.uses_seed ? (" seed=" + std::to_string(d.seed)).c_str() : "");
  }
  std::printf(
      "\nparameters: k_f gain, r_d detection radius (m), r_a agent radius (m), eps distance clamp (m),\n"
      "f_max clip of the summed force (0 = none), seed (random heuristic), k_r repulsion gain added to the\n"
      "circular fields (0 = none). Set with --param NAME=VALUE.\n");
  return 0;
}

}  // namespace gmapp::cli
