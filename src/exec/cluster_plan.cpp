#include "cluster_plan.hpp"

#include "gmapp/core/error.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <numeric>

namespace gmapp::exec::detail {

bool one_wave(const std::vector<int>& plan, const ClusterSlots& slots) {
  for (int e = 0, s = 16; e < 5; ++e, s /= 2) {
    int used = 0;
    for (int b : plan) used += b >= s ? b / s : 0;
    if (used > slots.of[e]) return false;
  }
  return true;
}

std::vector<int> balanced_plan(const std::vector<double>& work, const ClusterSlots& slots) {
  const std::size_t n = work.size();
  for (double w : work)
    if (!(w > 0.0 && w < 1e300)) throw Error("CUDA rollouts: an agent's sphere work must be finite and positive (its reach?)");
  std::vector<int> plan(n, 1), p(n);
  if (static_cast<int>(n) > slots.of[4]) return plan;
  const int cap = slots.of[0] > 0 ? 16 : 8;
  const double rel = 1.0 + 1e-12;  // τ equal to a work / blocks, up to rounding
  // The blocks each agent needs for τ, or false where that plan does not run in one wave.
  auto fits = [&](double tau, std::vector<int>& out) {
    for (std::size_t i = 0; i < n; ++i) {
      int b = 1;
      while (b < cap && work[i] / b > tau * rel) b *= 2;
      if (work[i] / b > tau * rel) return false;
      out[i] = b;
    }
    return one_wave(out, slots);
  };
  std::vector<double> taus;
  for (std::size_t i = 0; i < n; ++i)
    for (int b = 1; b <= cap; b *= 2) taus.push_back(work[i] / b);
  std::sort(taus.begin(), taus.end());
  for (double tau : taus)
    if (fits(tau, p)) {
      plan = p;
      break;
    }
  double slowest = 0.0;
  for (std::size_t i = 0; i < n; ++i) slowest = std::max(slowest, work[i] / plan[i]);
  std::vector<char> frozen(n, 0);
  for (;;) {
    double top = 0.0;
    for (std::size_t i = 0; i < n; ++i)
      if (plan[i] < cap && !frozen[i]) top = std::max(top, work[i] / plan[i]);
    if (top <= 0.0 || top < 0.25 * slowest) break;
    p = plan;
    for (std::size_t i = 0; i < n; ++i)
      if (plan[i] < cap && !frozen[i] && work[i] / plan[i] >= 0.9 * top) p[i] *= 2;
    if (one_wave(p, slots)) {
      plan = p;
    } else {
      for (std::size_t i = 0; i < n; ++i)
        if (p[i] != plan[i]) frozen[i] = 1;
    }
  }
  return plan;
}

namespace {
/// Agents by loop, shortest first (ties by index).
std::vector<std::size_t> by_loop(const RolloutTiming& t) {
  std::vector<std::size_t> o(t.agent.size());
  std::iota(o.begin(), o.end(), std::size_t{0});
  // The order of a stable sort, by a total order (libstdc++ 12's stable_sort frees its buffer in a
  // way AddressSanitizer reports as a new/free mismatch).
  std::sort(o.begin(), o.end(),
            [&](std::size_t a, std::size_t b) { return t.agent[a] < t.agent[b] || (t.agent[a] == t.agent[b] && a < b); });
  return o;
}
bool same(const RolloutConfig& a, const RolloutConfig& b) { return a.blocks == b.blocks && a.skin == b.skin && a.lead == b.lead; }
}  // namespace

std::vector<RolloutConfig> tune_moves(const RolloutConfig& c, const RolloutTiming& t, std::size_t i, const ClusterSlots& slots,
                                      const TuneOptions& options) {
  std::vector<RolloutConfig> out;
  const int cap = slots.of[0] > 0 ? 16 : 8;
  if (options.blocks && c.blocks[i] < cap) {
    RolloutConfig up = c;
    up.blocks[i] *= 2;
    if (one_wave(up.blocks, slots)) {
      out.push_back(up);
    } else {
      // Donors: the other agents with blocks to give, shortest loop first. Each donor in turn
      // starts a candidate; the next ones in that order are halved until the plan fits.
      std::vector<std::size_t> donors;
      for (std::size_t j : by_loop(t))
        if (j != i && c.blocks[j] > 1) donors.push_back(j);
      for (std::size_t d = 0; d < donors.size() && out.size() < 2; ++d) {
        RolloutConfig q = up;
        q.blocks[donors[d]] /= 2;
        for (std::size_t e = 0, extra = 0; !one_wave(q.blocks, slots) && e < donors.size() && extra < 2; ++e) {
          if (e == d || q.blocks[donors[e]] <= 1) continue;
          q.blocks[donors[e]] /= 2;
          ++extra;
        }
        if (!one_wave(q.blocks, slots)) continue;
        bool dup = false;
        for (const RolloutConfig& o : out) dup = dup || same(o, q);
        if (!dup) out.push_back(q);
      }
    }
  }
  if (options.skin && !options.skins.empty()) {
    const std::vector<float>& s = options.skins;
    const auto at = std::find(s.begin(), s.end(), c.skin[i]);
    const std::ptrdiff_t k = at == s.end() ? -1 : at - s.begin();
    auto with = [&](float v) {
      RolloutConfig q = c;
      q.skin[i] = v;
      out.push_back(q);
    };
    if (k < 0) {  // a skin not in the list (the variable's): the nearest listed ones around it
      const auto above = std::upper_bound(s.begin(), s.end(), c.skin[i]);
      if (above != s.end()) with(*above);
      if (above != s.begin()) with(*(above - 1));
    } else {
      if (k + 1 < static_cast<std::ptrdiff_t>(s.size())) with(s[static_cast<std::size_t>(k + 1)]);
      if (k > 0) with(s[static_cast<std::size_t>(k - 1)]);
    }
  }
  if (options.lead) {
    RolloutConfig q = c;
    if (q.lead.empty()) q.lead.assign(c.blocks.size(), 0.0f);
    q.lead[i] = q.lead[i] != 0.0f ? 0.0f : options.lead_ahead;
    out.push_back(q);
  }
  return out;
}

TuneResult tune_rollouts(const RolloutConfig& start, const ClusterSlots& slots, const TuneOptions& options,
                         const std::function<RolloutTiming(const RolloutConfig&)>& measure) {
  const std::size_t n = start.blocks.size();
  if (n == 0 || start.skin.size() != n) throw Error("rollout tuner: the start needs a block count and a skin for every agent");
  if (!start.lead.empty() && start.lead.size() != n)
    throw Error("rollout tuner: the start needs no lead or a lead for every agent");
  if (options.lead && !(options.lead_ahead > 0.0f && options.lead_ahead <= 1.0f))
    throw Error(
        "rollout tuner: the lead tried must be in (0, 1] skins (beyond one, a fresh list misses the reach behind the agent)");
  RolloutConfig first = start;
  if (first.lead.empty()) first.lead.assign(n, 0.0f);
  TuneResult r;
  r.config = first;
  r.start = r.best = measure(first);
  r.trials = 1;
  if (r.best.agent.size() != n) throw Error("rollout tuner: a measurement must time every agent");
  // What was measured is not measured again (a kept move's reverse comes up next round; a noisy
  // second timing could take back what the first rejected).
  std::vector<RolloutConfig> seen{first};
  auto was_seen = [&](const RolloutConfig& c) {
    for (const RolloutConfig& o : seen)
      if (same(o, c)) return true;
    return false;
  };
  for (bool moved = true; moved && r.trials < options.max_trials;) {
    moved = false;
    const std::vector<std::size_t> order = by_loop(r.best);
    for (std::size_t k = 0; k < n && static_cast<int>(k) < options.agents_a_round && !moved; ++k) {
      const std::size_t i = order[n - 1 - k];
      for (const RolloutConfig& c : tune_moves(r.config, r.best, i, slots, options)) {
        if (r.trials >= options.max_trials) break;
        if (was_seen(c)) continue;
        seen.push_back(c);
        const RolloutTiming t = measure(c);
        ++r.trials;
        if (t.agent.size() != n) throw Error("rollout tuner: a measurement must time every agent");
        if (t.time < r.best.time * (1.0 - options.min_gain)) {
          r.config = c;
          r.best = t;
          ++r.accepted;
          moved = true;
          break;
        }
      }
    }
  }
  return r;
}

std::string describe(const RolloutConfig& c) {
  std::string s;
  for (std::size_t i = 0; i < c.blocks.size(); ++i) s += (i ? "," : "") + std::to_string(c.blocks[i]);
  s += " skins ";
  auto floats = [&s](const std::vector<float>& v) {
    for (std::size_t i = 0; i < v.size(); ++i) {
      char b[32];
      std::snprintf(b, sizeof b, "%s%g", i ? "," : "", static_cast<double>(v[i]));
      s += b;
    }
  };
  floats(c.skin);
  if (std::any_of(c.lead.begin(), c.lead.end(), [](float l) { return l != 0.0f; })) {
    s += " leads ";
    floats(c.lead);
  }
  return s;
}

}  // namespace gmapp::exec::detail
