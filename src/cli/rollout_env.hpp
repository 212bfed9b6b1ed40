// The GPU rollouts' launch options from the environment, for the tools: the gmapp CLI and the
// benchmarks that scripts/gpu-check drives (the library itself reads no environment variable):
//   GMAPP_CUDA_THREADS=256|384|512   GMAPP_CUDA_SKIN=m   GMAPP_CUDA_LEAD=skins
//   GMAPP_CUDA_BLOCKS_PER_AGENT=0|1|2|4|8|16   GMAPP_CUDA_BLOCKS_PLAN=b0,b1,...   GMAPP_CUDA_FAST=0|1
//   GMAPP_CUDA_LIST_SLOTS=n   GMAPP_CUDA_WALK_RANKS=mask   GMAPP_CUDA_NO_REGISTER=1   GMAPP_CUDA_HOST_TIMES=1
//   GMAPP_CUDA_PROFILE=1 [GMAPP_CUDA_ABLATE=mask]   (the tools' phase profile: bench_cycle only)
// Any other GMAPP_CUDA_ variable is an error, so that a script setting a removed one does not label
// the default kernel's numbers with it.
#pragma once

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/exec/rollout_options.hpp"
#if defined(GMAPP_BENCH_ROLLOUT_PROFILER)
#include "profiler.hpp"
#endif

extern char** environ;

namespace gmapp::tools {

namespace detail {
inline const char* env(const char* name) { return std::getenv(name); }
/// The whole of `v` as a number, else an Error naming the variable.
inline double env_number(const char* name, const char* v) {
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  if (end == v || *end != '\0') throw Error(std::string(name) + " must be a number, got '" + v + "'");
  return x;
}
/// The whole of `v` as an integer in [lo, hi] (decimal, or 0x hex), else an Error naming the variable.
inline long env_integer(const char* name, const char* v, long lo, long hi) {
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v, &end, 0);
  if (end == v || *end != '\0' || errno == ERANGE || x < lo || x > hi)
    throw Error(std::string(name) + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v +
                "'");
  return x;
}
inline bool env_flag(const char* name, const char* v) {
  if (std::strcmp(v, "0") != 0 && std::strcmp(v, "1") != 0) throw Error(std::string(name) + " must be 0 or 1, got '" + v + "'");
  return v[0] == '1';
}
/// Every GMAPP_CUDA_ variable set must be one of the options'.
inline void refuse_unknown_variables() {
  static const char* const known[] = {"THREADS",    "SKIN",        "LEAD",       "BLOCKS_PER_AGENT", "BLOCKS_PLAN", "FAST",
                                      "WALK_RANKS", "NO_REGISTER", "HOST_TIMES", "PROFILE",          "ABLATE",      "LIST_SLOTS"};
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    if (kv.rfind("GMAPP_CUDA_", 0) != 0) continue;
    const std::string name = kv.substr(11, kv.find('=') - 11);
    bool ok = false;
    for (const char* k : known) ok = ok || name == k;
    if (!ok)
      throw Error("GMAPP_CUDA_" + name + " is not an option of the rollouts (src/cli/rollout_env.hpp lists them); unset it");
  }
}
}  // namespace detail

/// The options the variables set (validated: exec::validate), and policy.fast_math where
/// GMAPP_CUDA_FAST is set. Throws gmapp::Error naming the variable.
inline exec::RolloutOptions rollout_options_from_env(exec::Policy& policy) {
  using namespace detail;
  refuse_unknown_variables();
  exec::RolloutOptions o;
  if (const char* v = env("GMAPP_CUDA_THREADS")) o.threads = static_cast<int>(env_integer("GMAPP_CUDA_THREADS", v, 0, 4096));
  if (const char* v = env("GMAPP_CUDA_SKIN")) o.skin = static_cast<float>(env_number("GMAPP_CUDA_SKIN", v));
  if (const char* v = env("GMAPP_CUDA_LEAD")) o.lead = static_cast<float>(env_number("GMAPP_CUDA_LEAD", v));
  if (const char* v = env("GMAPP_CUDA_BLOCKS_PER_AGENT"))
    o.blocks_per_agent = static_cast<int>(env_integer("GMAPP_CUDA_BLOCKS_PER_AGENT", v, 0, 16));
  if (const char* v = env("GMAPP_CUDA_BLOCKS_PLAN")) {
    const std::string list = v;
    for (std::size_t at = 0; at <= list.size();) {
      std::size_t comma = list.find(',', at);
      if (comma == std::string::npos) comma = list.size();
      const std::string item = list.substr(at, comma - at);
      o.blocks_plan.push_back(static_cast<int>(env_integer("GMAPP_CUDA_BLOCKS_PLAN", item.c_str(), 1, 16)));
      at = comma + 1;
    }
  }
  if (const char* v = env("GMAPP_CUDA_FAST")) policy.fast_math = env_flag("GMAPP_CUDA_FAST", v);
  if (const char* v = env("GMAPP_CUDA_LIST_SLOTS"))
    o.list_slots = static_cast<int>(env_integer("GMAPP_CUDA_LIST_SLOTS", v, 0, 65536));
  if (const char* v = env("GMAPP_CUDA_WALK_RANKS"))
    o.walk_ranks = static_cast<unsigned>(env_integer("GMAPP_CUDA_WALK_RANKS", v, 0, 0xffff));
  if (const char* v = env("GMAPP_CUDA_NO_REGISTER")) o.register_outputs = !env_flag("GMAPP_CUDA_NO_REGISTER", v);
  if (const char* v = env("GMAPP_CUDA_HOST_TIMES")) o.host_times = env_flag("GMAPP_CUDA_HOST_TIMES", v);
  const char* profile = env("GMAPP_CUDA_PROFILE");
  const char* ablate = env("GMAPP_CUDA_ABLATE");
  const bool profiled = profile && env_flag("GMAPP_CUDA_PROFILE", profile);
  if (ablate && !profiled) throw Error("GMAPP_CUDA_ABLATE needs GMAPP_CUDA_PROFILE=1 (it changes the results)");
  if (profiled) {
#if defined(GMAPP_BENCH_ROLLOUT_PROFILER)
    const unsigned mask = ablate ? static_cast<unsigned>(env_integer("GMAPP_CUDA_ABLATE", ablate, 0, 31)) : 0u;
    o.profiler = exec::detail::make_rollout_profiler(mask);
#else
    throw Error("GMAPP_CUDA_PROFILE: this tool is built without the rollout profiler (bench_cycle has it)");
#endif
  }
  exec::validate(o);
  return o;
}

}  // namespace gmapp::tools
