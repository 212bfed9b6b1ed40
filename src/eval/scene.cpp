#include "gmapp/eval/scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "fcl_check.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"
#include "gmapp/world/world_io.hpp"

namespace gmapp::eval {

void Scene::add(const world::Box& b, Motion m) {
  boxes.push_back(b);
  box_motion.push_back(m);
}
void Scene::add(const world::Sphere& s, Motion m) {
  balls.push_back(s);
  ball_motion.push_back(m);
}
void Scene::add(const world::Cylinder& c, Motion m) {
  cylinders.push_back(c);
  cylinder_motion.push_back(m);
}
bool Scene::dynamic() const {
  for (const auto* v : {&box_motion, &ball_motion, &cylinder_motion})
    for (const Motion& m : *v)
      if (m.moving()) return true;
  return false;
}

namespace {

using V3 = Vec3<float>;

world::Box box(V3 centre, V3 size, V3 rot = {}) {
  world::Box b;
  b.pose = Motorf(Rotor<float>::from_rotation_vector(rot), centre);
  b.size = size;
  return b;
}

// A wall in the x–z plane at y, of width w (x) and height h (z), thickness t, centred at (cx, cz),
// with a rectangular hole of hw × hh centred at (hx, hz) (hw = 0: no hole).
void wall_with_hole(Scene& s, float y, float cx, float cz, float w, float h, float t, float hx, float hz, float hw, float hh) {
  const float x0 = cx - w / 2, x1 = cx + w / 2, z0 = cz - h / 2, z1 = cz + h / 2;
  if (hw <= 0.0f) {
    s.add(box({cx, y, cz}, {w, t, h}));
    return;
  }
  const float hx0 = hx - hw / 2, hx1 = hx + hw / 2, hz0 = hz - hh / 2, hz1 = hz + hh / 2;
  auto add = [&](float ax0, float ax1, float az0, float az1) {
    if (ax1 - ax0 > 1e-4f && az1 - az0 > 1e-4f) s.add(box({(ax0 + ax1) / 2, y, (az0 + az1) / 2}, {ax1 - ax0, t, az1 - az0}));
  };
  add(x0, hx0, z0, z1);  // left of the hole, full height
  add(hx1, x1, z0, z1);  // right
  add(hx0, hx1, hz1, z1);  // above
  add(hx0, hx1, z0, hz0);  // below
}

// Cube cup of edge e centred at c, open towards −y; walls of thickness t.
void cup(Scene& s, V3 c, float e, float t, Motion m) {
  const float h = e / 2;
  s.add(box({c.x, c.y + h, c.z}, {e, t, e}), m);  // back (+y)
  s.add(box({c.x - h, c.y, c.z}, {t, e, e}), m);  // −x
  s.add(box({c.x + h, c.y, c.z}, {t, e, e}), m);  // +x
  s.add(box({c.x, c.y, c.z - h}, {e, e, t}), m);  // −z
  s.add(box({c.x, c.y, c.z + h}, {e, e, t}), m);  // +z
}

Scene trap() {
  Scene s;
  s.name = "trap";
  cup(s, {0, 0, 0}, 1.0f, 0.08f, {});
  return s;
}

// Three w × 2 m walls at y = −1, 0, 1, each with a hole of hw × hh at x = −offset, +offset, −offset.
Scene three_walls(const char* name, float w, float offset, float hw, float hh) {
  Scene s;
  s.name = name;
  const float hx[3] = {-offset, offset, -offset};
  for (int i = 0; i < 3; ++i) wall_with_hole(s, -1.0f + i, 0, 0, w, 2.0f, 0.08f, hx[i], 0.0f, hw, hh);
  return s;
}
Scene opening() { return three_walls("opening", 2.0f, 0.5f, 0.5f, 0.5f); }
Scene passage() { return three_walls("passage", 4.0f, 1.0f, 0.5f, 2.0f); }

Scene opening2() {
  Scene s;
  s.name = "opening2";
  wall_with_hole(s, -0.5f, 0, 0, 2.0f, 2.0f, 0.08f, 0.5f, 0.5f, 0.4f, 0.4f);
  wall_with_hole(s, 0.5f, 0, 0, 2.0f, 2.0f, 0.08f, -0.5f, -0.5f, 0.4f, 0.4f);
  return s;
}

Scene cluttered() {
  Scene s;
  s.name = "cluttered";
  std::mt19937 rng(20261212);
  std::uniform_real_distribution<float> ux(-0.8f, 0.8f), uy(-1.2f, 1.2f), size(0.1f, 0.35f), ang(-1.5f, 1.5f);
  int placed = 0;
  while (placed < 36) {
    const V3 c(ux(rng), uy(rng), ux(rng));
    // keep the start and goal regions free
    if (std::fabs(c.y) > 1.0f && std::hypot(c.x, c.z) < 0.5f) continue;
    if (placed % 3 == 2) {
      world::Cylinder cy;
      cy.pose = Motorf(Rotor<float>::from_rotation_vector({ang(rng), ang(rng), 0}), c);
      cy.radius = 0.5f * size(rng);
      cy.height = 2.0f * size(rng);
      s.add(cy);
    } else {
      s.add(box(c, {size(rng), size(rng), size(rng)}, {ang(rng), ang(rng), ang(rng)}));
    }
    ++placed;
  }
  return s;
}

Scene bookshelf() {
  Scene s;
  s.name = "bookshelf";
  s.robot = "panda";
  // A shelf in front of the robot (base at the origin): 1.0 m wide, 0.4 m deep, 1.2 m high,
  // boards 4 layers thick, rows of books; the goal is inside the middle compartment.
  const float t = 0.08f, x0 = 0.55f, w = 1.0f, d = 0.4f, h = 1.2f;
  const float cx = x0 + d / 2;
  s.add(box({cx, -w / 2, h / 2}, {d, t, h}));  // sides
  s.add(box({cx, w / 2, h / 2}, {d, t, h}));
  s.add(box({x0 + d, 0, h / 2}, {t, w, h}));  // back
  for (int k = 0; k < 4; ++k) s.add(box({cx, 0, 0.04f + k * 0.38f}, {d, w, t}));  // boards
  for (int k = 0; k < 3; ++k) {  // books on the lower and upper boards
    if (k == 1) continue;
    s.add(box({cx + 0.05f, -0.25f, 0.08f + k * 0.38f + 0.14f}, {0.28f, 0.36f, 0.28f}));
    s.add(box({cx + 0.05f, 0.25f, 0.08f + k * 0.38f + 0.14f}, {0.28f, 0.36f, 0.28f}));
  }
  s.add(box({cx + 0.05f, 0.3f, 0.46f + 0.14f}, {0.28f, 0.2f, 0.28f}));  // a block beside the goal
  // The Panda (base at the origin) starts in its ready pose, the TCP at (0.307, 0, 0.487) pointing
  // down; the goal is 0.2 m deep in the middle compartment with the tool pointing into the shelf:
  // tool z = +x, tool x = −y, the fingers opening vertically (the ready orientation turned by −π/2
  // about world y, then by π/2 about the tool axis: of the four tool yaws this one leaves joint 6
  // farthest from its limit, q6 ≈ 2.96 against 3.75, docs/robot.md).
  s.robot_base = Motorf();
  s.q_start = robot::kPandaReady;
  s.start = s.robot_base * robot::panda_fk(s.q_start);
  const Rotor<float> down = Rotor<float>::from_rotation_vector({3.14159265f, 0, 0});
  const Rotor<float> yaw = Rotor<float>::from_rotation_vector({0, 0, 1.5707963f});
  s.goal = Motorf(Rotor<float>::from_rotation_vector({0, -1.5707963f, 0}) * down * yaw, {0.75f, -0.1f, 0.6f});
  s.time_limit = 60.0f;
  s.r_o = 0.01f;  // a finer lattice for the manipulator scene
  return s;
}

Scene tabletop() {
  Scene s;
  s.name = "tabletop";
  s.robot = "panda";
  // A table in front of the Panda (top at the base's height, z = 0) with a 0.4 m high wall standing
  // across the straight line from the ready pose to the goal, which is 0.15 m above the table
  // behind the wall, the tool pointing down.
  s.add(box({0.55f, 0.0f, -0.02f}, {0.7f, 1.0f, 0.04f}));  // table top, x 0.2..0.9
  s.add(box({0.45f, -0.15f, 0.2f}, {0.4f, 0.04f, 0.4f}));  // the wall, x 0.25..0.65
  s.robot_base = Motorf();
  s.q_start = robot::kPandaReady;
  s.start = s.robot_base * robot::panda_fk(s.q_start);
  s.goal = Motorf(Rotor<float>::from_rotation_vector({3.14159265f, 0, 0}), {0.45f, -0.35f, 0.15f});
  s.time_limit = 60.0f;
  s.r_o = 0.01f;
  return s;
}

Scene mobile_trap() {
  Scene s = Scene();
  s.name = "mobile_trap";
  cup(s, {0, 0.3f, 0}, 1.0f, 0.08f, Motion{{0.05f, -0.05f, 0.0f}, {}});
  return s;
}

Scene complex_scene() {
  Scene s;
  s.name = "complex";
  // Four 3 m × 2 m walls, 4 layers thick, with narrow offset slots; a floor, a ceiling and side
  // walls; two bars spinning in the gaps and two boxes drifting across: about 116k spheres.
  const float slot[4] = {-0.9f, 0.6f, -0.3f, 0.9f};
  for (int i = 0; i < 4; ++i) wall_with_hole(s, -1.2f + 0.8f * i, 0, 0, 3.0f, 2.0f, 0.16f, slot[i], 0.0f, 0.35f, 0.6f);
  s.add(box({0, 0, -1.1f}, {3.0f, 3.2f, 0.12f}));
  s.add(box({0, 0, 1.1f}, {3.0f, 3.2f, 0.12f}));
  s.add(box({-1.56f, 0, 0}, {0.08f, 3.2f, 2.0f}));
  s.add(box({1.56f, 0, 0}, {0.08f, 3.2f, 2.0f}));
  s.add(box({0.0f, -0.8f, 0.5f}, {1.2f, 0.08f, 0.08f}), Motion{{}, {0, 1.5f, 0}});
  s.add(box({0.0f, 0.8f, -0.5f}, {1.2f, 0.08f, 0.08f}), Motion{{}, {0, -1.5f, 0}});
  s.add(box({-1.2f, -0.4f, 0.0f}, {0.3f, 0.3f, 0.3f}), Motion{{0.4f, 0, 0}, {0, 0, 0.5f}});
  s.add(box({1.2f, 0.4f, 0.2f}, {0.3f, 0.3f, 0.3f}), Motion{{-0.4f, 0, 0}, {0.5f, 0, 0}});
  s.start = Motorf::from_translation({0.0f, -1.5f, 0.0f});
  s.goal = Motorf::from_translation({0.0f, 1.5f, 0.0f});
  return s;
}

using detail::posed;

float box_distance(const world::Box& b, const V3& p) {
  const V3 q = b.pose.inverse().act(p);
  const V3 d(std::fabs(q.x) - 0.5f * b.size.x, std::fabs(q.y) - 0.5f * b.size.y, std::fabs(q.z) - 0.5f * b.size.z);
  const V3 o(std::max(d.x, 0.0f), std::max(d.y, 0.0f), std::max(d.z, 0.0f));
  return norm(o) + std::min(std::max(d.x, std::max(d.y, d.z)), 0.0f);
}
float cylinder_distance(const world::Cylinder& c, const V3& p) {
  const V3 q = c.pose.inverse().act(p);
  const float dr = std::hypot(q.x, q.y) - c.radius, dz = std::fabs(q.z) - 0.5f * c.height;
  return std::hypot(std::max(dr, 0.0f), std::max(dz, 0.0f)) + std::min(std::max(dr, dz), 0.0f);
}

}  // namespace

const std::vector<std::string>& builtin_scene_names() {
  static const std::vector<std::string> names{"trap",      "opening",     "cluttered", "passage", "opening2",
                                              "bookshelf", "mobile_trap", "complex",   "tabletop"};
  return names;
}

Scene builtin_scene(const std::string& name, std::uint32_t variation) {
  Scene s;
  if (name == "trap")
    s = trap();
  else if (name == "opening")
    s = opening();
  else if (name == "cluttered")
    s = cluttered();
  else if (name == "passage")
    s = passage();
  else if (name == "opening2")
    s = opening2();
  else if (name == "bookshelf")
    s = bookshelf();
  else if (name == "mobile_trap")
    s = mobile_trap();
  else if (name == "complex")
    s = complex_scene();
  else if (name == "tabletop")
    s = tabletop();
  else {
    std::string valid;
    for (const auto& n : builtin_scene_names()) valid += (valid.empty() ? "" : ", ") + n;
    throw Error("unknown scene '" + name + "' (built-in: " + valid + "; or a .json scene file)");
  }
  return varied_scene(s, variation);
}

Scene varied_scene(const Scene& base, std::uint32_t variation) {
  if (variation == 0) return base;
  // Draws from one seeded stream until start and goal are clear of the obstacles at t = 0 (the
  // agent's radius plus 5 cm, or as clear as the scene's own pose where that is closer), so that
  // a trial never starts or ends inside one.
  std::mt19937 rng(variation * 7919u + 17u);
  const float clear = base.agent_radius + 0.05f;
  const float clear_start = std::min(clear, distance_to_scene(base, 0.0f, base.start.translation));
  const float clear_goal = std::min(clear, distance_to_scene(base, 0.0f, base.goal.translation));
  const auto free = [&](const Vec3<float>& p, float c) { return distance_to_scene(base, 0.0f, p) >= c; };
  constexpr int kTries = 100;
  for (int attempt = 0; attempt < kTries; ++attempt) {
    Scene s = base;
    if (s.robot == "pointmass") {
      std::uniform_real_distribution<float> u(-0.5f, 0.5f);
      s.start.translation.x += u(rng);
      s.start.translation.z += u(rng);
      s.goal.translation.x += u(rng);
      s.goal.translation.z += u(rng);
    } else if (s.robot == "urdf") {
      // URDF arms as the Panda: another start configuration near arm_q_start, within the limits.
      std::uniform_real_distribution<double> dq(-0.15, 0.15);
      std::uniform_real_distribution<float> u(-0.05f, 0.05f);
      const robot::Chain<double>& c = s.arm.arm->chain();
      for (int i = 0; i < c.num_joints; ++i) {
        double& q = s.arm_q_start[static_cast<std::size_t>(i)];
        q += dq(rng);
        if (std::isfinite(c.lower[i])) q = std::max(q, c.lower[i] + std::min(0.01, 0.5 * (c.upper[i] - c.lower[i])));
        if (std::isfinite(c.upper[i])) q = std::min(q, c.upper[i] - std::min(0.01, 0.5 * (c.upper[i] - c.lower[i])));
      }
      s.start = s.arm.arm->pose(s.arm_q_start);
      s.goal.translation.y += u(rng);
      s.goal.translation.z += u(rng);
    } else {
      // Panda scenes: another start configuration near q_start, the goal moved a little within
      // its free space.
      std::uniform_real_distribution<double> dq(-0.15, 0.15);
      std::uniform_real_distribution<float> u(-0.05f, 0.05f);
      for (int i = 0; i < robot::kPandaJoints; ++i)
        s.q_start[i] = std::clamp(s.q_start[i] + dq(rng), robot::PandaModel::q_min[i] + 0.01, robot::PandaModel::q_max[i] - 0.01);
      s.start = s.robot_base * robot::panda_fk(s.q_start);
      s.goal.translation.y += u(rng);
      s.goal.translation.z += u(rng);
    }
    if (free(s.start.translation, clear_start) && free(s.goal.translation, clear_goal)) return s;
  }
  throw Error("scene '" + base.name + "': variation " + std::to_string(variation) +
              " found no start and goal clear of the obstacles in " + std::to_string(kTries) + " draws");
}

namespace {
// Lattice points along one axis, as world::sample counts them: max(1, round(extent / spacing)).
double cells(double extent, double spacing) { return std::max(1.0, std::floor(extent / spacing + 0.5)); }

// The estimate of every primitive, and which one is the largest.
struct Estimate {
  double total = 0, largest = 0;
  std::string largest_name;
  void add(double n, const char* list, std::size_t i) {
    total += n;
    if (n > largest) {
      largest = n;
      largest_name = std::string(list) + "[" + std::to_string(i) + "]";
    }
  }
};
Estimate estimate(const Scene& s) {
  constexpr double kPi = 3.14159265358979323846;
  Estimate e;
  const double sp = 2.0 * static_cast<double>(s.r_o);
  for (std::size_t i = 0; i < s.boxes.size(); ++i) {
    const auto& z = s.boxes[i].size;
    e.add(cells(z.x, sp) * cells(z.y, sp) * cells(z.z, sp), "boxes", i);
  }
  for (std::size_t i = 0; i < s.balls.size(); ++i) {
    const double n = cells(2.0 * s.balls[i].radius, sp);
    e.add(std::max(1.0, n * n * n * kPi / 6.0), "balls", i);
  }
  for (std::size_t i = 0; i < s.cylinders.size(); ++i) {
    const double n = cells(2.0 * s.cylinders[i].radius, sp);
    e.add(std::max(1.0, n * n * kPi / 4.0) * cells(s.cylinders[i].height, sp), "cylinders", i);
  }
  e.total += static_cast<double>(s.raw.size());
  return e;
}
std::string count_text(double n) {
  if (n < 1e15) return std::to_string(static_cast<long long>(std::ceil(n)));
  std::ostringstream o;
  o.precision(3);
  o << n;
  return o.str();
}
}  // namespace

double estimated_spheres(const Scene& s) { return estimate(s).total; }

world::SphereWorld sample_scene(const Scene& s, float t) {
  // Refused before any work: a size or r_o typo would otherwise take minutes and all the memory.
  if (!std::isfinite(s.r_o) || !(s.r_o > 0.0f))
    throw Error("scene '" + s.name + "': r_o must be finite and > 0, got " + std::to_string(s.r_o));
  const Estimate e = estimate(s);
  if (!(e.total <= static_cast<double>(s.max_spheres)))
    throw Error("scene '" + s.name + "' would sample to about " + count_text(e.total) + " spheres (the largest, " +
                (e.largest_name.empty() ? std::string("the raw spheres") : e.largest_name + ", " + count_text(e.largest)) +
                "), more than its limit of " + std::to_string(s.max_spheres) +
                " (Scene::max_spheres, gmapp --max-spheres): check the primitives' sizes and r_o = " + std::to_string(s.r_o) +
                " m");
  try {
    world::SphereWorld w = s.raw;
    w.reserve(static_cast<std::size_t>(e.total) + 1);
    for (std::size_t i = 0; i < s.boxes.size(); ++i) {
      world::Box b = s.boxes[i];
      b.pose = posed(b.pose, s.box_motion[i], t);
      w.append(world::sample(b, s.r_o));
    }
    for (std::size_t i = 0; i < s.balls.size(); ++i) {
      world::Sphere b = s.balls[i];
      b.centre = posed(Motorf::from_translation(b.centre), s.ball_motion[i], t).translation;
      w.append(world::sample(b, s.r_o));
    }
    for (std::size_t i = 0; i < s.cylinders.size(); ++i) {
      world::Cylinder c = s.cylinders[i];
      c.pose = posed(c.pose, s.cylinder_motion[i], t);
      w.append(world::sample(c, s.r_o));
    }
    return w;
  } catch (const std::bad_alloc&) {
    throw Error("scene '" + s.name + "': out of memory sampling about " + count_text(e.total) + " spheres");
  }
}

float distance_to_scene(const Scene& s, float t, const V3& p) {
  float d = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < s.boxes.size(); ++i) {
    world::Box b = s.boxes[i];
    b.pose = posed(b.pose, s.box_motion[i], t);
    d = std::min(d, box_distance(b, p));
  }
  for (std::size_t i = 0; i < s.balls.size(); ++i) {
    const V3 c = posed(Motorf::from_translation(s.balls[i].centre), s.ball_motion[i], t).translation;
    d = std::min(d, norm(p - c) - s.balls[i].radius);
  }
  for (std::size_t i = 0; i < s.cylinders.size(); ++i) {
    world::Cylinder c = s.cylinders[i];
    c.pose = posed(c.pose, s.cylinder_motion[i], t);
    d = std::min(d, cylinder_distance(c, p));
  }
  for (std::size_t i = 0; i < s.raw.size(); ++i) d = std::min(d, norm(p - s.raw.centre(i)) - s.raw.radius(i));
  return d;
}

// ---- JSON -------------------------------------------------------------------------------------

namespace {
using nlohmann::json;
using Keys = std::vector<std::string>;

// Bounds of the file's numbers (docs/scenes.md): coordinates, sizes and radii within 10 km
// (world::kMaxFileCoordinate), velocities within 1 km/s and 1000 rad/s, a time limit of an hour.
constexpr double kMaxCoordinate = world::kMaxFileCoordinate;
constexpr double kMaxSpeed = 1e3;
constexpr double kMaxTimeLimit = 3600.0;

const Keys kSceneKeys{"name",  "robot", "robot_base", "q_start", "r_o",       "agent_radius", "time_limit",
                      "start", "goal",  "boxes",      "balls",   "cylinders", "spheres"};
const Keys kPoseKeys{"position", "orientation"};
const Keys kRobotKeys{"urdf", "tip", "base_link", "base", "q_start", "spheres", "package_paths"};
const Keys kBoxKeys{"centre", "size", "orientation", "velocity", "angular_velocity"};
const Keys kBallKeys{"centre", "radius", "velocity", "angular_velocity"};
const Keys kCylinderKeys{"centre", "radius", "height", "orientation", "velocity", "angular_velocity"};

std::string shown(double d) {
  std::ostringstream o;
  o << d;
  return o.str();
}

struct Reader {
  const std::string& src;
  // Every key of object o is one of `valid` (where: the object's path, "" at the top level).
  void keys(const json& o, const Keys& valid, const std::string& where) const {
    for (const auto& kv : o.items())
      if (std::find(valid.begin(), valid.end(), kv.key()) == valid.end())
        throw Error(src + ": " + (where.empty() ? "" : where + ": ") + world::detail::unknown_key_message(kv.key(), valid));
  }
  // A number within ±limit (unit for the message).
  float num(const json& j, const std::string& where, double limit = kMaxCoordinate, const char* unit = " m") const {
    if (!j.is_number()) throw Error(src + ": " + where + " must be a number");
    const double d = j.get<double>();
    if (!std::isfinite(d) || std::fabs(d) > 3.4e38)
      throw Error(src + ": " + where + " = " + shown(d) + " is outside float's range");
    if (std::fabs(d) > limit)
      throw Error(src + ": " + where + " = " + shown(d) + " is beyond ±" + shown(limit) + unit + " (docs/scenes.md)");
    return static_cast<float>(d);
  }
  V3 vec(const json& o, const char* key, const std::string& where, V3 def, bool required = false, double limit = kMaxCoordinate,
         const char* unit = " m") const {
    const auto it = o.find(key);
    if (it == o.end()) {
      if (required) throw Error(src + ": " + where + " needs \"" + key + "\": [x, y, z]");
      return def;
    }
    if (!it->is_array() || it->size() != 3) throw Error(src + ": " + where + "." + key + " must be [x, y, z]");
    const std::string w = where + "." + key;
    return {num((*it)[0], w + "[0]", limit, unit), num((*it)[1], w + "[1]", limit, unit), num((*it)[2], w + "[2]", limit, unit)};
  }
  Rotor<float> quat(const json& o, const std::string& where) const {
    const auto it = o.find("orientation");
    if (it == o.end()) return Rotor<float>();
    const std::string w = where + ".orientation";
    if (!it->is_array() || it->size() != 4) throw Error(src + ": " + w + " must be [qw, qx, qy, qz]");
    double q[4], n2 = 0.0;
    for (int k = 0; k < 4; ++k) {
      q[k] = num((*it)[k], w + "[" + std::to_string(k) + "]", 2.0, "");
      n2 += q[k] * q[k];
    }
    if (!(n2 > 1e-12)) throw Error(src + ": " + w + " must not be zero");
    // A unit quaternion written with a few digits (0.7071) is normalised; another length is a
    // mistake (an axis, degrees), not a rotation.
    const double n = std::sqrt(n2);
    if (std::fabs(n - 1.0) > 1e-3)
      throw Error(src + ": " + w + " must be a unit quaternion [qw, qx, qy, qz], its norm is " + shown(n));
    return Rotor<float>(static_cast<float>(q[0] / n), static_cast<float>(q[1] / n), static_cast<float>(q[2] / n),
                        static_cast<float>(q[3] / n));
  }
  // A required number in (0, limit].
  float positive(const json& o, const char* key, const std::string& where, double limit = kMaxCoordinate,
                 const char* unit = " m") const {
    const auto it = o.find(key);
    if (it == o.end()) throw Error(src + ": " + where + " needs \"" + key + "\"");
    const float v = num(*it, where + "." + key, 3.4e38, unit);
    if (!(v > 0.0f) || v > limit)
      throw Error(src + ": " + where + "." + key + " must be in (0, " + shown(limit) + "]" + unit + ", got " + shown(v));
    return v;
  }
  Motion motion(const json& o, const std::string& where) const {
    return Motion{vec(o, "velocity", where, {}, false, kMaxSpeed, " m/s"),
                  vec(o, "angular_velocity", where, {}, false, kMaxSpeed, " rad/s")};
  }
  Motorf pose(const json& o, const char* key, Motorf def) const {
    const auto it = o.find(key);
    if (it == o.end()) return def;
    if (!it->is_object())
      throw Error(src + ": " + key + " must be an object {\"position\": [x,y,z], \"orientation\": [qw,qx,qy,qz]}");
    keys(*it, kPoseKeys, key);
    return Motorf(quat(*it, key), vec(*it, "position", key, {}, true));
  }
  // The object at list[i], its keys checked.
  const json& item(const json& list, std::size_t i, const char* name, const Keys& valid, std::string& where) const {
    const json& o = list[i];
    where = std::string(name) + "[" + std::to_string(i) + "]";
    if (!o.is_object()) throw Error(src + ": " + where + " must be an object");
    keys(o, valid, where);
    return o;
  }
};

json vec_json(const V3& v) { return json::array({v.x, v.y, v.z}); }
json quat_json(const Rotor<float>& r) { return json::array({r.w, r.x, r.y, r.z}); }
json motion_json(json o, const Motion& m) {
  if (squared_norm(m.linear) > 0) o["velocity"] = vec_json(m.linear);
  if (squared_norm(m.angular) > 0) o["angular_velocity"] = vec_json(m.angular);
  return o;
}

/// "robot": {"urdf": FILE, "tip": LINK, "base_link"?, "base"?, "q_start"?, "spheres"?,
/// "package_paths"?}: the arm read (relative paths against the scene file's folder), its base (the
/// object's "base", else the scene's robot_base), its start configuration (default: zeros clamped
/// into the limits).
void read_scene_arm(const json& o, const std::string& source, const Reader& rd, Scene& s) {
  rd.keys(o, kRobotKeys, "robot");
  const auto text = [&](const char* key, bool required) {
    const auto it = o.find(key);
    if (it == o.end()) {
      if (required) throw Error(source + ": robot needs \"" + key + "\"");
      return std::string();
    }
    if (!it->is_string() || it->get<std::string>().empty())
      throw Error(source + ": robot." + key + " must be a non-empty string");
    return it->get<std::string>();
  };
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path dir = fs::is_regular_file(source, ec) ? fs::path(source).parent_path() : fs::path();
  const auto resolved = [&](const std::string& p) {
    if (p.empty() || fs::path(p).is_absolute() || p.rfind("package://", 0) == 0 || dir.empty()) return p;
    return (dir / p).string();
  };
  std::vector<std::string> packages;
  if (o.contains("package_paths")) {
    const json& a = o["package_paths"];
    if (!a.is_array()) throw Error(source + ": robot.package_paths must be an array of folders");
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!a[i].is_string()) throw Error(source + ": robot.package_paths[" + std::to_string(i) + "] must be a string");
      packages.push_back(resolved(a[i].get<std::string>()));
    }
  }
  s.robot = "urdf";
  s.robot_base = rd.pose(o, "base", s.robot_base);
  try {
    s.arm = load_scene_arm(resolved(text("urdf", true)), text("tip", true), text("base_link", false),
                           resolved(text("spheres", false)), packages, s.robot_base);
  } catch (const Error& e) {
    throw Error(source + ": robot: " + e.what());
  }
  const robot::Chain<double>& c = s.arm.arm->chain();
  s.arm_q_start.clear();
  if (o.contains("q_start")) {
    const json& q = o["q_start"];
    if (!q.is_array() || static_cast<int>(q.size()) != c.num_joints)
      throw Error(source + ": robot.q_start must be an array of " + std::to_string(c.num_joints) + " joint values (the arm's)");
    for (std::size_t i = 0; i < q.size(); ++i) {
      if (!q[i].is_number() || !std::isfinite(q[i].get<double>()))
        throw Error(source + ": robot.q_start[" + std::to_string(i) + "] must be a finite number");
      s.arm_q_start.push_back(q[i].get<double>());
    }
    s.arm.arm->validate(s.arm_q_start, (source + ": robot.q_start").c_str());
  } else {
    for (int i = 0; i < c.num_joints; ++i) s.arm_q_start.push_back(std::clamp(0.0, c.lower[i], c.upper[i]));
  }
}

Scene read_scene(const json& j, const std::string& source, bool require_world) {
  if (!j.is_object()) throw Error(source + ": a scene must be a JSON object");
  const Reader rd{source};
  rd.keys(j, kSceneKeys, "");
  if (require_world && !j.contains("boxes") && !j.contains("balls") && !j.contains("cylinders") && !j.contains("spheres"))
    throw Error(source +
                ": the scene has no obstacles: give \"boxes\", \"balls\", \"cylinders\" or \"spheres\" (\"spheres\": [] "
                "for an empty world)");
  Scene s;
  s.name = "custom";
  if (j.contains("name")) {
    if (!j["name"].is_string()) throw Error(source + ": name must be a string");
    s.name = j["name"].get<std::string>();
  }
  if (j.contains("r_o")) s.r_o = rd.positive(j, "r_o", "scene");
  if (j.contains("agent_radius")) s.agent_radius = rd.positive(j, "agent_radius", "scene");
  if (j.contains("time_limit")) s.time_limit = rd.positive(j, "time_limit", "scene", kMaxTimeLimit, " s");
  s.robot_base = rd.pose(j, "robot_base", s.robot_base);
  if (j.contains("robot")) {
    if (j["robot"].is_object()) {
      read_scene_arm(j["robot"], source, rd, s);
    } else {
      if (!j["robot"].is_string())
        throw Error(source + ": robot must be \"pointmass\", \"panda\" or {\"urdf\": FILE, \"tip\": LINK, ...}");
      s.robot = j["robot"].get<std::string>();
      if (s.robot != "pointmass" && s.robot != "panda")
        throw Error(source + ": robot must be \"pointmass\", \"panda\" or {\"urdf\": FILE, \"tip\": LINK, ...}");
    }
  }
  if (j.contains("q_start")) {
    if (s.robot == "urdf") throw Error(source + ": a URDF robot's q_start goes inside \"robot\": {..., \"q_start\": [...]}");
    const json& q = j["q_start"];
    if (!q.is_array() || q.size() != robot::kPandaJoints)
      throw Error(source + ": q_start must be an array of 7 joint angles (rad)");
    for (int i = 0; i < robot::kPandaJoints; ++i) {
      // Doubles, not rd.num's float: a limit written as a double must read back within the limit.
      if (!q[i].is_number() || !std::isfinite(q[i].get<double>()))
        throw Error(source + ": q_start[" + std::to_string(i) + "] must be a finite number");
      s.q_start[i] = q[i].get<double>();
    }
    robot::validate_joints(s.q_start, (source + ": q_start").c_str());
  }
  // An arm scene without a start starts where the arm is.
  const Motorf arm_at = s.robot == "panda"  ? s.robot_base * robot::panda_fk(s.q_start)
                        : s.robot == "urdf" ? s.arm.arm->pose(s.arm_q_start)
                                            : s.start;
  s.start = rd.pose(j, "start", arm_at);
  s.goal = rd.pose(j, "goal", s.goal);
  auto list = [&](const char* key) -> const json* {
    const auto it = j.find(key);
    if (it == j.end()) return nullptr;
    if (!it->is_array()) throw Error(source + ": \"" + key + "\" must be an array");
    return &*it;
  };
  std::string w;
  if (const json* a = list("boxes")) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const json& o = rd.item(*a, i, "boxes", kBoxKeys, w);
      world::Box b;
      b.pose = Motorf(rd.quat(o, w), rd.vec(o, "centre", w, {}, true));
      b.size = rd.vec(o, "size", w, {}, true);
      if (!(b.size.x > 0 && b.size.y > 0 && b.size.z > 0))
        throw Error(source + ": " + w + ".size must be > 0, got [" + shown(b.size.x) + ", " + shown(b.size.y) + ", " +
                    shown(b.size.z) + "]");
      s.add(b, rd.motion(o, w));
    }
  }
  if (const json* a = list("balls")) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const json& o = rd.item(*a, i, "balls", kBallKeys, w);
      const V3 c = rd.vec(o, "centre", w, {}, true);
      s.add(world::Sphere{c, rd.positive(o, "radius", w)}, rd.motion(o, w));
    }
  }
  if (const json* a = list("cylinders")) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const json& o = rd.item(*a, i, "cylinders", kCylinderKeys, w);
      world::Cylinder c;
      c.pose = Motorf(rd.quat(o, w), rd.vec(o, "centre", w, {}, true));
      c.radius = rd.positive(o, "radius", w);
      c.height = rd.positive(o, "height", w);
      s.add(c, rd.motion(o, w));
    }
  }
  if (const json* a = list("spheres")) {
    s.raw.reserve(a->size());
    for (std::size_t i = 0; i < a->size(); ++i) {
      const json& o = (*a)[i];
      w = "spheres[" + std::to_string(i) + "]";
      if (!o.is_array() || o.size() != 4) throw Error(source + ": " + w + " must be an array of 4 numbers [x, y, z, r]");
      const float x = rd.num(o[0], w + "[0]"), y = rd.num(o[1], w + "[1]"), z = rd.num(o[2], w + "[2]");
      const float r = rd.num(o[3], w + "[3]");
      if (!(r > 0)) throw Error(source + ": " + w + ": radius must be > 0, got " + shown(r));
      s.raw.add(x, y, z, r);
    }
  }
  return s;
}
}  // namespace

Scene parse_scene_json(const std::string& text, const std::string& source, bool require_world) {
  json j;
  try {
    j = json::parse(text);
  } catch (const std::exception&) {  // every nlohmann::json exception, std::bad_alloc
    throw Error(world::detail::json_error(text, source));
  }
  try {
    return read_scene(j, source, require_world);
  } catch (const std::bad_alloc&) {
    throw Error(source + ": out of memory reading the scene");
  } catch (const json::exception& e) {  // not expected: every access above is checked
    throw Error(source + ": " + e.what());
  }
}

SceneArm load_scene_arm(const std::string& urdf, const std::string& tip, const std::string& base_link, const std::string& spheres,
                        const std::vector<std::string>& package_paths, const Motorf& base) {
  robot::UrdfOptions o;
  o.tip = tip;
  o.base = base_link;
  o.sphere_file = spheres;
  o.package_paths = package_paths;
  SceneArm a{urdf, tip, base_link, spheres, package_paths, nullptr};
  a.arm = std::make_shared<const robot::ChainArm>(robot::load_urdf(urdf, o), base);
  return a;
}

Scene load_scene(const std::string& name_or_path) {
  const auto& names = builtin_scene_names();
  if (std::find(names.begin(), names.end(), name_or_path) != names.end()) return builtin_scene(name_or_path);
  std::ifstream f(name_or_path, std::ios::binary);
  if (!f) {
    std::string valid;
    for (const auto& n : names) valid += (valid.empty() ? "" : ", ") + n;
    throw Error("scene '" + name_or_path + "' is neither a built-in scene (" + valid + ") nor a readable file");
  }
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw Error(name_or_path + ": read error");
  return parse_scene_json(ss.str(), name_or_path, true);
}

std::string to_scene_json(const Scene& s) {
  json j;
  j["name"] = s.name;
  j["robot"] = s.robot;
  j["r_o"] = s.r_o;
  j["agent_radius"] = s.agent_radius;
  j["time_limit"] = s.time_limit;
  j["start"] = {{"position", vec_json(s.start.translation)}, {"orientation", quat_json(s.start.rotor)}};
  j["goal"] = {{"position", vec_json(s.goal.translation)}, {"orientation", quat_json(s.goal.rotor)}};
  if (s.robot == "panda") {
    j["robot_base"] = {{"position", vec_json(s.robot_base.translation)}, {"orientation", quat_json(s.robot_base.rotor)}};
    j["q_start"] = s.q_start;
  }
  if (s.robot == "urdf") {
    json r = {{"urdf", s.arm.urdf},
              {"tip", s.arm.tip},
              {"base", {{"position", vec_json(s.robot_base.translation)}, {"orientation", quat_json(s.robot_base.rotor)}}},
              {"q_start", s.arm_q_start}};
    if (!s.arm.base_link.empty()) r["base_link"] = s.arm.base_link;
    if (!s.arm.spheres.empty()) r["spheres"] = s.arm.spheres;
    if (!s.arm.package_paths.empty()) r["package_paths"] = s.arm.package_paths;
    j["robot"] = r;
  }
  json boxes = json::array(), balls = json::array(), cyl = json::array(), raw = json::array();
  for (std::size_t i = 0; i < s.boxes.size(); ++i)
    boxes.push_back(motion_json({{"centre", vec_json(s.boxes[i].pose.translation)},
                                 {"size", vec_json(s.boxes[i].size)},
                                 {"orientation", quat_json(s.boxes[i].pose.rotor)}},
                                s.box_motion[i]));
  for (std::size_t i = 0; i < s.balls.size(); ++i)
    balls.push_back(motion_json({{"centre", vec_json(s.balls[i].centre)}, {"radius", s.balls[i].radius}}, s.ball_motion[i]));
  for (std::size_t i = 0; i < s.cylinders.size(); ++i)
    cyl.push_back(motion_json({{"centre", vec_json(s.cylinders[i].pose.translation)},
                               {"radius", s.cylinders[i].radius},
                               {"height", s.cylinders[i].height},
                               {"orientation", quat_json(s.cylinders[i].pose.rotor)}},
                              s.cylinder_motion[i]));
  for (std::size_t i = 0; i < s.raw.size(); ++i)
    raw.push_back(json::array({s.raw.x()[i], s.raw.y()[i], s.raw.z()[i], s.raw.r()[i]}));
  j["boxes"] = boxes;
  j["balls"] = balls;
  j["cylinders"] = cyl;
  j["spheres"] = raw;
  return j.dump(1) + "\n";
}

}  // namespace gmapp::eval
