#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <new>
#include <sstream>

#include <nlohmann/json.hpp>

#include "gmapp/core/error.hpp"
#include "gmapp/world/world_io.hpp"

namespace gmapp::world {

namespace detail {

namespace {
// Line and column of a byte offset, for error messages.
std::string position(const std::string& text, std::size_t byte) {
  std::size_t line = 1, col = 1;
  for (std::size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

// The key path of the value being parsed when the parser stopped: parses again, tracking the
// containers and their current key or index. Only on an error, so valid files pay nothing.
std::string failing_path(const std::string& text) {
  struct Frame {
    bool array;
    std::size_t index;
    std::string key;
  };
  std::vector<Frame> stack;
  using json = nlohmann::json;
  const json::parser_callback_t track = [&](int, json::parse_event_t ev, json& parsed) {
    switch (ev) {
      case json::parse_event_t::object_start: stack.push_back({false, 0, ""}); break;
      case json::parse_event_t::array_start: stack.push_back({true, 0, ""}); break;
      case json::parse_event_t::key:
        if (!stack.empty() && parsed.is_string()) stack.back().key = parsed.get<std::string>();
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!stack.empty()) stack.pop_back();
        [[fallthrough]];
      case json::parse_event_t::value:
        if (!stack.empty() && stack.back().array) ++stack.back().index;
        break;
    }
    return true;
  };
  try {
    const json discarded = json::parse(text, track);
    (void)discarded;
  } catch (const json::exception&) {
  }
  std::string path;
  for (const Frame& f : stack) {
    if (f.array)
      path += "[" + std::to_string(f.index) + "]";
    else
      path += (path.empty() ? "" : ".") + f.key;
  }
  if (path.size() > 160)
    path = path.substr(0, 80) + "..." + path.substr(path.size() - 60) + " (depth " + std::to_string(stack.size()) + ")";
  return path.empty() ? "the top level" : path;
}
}  // namespace

std::string json_error(const std::string& text, const std::string& source) {
  using json = nlohmann::json;
  try {
    const json parsed = json::parse(text);
    (void)parsed;
  } catch (const json::parse_error& e) {
    return source + ": not valid JSON at " + position(text, e.byte == 0 ? 0 : e.byte - 1);
  } catch (const json::out_of_range& e) {
    // 406: a number beyond double's range ("number overflow parsing '1e400'").
    std::string what = e.what(), number;
    const auto a = what.find('\''), b = what.rfind('\'');
    if (a != std::string::npos && b > a) number = what.substr(a + 1, b - a - 1);
    if (e.id == 406) return source + ": " + failing_path(text) + ": the number " + number + " is outside float's range";
    return source + ": " + failing_path(text) + ": " + what;
  } catch (const json::exception& e) {
    return source + ": " + failing_path(text) + ": " + e.what();
  } catch (const std::bad_alloc&) {
    return source + ": out of memory parsing " + std::to_string(text.size()) + " bytes of JSON";
  }
  return source + ": not valid JSON";
}

std::pair<std::string, std::size_t> nearest_name(const std::string& key, const std::vector<std::string>& valid) {
  std::pair<std::string, std::size_t> best{"", static_cast<std::size_t>(-1)};
  const std::size_t n = key.size();
  for (const std::string& v : valid) {
    const std::size_t m = v.size();
    // Optimal string alignment: insertions, deletions, substitutions, adjacent transpositions.
    std::vector<std::size_t> d((n + 1) * (m + 1));
    auto at = [&](std::size_t i, std::size_t j) -> std::size_t& { return d[i * (m + 1) + j]; };
    for (std::size_t i = 0; i <= n; ++i) at(i, 0) = i;
    for (std::size_t j = 0; j <= m; ++j) at(0, j) = j;
    for (std::size_t i = 1; i <= n; ++i)
      for (std::size_t j = 1; j <= m; ++j) {
        const std::size_t cost = key[i - 1] == v[j - 1] ? 0 : 1;
        at(i, j) = std::min({at(i - 1, j) + 1, at(i, j - 1) + 1, at(i - 1, j - 1) + cost});
        if (i > 1 && j > 1 && key[i - 1] == v[j - 2] && key[i - 2] == v[j - 1])
          at(i, j) = std::min(at(i, j), at(i - 2, j - 2) + 1);
      }
    if (at(n, m) < best.second) best = {v, at(n, m)};
  }
  return best;
}

std::string unknown_key_message(const std::string& key, const std::vector<std::string>& valid) {
  // A key of a megabyte is not a typo of a valid one: show its start only, compare nothing.
  const std::string shown = key.size() > 64 ? key.substr(0, 64) + "..." : key;
  if (key.size() <= 64) {
    const auto [name, dist] = nearest_name(key, valid);
    if (!name.empty() && dist <= std::max<std::size_t>(2, name.size() / 3))
      return "unknown key \"" + shown + "\" (did you mean \"" + name + "\"?)";
  }
  std::string list;
  for (const std::string& v : valid) list += (list.empty() ? "" : ", ") + v;
  return "unknown key \"" + shown + "\" (valid keys: " + list + ")";
}

}  // namespace detail

namespace {
// The scene's keys (eval::parse_scene_json) a world file may carry and that do not change its
// spheres; its primitive lists are accepted only when empty.
const std::vector<std::string>& world_keys() {
  static const std::vector<std::string> keys{"spheres",    "name",  "robot", "robot_base", "q_start", "r_o",      "agent_radius",
                                             "time_limit", "start", "goal",  "boxes",      "balls",   "cylinders"};
  return keys;
}
}  // namespace

SphereWorld parse_world_json(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception&) {  // every nlohmann::json exception, std::bad_alloc
    throw Error(detail::json_error(text, source));
  }
  if (!j.is_object()) throw Error(source + ": the top level must be a JSON object with a \"spheres\" array");
  for (const auto& kv : j.items()) {
    const auto& keys = world_keys();
    if (std::find(keys.begin(), keys.end(), kv.key()) == keys.end())
      throw Error(source + ": " + detail::unknown_key_message(kv.key(), keys));
    if ((kv.key() == "boxes" || kv.key() == "balls" || kv.key() == "cylinders") && !(kv.value().is_array() && kv.value().empty()))
      throw Error(source + ": \"" + kv.key() +
                  "\" holds scene primitives, which a sphere world does not sample: read the file as a scene "
                  "(eval::load_scene; gmapp forces --world does)");
  }
  const auto it = j.find("spheres");
  if (it == j.end()) throw Error(source + ": missing \"spheres\" (expected {\"spheres\": [[x, y, z, r], ...]})");
  if (!it->is_array()) throw Error(source + ": \"spheres\" must be an array of [x, y, z, r]");
  SphereWorld w;
  try {
    w.reserve(it->size());
  } catch (const std::bad_alloc&) {
    throw Error(source + ": out of memory for " + std::to_string(it->size()) + " spheres");
  }
  std::size_t i = 0;
  for (const auto& s : *it) {
    const std::string where = source + ": spheres[" + std::to_string(i) + "]";
    if (!s.is_array() || s.size() != 4) throw Error(where + " must be an array of 4 numbers [x, y, z, r]");
    float v[4];
    for (int k = 0; k < 4; ++k) {
      const std::string at = where + "[" + std::to_string(k) + "]";
      if (!s[k].is_number()) throw Error(at + " is not a number");
      const double d = s[k].get<double>();
      if (!std::isfinite(d) || std::fabs(d) > kMaxFileCoordinate) {
        std::ostringstream o;
        o << at << " = " << d;
        if (std::fabs(d) > 3.4e38)
          o << " is outside float's range";
        else
          o << " is beyond ±" << kMaxFileCoordinate << " m (docs/scenes.md)";
        throw Error(o.str());
      }
      v[k] = static_cast<float>(d);
    }
    if (!(v[3] > 0.0f)) throw Error(where + ": radius must be > 0, got " + std::to_string(v[3]));
    w.add(v[0], v[1], v[2], v[3]);
    ++i;
  }
  return w;
}

SphereWorld load_world_json(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open the world file");
  std::stringstream ss;
  try {
    ss << f.rdbuf();
  } catch (const std::bad_alloc&) {
    throw Error(path + ": out of memory reading the world file");
  }
  if (f.bad()) throw Error(path + ": read error");
  return parse_world_json(ss.str(), path);
}

std::string to_world_json(const SphereWorld& w) {
  std::ostringstream o;
  o << std::setprecision(9) << "{\"spheres\": [";
  for (std::size_t i = 0; i < w.size(); ++i) {
    o << (i ? ",\n  " : "\n  ") << '[' << w.x()[i] << ", " << w.y()[i] << ", " << w.z()[i] << ", " << w.r()[i] << ']';
  }
  o << (w.size() ? "\n" : "") << "]}\n";
  return o.str();
}

}  // namespace gmapp::world
