// The GPU rollout engine: the whole planning cycle's rollouts in one launch per cluster size. It
// turns the planner's agents into the kernels' (RolloutAgent), plans the blocks of each agent,
// uploads each cycle's rotor trajectories, launches the kernel set of its options (kernels.cu,
// kernels_fast.cu, or a tool's profiler) and returns the samples the kernels wrote (outputs.cuh).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cluster_plan.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "outputs.cuh"
#include "shared.cuh"
#include "probe.cuh"
#include "profiler.cuh"
#include "rollout_engine.hpp"

namespace gmapp::exec::detail {

namespace {

/// Host time of consecutive phases (RolloutOptions::host_times): lap(sum) adds the time since the
/// last lap, in µs; nothing when off.
struct HostClock {
  explicit HostClock(bool on) : on(on) {
    if (on) t = std::chrono::steady_clock::now();
  }
  void lap(double& sum) {
    if (!on) return;
    const auto now = std::chrono::steady_clock::now();
    sum += std::chrono::duration<double, std::micro>(now - t).count();
    t = now;
  }
  bool on;
  std::chrono::steady_clock::time_point t;
};

/// The kernels' agents from the planner's: classes of bitwise equal gains and inertia (one rotor
/// trajectory each, `classes`), every agent with the default skin and lead.
std::vector<RolloutAgent> rollout_agents(const std::vector<planner::AgentConfig>& agents, float r_obs, float skin, float lead,
                                         std::vector<RolloutAgent>& classes) {
  std::vector<RolloutAgent> out(agents.size());
  classes.clear();
  for (std::size_t i = 0; i < agents.size(); ++i) {
    RolloutAgent& ra = out[i];
    ra.query = PreparedQuery{};
    set_agent(ra.query, agents[i].heuristic, agents[i].params, r_obs);
    ra.gains = agents[i].gains;
    ra.inertia = agents[i].inertia;
    std::size_t c = 0;
    while (c < classes.size() && !(std::memcmp(&classes[c].gains, &ra.gains, sizeof ra.gains) == 0 &&
                                   std::memcmp(&classes[c].inertia, &ra.inertia, sizeof ra.inertia) == 0))
      ++c;
    if (c == classes.size()) classes.push_back(ra);
    ra.angular_class = static_cast<int>(c);
    ra.skin = skin;
    ra.lead = lead;
  }
  return out;
}

class CudaRollouts final : public RolloutEngine {
 public:
  CudaRollouts(const Policy& policy, const std::vector<planner::AgentConfig>& agents, const RolloutSpec& spec,
               const RolloutOptions& options)
      : options_(options), spec_(spec), outputs_(options.register_outputs) {
    validate(options, agents.size());
    if (agents.empty() || spec.steps < 1) throw Error("CUDA rollouts: no agents or no steps");
    threads_ = options.threads;
    skin_ = options.skin.value_or(0.2f);
    lead_ = options.lead.value_or(0.0f);
    try {
      if (policy.stream) {
        stream_ = policy.stream;
      } else {
        GMAPP_CUDA(cudaStreamCreateWithFlags(&own_, cudaStreamNonBlocking));
        stream_ = own_;
      }
      int dev = 0;
      GMAPP_CUDA(cudaGetDevice(&dev));
      GMAPP_CUDA(cudaDeviceGetAttribute(&cc_major_, cudaDevAttrComputeCapabilityMajor, dev));
      GMAPP_CUDA(cudaDeviceGetAttribute(&sms_, cudaDevAttrMultiProcessorCount, dev));
      list_slots_ = choose_list_slots(dev, options.list_slots);
      plain_ = &rollout_kernels(policy.fast_math, false);
      timed_ = &rollout_kernels(policy.fast_math, true);
      launched_ = options_.profiler ? &options_.profiler->kernels(policy.fast_math) : plain_;
      plain_->prepare(cc_major_ >= 9, list_slots_);
      timed_->prepare(cc_major_ >= 9, list_slots_);
      if (launched_ != plain_) launched_->prepare(cc_major_ >= 9, list_slots_);
      set_agents(agents);
    } catch (...) {
      release();  // no destructor runs for an object whose constructor throws
      throw;
    }
  }
  ~CudaRollouts() override {
    if (host_times_.cycles > 0) print_host_times();
    release();
  }

  bool on_gpu() const override { return true; }
  void set_world(const world::SnapshotPtr& snapshot) override { world_.set(snapshot, stream_); }
  void set_world(const world::DeviceSnapshotPtr& snapshot) override { world_.set(snapshot, stream_); }

  void run(const planner::RobotState& rs, const Motorf& goal, planner::Rollouts& out) override {
    // The rotor halves are integrated from the start's and the goal's rotors as given.
    if (std::fabs(rs.agent.pose.rotor.squared_norm() - 1.0f) > 1e-3f || std::fabs(goal.rotor.squared_norm() - 1.0f) > 1e-3f)
      throw Error("planner: the robot pose or the goal rotor is not a unit quaternion");
    HostClock clock(host_times_.on);
    RolloutArgs a = prepare(rs.agent, goal);
    // The caller's arrays, where they can be registered: the kernels write the samples into them
    // and nothing is copied after the launch (else into the pinned outputs).
    host_times_.in_place = outputs_.bind(a, out.poses.data(), out.twists.data(), out.clearance.data());
    clock.lap(host_times_.prepare);
    const void* probe = options_.profiler ? options_.profiler->begin(n_, stream_) : nullptr;
    if (options_.profiler) {
      make_events();
      GMAPP_CUDA(cudaEventRecord(ev_[0], stream_));
    }
    try {
      launch_all(a, *launched_, probe);
      if (options_.profiler) GMAPP_CUDA(cudaEventRecord(ev_[1], stream_));
    } catch (...) {
      wait_all();  // nothing launched may still write into the caller's arrays after the throw
      throw;
    }
    clock.lap(host_times_.launch);
    GMAPP_CUDA(cudaStreamSynchronize(stream_));  // the kernels' writes to the pinned outputs are visible from here
    if (take_injected_failure(options_)) GMAPP_CUDA(cudaErrorLaunchFailure);  // a test's fault, on the real error path
    clock.lap(host_times_.wait);
    if (options_.profiler) report_profile();
    const int bad = outputs_.first_bad();
    if (bad >= 0)
      throw Error(
          "CUDA rollouts: agent " + std::to_string(bad) +
          ": the repulsive force overflowed float (agent within eps of many spheres with a large k_f?); set f_max to clip it");
    outputs_.copy_back(out.poses.data(), out.twists.data(), out.clearance.data(), out.costs.data());
    clock.lap(host_times_.copy);
    host_times_.cycles += host_times_.on ? 1 : 0;
  }

  std::string tune(const planner::AgentState& start, const Motorf& goal) override;

 private:
  struct Group {
    int blocks, first, agents;  ///< cluster size, where its agents begin in order_, how many
  };

  void set_agents(const std::vector<planner::AgentConfig>& agents);
  RolloutArgs prepare(const planner::AgentState& start, const Motorf& goal);
  void upload_halves(const planner::AgentState& start, const Motorf& goal);
  void launch_all(RolloutArgs a, const RolloutKernels& kernels, const void* probe);
  void apply(const RolloutConfig& c);
  std::vector<int> plan_blocks(const std::vector<RolloutAgent>& agents);
  std::vector<int> automatic_plan(const std::vector<RolloutAgent>& agents) const;
  void commit_plan(std::vector<int> plan);
  RolloutTiming measure(RolloutArgs& a, const RolloutConfig& c, std::vector<unsigned long long>& loops);
  void report_profile();
  void print_host_times() const;

  int max_clusters(int blocks) const { return plain_->max_active_clusters(threads_, blocks, list_slots_); }
  static int choose_list_slots(int dev, int asked);
  ClusterSlots cluster_slots() const {
    ClusterSlots slots;
    for (int e = 0, s = 16; e < 4; ++e, s /= 2) slots.of[e] = max_clusters(s);
    slots.of[4] = sms_;  // one block an SM (the kernels' launch bounds and shared memory)
    return slots;
  }
  /// Waits for every stream of this object's, quietly (on an error path: the first error is the
  /// one to report).
  void wait_all() noexcept {
    if (stream_) (void)cudaStreamSynchronize(stream_);
    for (cudaStream_t st : side_) (void)cudaStreamSynchronize(st);
    (void)cudaGetLastError();
  }
  /// Waits for the launches, unregisters the caller's arrays (nothing writes into them any more)
  /// and destroys the streams and events this object made.
  void release() noexcept {
    wait_all();
    outputs_.release_targets();
    for (cudaEvent_t e : ev_)
      if (e) cudaEventDestroy(e);
    for (cudaStream_t st : side_) cudaStreamDestroy(st);
    for (cudaEvent_t e : join_) cudaEventDestroy(e);
    if (fork_) cudaEventDestroy(fork_);
    if (own_) cudaStreamDestroy(own_);
    ev_[0] = ev_[1] = fork_ = nullptr;
    side_.clear();
    join_.clear();
    own_ = stream_ = nullptr;
  }
  void make_events() {
    if (ev_[0]) return;
    GMAPP_CUDA(cudaEventCreate(&ev_[0]));
    GMAPP_CUDA(cudaEventCreate(&ev_[1]));
  }
  /// The kernel time between ev_[0] and ev_[1], ms (after they completed).
  float elapsed_ms() const {
    float ms = 0.0f;
    GMAPP_CUDA(cudaEventElapsedTime(&ms, ev_[0], ev_[1]));
    return ms;
  }

  RolloutOptions options_;
  RolloutSpec spec_;
  const RolloutKernels* plain_ = nullptr;  ///< the library's kernels
  const RolloutKernels* timed_ = nullptr;  ///< the same with each agent's loop clocked (the tuner)
  const RolloutKernels* launched_ = nullptr;  ///< what run() and the tuner's timings launch: plain_ or the profiler's
  cudaEvent_t ev_[2] = {nullptr, nullptr};
  int threads_ = 384;
  float skin_ = 0.2f;  ///< Verlet skin, m: 0.2 beat 0.1 from 1k to 100k spheres and lost 1.7 % at 1M (docs/benchmarks.md)
  float lead_ = 0.0f;  ///< RolloutAgent::lead before tuning
  bool blocks_fixed_ = false;  ///< the plan was fixed by the options: the tuner leaves it
  std::vector<RolloutAgent> classes_;  ///< one agent of each (gains, inertia) class
  std::vector<RolloutAgent> agents_h_;  ///< the agents as uploaded
  PinnedBuffer<planner::PointMassHalfStep> halves_h_;
  DeviceBuffer<planner::PointMassHalfStep> halves_d_;
  /// What the uploaded rotor halves were computed from.
  struct HalvesKey {
    Rotor<float> start;
    Vec3<float> angular;
    Rotor<float> goal;
  };
  HalvesKey halves_key_{};
  bool halves_key_valid_ = false;
  struct HostTimes {  ///< RolloutOptions::host_times: run()'s phases, summed (µs)
    bool on = false;
    std::uint64_t cycles = 0, halves_computed = 0;
    int in_place = 0;  ///< of the three sample arrays, those the last cycle's kernels wrote in place
    double prepare = 0, halves = 0, launch = 0, wait = 0, copy = 0;
  } host_times_;
  DeviceBuffer<unsigned long long> loops_d_;  ///< each agent's loop in cycles (the tuner's timed launches)
  int cc_major_ = 0, sms_ = 1, n_ = 0;
  int list_slots_ = 0;  ///< RolloutArgs::list_slots (choose_list_slots)
  std::vector<int> plan_;  ///< blocks an agent
  std::vector<Group> groups_;  ///< one launch each
  DeviceBuffer<int> order_d_;  ///< the agents, grouped as groups_
  std::vector<cudaStream_t> side_;  ///< the streams of groups 1, 2, ...
  std::vector<cudaEvent_t> join_;  ///< their completion
  cudaEvent_t fork_ = nullptr;
  cudaStream_t stream_ = nullptr, own_ = nullptr;
  DeviceWorld world_;
  DeviceBuffer<RolloutAgent> agents_d_;
  DeviceBuffer<Motorf> poses_d_;  ///< the samples the cost pass reads (poses, clearances)
  DeviceBuffer<float> clear_d_;
  RolloutOutputs outputs_;
};

void CudaRollouts::set_agents(const std::vector<planner::AgentConfig>& agents) {
  host_times_.on = options_.host_times;
  agents_h_ = rollout_agents(agents, spec_.cost.r_obs, skin_, lead_, classes_);
  std::vector<int> plan = plan_blocks(agents_h_);  // before any state changes: it may throw
  n_ = static_cast<int>(agents.size());
  halves_key_valid_ = false;
  const std::size_t halves = classes_.size() * static_cast<std::size_t>(spec_.steps);
  halves_h_.reserve(halves);
  halves_d_.reserve(halves);
  agents_d_.reserve(agents.size());
  // On the rollouts' stream, which the launches follow (a plain cudaMemcpy goes on the legacy
  // stream, which a non-blocking stream does not wait for; a pageable source is staged at once).
  GMAPP_CUDA(
      cudaMemcpyAsync(agents_d_.p, agents_h_.data(), agents.size() * sizeof(RolloutAgent), cudaMemcpyHostToDevice, stream_));
  const std::size_t samples = agents.size() * static_cast<std::size_t>(spec_.steps);
  poses_d_.reserve(samples);
  clear_d_.reserve(samples);
  outputs_.reserve(n_, spec_.steps);
  commit_plan(std::move(plan));
}

/// The launch arguments of a cycle from (start, goal), writing the pinned outputs, with the rotor
/// trajectories uploaded on the rollouts' stream and the agents' error flags cleared.
RolloutArgs CudaRollouts::prepare(const planner::AgentState& start, const Motorf& goal) {
  if (!world_.has_world()) throw Error("CUDA rollouts: no world set");
  if (!outputs_.ready()) throw Error("CUDA rollouts: no outputs");
  RolloutArgs a;
  a.w = world_.view();
  a.agents = agents_d_.p;
  a.order = order_d_.p;
  a.first = 0;
  a.steps = spec_.steps;
  a.dt = spec_.dt;
  a.cost = spec_.cost;
  a.weights = spec_.weights;
  a.min_clearance = spec_.min_clearance;
  a.start = start;
  a.goal = goal;
  a.poses = poses_d_.p;
  a.clearance = clear_d_.p;
  outputs_.bind_pinned(a);
  a.halves = halves_d_.p;
  a.walk_ranks = options_.walk_ranks;
  a.list_slots = list_slots_;
  upload_halves(start, goal);
  // No launch of this object's is in flight (run and tune wait for theirs), so the host may
  // clear the flags the next launch sets.
  outputs_.clear_flags();
  return a;
}

/// The rotor trajectories, one per class of agents: they follow from the start's rotor and
/// angular velocity and the goal's rotor alone (point_mass_rotor_halves), so where those are the
/// bits of the last upload (a robot that does not turn, every cycle) the device has them.
void CudaRollouts::upload_halves(const planner::AgentState& start, const Motorf& goal) {
  const HalvesKey key{start.pose.rotor, start.twist.angular, goal.rotor};
  if (spec_.steps <= 1 || (halves_key_valid_ && std::memcmp(&key, &halves_key_, sizeof key) == 0)) return;
  HostClock clock(host_times_.on);
  halves_key_valid_ = false;  // until the upload is queued
  const std::size_t per = static_cast<std::size_t>(spec_.steps);
  for (std::size_t c = 0; c < classes_.size(); ++c)
    planner::point_mass_rotor_halves(classes_[c].gains, classes_[c].inertia, start, goal, spec_.dt, spec_.steps,
                                     halves_h_.p + c * per);
  GMAPP_CUDA(cudaMemcpyAsync(halves_d_.p, halves_h_.p, classes_.size() * per * sizeof(planner::PointMassHalfStep),
                             cudaMemcpyHostToDevice, stream_));
  halves_key_ = key;
  halves_key_valid_ = true;
  clock.lap(host_times_.halves);
  ++host_times_.halves_computed;
}

/// The launches of a cycle: one per cluster size, each on its own stream (forked from and joined
/// back to the rollouts' stream): a launch's clusters are all of one size.
void CudaRollouts::launch_all(RolloutArgs a, const RolloutKernels& kernels, const void* probe) {
  if (groups_.size() > 1) GMAPP_CUDA(cudaEventRecord(fork_, stream_));
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const Group& grp = groups_[g];
    cudaStream_t st = g == 0 ? stream_ : side_[g - 1];
    if (g > 0) GMAPP_CUDA(cudaStreamWaitEvent(st, fork_, 0));
    a.first = grp.first;
    kernels.launch(threads_, grp.agents, grp.blocks, st, a, probe);
    if (g > 0) {
      GMAPP_CUDA(cudaEventRecord(join_[g - 1], st));
      GMAPP_CUDA(cudaStreamWaitEvent(stream_, join_[g - 1], 0));
    }
  }
}

/// Makes c the launches' configuration: its plan (commit_plan), the agents' skins and leads (no
/// leads in c: the options' default). A lead outside [0, 1] skins is an error: beyond one skin a
/// fresh list would not cover the reach behind the agent.
void CudaRollouts::apply(const RolloutConfig& c) {
  if (!c.lead.empty() && c.lead.size() != agents_h_.size()) throw Error("CUDA rollouts: a lead for every agent, or none");
  for (float l : c.lead)
    if (!(l >= 0.0f && l <= 1.0f)) throw Error("CUDA rollouts: a list's lead must be in [0, 1] skins");
  if (c.blocks != plan_) commit_plan(c.blocks);
  bool changed = false;
  for (std::size_t i = 0; i < agents_h_.size(); ++i) {
    const float lead = c.lead.empty() ? lead_ : c.lead[i];
    changed = changed || agents_h_[i].skin != c.skin[i] || agents_h_[i].lead != lead;
    agents_h_[i].skin = c.skin[i];
    agents_h_[i].lead = lead;
  }
  if (changed)
    GMAPP_CUDA(
        cudaMemcpyAsync(agents_d_.p, agents_h_.data(), agents_h_.size() * sizeof(RolloutAgent), cudaMemcpyHostToDevice, stream_));
}

/// The list slots of every block (RolloutOptions::list_slots): as many as the device's shared
/// memory a block allows beside the step's own, or the options' where they fit. A list that
/// overflows makes its block walk the grid every step until the next gather (4-5x the cycles of a
/// listed step, `profile` at 64 agents x 200 steps, docs/benchmarks.md), so the default takes all.
int CudaRollouts::choose_list_slots(int dev, int asked) {
  int optin = 0;
  GMAPP_CUDA(cudaDeviceGetAttribute(&optin, cudaDevAttrMaxSharedMemoryPerBlockOptin, dev));
  const int most = list_slots_for(static_cast<std::size_t>(optin));
  if (most == 0)
    throw Error("CUDA rollouts: the device allows " + std::to_string(optin) +
                " bytes of shared memory a block, too few for a list of " + std::to_string(kMinListSlots) + " spheres");
  if (asked == 0) return most;
  if (asked > most)
    throw Error("GPU rollout options: list_slots " + std::to_string(asked) +
                " does not fit this device's shared memory (at most " + std::to_string(most) + ")");
  return asked / kListSlotsQuantum * kListSlotsQuantum;
}

/// Blocks an agent: without clusters (before sm_90) one block an agent; else the options' plan
/// (blocks_plan, blocks_per_agent) where they fix one, or automatic_plan.
std::vector<int> CudaRollouts::plan_blocks(const std::vector<RolloutAgent>& agents) {
  std::vector<int> plan(agents.size(), 1);
  blocks_fixed_ = !options_.blocks_plan.empty() || options_.blocks_per_agent > 0;
  if (!options_.blocks_plan.empty())
    plan = options_.blocks_plan;
  else if (options_.blocks_per_agent > 0)
    plan.assign(agents.size(), options_.blocks_per_agent);
  else if (cc_major_ >= 9)
    plan = automatic_plan(agents);
  if (cc_major_ < 9 && *std::max_element(plan.begin(), plan.end()) > 1)
    throw Error("CUDA rollouts: thread-block clusters need compute capability 9.0 or newer");
  return plan;
}

/// The automatic plan (balanced_plan, src/exec/cluster_plan.hpp). An agent's sphere work a step
/// is modelled by the volume its list is gathered in, (reach + r_a + skin)³: the trajectories,
/// which decide the true counts, are not known before the launch. On the H100 the benchmark's 11
/// agents, 6 of reach 1 m and 5 of 0.3 m, get 16 and 4 or 8 blocks (120 SMs); their cycle at 100k
/// spheres went from 759 to 667 µs against 8 blocks each, and plans of more blocks than SMs (136)
/// or of 124 and 128 blocks were slower, which one_wave refuses (docs/benchmarks.md).
std::vector<int> CudaRollouts::automatic_plan(const std::vector<RolloutAgent>& agents) const {
  std::vector<double> w(agents.size());
  for (std::size_t i = 0; i < w.size(); ++i) {
    const double r = double(agents[i].query.reach) + agents[i].query.r_a + skin_;
    w[i] = r * r * r;
  }
  return balanced_plan(w, cluster_slots());
}

/// Makes `plan` the launches' (plan_, groups_, the agent order on the device, the side streams).
void CudaRollouts::commit_plan(std::vector<int> plan) {
  // The launches: agents grouped by cluster size, the largest first (placed while the chip is free).
  std::vector<int> order;
  std::vector<Group> groups;
  for (int b = 16; b >= 1; b /= 2) {
    Group g{b, static_cast<int>(order.size()), 0};
    for (std::size_t i = 0; i < plan.size(); ++i)
      if (plan[i] == b) {
        order.push_back(static_cast<int>(i));
        ++g.agents;
      }
    if (g.agents > 0) groups.push_back(g);
  }
  if (!fork_) GMAPP_CUDA(cudaEventCreateWithFlags(&fork_, cudaEventDisableTiming));
  while (side_.size() + 1 < groups.size()) {
    cudaStream_t st = nullptr;
    GMAPP_CUDA(cudaStreamCreateWithFlags(&st, cudaStreamNonBlocking));
    side_.push_back(st);
    cudaEvent_t e = nullptr;
    GMAPP_CUDA(cudaEventCreateWithFlags(&e, cudaEventDisableTiming));
    join_.push_back(e);
  }
  order_d_.reserve(order.size());
  // On the rollouts' stream, which every launch follows (a pageable source is staged before the
  // call returns, so the vector may go).
  GMAPP_CUDA(cudaMemcpyAsync(order_d_.p, order.data(), order.size() * sizeof(int), cudaMemcpyHostToDevice, stream_));
  plan_ = std::move(plan);
  groups_ = std::move(groups);
}

/// A configuration's time: the fastest of three launches (events on the rollouts' stream, the
/// side streams joined back); its agents' loops: one launch of the timed kernels.
RolloutTiming CudaRollouts::measure(RolloutArgs& a, const RolloutConfig& c, std::vector<unsigned long long>& loops) {
  apply(c);
  RolloutTiming t;
  t.time = 1e30;
  for (int rep = 0; rep < 3; ++rep) {
    const void* probe =
        options_.profiler ? options_.profiler->begin(n_, stream_) : nullptr;  // a profiler's kernels: every launch profiled
    GMAPP_CUDA(cudaEventRecord(ev_[0], stream_));
    launch_all(a, *launched_, probe);
    GMAPP_CUDA(cudaEventRecord(ev_[1], stream_));
    GMAPP_CUDA(cudaEventSynchronize(ev_[1]));
    t.time = std::min(t.time, double(elapsed_ms()));
  }
  const LoopClock::Args clocked{loops_d_.p};
  launch_all(a, *timed_, &clocked);
  GMAPP_CUDA(
      cudaMemcpyAsync(loops.data(), loops_d_.p, loops.size() * sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream_));
  GMAPP_CUDA(cudaStreamSynchronize(stream_));
  for (unsigned long long l : loops) t.agent.push_back(double(l));
  return t;
}

std::string CudaRollouts::tune(const planner::AgentState& start, const Motorf& goal) {
  TuneOptions opt;
  opt.blocks = !blocks_fixed_ && cc_major_ >= 9;
  opt.skin = !options_.skin;
  opt.lead = !options_.lead && !options_.skin;  // a lead is a fraction of the skin: with the skin fixed, the lead is left too
  RolloutConfig first;
  first.blocks = plan_;
  for (const RolloutAgent& ag : agents_h_) {
    first.skin.push_back(ag.skin);
    first.lead.push_back(ag.lead);
  }
  if (!opt.blocks && !opt.skin)  // (opt.lead needs opt.skin)
    return std::string("tuning: nothing to tune (") +
           (cc_major_ >= 9 ? "blocks fixed by the options" : "one block an agent before sm_90") +
           ", skin fixed by the options, and so the lead)";
  const auto t0 = std::chrono::steady_clock::now();
  RolloutArgs a = prepare(start, goal);
  loops_d_.reserve(static_cast<std::size_t>(n_));
  std::vector<unsigned long long> loops(static_cast<std::size_t>(n_));
  make_events();
  TuneResult r;
  try {
    r = tune_rollouts(first, cluster_slots(), opt, [&](const RolloutConfig& c) { return measure(a, c, loops); });
  } catch (...) {
    // A failed measurement: nothing of this object's may still run when the next prepare()
    // writes the pinned inputs, and the search's start is restored (quietly: the first error
    // is the one to report).
    wait_all();
    try {
      apply(first);
      GMAPP_CUDA(cudaStreamSynchronize(stream_));
    } catch (...) {
    }
    throw;
  }
  apply(r.config);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  char line[160];
  std::snprintf(line, sizeof line, ": kernel %.1f -> %.1f us (fastest of 3), %d configurations measured, %d moves kept, %.0f ms",
                r.start.time * 1e3, r.best.time * 1e3, r.trials, r.accepted, ms);
  return "tuning: blocks " + describe(r.config) + line;
}

void CudaRollouts::report_profile() {
  ProfileContext c{plan_, threads_, {max_clusters(16), max_clusters(8), max_clusters(4)}, elapsed_ms(), spec_.steps, agents_h_};
  options_.profiler->report(c, stream_);
}

void CudaRollouts::print_host_times() const {
  const double n = double(host_times_.cycles);
  std::fprintf(stderr,
               "rollout host phases (RolloutOptions::host_times, mean of %llu cycles, us): prepare %.2f (rotor halves %.2f, "
               "computed in %llu cycles), launches %.2f, wait %.2f, copies %.2f; in place %d of 3 arrays\n",
               static_cast<unsigned long long>(host_times_.cycles), host_times_.prepare / n, host_times_.halves / n,
               static_cast<unsigned long long>(host_times_.halves_computed), host_times_.launch / n, host_times_.wait / n,
               host_times_.copy / n, host_times_.in_place);
}

}  // namespace

std::unique_ptr<RolloutEngine> make_cuda_rollouts(const Policy& policy, const std::vector<planner::AgentConfig>& agents,
                                                  const RolloutSpec& spec, const RolloutOptions& gpu) {
  return std::make_unique<CudaRollouts>(policy, agents, spec, gpu);
}

}  // namespace gmapp::exec::detail
