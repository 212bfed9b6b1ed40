// cuRobo's collision-sphere file through yaml-cpp.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"

namespace gmapp::robot {
namespace {

double number(const YAML::Node& n, const std::string& where) {
  if (!n || !n.IsScalar()) throw Error(where + " is not a number");
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    throw Error(where + ": '" + n.Scalar() + "' is not a number");
  }
  if (!std::isfinite(v)) throw Error(where + " is not finite");
  return v;
}

/// An upper bound on the nesting of flow collections ([ and {): yaml-cpp parses them recursively,
/// so a hostile file nested thousands deep would overflow the stack. Every opening bracket counts
/// (comments aside), a closing one only outside quotes: a misread quote can only make the bound
/// larger, never hide a level.
int flow_depth(const std::string& s) {
  int depth = 0, deepest = 0;
  char quote = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '[' || c == '{') deepest = std::max(deepest, ++depth);
    if (quote != 0) {
      if (quote == '"' && c == '\\')
        ++i;  // an escaped character, a quote included
      else if (c == quote)
        quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#' && (i == 0 || std::isspace(static_cast<unsigned char>(s[i - 1])))) {
      while (i < s.size() && s[i] != '\n') ++i;
    } else if (c == ']' || c == '}') {
      depth = std::max(depth - 1, 0);
    }
  }
  return deepest;
}

/// Appends the spheres of every link in `all` (the map under collision_spheres) to `out`.
void read_links(const YAML::Node& all, const std::string& path, std::vector<NamedSphere>& out) {
  for (const auto& entry : all) {
    if (!entry.first.IsScalar()) throw Error(path + ": collision_spheres has a key that is not a link name");
    const std::string link = entry.first.Scalar();
    const std::string at = path + ": collision_spheres." + link;
    if (entry.second.IsNull()) continue;  // a link listed without spheres
    if (!entry.second.IsSequence()) throw Error(at + " is not a list of spheres");
    for (std::size_t i = 0; i < entry.second.size(); ++i) {
      const YAML::Node s = entry.second[i];
      const std::string where = at + "[" + std::to_string(i) + "]";
      if (!s.IsMap()) throw Error(where + " is not {center: [x, y, z], radius: r}");
      const YAML::Node c = s["center"];
      if (!c || !c.IsSequence() || c.size() != 3) throw Error(where + ".center is not [x, y, z]");
      NamedSphere n;
      n.link = link;
      n.centre = Vec3<double>(number(c[0], where + ".center[0]"), number(c[1], where + ".center[1]"),
                              number(c[2], where + ".center[2]"));
      n.radius = number(s["radius"], where + ".radius");
      if (!(n.radius > 0)) throw Error(where + ".radius must be > 0, got " + std::to_string(n.radius));
      out.push_back(n);
    }
  }
}

constexpr std::uintmax_t kMaxSphereFileBytes = 64u << 20;
constexpr int kMaxFlowDepth = 64;

}  // namespace

std::vector<NamedSphere> read_sphere_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error("cannot open the sphere file '" + path + "'");
  if (std::filesystem::file_size(path, ec) > kMaxSphereFileBytes || ec)
    throw Error("the sphere file '" + path + "' is larger than " + std::to_string(kMaxSphereFileBytes >> 20) + " MiB");
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (flow_depth(text) > kMaxFlowDepth)
    throw Error("the sphere file '" + path + "' nests [ ] or { } deeper than " + std::to_string(kMaxFlowDepth));
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error("the sphere file '" + path + "' is not YAML: " + e.what());
  }
  const YAML::Node all = root.IsMap() ? root["collision_spheres"] : YAML::Node();
  if (!all || !all.IsMap())
    throw Error("the sphere file '" + path + "' has no map 'collision_spheres: {LINK: [{center: [x, y, z], radius: r}]}'");
  std::vector<NamedSphere> out;
  try {
    read_links(all, path, out);
  } catch (const YAML::Exception& e) {
    // A yaml-cpp conversion that the checks in read_links do not foresee still names the file.
    throw Error("the sphere file '" + path + "' cannot be read: " + e.what());
  }
  return out;
}

}  // namespace gmapp::robot
