// The GPU rollouts' launch options (exec::RolloutOptions): every field checked by name, with every
// policy (the CPU planner refuses them too, so a configuration error shows where CI runs), and the
// benchmarks' reading of them from the environment (src/cli/rollout_env.hpp).
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/rollout_options.hpp"
#include "gmapp/planner/planner.hpp"
#include "rollout_env.hpp"

namespace gmapp::exec {
namespace {

// Expects validate (and a CPU planner) to refuse o with a message naming `field`.
void expect_refused(const RolloutOptions& o, const std::string& field) {
  try {
    validate(o, 16);
    ADD_FAILURE() << field << ": accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
  planner::PlannerSettings ps;
  ps.gpu = o;
  EXPECT_THROW(planner::Planner(planner::multi_ensemble(), ps, cpu_grid), Error) << field;
}

TEST(RolloutOptions, TheDefaultsAreValid) {
  EXPECT_NO_THROW(validate(RolloutOptions{}, 16));
  RolloutOptions o;
  o.threads = 512;
  o.skin = 0.0f;  // walk the grid every step
  o.lead = 1.0f;
  o.blocks_plan = std::vector<int>(16, 16);
  o.walk_ranks = 0xffff;
  o.list_slots = 512;
  EXPECT_NO_THROW(validate(o, 16));
  o.list_slots = 65536;
  EXPECT_NO_THROW(validate(o, 16));
}

TEST(RolloutOptions, EachBadFieldIsRefusedByName) {
  const std::vector<std::pair<const char*, std::function<void(RolloutOptions&)>>> bad = {
      {"threads", [](RolloutOptions& o) { o.threads = 1024; }},
      {"threads", [](RolloutOptions& o) { o.threads = 0; }},
      {"skin", [](RolloutOptions& o) { o.skin = -1.0f; }},
      {"skin", [](RolloutOptions& o) { o.skin = 1.5f; }},
      {"skin", [](RolloutOptions& o) { o.skin = std::nanf(""); }},
      {"lead", [](RolloutOptions& o) { o.lead = -0.5f; }},
      {"lead", [](RolloutOptions& o) { o.lead = 1.5f; }},
      {"blocks_per_agent", [](RolloutOptions& o) { o.blocks_per_agent = 32; }},
      {"blocks_per_agent", [](RolloutOptions& o) { o.blocks_per_agent = 3; }},
      {"blocks_plan",
       [](RolloutOptions& o) {
         o.blocks_plan = {8, 8};
       }},
      {"blocks_plan[15]", [](RolloutOptions& o) { o.blocks_plan = std::vector<int>(16, 8), o.blocks_plan[15] = 3; }},
      {"exclude", [](RolloutOptions& o) { o.blocks_plan = std::vector<int>(16, 8), o.blocks_per_agent = 4; }},
      {"walk_ranks", [](RolloutOptions& o) { o.walk_ranks = 0x10000; }},
      {"list_slots", [](RolloutOptions& o) { o.list_slots = 511; }},
      {"list_slots", [](RolloutOptions& o) { o.list_slots = -1; }},
      {"list_slots", [](RolloutOptions& o) { o.list_slots = 65537; }},
  };
  for (const auto& [field, make] : bad) {
    RolloutOptions o;
    make(o);
    expect_refused(o, field);
  }
}

// An environment variable set for a scope, restored (or unset) at its end.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old, had_ = true;
    setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (had_)
      setenv(name_, old_.c_str(), 1);
    else
      unsetenv(name_);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

TEST(RolloutOptionsFromEnv, TheVariablesSetTheOptions) {
  ScopedEnv t("GMAPP_CUDA_THREADS", "512"), s("GMAPP_CUDA_SKIN", "0.3"), l("GMAPP_CUDA_LEAD", "0.75"),
      p("GMAPP_CUDA_BLOCKS_PLAN", "16,8,4"), f("GMAPP_CUDA_FAST", "1"), w("GMAPP_CUDA_WALK_RANKS", "0x55"),
      r("GMAPP_CUDA_NO_REGISTER", "1"), h("GMAPP_CUDA_HOST_TIMES", "1"), n("GMAPP_CUDA_LIST_SLOTS", "2048");
  Policy policy = cuda;
  const RolloutOptions o = tools::rollout_options_from_env(policy);
  EXPECT_EQ(o.threads, 512);
  EXPECT_FLOAT_EQ(o.skin.value_or(-1.0f), 0.3f);
  EXPECT_FLOAT_EQ(o.lead.value_or(-1.0f), 0.75f);
  EXPECT_EQ(o.blocks_plan, (std::vector<int>{16, 8, 4}));
  EXPECT_TRUE(policy.fast_math);
  EXPECT_EQ(o.walk_ranks, 0x55u);
  EXPECT_FALSE(o.register_outputs);
  EXPECT_TRUE(o.host_times);
  EXPECT_EQ(o.list_slots, 2048);
  EXPECT_EQ(o.profiler, nullptr);
}

TEST(RolloutOptionsFromEnv, BadValuesAndUnknownVariablesAreRefusedByName) {
  for (const auto& [var, value] : {std::pair{"GMAPP_CUDA_THREADS", "1024"}, std::pair{"GMAPP_CUDA_SKIN", "-1"},
                                   std::pair{"GMAPP_CUDA_LEAD", "1.5"}, std::pair{"GMAPP_CUDA_BLOCKS_PER_AGENT", "16x"},
                                   std::pair{"GMAPP_CUDA_FAST", "yes"}, std::pair{"GMAPP_CUDA_WALK_RANKS", "0x10000"},
                                   std::pair{"GMAPP_CUDA_BLOCKS_PLAN", "8,8,"}, std::pair{"GMAPP_CUDA_ABLATE", "1"},
                                   std::pair{"GMAPP_CUDA_EXCHANGE", "pull"}, std::pair{"GMAPP_CUDA_BLOCKS_PER_AGENT", "8.5"},
                                   std::pair{"GMAPP_CUDA_WALK_RANKS", "0x100000000"}, std::pair{"GMAPP_CUDA_THREADS", "1e10"},
                                   std::pair{"GMAPP_CUDA_PROFILE", "1"}, std::pair{"GMAPP_CUDA_LIST_SLOTS", "100"}}) {
    ScopedEnv e(var, value);
    Policy policy = cuda;
    try {
      tools::rollout_options_from_env(policy);
      ADD_FAILURE() << var << "=" << value << " was accepted";
    } catch (const Error& err) {
      // The variable, or the option it sets.
      const std::string m = err.what(), field = std::string(var).substr(11);
      std::string lower;
      for (char c : field) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      EXPECT_TRUE(m.find(var) != std::string::npos || m.find(lower) != std::string::npos) << m;
    }
  }
}

}  // namespace
}  // namespace gmapp::exec
