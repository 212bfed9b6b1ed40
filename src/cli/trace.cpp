// Traces of planning trials (docs/trace.md).
#include "trace.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "gmapp/heuristics/registry.hpp"

namespace gmapp::cli {

namespace {

std::string base64(const unsigned char* p, std::size_t n) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < n; i += 3) {
    const unsigned v = (unsigned(p[i]) << 16) | (unsigned(p[i + 1]) << 8) | p[i + 2];
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i < n) {
    const unsigned v = (unsigned(p[i]) << 16) | (i + 1 < n ? unsigned(p[i + 1]) << 8 : 0u);
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += i + 1 < n ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// Little-endian bytes of 4-byte values (the hosts this builds for are little-endian; the copy
// keeps it explicit).
template <class T>
std::string base64_le(const std::vector<T>& v) {
  static_assert(sizeof(T) == 4);
  std::vector<unsigned char> b(v.size() * 4);
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::uint32_t u;
    std::memcpy(&u, &v[i], 4);
    for (int j = 0; j < 4; ++j) b[4 * i + j] = static_cast<unsigned char>(u >> (8 * j));
  }
  return base64(b.data(), b.size());
}

nlohmann::json xyz(const Vec3<float>& p) { return {p.x, p.y, p.z}; }

// A float setting as its decimal value (0.02, not 0.019999999552965164).
double decimal(float v) { return std::round(static_cast<double>(v) * 1e9) / 1e9; }

}  // namespace

nlohmann::json f32_array(const std::vector<float>& v, const std::vector<std::size_t>& shape) {
  return {{"f32", base64_le(v)}, {"shape", shape}};
}
nlohmann::json i32_array(const std::vector<std::int32_t>& v, const std::vector<std::size_t>& shape) {
  return {{"i32", base64_le(v)}, {"shape", shape}};
}

std::vector<int> kept_steps(int n, int stride) {
  std::vector<int> k;
  for (int i = 0; i < n; i += std::max(1, stride)) k.push_back(i);
  if (n > 0 && k.back() != n - 1) k.push_back(n - 1);
  return k;
}

int default_stride(int steps) { return std::max(1, (steps - 1 + 24) / 25); }

TraceRecorder::TraceRecorder(int steps, int stride) : kept_(kept_steps(steps, stride)), stride_(stride) {}

void TraceRecorder::begin(int trial, std::uint32_t variation, const eval::Scene& scene) {
  TrialTrace t;
  t.trial = trial;
  t.variation = variation;
  t.start = scene.start.translation;
  t.goal = scene.goal.translation;
  trials_.push_back(std::move(t));
}

void TraceRecorder::on_cycle(const planner::PlanResult& plan, float t, double wall_ms) {
  TrialTrace& tr = trials_.back();
  const planner::Rollouts& ro = plan.rollouts;
  tr.agents = ro.agents;
  tr.cycle_t.push_back(t);
  tr.wall_ms.push_back(static_cast<float>(wall_ms));
  tr.best.push_back(plan.best);
  for (int a = 0; a < ro.agents; ++a) {
    tr.cost_total.push_back(ro.costs[static_cast<std::size_t>(a)].total);
    for (int k : kept_) {
      const Vec3<float>& p = ro.pose(a, std::min(k, ro.steps - 1)).translation;
      tr.rollouts.insert(tr.rollouts.end(), {p.x, p.y, p.z});
    }
  }
}

void TraceRecorder::end(const eval::TrialResult& r, nlohmann::json result) {
  TrialTrace& tr = trials_.back();
  tr.result = std::move(result);
  for (std::size_t i = 0; i < r.path.size(); ++i) {
    tr.path.insert(tr.path.end(), {r.path[i].x, r.path[i].y, r.path[i].z});
    tr.path_agent.push_back(r.agent[i]);
  }
}

nlohmann::json trace_json(const TraceHeader& h, const TraceRecorder& rec) {
  nlohmann::json j;
  j["format"] = "gmapp-trace";
  j["version"] = 2;
  j["encoding"] =
      "numbers as {\"f32\"|\"i32\": base64 of little-endian float32|int32, \"shape\": [...]}, row-major; rollouts keep every "
      "rollout_stride-th step and the last";
  nlohmann::json scene = nlohmann::json::parse(eval::to_scene_json(*h.scene));
  // Raw spheres are in "world" (with the sampled primitives); the scene names their count only.
  scene["raw_spheres"] = h.scene->raw.size();
  scene.erase("spheres");
  j["scene"] = scene;
  const world::SphereWorld& w = *h.world;
  std::vector<float> s;
  s.reserve(w.size() * 4);
  for (std::size_t i = 0; i < w.size(); ++i) s.insert(s.end(), {w.x()[i], w.y()[i], w.z()[i], w.r()[i]});
  j["world"] = {{"t", 0.0}, {"spheres", f32_array(s, {w.size(), 4})}};
  j["agents"] = nlohmann::json::array();
  for (const auto& a : h.agents) j["agents"].push_back({{"name", a.name}, {"heuristic", heuristic_info(a.heuristic).name}});
  j["steps"] = h.steps;
  j["dt"] = decimal(h.dt);
  j["rollout_stride"] = rec.stride();
  const std::size_t kept = kept_steps(h.steps, rec.stride()).size();
  j["rollout_points"] = kept;
  j["plan_time"] = h.plan_time;
  j["trials"] = nlohmann::json::array();
  for (const TrialTrace& t : rec.trials()) {
    const std::size_t c = t.cycle_t.size(), a = static_cast<std::size_t>(t.agents);
    nlohmann::json tj;
    tj["trial"] = t.trial;
    tj["variation"] = t.variation;
    tj["start"] = xyz(t.start);
    tj["goal"] = xyz(t.goal);
    tj["result"] = t.result;
    tj["control_dt"] = decimal(h.control_dt);
    tj["path"] = f32_array(t.path, {t.path_agent.size(), 3});
    tj["path_agent"] = i32_array(t.path_agent, {t.path_agent.size()});
    nlohmann::json cj;
    cj["t"] = f32_array(t.cycle_t, {c});
    if (h.wall_times) cj["wall_ms"] = f32_array(t.wall_ms, {c});
    cj["best"] = i32_array(t.best, {c});
    cj["cost_total"] = f32_array(t.cost_total, {c, a});
    cj["rollouts"] = f32_array(t.rollouts, {c, a, kept, 3});
    tj["cycles"] = cj;
    j["trials"].push_back(tj);
  }
  return j;
}

}  // namespace gmapp::cli
