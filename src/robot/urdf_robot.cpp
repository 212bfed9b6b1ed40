// What urdf.hpp offers without urdfdom: the loaded robot's frames and spheres at a configuration,
// URI resolution and the names of the enums.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"

namespace gmapp::robot {

const char* to_string(SphereSource s) {
  switch (s) {
    case SphereSource::sphere_file: return "sphere file";
    case SphereSource::primitives: return "primitives";
    case SphereSource::meshes: return "meshes";
    case SphereSource::mixed: return "primitives and meshes";
    case SphereSource::none: break;
  }
  return "none";
}

const char* to_string(JointType t) {
  switch (t) {
    case JointType::revolute: return "revolute";
    case JointType::continuous: return "continuous";
    case JointType::prismatic: return "prismatic";
    case JointType::fixed: break;
  }
  return "fixed";
}

std::vector<Motord> UrdfRobot::frames(const std::vector<double>& q) const {
  if (q.size() != joints.size())
    throw Error("robot '" + name + "': " + std::to_string(joints.size()) + " joint values expected, got " +
                std::to_string(q.size()));
  for (std::size_t j = 0; j < q.size(); ++j)
    if (!std::isfinite(q[j])) throw Error("robot '" + name + "': joint '" + joints[j].name + "' is not finite");
  std::vector<Motord> f(static_cast<std::size_t>(chain.num_links));
  link_frames(chain, q.data(), f.data());
  return f;
}

std::vector<UrdfSphere> UrdfRobot::posed_spheres(const std::vector<double>& q) const {
  const std::vector<Motord> f = frames(q);
  std::vector<UrdfSphere> out = spheres;
  for (UrdfSphere& s : out) s.centre = f[static_cast<std::size_t>(s.link)].act(s.centre);
  return out;
}

int UrdfRobot::link_index(const std::string& link) const {
  for (std::size_t i = 0; i < links.size(); ++i)
    if (links[i] == link) return static_cast<int>(i);
  return -1;
}

std::string resolve_uri(const std::string& uri, const std::string& urdf_dir, const std::vector<std::string>& package_paths) {
  namespace fs = std::filesystem;
  const std::string pkg = "package://", file = "file://";
  if (uri.compare(0, pkg.size(), pkg) == 0) {
    const std::string rest = uri.substr(pkg.size());
    const std::size_t slash = rest.find('/');
    if (slash == std::string::npos || slash == 0 || slash + 1 == rest.size())
      throw Error("'" + uri + "' is not package://NAME/PATH");
    const std::string name = rest.substr(0, slash), path = rest.substr(slash + 1);
    std::string tried;
    for (const std::string& dir : package_paths) {
      if (dir.empty()) continue;
      // DIR holds the package (DIR/NAME/PATH), or is the package itself (ROS_PACKAGE_PATH may name it).
      fs::path d(dir);
      if (!d.has_filename()) d = d.parent_path();  // "DIR/"
      std::vector<fs::path> candidates = {d / name / path};
      if (d.filename() == name) candidates.push_back(d / path);
      for (const fs::path& p : candidates) {
        std::error_code ec;
        if (fs::exists(p, ec)) return p.string();
        tried += (tried.empty() ? "" : ", ") + p.string();
      }
    }
    if (tried.empty())
      throw Error("'" + uri + "': no package path to look for package '" + name +
                  "' in (give --package-path DIR or set ROS_PACKAGE_PATH)");
    throw Error("'" + uri + "': not found in the package paths (tried " + tried + ")");
  }
  std::string path = uri.compare(0, file.size(), file) == 0 ? uri.substr(file.size()) : uri;
  if (path.empty()) throw Error("an empty file name");
  const fs::path p(path);
  return p.is_absolute() ? p.string() : (fs::path(urdf_dir) / p).string();
}

}  // namespace gmapp::robot
