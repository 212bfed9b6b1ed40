// gmapp bench: the paper's evaluation (Table I, Table II, Fig. 6) in one command, with the paper's
// published figures beside gmapp's (docs/bench.md).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/eval/stats.hpp"
#include "gmapp/exec/policy.hpp"
#include "progress.hpp"
#include "report.hpp"
#include "rollout_env.hpp"
#include "trace.hpp"

namespace gmapp::cli {

namespace {

// ---------------------------------------------------------------------------------------------
// The paper's figures (G-MAPP, RA-L 2026), measured there on an RTX 3070 / i7-8565U with ROS 2.

struct Paper1 {  // Table I: one scene, device and N_k
  const char* scene;
  int agents;
  const char* device;
  int steps;
  double success, t_c, t_c_sd, t_m, t_m_sd;  // %, ms, s
};
constexpr Paper1 kTable1[] = {
    {"trap", 2, "cuda", 50, 30, 119.76, 9.12, 112.64, 0.00},
    {"trap", 2, "cuda", 100, 50, 238.89, 19.97, 112.64, 0.01},
    {"trap", 2, "cuda", 200, 70, 478.55, 36.08, 112.14, 0.01},
    {"trap", 2, "cpu", 50, 30, 206.98, 16.56, 112.63, 0.00},
    {"trap", 2, "cpu", 100, 40, 420.14, 22.22, 112.25, 0.22},
    {"trap", 2, "cpu", 200, 40, 836.72, 42.98, 111.62, 0.00},
    {"opening", 1, "cuda", 50, 100, 101.05, 2.54, 104.68, 3.79},
    {"opening", 1, "cuda", 100, 100, 201.57, 3.62, 104.78, 3.85},
    {"opening", 1, "cuda", 200, 100, 403.42, 6.42, 104.83, 4.03},
    {"opening", 1, "cpu", 50, 90, 249.8, 14.06, 105.01, 5.02},
    {"opening", 1, "cpu", 100, 90, 499.45, 25.04, 103.39, 4.63},
    {"opening", 1, "cpu", 200, 90, 999.86, 42.15, 103.67, 4.55},
    {"cluttered", 1, "cuda", 50, 100, 100.96, 2.57, 107.48, 13.05},
    {"cluttered", 1, "cuda", 100, 100, 203.04, 4.28, 107.38, 13.06},
    {"cluttered", 1, "cuda", 200, 100, 405.55, 7.28, 106.63, 12.92},
    {"cluttered", 1, "cpu", 50, 100, 401.98, 21.81, 106.12, 12.98},
    {"cluttered", 1, "cpu", 100, 100, 802.86, 37.24, 105.82, 12.83},
    {"cluttered", 1, "cpu", 200, 100, 1599.15, 70.03, 105.77, 12.51},
    {"passage", 2, "cuda", 50, 100, 120.49, 9.34, 108.33, 0.24},
    {"passage", 2, "cuda", 100, 100, 241.29, 16.81, 108.28, 0.23},
    {"passage", 2, "cuda", 200, 100, 481.96, 30.48, 107.73, 0.20},
    {"passage", 2, "cpu", 50, 70, 676.10, 41.53, 107.69, 0.17},
    {"passage", 2, "cpu", 100, 60, 1345.46, 60.26, 107.37, 0.25},
    {"passage", 2, "cpu", 200, 70, 2680.91, 101.83, 105.76, 0.23},
};

struct Paper2 {  // Table II (GPU): one scene and method
  const char* scene;
  const char* planner;
  int steps, agents;
  double t_c, t_c_sd, t_m, t_m_sd, l_min, l_min_sd, n_sw, n_sw_sd, success;
};
constexpr Paper2 kTable2[] = {
    {"opening2", "apf", 100, 2, 145.33, 0.00, 0.00, 0.00, 0.75, 0.01, 0.00, 0.00, 0.00},
    {"opening2", "mfi", 100, 2, 184.43, 0.00, 23.27, 2.21, 0.24, 0.03, 2.20, 3.21, 66.67},
    {"opening2", "multi", 100, 11, 257.01, 0.00, 24.77, 1.59, 0.24, 0.03, 7.40, 1.74, 73.33},
    {"mobile_trap", "apf", 150, 2, 156.97, 28.81, 0.00, 0.00, 0.33, 0.09, 0.53, 1.02, 0.00},
    {"mobile_trap", "mfi", 150, 2, 178.64, 24.48, 21.78, 1.74, 0.26, 0.05, 2.73, 1.84, 100.00},
    {"mobile_trap", "multi", 150, 11, 227.29, 43.41, 22.68, 1.76, 0.22, 0.06, 11.07, 2.17, 100.00},
    {"bookshelf", "apf", 200, 2, 230.85, 18.64, 0.00, 0.00, 0.11, 0.00, 13.27, 0.57, 0.00},
    {"bookshelf", "mfi", 200, 2, 250.48, 17.51, 16.53, 0.32, 0.07, 0.00, 6.13, 0.72, 100.00},
    {"bookshelf", "multi", 200, 7, 469.82, 23.82, 10.99, 0.57, 0.11, 0.00, 12.13, 1.26, 100.00},
    {"complex", "apf", 75, 2, 97.10, 17.26, 0.00, 0.00, 0.13, 0.01, 0.00, 0.00, 0.00},
    {"complex", "mfi", 75, 2, 100.70, 18.09, 9.59, 3.04, 0.07, 0.04, 13.07, 8.86, 80.00},
    {"complex", "multi", 75, 10, 173.03, 43.68, 8.20, 1.80, 0.07, 0.04, 25.87, 13.00, 93.33},
};

const Paper1* paper1(const std::string& scene, const std::string& device, int steps) {
  for (const Paper1& p : kTable1)
    if (scene == p.scene && device == p.device && steps == p.steps) return &p;
  return nullptr;
}
const Paper2* paper2(const std::string& scene, const std::string& planner) {
  for (const Paper2& p : kTable2)
    if (scene == p.scene && planner == p.planner) return &p;
  return nullptr;
}

// ---------------------------------------------------------------------------------------------

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');)
    if (!x.empty()) out.push_back(x);
  return out;
}

/// One row of a table: a scene run with one planner, device and N_k, `trials` times.
struct Case {
  std::string table, scene, planner, device, robot = "pointmass";
  int steps = 0, agents = 0;  ///< agents: the first N of the planner's ensemble (0 = all)
  std::vector<eval::TrialResult> results;
  std::vector<std::uint32_t> variations;
  bool skipped = false;
  std::string skip_reason;
};

struct Stat {
  double mean = 0, sd = 0;
  std::size_t n = 0;
};
Stat stat(const std::vector<double>& v) {
  Stat s;
  s.n = v.size();
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  for (double x : v) s.sd += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(s.sd / static_cast<double>(v.size() - 1)) : 0.0;
  return s;
}

struct CaseStats {
  double success = 0;  ///< %
  eval::Interval success_ci;  ///< its 95 % Wilson score interval, as fractions
  Stat t_c, t_m, l_min, n_sw;
  int collisions = 0, cycles = 0;
};
CaseStats case_stats(const Case& c) {
  CaseStats s;
  std::vector<double> t_c, t_m, l_min, n_sw;
  int ok = 0;
  for (const eval::TrialResult& r : c.results) {
    ok += r.success;
    s.collisions += r.collided;
    s.cycles += r.cycles;
    t_c.insert(t_c.end(), r.t_c_ms.begin(), r.t_c_ms.end());
    if (r.success) t_m.push_back(r.t_m);
    if (std::isfinite(r.l_min)) l_min.push_back(r.l_min);
    n_sw.push_back(r.switches);
  }
  s.success = c.results.empty() ? 0.0 : 100.0 * ok / static_cast<double>(c.results.size());
  s.success_ci = eval::wilson_interval(ok, static_cast<long>(c.results.size()));
  s.t_c = stat(t_c);
  s.t_m = stat(t_m);
  s.l_min = stat(l_min);
  s.n_sw = stat(n_sw);
  return s;
}

std::string pm(const Stat& s, int digits) {
  if (s.n == 0) return "–";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f ± %.*f", digits, s.mean, digits, s.sd);
  return b;
}
std::string num(double v, int digits) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}
std::string pm(double m, double sd, int digits) { return num(m, digits) + " ± " + num(sd, digits); }
/// A success rate with its 95 % Wilson score interval: "80 % (38–96 %)".
std::string success_text(const CaseStats& s, int digits) {
  return num(s.success, digits) + " % (" + num(100.0 * s.success_ci.lo, digits) + "–" + num(100.0 * s.success_ci.hi, digits) +
         " %)";
}

/// The planner a case runs, built once a worker.
struct Runner {
  planner::Planner planner;
  eval::SimSettings sim;
};

Runner make_runner(const Case& c, const exec::Policy& policy, const exec::RolloutOptions& gpu, float fixed_plan_time,
                   const eval::Scene& base) {
  const std::vector<planner::AgentConfig> ens = planner::ensemble(c.planner, c.agents);
  planner::PlannerSettings ps;
  ps.steps = c.steps;
  ps.gpu = gpu;
  if (c.robot == "panda") ps.robot = planner::RobotModel::panda_at(base.robot_base);
  eval::SimSettings ss;
  ss.fixed_plan_time = fixed_plan_time;
  return Runner{planner::Planner(ens, ps, policy), ss};
}

// ---------------------------------------------------------------------------------------------
// Tables: markdown on stdout, the same rows in the JSON and the report.

struct Table {
  std::string title, note;
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
};

void print_markdown(const Table& t) {
  std::printf("\n### %s\n\n", t.title.c_str());
  std::string head = "|", rule = "|";
  for (const std::string& c : t.columns) {
    head += " " + c + " |";
    rule += " --- |";
  }
  std::printf("%s\n%s\n", head.c_str(), rule.c_str());
  for (const auto& r : t.rows) {
    std::string line = "|";
    for (const std::string& v : r) line += " " + v + " |";
    std::printf("%s\n", line.c_str());
  }
  if (!t.note.empty()) std::printf("\n%s\n", t.note.c_str());
}

nlohmann::json table_json(const Table& t) {
  return {{"title", t.title}, {"note", t.note}, {"columns", t.columns}, {"rows", t.rows}};
}

std::string ratio(double paper, double ours) {
  if (!(ours > 0)) return "–";
  return num(paper / ours, paper / ours >= 100 ? 0 : 1) + "×";
}

// T_C with a fixed plan time: wall times stay out of the tables (and the JSON), so that two runs
// print the same; --plan-time measured measures them.
const char* kNotMeasured = "fixed plan time";

const char* kPaperMachine = "the paper's figures were measured on an RTX 3070 (GPU) / i7-8565U (CPU) with ROS 2";

Table table1(const std::vector<Case>& cases, bool wall) {
  Table t;
  t.title = "Table I: CPU and GPU, N_k 50 / 100 / 200";
  t.columns = {"scene",   "N_a",           "device",         "N_k",           "success",        "T_C (ms)",
               "T_M (s)", "paper success", "paper T_C (ms)", "paper T_M (s)", "paper T_C / T_C"};
  for (const Case& c : cases) {
    if (c.table != "table1") continue;
    const Paper1* p = paper1(c.scene, c.device, c.steps);
    std::vector<std::string> r = {c.scene, std::to_string(c.agents), c.device, std::to_string(c.steps)};
    if (c.skipped) {
      r.insert(r.end(), {"not run: " + c.skip_reason, "", ""});
    } else {
      const CaseStats s = case_stats(c);
      r.insert(r.end(), {success_text(s, 0), wall ? pm(s.t_c, 3) : kNotMeasured, pm(s.t_m, 2)});
    }
    if (p) {
      r.insert(r.end(), {num(p->success, 0) + " %", pm(p->t_c, p->t_c_sd, 2), pm(p->t_m, p->t_m_sd, 2)});
      r.push_back(c.skipped || !wall ? "–" : ratio(p->t_c, case_stats(c).t_c.mean));
    } else {
      r.insert(r.end(), {"–", "–", "–", "–"});
    }
    t.rows.push_back(r);
  }
  t.note = std::string(
               "success: the rate, in brackets its 95 % Wilson score interval; T_C: wall time of a planning cycle, mean "
               "± SD over every cycle of every trial; T_M: motion time of the successful trials. N_a: the first N_a "
               "agents of the MULTI ensemble (docs/planner.md); ") +
           kPaperMachine + ", T_C including ROS 2 communication.";
  return t;
}

Table table2(const std::vector<Case>& cases, bool wall) {
  Table t;
  t.title = "Table II: APF, MFI and MULTI";
  t.columns = {"scene",         "method",          "device",     "N_k",          "N_a",       "T_C (ms)",
               "T_M (s)",       "L_min (m)",       "N_sw",       "success",      "paper N_a", "paper T_C (ms)",
               "paper T_M (s)", "paper L_min (m)", "paper N_sw", "paper success"};
  for (const Case& c : cases) {
    if (c.table != "table2") continue;
    std::vector<std::string> r = {c.scene, c.planner, c.device, std::to_string(c.steps), std::to_string(c.agents)};
    if (c.skipped) {
      r.insert(r.end(), {"not run: " + c.skip_reason, "", "", "", ""});
    } else {
      const CaseStats s = case_stats(c);
      r.insert(r.end(), {wall ? pm(s.t_c, 3) : kNotMeasured, pm(s.t_m, 2), pm(s.l_min, 3), pm(s.n_sw, 2), success_text(s, 1)});
    }
    if (const Paper2* p = paper2(c.scene, c.planner))
      r.insert(r.end(), {std::to_string(p->agents), pm(p->t_c, p->t_c_sd, 2), pm(p->t_m, p->t_m_sd, 2),
                         pm(p->l_min, p->l_min_sd, 2), pm(p->n_sw, p->n_sw_sd, 2), num(p->success, 2) + " %"});
    else
      r.insert(r.end(), 6, "–");
    t.rows.push_back(r);
  }
  t.note = std::string(
               "Each case: the trials' T_C (every cycle), T_M (successful trials), L_min and N_sw (a trial each), mean "
               "± SD; success with its 95 % Wilson score interval in brackets. MULTI is gmapp's 16-agent ensemble; "
               "bookshelf runs the Panda. The paper's Table II ran on the GPU; ") +
           kPaperMachine + ".";
  return t;
}

// Fig. 6: T_C against N_k per device, pooled over Table I's scenes (pooled SD: every cycle of
// every scene); the paper's from its Table I (the scenes' means and SDs pooled, equal weights).
nlohmann::json fig6(const std::vector<Case>& cases, const std::vector<int>& steps, const std::vector<std::string>& devices,
                    bool wall) {
  nlohmann::json series = nlohmann::json::array();
  for (const std::string& d : devices) {
    nlohmann::json ours = {{"label", std::string("gmapp ") + (d == "cuda" ? "GPU" : "CPU")},
                           {"x", nlohmann::json::array()},
                           {"mean", nlohmann::json::array()},
                           {"sd", nlohmann::json::array()}};
    nlohmann::json paper = {{"label", std::string("paper ") + (d == "cuda" ? "GPU (RTX 3070)" : "CPU (i7-8565U)")},
                            {"x", nlohmann::json::array()},
                            {"mean", nlohmann::json::array()},
                            {"sd", nlohmann::json::array()}};
    for (int k : steps) {
      std::vector<double> all;
      for (const Case& c : cases)
        if (c.table == "table1" && c.device == d && c.steps == k && !c.skipped)
          for (const auto& r : c.results) all.insert(all.end(), r.t_c_ms.begin(), r.t_c_ms.end());
      if (!all.empty() && wall) {
        const Stat s = stat(all);
        ours["x"].push_back(k);
        ours["mean"].push_back(s.mean);
        ours["sd"].push_back(s.sd);
      }
      double m = 0, v = 0;
      int n = 0;
      for (const Paper1& p : kTable1)
        if (d == p.device && k == p.steps) {
          m += p.t_c;
          v += p.t_c_sd * p.t_c_sd + p.t_c * p.t_c;
          ++n;
        }
      if (n > 0) {
        m /= n;
        paper["x"].push_back(k);
        paper["mean"].push_back(m);
        paper["sd"].push_back(std::sqrt(std::max(0.0, v / n - m * m)));
      }
    }
    if (!ours["x"].empty()) series.push_back(ours);
    if (!paper["x"].empty()) series.push_back(paper);
  }
  return {{"title", "Fig. 6: T_C against N_k"}, {"x_label", "N_k"}, {"y_label", "T_C (ms)"}, {"log_y", true}, {"series", series}};
}

void print_fig6(const nlohmann::json& f) {
  std::printf("\n### %s (mean ± SD, ms)\n\n| series | N_k | T_C (ms) |\n| --- | --- | --- |\n",
              f["title"].get<std::string>().c_str());
  for (const auto& s : f["series"])
    for (std::size_t i = 0; i < s["x"].size(); ++i)
      std::printf("| %s | %d | %s |\n", s["label"].get<std::string>().c_str(), s["x"][i].get<int>(),
                  pm(s["mean"][i].get<double>(), s["sd"][i].get<double>(), 3).c_str());
}

// ---------------------------------------------------------------------------------------------

nlohmann::json trial_json(const eval::TrialResult& r, std::uint32_t variation, bool wall_times) {
  nlohmann::json j = {{"variation", variation},
                      {"success", r.success},
                      {"collided", r.collided},
                      {"t_m_s", r.t_m},
                      {"l_min_m", std::isfinite(r.l_min) ? nlohmann::json(r.l_min) : nlohmann::json(nullptr)},
                      {"switches", r.switches},
                      {"cycles", r.cycles}};
  if (wall_times) {
    const Stat s = stat(r.t_c_ms);
    j["t_c_ms"] = {{"mean", s.mean}, {"sd", s.sd}};
  }
  return j;
}

/// The cases as JSON, those from `ran` on as pending (a run cut short keeps what it measured).
nlohmann::json cases_json(const std::vector<Case>& cases, std::size_t ran, bool wall_times) {
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    nlohmann::json cj = {{"table", c.table}, {"scene", c.scene}, {"planner", c.planner}, {"device", c.device},
                         {"robot", c.robot}, {"steps", c.steps}, {"agents", c.agents}};
    if (c.skipped) {
      cj["skipped"] = c.skip_reason;
    } else if (i >= ran) {
      cj["pending"] = true;
    } else {
      const CaseStats s = case_stats(c);
      cj["success_rate"] = s.success / 100.0;
      cj["success_ci95"] = {s.success_ci.lo, s.success_ci.hi};
      cj["collisions"] = s.collisions;
      if (wall_times) cj["t_c_ms"] = {{"mean", s.t_c.mean}, {"sd", s.t_c.sd}};
      cj["t_m_s"] = {{"mean", s.t_m.mean}, {"sd", s.t_m.sd}};
      cj["trials"] = nlohmann::json::array();
      for (std::size_t k = 0; k < c.results.size(); ++k)
        cj["trials"].push_back(trial_json(c.results[k], c.variations[k], wall_times));
    }
    out.push_back(cj);
  }
  return out;
}

}  // namespace

void add_bench_options(CLI::App& app, BenchArgs& a) {
  app.add_option("what", a.what, "table1 | table2 | fig6 | all")->required();
  app.add_option("--scenes", a.scenes_s,
                 "scenes (default: table1/fig6 trap,opening,cluttered,passage; table2 opening2,mobile_trap,bookshelf,complex)");
  app.add_option("--devices", a.devices_s, "table1/fig6: cpu,cuda (default both; cuda is skipped, saying so, without a GPU)");
  app.add_option("--steps", a.steps_s, "table1/fig6: N_k values (default 50,100,200)");
  app.add_option("--planners", a.planners_s, "table2: apf,mfi,multi (default all three)");
  a.o_agents = app.add_option("--agents", a.agents,
                              "table1: N_a for every scene, the first N_a agents of MULTI, in [1, " +
                                  std::to_string(planner::kMaxMultiAgents) + "] (default: the paper's N_a a scene)");
  app.add_option("--trials", a.trials, "trials a case (default: the paper's, 10 in Table I, 15 in Table II)");
  app.add_option("--seed", a.seed, "first variation (default 0: trial k runs variation k)");
  app.add_option("--plan-time", a.plan_time, "measured (default) | fixed:MS (as gmapp plan)");
  app.add_option("--jobs", a.jobs,
                 "run N trials at once, each on its own planner with one thread (CPU cases with --plan-time fixed:MS only)");
  app.add_option("--json", a.json_path, "write every trial's result and the tables (JSON)");
  app.add_option("--report", a.report_path, "write a self-contained HTML report (tables, Fig. 6, one traced trial)");
  app.add_flag("--quiet", a.quiet, "no progress lines on stderr");
}

nlohmann::json bench_result(const BenchArgs& a) {
  std::vector<Case> cases;
  std::vector<int> steps;
  std::vector<std::string> devices;
  float fixed = -1.0f;
  std::ofstream json_file, report_file;
  {
    if (a.what != "table1" && a.what != "table2" && a.what != "fig6" && a.what != "all")
      throw Error("what must be table1, table2, fig6 or all, got '" + a.what + "'");
    fixed = parse_plan_time(a.plan_time);
    if (a.trials < 0 || a.trials > 1000) throw Error("--trials must be in [1, 1000]");
    if (a.jobs < 1 || a.jobs > 256) throw Error("--jobs must be in [1, 256]");
    // Table I's N_a: of planner multi; given, in [1, its most] (0 is not "all").
    if (a.o_agents != nullptr && a.o_agents->count() > 0 && (a.agents < 1 || a.agents > planner::kMaxMultiAgents))
      throw Error("--agents must be in [1, " + std::to_string(planner::kMaxMultiAgents) +
                  "] (table1's N_a, agents of planner multi), got " + std::to_string(a.agents));
    for (const std::string& d : split(a.devices_s)) {
      if (d != "cpu" && d != "cuda") throw Error("--devices: '" + d + "' is not cpu or cuda");
      devices.push_back(d);
    }
    for (const std::string& k : split(a.steps_s)) {
      const int v = static_cast<int>(parse_numbers("--steps", k, {1})[0]);
      if (v < 2 || v > 100000) throw Error("--steps: N_k must be in [2, 100000], got " + k);
      steps.push_back(v);
    }
    const bool t1 = a.what == "table1" || a.what == "fig6" || a.what == "all", t2 = a.what == "table2" || a.what == "all";
    const auto scenes_for = [&](const char* def) { return split(a.scenes_s.empty() || a.what == "all" ? def : a.scenes_s); };
    if (t1)
      for (const std::string& sc : scenes_for("trap,opening,cluttered,passage"))
        for (const std::string& d : devices)
          for (int k : steps) {
            Case c;
            c.table = "table1";
            c.scene = sc;
            c.planner = "multi";
            c.device = d;
            c.steps = k;
            const Paper1* p = paper1(sc, d, 50);
            c.agents = a.o_agents != nullptr && a.o_agents->count() > 0 ? a.agents : (p ? p->agents : 2);
            cases.push_back(c);
          }
    if (t2)
      for (const std::string& sc : scenes_for("opening2,mobile_trap,bookshelf,complex"))
        for (const std::string& pl : split(a.planners_s)) {
          Case c;
          c.table = "table2";
          c.scene = sc;
          c.planner = pl;
          const Paper2* p = paper2(sc, pl);
          c.steps = p ? p->steps : 200;
          // The paper's Table II is the GPU's: cuda where --devices names it and a GPU is there.
          const bool cuda = std::find(devices.begin(), devices.end(), "cuda") != devices.end() && exec::cuda_available();
          c.device = cuda ? "cuda" : "cpu";
          cases.push_back(c);
        }
    for (Case& c : cases) {
      const eval::Scene s = eval::load_scene(c.scene);  // names the scene that is unknown
      c.robot = s.robot;
      if (c.device == "cuda" && !exec::cuda_available()) {
        c.skipped = true;
        c.skip_reason = "no GPU (" + exec::cuda_unavailable_reason() + ")";
      }
      if (c.device == "cpu" && a.jobs > 1 && fixed < 0.0f)
        throw Error("--jobs " + std::to_string(a.jobs) +
                    " runs CPU trials side by side, which would charge each other's load to the measured plan time: add "
                    "--plan-time fixed:MS");
      (void)planner::max_agents(c.planner);  // an unknown planner: the error names the valid ones
      if (c.agents == 0) c.agents = static_cast<int>(planner::ensemble(c.planner).size());
    }
    if (!a.json_path.empty()) {
      json_file.open(a.json_path, std::ios::trunc);
      if (!json_file) throw Error("--json: cannot write " + a.json_path);
    }
    if (!a.report_path.empty()) {
      check_report_available();
      report_file.open(a.report_path, std::ios::binary | std::ios::trunc);
      if (!report_file) throw Error("--report: cannot write " + a.report_path);
    }
  }

  // The case the report draws: the first MULTI case of Table II, else the first case run.
  int traced_case = -1;
  for (std::size_t i = 0; i < cases.size() && traced_case < 0; ++i)
    if (!cases[i].skipped && cases[i].table == "table2" && cases[i].planner == "multi") traced_case = static_cast<int>(i);
  for (std::size_t i = 0; i < cases.size() && traced_case < 0; ++i)
    if (!cases[i].skipped) traced_case = static_cast<int>(i);

  int total = 0;
  for (const Case& c : cases)
    if (!c.skipped) total += a.trials > 0 ? a.trials : (c.table == "table1" ? 10 : 15);
  Progress progress("gmapp bench: trial", total, !a.quiet, !a.quiet);
  int finished = 0;
  std::mutex mu;
  nlohmann::json trace;
  {
    for (std::size_t ci = 0; ci < cases.size(); ++ci) {
      Case& c = cases[ci];
      if (c.skipped) continue;
      const int n = a.trials > 0 ? a.trials : (c.table == "table1" ? 10 : 15);
      const eval::Scene base = eval::load_scene(c.scene);
      exec::Policy policy = planner_policy(c.device, false, false, true, exec::cpu_grid);
      exec::RolloutOptions gpu;
      if (policy.backend == exec::Backend::cuda) gpu = tools::rollout_options_from_env(policy);
      const int jobs = c.device == "cuda" ? 1 : std::min(a.jobs, n);
      if (jobs > 1) policy = policy.with_threads(1);
      c.results.assign(static_cast<std::size_t>(n), eval::TrialResult{});
      c.variations.assign(static_cast<std::size_t>(n), 0);
      const bool trace_this = static_cast<int>(ci) == traced_case && report_file.is_open();
      TraceRecorder case_rec(c.steps, default_stride(c.steps));
      std::atomic<int> next{0};
      std::string failure;
      const auto worker = [&]() {
        try {
          Runner run = make_runner(c, policy, gpu, fixed, base);
          for (int k; (k = next.fetch_add(1)) < n;) {
            const std::uint32_t var = a.seed + static_cast<std::uint32_t>(k);
            const eval::Scene sc = eval::varied_scene(base, var);
            const bool traced = trace_this && k == 0;
            eval::SimSettings ss = run.sim;
            if (traced) {
              case_rec.begin(k, var, sc);
              ss.on_cycle = [&](const planner::PlanResult& p, float t, double w) { case_rec.on_cycle(p, t, w); };
            }
            eval::TrialResult r = eval::simulate(sc, run.planner, ss);
            std::lock_guard<std::mutex> lock(mu);
            if (traced) case_rec.end(r, trial_json(r, var, fixed < 0.0f));
            c.variations[static_cast<std::size_t>(k)] = var;
            c.results[static_cast<std::size_t>(k)] = std::move(r);
            const eval::TrialResult& rr = c.results[static_cast<std::size_t>(k)];
            progress.done(finished++, c.scene + " " + c.planner + " " + c.device + " N_k " + std::to_string(c.steps) + " trial " +
                                          std::to_string(k) + ": " +
                                          (rr.success    ? "success"
                                           : rr.collided ? "collision"
                                                         : "timeout"));
          }
        } catch (const std::exception& e) {
          std::lock_guard<std::mutex> lock(mu);
          if (failure.empty()) failure = e.what();
          next = n;
        }
      };
      if (jobs == 1) {
        worker();
      } else {
        std::vector<std::thread> pool;
        for (int j = 0; j < jobs; ++j) pool.emplace_back(worker);
        for (auto& t : pool) t.join();
      }
      if (!failure.empty())
        throw Error(c.scene + " (" + c.planner + ", " + c.device + ", N_k " + std::to_string(c.steps) + "): " + failure);
      if (json_file.is_open()) {  // what is measured so far, rewritten after every case
        std::ofstream partial(a.json_path, std::ios::trunc);
        partial << nlohmann::json{{"what", a.what},
                                  {"plan_time", a.plan_time},
                                  {"complete", false},
                                  {"cases", cases_json(cases, ci + 1, fixed < 0.0f)}}
                       .dump(1)
                << "\n";
      }
      if (trace_this) {
        TraceHeader h;
        h.scene = &base;
        const world::SphereWorld w0 = eval::sample_scene(base, 0.0f);
        h.world = &w0;
        h.agents = planner::ensemble(c.planner, c.agents);
        h.steps = c.steps;
        h.dt = planner::PlannerSettings{}.dt;
        h.control_dt = 1.0f / eval::SimSettings{}.control_rate;
        h.plan_time = a.plan_time;
        h.wall_times = fixed < 0.0f;
        trace = trace_json(h, case_rec);
      }
    }
  }

  // The tables.
  std::vector<Table> tables;
  const bool t1 = a.what == "table1" || a.what == "all", t2 = a.what == "table2" || a.what == "all";
  const bool f6 = a.what == "fig6" || a.what == "all";
  if (t1) tables.push_back(table1(cases, fixed < 0.0f));
  if (t2) tables.push_back(table2(cases, fixed < 0.0f));
  std::printf("gmapp bench %s: plan time %s, jobs %d, collisions: %s\n", a.what.c_str(), a.plan_time.c_str(), a.jobs,
              eval::collision_checker());
  for (const Table& t : tables) print_markdown(t);
  nlohmann::json fig;
  if (f6) {
    fig = fig6(cases, steps, devices, fixed < 0.0f);
    print_fig6(fig);
  }
  std::fflush(stdout);
  nlohmann::json out;
  out["what"] = a.what;
  out["plan_time"] = a.plan_time;
  out["jobs"] = a.jobs;
  out["seed"] = a.seed;
  out["tables"] = nlohmann::json::array();
  for (const Table& t : tables) out["tables"].push_back(table_json(t));
  if (f6) out["fig6"] = fig;
  out["cases"] = cases_json(cases, cases.size(), fixed < 0.0f);
  out["complete"] = true;
  {
    if (json_file.is_open()) {
      json_file.close();
      json_file.open(a.json_path, std::ios::trunc);
      json_file << out.dump(1) << "\n";
      if (!json_file) throw Error("--json: writing " + a.json_path + " failed");
      std::printf("\nwrote %s\n", a.json_path.c_str());
    }
    if (report_file.is_open()) {
      nlohmann::json data;
      data["kind"] = "bench";
      data["title"] = "gmapp bench " + a.what;
      data["bench"] = {{"tables", out["tables"]}};
      if (f6) data["bench"]["fig6"] = fig;
      if (!trace.is_null()) data["trace"] = trace;
      report_file << report_html(data);
      if (!report_file) throw Error("--report: writing " + a.report_path + " failed");
      std::printf("wrote the report %s\n", a.report_path.c_str());
    }
  }
  return out;
}

int run_bench(int argc, char** argv) {
  CLI::App app("The paper's evaluation: Table I, Table II and Fig. 6 with the paper's figures beside gmapp's", "gmapp bench");
  BenchArgs a;
  add_bench_options(app, a);
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  try {
    bench_result(a);
  } catch (const Error& e) {
    std::cerr << "gmapp bench: " << e.what() << "\n";
    return kExitUsage;
  }
  return 0;
}

}  // namespace gmapp::cli
