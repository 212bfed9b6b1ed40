// gmapp/eval/scene.hpp — evaluation scenes: true geometry (boxes, balls, cylinders, each with a
// constant linear and angular velocity), raw spheres, start and goal, and their sampling to the
// sphere world the planner sees. File format: docs/scenes.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gmapp/robot/chain_arm.hpp"
#include "gmapp/robot/panda.hpp"
#include "gmapp/world/primitives.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::eval {

/// Constant world-frame velocity of an obstacle; the angular velocity turns it about its centre.
struct Motion {
  Vec3<float> linear;  ///< m/s
  Vec3<float> angular;  ///< rad/s
  bool moving() const { return squared_norm(linear) > 0.0f || squared_norm(angular) > 0.0f; }
};

/// The spheres a scene may sample to unless its Scene::max_spheres says otherwise: 10^7 take about
/// 2 s and 0.5 GB to sample and index (gmapp forces, 2-core VM); the largest built-in scene has
/// 111 848.
constexpr std::size_t kDefaultMaxSpheres = 10'000'000;

/// A URDF arm a scene names ("robot": {"urdf": FILE, "tip": LINK, ...}, docs/scenes.md): what it
/// was read from, and the arm (at the scene's robot_base).
struct SceneArm {
  std::string urdf;  ///< the URDF file (a scene file's relative paths resolved against its folder)
  std::string tip, base_link;  ///< the chain's last and first link (base_link empty: the URDF's root)
  std::string spheres;  ///< a sphere file (cuRobo's layout), or empty: covers of the URDF's geometry
  std::vector<std::string> package_paths;  ///< where package:// URIs resolve
  std::shared_ptr<const robot::ChainArm> arm;
};
/// Reads the arm's URDF (robot::load_urdf) and builds its ChainArm at `base`. Throws gmapp::Error
/// naming the file and the element.
SceneArm load_scene_arm(const std::string& urdf, const std::string& tip, const std::string& base_link, const std::string& spheres,
                        const std::vector<std::string>& package_paths, const Motorf& base);

struct Scene {
  std::string name;
  std::vector<world::Box> boxes;
  std::vector<Motion> box_motion;  ///< one per box
  std::vector<world::Sphere> balls;
  std::vector<Motion> ball_motion;
  std::vector<world::Cylinder> cylinders;
  std::vector<Motion> cylinder_motion;
  world::SphereWorld raw;  ///< spheres given as they are (static), e.g. from perception
  Motorf start = Motorf::from_translation({0.0f, -2.0f, 0.0f});
  Motorf goal = Motorf::from_translation({0.0f, 2.0f, 0.0f});
  float r_o = 0.02f;  ///< sphere radius of the sampled world, m (lattice 2·r_o)
  float agent_radius = 0.02f;  ///< m
  float time_limit = 120.0f;  ///< s
  std::string robot = "pointmass";  ///< the robot the scene is meant for ("pointmass", "panda" or "urdf")
  SceneArm arm;  ///< robot == "urdf": the arm (its start configuration is arm_q_start)
  /// The Panda's base frame in the world and its start configuration (used when a trial runs with
  /// the Panda: it starts at robot_base · FK(q_start), and `start` is the point mass's start).
  /// Built-in Panda scenes set start to that same pose, so both robots start alike.
  Motorf robot_base;
  robot::JointVector q_start = robot::kPandaReady;
  /// A chain arm's start configuration (one value a movable joint, base to tip), used when a
  /// trial runs with a chain arm (planner::RobotModel::chain_arm): it starts at robot_base ·
  /// FK(arm_q_start). Empty: no chain arm start is set.
  std::vector<double> arm_q_start;
  /// sample_scene refuses a scene whose estimate (estimated_spheres) exceeds this, before any
  /// sampling. A setting of the reader, not a key of the file (gmapp plan/control/forces
  /// --max-spheres).
  std::size_t max_spheres = kDefaultMaxSpheres;

  void add(const world::Box& b, Motion m = {});
  void add(const world::Sphere& s, Motion m = {});
  void add(const world::Cylinder& c, Motion m = {});
  bool dynamic() const;
};

/// Names of the built-in scenes: trap, opening, cluttered, passage, opening2, bookshelf,
/// mobile_trap, complex, tabletop.
const std::vector<std::string>& builtin_scene_names();
/// A built-in scene. variation 0 is the scene's own start and goal (the public evaluation's
/// (0,−2,0) → (0,2,0) for the point-mass scenes); variation k > 0 (seeded by k) moves start and
/// goal in x and z uniformly within ±0.5 m in point-mass scenes, and in Panda scenes (bookshelf,
/// tabletop) turns every joint of q_start by up to ±0.15 rad (start = base · FK(q_start)) and
/// moves the goal by up to ±0.05 m in y and z. Throws gmapp::Error naming the valid scenes.
Scene builtin_scene(const std::string& name, std::uint32_t variation = 0);
/// Variation k of any scene (a built-in one or a file), as builtin_scene describes: k = 0 is the
/// scene itself; k > 0 moves start and goal (point mass) or q_start and the goal (Panda), drawn
/// again (from the same seeded stream) until both are more than agent_radius + 5 cm from the
/// obstacles at t = 0. Throws gmapp::Error when 100 draws find none.
Scene varied_scene(const Scene& base, std::uint32_t variation);

/// The spheres sample_scene would give, estimated from the primitives' lattice counts (boxes
/// exactly, balls and cylinders by their volume fraction) plus the raw spheres, without sampling.
double estimated_spheres(const Scene& s);
/// The sphere world of the scene at time t (moving obstacles posed at t). Throws gmapp::Error,
/// naming the scene, the estimate and its largest primitive, when estimated_spheres(s) exceeds
/// s.max_spheres, and when memory runs out.
world::SphereWorld sample_scene(const Scene& s, float t);
/// Signed distance (m) from p to the true geometry at time t (negative inside an obstacle;
/// +inf when the scene has none). Raw spheres count as solid balls.
float distance_to_scene(const Scene& s, float t, const Vec3<float>& p);

/// JSON (docs/scenes.md). Throws gmapp::Error naming the source and the field: invalid JSON (line
/// and column), a number beyond float's range or the file bounds (key and index), an unknown key
/// (with the nearest valid one), a zero or non-unit quaternion, a size or radius <= 0, too little
/// memory. With require_world, a scene that has none of "boxes", "balls", "cylinders", "spheres"
/// is refused: an empty world must be said ("spheres": []). load_scene and the gmapp tool require
/// it; the default keeps text from code (a scene of settings only) readable.
Scene parse_scene_json(const std::string& text, const std::string& source = "<string>", bool require_world = false);
/// A built-in name, else a JSON file, read with require_world.
Scene load_scene(const std::string& name_or_path);
std::string to_scene_json(const Scene& s);

}  // namespace gmapp::eval
