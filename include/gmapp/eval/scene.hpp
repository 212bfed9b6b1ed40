// gmapp/eval/scene.hpp — evaluation scenes: true geometry (boxes, balls, cylinders, each with a
// constant linear and angular velocity), raw spheres, start and goal, and their sampling to the
// sphere world the planner sees. File format: docs/scenes.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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
  std::string robot = "pointmass";  ///< the robot the scene is meant for ("pointmass" or "panda")
  /// The Panda's base frame in the world and its start configuration (used when a trial runs with
  /// the Panda: it starts at robot_base · FK(q_start), and `start` is the point mass's start).
  /// Built-in Panda scenes set start to that same pose, so both robots start alike.
  Motorf robot_base;
  robot::JointVector q_start = robot::kPandaReady;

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

/// The sphere world of the scene at time t (moving obstacles posed at t).
world::SphereWorld sample_scene(const Scene& s, float t);
/// Signed distance (m) from p to the true geometry at time t (negative inside an obstacle;
/// +inf when the scene has none). Raw spheres count as solid balls.
float distance_to_scene(const Scene& s, float t, const Vec3<float>& p);

/// JSON (docs/scenes.md). Errors name the source and the field.
Scene parse_scene_json(const std::string& text, const std::string& source = "<string>");
Scene load_scene(const std::string& name_or_path);  ///< a built-in name, else a JSON file
std::string to_scene_json(const Scene& s);

}  // namespace gmapp::eval
