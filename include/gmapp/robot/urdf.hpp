// gmapp/robot/urdf.hpp — a robot's serial chain and collision spheres from its URDF (urdfdom),
// with the spheres from a cuRobo-style YAML file, the URDF's primitive shapes or its collision
// meshes (assimp) (docs/robot.md, "Robots from URDF").
//
// Built with GMAPP_WITH_URDF (CMake option, on by default). Without it the declarations stay and
// load_urdf throws gmapp::Error saying that this gmapp was built without URDF support.
#pragma once

#include <string>
#include <vector>

#include "gmapp/core/vec3.hpp"
#include "gmapp/math/motor.hpp"
#include "gmapp/robot/chain.hpp"

namespace gmapp::robot {

/// Whether this build reads URDF (GMAPP_WITH_URDF).
bool urdf_supported();

struct UrdfOptions {
  std::string tip;  ///< the chain's last link (required)
  std::string base;  ///< its first link; empty: the URDF's root link
  /// Folders that `package://NAME/rest` resolves against: DIR/NAME/rest, in order, for each DIR
  /// (the CLI passes --package-path and then ROS_PACKAGE_PATH's entries; the library reads no
  /// environment variable).
  std::vector<std::string> package_paths;
  /// A sphere file in cuRobo's layout (`collision_spheres: {LINK: [{center: [x, y, z], radius: r},
  /// ...]}`, link frames, metres); empty: the spheres cover the URDF's collision geometry.
  std::string sphere_file;
  /// false: the kinematics only (no spheres; collision meshes are not read).
  bool spheres = true;
  /// The most any covering sphere may reach beyond the shape it covers (m, > 0): smaller gives
  /// tighter covers with more spheres.
  double max_bulge = 0.02;
  /// The most spheres one shape's cover may have (a shape needing more is an error naming it).
  int max_spheres_per_shape = 4096;
};

/// A movable joint on the chain, base to tip.
struct UrdfJoint {
  std::string name;
  JointType type = JointType::revolute;
  double lower = 0, upper = 0;  ///< position limits (±infinity for a continuous joint)
  double velocity = 0;  ///< velocity limit (rad/s or m/s)
  int link = 0;  ///< the chain link it moves
};

/// A collision sphere in the frame of chain link `link` (index into UrdfRobot::links).
struct UrdfSphere {
  int link = 0;
  Vec3<double> centre;
  double radius = 0;
};

/// Where the spheres of a link came from.
enum class SphereSource { none, sphere_file, primitives, meshes, mixed };
const char* to_string(SphereSource s);
const char* to_string(JointType t);

struct UrdfRobot {
  std::string file;  ///< the URDF file as given
  std::string name;  ///< <robot name>
  std::string base, tip;  ///< the chain's first and last link
  std::vector<std::string> links;  ///< every link on the chain, base first (chain.num_links)
  std::vector<UrdfJoint> joints;  ///< the movable joints, base to tip (chain.num_joints)
  Chain<double> chain;  ///< the kinematics (chain.hpp)
  std::vector<UrdfSphere> spheres;
  SphereSource sphere_source = SphereSource::none;
  /// An upper bound (m) on how far any sphere reaches beyond the shape it covers: every point of a
  /// sphere lies within this distance of its shape (0 for a sphere file and for URDF spheres, which
  /// are taken as they are).
  double cover_bulge = 0;
  /// What was left out or changed, one line each, for the caller to print (mimic joints, links
  /// and joints off the chain, geometry folded into a chain link, ...).
  std::vector<std::string> notes;

  /// Every chain link's frame in the base frame at q (q.size() == joints.size()).
  std::vector<Motord> frames(const std::vector<double>& q) const;
  /// The spheres in the base frame at q: centres moved by their link's frame.
  std::vector<UrdfSphere> posed_spheres(const std::vector<double>& q) const;
  /// The chain link named `link`, or −1.
  int link_index(const std::string& link) const;
};

/// Reads `path` (a URDF file) and builds the chain from options.base to options.tip with its
/// spheres. Throws gmapp::Error naming the file and the element: the file missing or not URDF, an
/// unknown base or tip link, a tip not below the base, a floating, planar or mimic joint on the
/// chain, a movable joint without limits (a continuous joint needs only a velocity limit), more
/// than kMaxChainJoints movable joints or kMaxChainLinks links, a mesh or sphere file missing or
/// unreadable, a `package://` URI that no package path resolves.
UrdfRobot load_urdf(const std::string& path, const UrdfOptions& options);

/// `package://NAME/rest` → the first DIR/NAME/rest of `package_paths` that exists, `file://X` →
/// X, a relative path → relative to the URDF's folder `urdf_dir`. Throws gmapp::Error naming the
/// URI and the folders tried.
std::string resolve_uri(const std::string& uri, const std::string& urdf_dir, const std::vector<std::string>& package_paths);

/// cuRobo's sphere file: per link name, its spheres (link frame). Throws gmapp::Error naming the
/// file and the entry (not YAML, no `collision_spheres` map, a centre not 3 numbers, a radius not
/// a positive number).
struct NamedSphere {
  std::string link;
  Vec3<double> centre;
  double radius = 0;
};
std::vector<NamedSphere> read_sphere_file(const std::string& path);

// Covers of primitive shapes, in the shape's own frame (box centred at the origin with its edges
// along the axes, cylinder centred with its axis along z, capsule the same with hemispherical
// ends). Every point of the shape lies inside some sphere of the cover; `bulge` receives the
// bound on how far any sphere reaches beyond the shape (m), which is at most max_bulge.
struct CoverSphere {
  Vec3<double> centre;
  double radius = 0;
};
std::vector<CoverSphere> cover_box(const Vec3<double>& size, double max_bulge, int max_spheres, double& bulge);
std::vector<CoverSphere> cover_cylinder(double radius, double length, double max_bulge, int max_spheres, double& bulge);
std::vector<CoverSphere> cover_capsule(double radius, double length, double max_bulge, int max_spheres, double& bulge);
/// A closed triangle mesh (vertices, 3 indices a triangle) as a solid: every point inside it or on
/// its surface lies inside a sphere; the bound assumes the mesh is closed (inside is decided by the
/// winding number).
std::vector<CoverSphere> cover_mesh(const std::vector<Vec3<double>>& vertices, const std::vector<int>& triangles,
                                    double max_bulge, int max_spheres, double& bulge);

}  // namespace gmapp::robot
