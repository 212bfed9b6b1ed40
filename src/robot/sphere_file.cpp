// cuRobo's collision-sphere file through yaml-cpp.
#include <cmath>
#include <filesystem>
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

}  // namespace

std::vector<NamedSphere> read_sphere_file(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw Error("cannot open the sphere file '" + path + "'");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw Error("the sphere file '" + path + "' is not YAML: " + e.what());
  }
  const YAML::Node all = root.IsMap() ? root["collision_spheres"] : YAML::Node();
  if (!all || !all.IsMap())
    throw Error("the sphere file '" + path + "' has no map 'collision_spheres: {LINK: [{center: [x, y, z], radius: r}]}'");
  std::vector<NamedSphere> out;
  for (const auto& entry : all) {
    const std::string link = entry.first.as<std::string>();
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
  return out;
}

}  // namespace gmapp::robot
