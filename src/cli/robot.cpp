// gmapp robot: a robot from its URDF as gmapp sees it: the chain, its joints, the link frames and
// the collision spheres at a configuration (docs/robot.md, "Robots from URDF").
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"

namespace gmapp::cli {

void add_robot_options(CLI::App& app, RobotArgs& a) {
  app.add_option("--urdf", a.urdf, "the robot's URDF file")->required();
  app.add_option("--tip", a.tip, "the chain's last link")->required();
  app.add_option("--base", a.base, "the chain's first link (default: the URDF's root link)");
  app.add_option("--package-path", a.package_paths,
                 "a folder that package://NAME/... resolves in (DIR/NAME/...), repeatable; then ROS_PACKAGE_PATH's");
  app.add_option("--spheres", a.spheres,
                 "collision spheres in cuRobo's YAML layout (default: cover the URDF's collision geometry)");
  app.add_option("--joints", a.joints, "joint positions q1,...,qn base to tip (rad or m; default zeros clamped into the limits)");
  app.add_option("--max-bulge", a.max_bulge, "the most a covering sphere may reach beyond its shape, m (default 0.02)");
  app.add_flag("--json", a.json, "print one JSON object");
}

std::vector<std::string> with_ros_package_path(std::vector<std::string> paths) {
  if (const char* env = std::getenv("ROS_PACKAGE_PATH")) {
    const std::string s = env;
    for (std::size_t start = 0; start <= s.size();) {
      const std::size_t end = std::min(s.find(':', start), s.size());
      if (end > start) paths.push_back(s.substr(start, end - start));
      start = end + 1;
    }
  }
  return paths;
}

namespace {

nlohmann::json limit(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::vector<double> joint_values(const RobotArgs& a, const robot::UrdfRobot& r) {
  std::vector<double> q;
  if (a.joints.empty()) {
    for (const robot::UrdfJoint& j : r.joints) q.push_back(std::clamp(0.0, j.lower, j.upper));
    return q;
  }
  q = parse_numbers("--joints", a.joints, {r.joints.size()});
  for (std::size_t i = 0; i < q.size(); ++i) {
    const robot::UrdfJoint& j = r.joints[i];
    if (q[i] < j.lower - 1e-12 || q[i] > j.upper + 1e-12) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "--joints: joint %zu ('%s') = %g is outside its limits [%g, %g]", i + 1, j.name.c_str(),
                    q[i], j.lower, j.upper);
      throw Error(buf);
    }
  }
  return q;
}

void print_summary(const robot::UrdfRobot& r, const std::vector<double>& q, double max_bulge) {
  std::printf("robot '%s' (%s): %s -> %s, %zu links, %zu movable joints\n", r.name.c_str(), r.file.c_str(), r.base.c_str(),
              r.tip.c_str(), r.links.size(), r.joints.size());
  std::printf("\n  %-28s %-11s %10s %10s %10s %10s\n", "joint", "type", "lower", "upper", "velocity", "q");
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    const robot::UrdfJoint& j = r.joints[i];
    std::printf("  %-28s %-11s %10.4f %10.4f %10.4f %10.4f\n", j.name.c_str(), robot::to_string(j.type), j.lower, j.upper,
                j.velocity, q[i]);
  }
  const Motord tip = r.frames(q).back().canonical();
  std::printf("\n  %s at q: position (%.6f, %.6f, %.6f), orientation (qw, qx, qy, qz) (%.6f, %.6f, %.6f, %.6f)\n", r.tip.c_str(),
              tip.translation.x, tip.translation.y, tip.translation.z, tip.rotor.w, tip.rotor.x, tip.rotor.y, tip.rotor.z);
  std::printf("\nspheres: %zu from %s", r.spheres.size(), robot::to_string(r.sphere_source));
  if (r.sphere_source == robot::SphereSource::primitives || r.sphere_source == robot::SphereSource::meshes ||
      r.sphere_source == robot::SphereSource::mixed)
    std::printf(", every point of the shapes inside; no sphere reaches more than %.4f m beyond its shape (max %.4f)",
                r.cover_bulge, max_bulge);
  std::printf("\n");
  std::vector<int> count(r.links.size(), 0);
  for (const robot::UrdfSphere& s : r.spheres) ++count[static_cast<std::size_t>(s.link)];
  for (std::size_t i = 0; i < r.links.size(); ++i) std::printf("  %-28s %6d\n", r.links[i].c_str(), count[i]);
  if (!r.notes.empty()) {
    std::printf("\nnotes:\n");
    for (const std::string& n : r.notes) std::printf("  - %s\n", n.c_str());
  }
}

robot::UrdfRobot load(const RobotArgs& a) {
  robot::UrdfOptions o;
  o.tip = a.tip;
  o.base = a.base;
  o.package_paths = a.package_paths;
  o.sphere_file = a.spheres;
  if (!(a.max_bulge > 0) || !std::isfinite(a.max_bulge)) throw Error("--max-bulge must be a positive number of metres");
  o.max_bulge = a.max_bulge;
  return robot::load_urdf(a.urdf, o);
}

}  // namespace

nlohmann::json robot_result(const RobotArgs& a) {
  const robot::UrdfRobot r = load(a);
  const std::vector<double> q = joint_values(a, r);
  nlohmann::json j;
  j["name"] = r.name;
  j["base"] = r.base;
  j["tip"] = r.tip;
  j["joints"] = nlohmann::json::array();
  for (const robot::UrdfJoint& u : r.joints)
    j["joints"].push_back({{"name", u.name},
                           {"type", robot::to_string(u.type)},
                           {"lower", limit(u.lower)},
                           {"upper", limit(u.upper)},
                           {"velocity", u.velocity}});
  const std::vector<Motord> f = r.frames(q);
  j["frames"] = nlohmann::json::object();
  for (std::size_t i = 0; i < r.links.size(); ++i) {
    const Motord m = f[i].canonical();
    j["frames"][r.links[i]] = {{"position", {m.translation.x, m.translation.y, m.translation.z}},
                               {"orientation", {m.rotor.w, m.rotor.x, m.rotor.y, m.rotor.z}}};
  }
  j["spheres"] = nlohmann::json::array();
  for (const robot::UrdfSphere& s : r.posed_spheres(q))
    j["spheres"].push_back({{"link", r.links[static_cast<std::size_t>(s.link)]},
                            {"centre", {s.centre.x, s.centre.y, s.centre.z}},
                            {"radius", s.radius}});
  return j;
}

int run_robot(int argc, char** argv) {
  CLI::App app("A robot from its URDF: chain, joints, link frames and collision spheres", "gmapp robot");
  RobotArgs a;
  add_robot_options(app, a);
  bool done = false;
  const int rc = parse_or_exit(app, argc, argv, done);
  if (done) return rc;
  a.package_paths = with_ros_package_path(a.package_paths);
  try {
    if (a.json) {
      std::cout << robot_result(a).dump() << "\n";
    } else {
      const robot::UrdfRobot r = load(a);
      print_summary(r, joint_values(a, r), a.max_bulge);
    }
  } catch (const Error& e) {
    std::cerr << "gmapp robot: " << e.what() << "\n";
    return kExitUsage;
  }
  return 0;
}

}  // namespace gmapp::cli
