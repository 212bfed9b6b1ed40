#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

#include "gmapp/core/error.hpp"
#include "gmapp/world/world_io.hpp"

namespace gmapp::world {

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
}  // namespace

SphereWorld parse_world_json(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(source + ": not valid JSON at " + position(text, e.byte == 0 ? 0 : e.byte - 1));
  }
  if (!j.is_object()) throw Error(source + ": the top level must be a JSON object with a \"spheres\" array");
  const auto it = j.find("spheres");
  if (it == j.end()) throw Error(source + ": missing \"spheres\" (expected {\"spheres\": [[x, y, z, r], ...]})");
  if (!it->is_array()) throw Error(source + ": \"spheres\" must be an array of [x, y, z, r]");
  SphereWorld w;
  w.reserve(it->size());
  std::size_t i = 0;
  for (const auto& s : *it) {
    const std::string where = source + ": spheres[" + std::to_string(i) + "]";
    if (!s.is_array() || s.size() != 4) throw Error(where + " must be an array of 4 numbers [x, y, z, r]");
    float v[4];
    for (int k = 0; k < 4; ++k) {
      if (!s[k].is_number()) throw Error(where + "[" + std::to_string(k) + "] is not a number");
      const double d = s[k].get<double>();
      if (!std::isfinite(d) || std::fabs(d) > 1e15) throw Error(where + "[" + std::to_string(k) + "] is not a finite number");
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
  ss << f.rdbuf();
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
