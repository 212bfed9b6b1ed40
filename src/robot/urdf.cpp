// URDF through urdfdom: the serial chain from the base to the tip, and the chain links' collision
// spheres (a sphere file, or covers of the URDF's collision shapes and meshes).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"
#include "mesh_file.hpp"

namespace gmapp::robot {
namespace {

namespace fs = std::filesystem;
using V = Vec3<double>;

/// urdfdom reports why a parse failed through console_bridge: gather it for the error message
/// instead of printing it.
class Capture : public console_bridge::OutputHandler {
 public:
  std::string errors;
  std::vector<std::string> warnings;
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR)
      errors += (errors.empty() ? "" : "; ") + text;
    else if (level == console_bridge::CONSOLE_BRIDGE_LOG_WARN)
      warnings.push_back(text);
  }
};

/// The deepest element nesting of an XML text (comments, CDATA, declarations skipped; quotes in
/// tags respected). urdfdom's TinyXML parses recursively: a hostile file nested thousands deep would
/// overflow the stack, so it is refused before parsing.
int xml_depth(const std::string& s) {
  int depth = 0, deepest = 0;
  const auto skip_to = [&](std::size_t& i, const char* end) {
    i = s.find(end, i);
    if (i != std::string::npos) i += std::char_traits<char>::length(end) - 1;
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '<') continue;
    if (s.compare(i, 4, "<!--") == 0) {
      skip_to(i, "-->");
    } else if (s.compare(i, 9, "<![CDATA[") == 0) {
      skip_to(i, "]]>");
    } else if (i + 1 < s.size() && (s[i + 1] == '?' || s[i + 1] == '!')) {
      skip_to(i, ">");
    } else {
      std::size_t j = i + 1;
      for (char quote = 0; j < s.size(); ++j) {
        if (quote != 0) {
          if (s[j] == quote) quote = 0;
        } else if (s[j] == '"' || s[j] == '\'') {
          quote = s[j];
        } else if (s[j] == '>') {
          break;
        }
      }
      if (j >= s.size()) break;
      if (s[i + 1] == '/')
        depth = std::max(depth - 1, 0);
      else if (s[j - 1] != '/')
        deepest = std::max(deepest, ++depth);
      i = j;
    }
    if (i == std::string::npos) break;
  }
  return deepest;
}

constexpr std::uintmax_t kMaxUrdfBytes = 64u << 20;
constexpr int kMaxUrdfDepth = 100;

urdf::ModelInterfaceSharedPtr parse(const std::string& path, std::vector<std::string>& notes) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error("cannot open the URDF file '" + path + "'");
  const std::uintmax_t bytes = fs::file_size(path, ec);
  if (ec || bytes > kMaxUrdfBytes)
    throw Error("'" + path + "' is larger than " + std::to_string(kMaxUrdfBytes >> 20) + " MiB: not a URDF");
  std::ifstream in(path, std::ios::binary);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) throw Error("cannot read the URDF file '" + path + "'");
  if (xml_depth(xml) > kMaxUrdfDepth)
    throw Error("'" + path + "' nests its elements deeper than " + std::to_string(kMaxUrdfDepth) + ": not a URDF");
  static std::mutex m;  // console_bridge's handler is global
  std::lock_guard<std::mutex> lock(m);
  Capture capture;
  const console_bridge::LogLevel level = console_bridge::getLogLevel();
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_WARN);
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    capture.errors += (capture.errors.empty() ? "" : "; ") + std::string(e.what());
  }
  console_bridge::restorePreviousOutputHandler();
  console_bridge::setLogLevel(level);
  for (const std::string& w : capture.warnings) notes.push_back("urdfdom: " + w);
  if (!model) throw Error("'" + path + "' is not a valid URDF" + (capture.errors.empty() ? "" : ": " + capture.errors));
  return model;
}

Motord to_motor(const urdf::Pose& p) {
  const Rotor<double> r = Rotor<double>(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized();
  return Motord(r, V(p.position.x, p.position.y, p.position.z));
}

bool finite(const urdf::Pose& p) {
  const double v[7] = {p.position.x, p.position.y, p.position.z, p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w};
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

/// Every <origin> the chain or a cover may use is finite (urdfdom 3.0 refuses "nan" and "1e999" itself;
/// this holds whatever the parser lets through).
void check_origins(const urdf::ModelInterface& m, const std::string& path) {
  for (const auto& kv : m.joints_)
    if (kv.second && !finite(kv.second->parent_to_joint_origin_transform))
      throw Error(path + ": joint '" + kv.first + "': the <origin> is not finite");
  for (const auto& kv : m.links_)
    for (std::size_t i = 0; kv.second && i < kv.second->collision_array.size(); ++i)
      if (kv.second->collision_array[i] && !finite(kv.second->collision_array[i]->origin))
        throw Error(path + ": link '" + kv.first + "', <collision> " + std::to_string(i + 1) + ": the <origin> is not finite");
}

/// The joint that moves `link`, checked and turned into chain data; `where` names file and joint.
void add_joint(const urdf::Joint& j, Chain<double>& c, std::vector<UrdfJoint>& joints, const std::string& where) {
  const int i = c.num_links;
  c.origin[i] = to_motor(j.parent_to_joint_origin_transform);
  c.joint[i] = -1;
  switch (j.type) {
    case urdf::Joint::FIXED:
      c.type[i] = JointType::fixed;
      c.axis[i] = V(0, 0, 1);
      return;
    case urdf::Joint::REVOLUTE: c.type[i] = JointType::revolute; break;
    case urdf::Joint::CONTINUOUS: c.type[i] = JointType::continuous; break;
    case urdf::Joint::PRISMATIC: c.type[i] = JointType::prismatic; break;
    default: throw Error(where + ": a floating or planar joint cannot be part of a serial chain");
  }
  if (j.mimic) throw Error(where + ": mimics joint '" + j.mimic->joint_name + "'; a mimic joint on the chain is not supported");
  const V axis(j.axis.x, j.axis.y, j.axis.z);
  const double n = norm(axis);
  if (!(n > 1e-12) || !std::isfinite(n)) throw Error(where + ": the <axis> must be a non-zero vector");
  UrdfJoint u;
  u.name = j.name;
  u.type = c.type[i];
  u.link = i;
  if (!j.limits) {
    throw Error(where + (u.type == JointType::continuous ? ": a continuous joint needs <limit velocity=...>"
                                                         : ": a movable joint needs <limit lower upper velocity>"));
  }
  u.velocity = j.limits->velocity;
  if (!(u.velocity > 0) || !std::isfinite(u.velocity))
    throw Error(where + ": <limit velocity> must be a positive number, got " + std::to_string(u.velocity));
  if (u.type == JointType::continuous) {
    u.lower = -std::numeric_limits<double>::infinity();
    u.upper = std::numeric_limits<double>::infinity();
  } else {
    u.lower = j.limits->lower;
    u.upper = j.limits->upper;
    // urdfdom reads a missing lower or upper as 0: a range of nothing is a missing limit.
    if (!std::isfinite(u.lower) || !std::isfinite(u.upper) || !(u.lower < u.upper))
      throw Error(where + ": <limit lower upper> must be finite with lower < upper, got [" + std::to_string(u.lower) + ", " +
                  std::to_string(u.upper) + "]");
  }
  if (c.num_joints >= kMaxChainJoints)
    throw Error(where + ": more than " + std::to_string(kMaxChainJoints) + " movable joints on the chain");
  const int k = c.num_joints++;
  c.axis[i] = axis * (1.0 / n);
  c.joint[i] = k;
  c.lower[k] = u.lower;
  c.upper[k] = u.upper;
  c.velocity[k] = u.velocity;
  c.link_of_joint[k] = i;
  joints.push_back(u);
}

/// A shape's spheres in its link's frame, with how they were made.
struct ShapeSpheres {
  std::vector<CoverSphere> spheres;
  double bulge = 0;
  bool mesh = false;
};

void place(const std::vector<CoverSphere>& in, const Motord& pose, ShapeSpheres& out) {
  for (const CoverSphere& s : in) out.spheres.push_back({pose.act(s.centre), s.radius});
}

/// The spheres of one link's <collision> elements, in the link's frame. A cylinder with a sphere of
/// about its radius centred on about each end face is one capsule (how URDFs without capsules write
/// them, often with rounded angles: rpy="1.57 0 0"): the capsule along the cylinder's own axis is
/// covered, and its end spheres grow to hold the URDF's spheres whole.
ShapeSpheres link_geometry(const urdf::Link& link, const UrdfOptions& o, const std::string& urdf_file,
                           const std::string& urdf_dir, int& capsules) {
  ShapeSpheres out;
  const auto& cs = link.collision_array;
  std::vector<bool> used(cs.size(), false);
  const std::string where = urdf_file + ": link '" + link.name + "'";
  const auto is = [&](std::size_t k, int type) { return cs[k] && cs[k]->geometry && cs[k]->geometry->type == type; };
  for (std::size_t i = 0; i < cs.size(); ++i) {
    if (!is(i, urdf::Geometry::CYLINDER)) continue;
    const auto& cyl = static_cast<const urdf::Cylinder&>(*cs[i]->geometry);
    if (!(cyl.radius > 0) || !(cyl.length > 0)) continue;  // cover_cylinder below names the problem
    const Motord pose = to_motor(cs[i]->origin);
    const V ends[2] = {pose.act(V(0, 0, -cyl.length / 2)), pose.act(V(0, 0, cyl.length / 2))};
    const double tol = 0.02 * cyl.radius;
    int found[2] = {-1, -1};
    for (int e = 0; e < 2; ++e)
      for (std::size_t k = 0; k < cs.size() && found[e] < 0; ++k) {
        if (used[k] || !is(k, urdf::Geometry::SPHERE) || static_cast<int>(k) == found[0]) continue;
        const double r = static_cast<const urdf::Sphere&>(*cs[k]->geometry).radius;
        if (std::abs(r - cyl.radius) <= tol && norm(to_motor(cs[k]->origin).translation - ends[e]) <= tol)
          found[e] = static_cast<int>(k);
      }
    if (found[0] < 0 || found[1] < 0) continue;
    double b = 0;
    std::vector<CoverSphere> cover = cover_capsule(cyl.radius, cyl.length, o.max_bulge, o.max_spheres_per_shape, b);
    for (CoverSphere& c : cover) c.centre = pose.act(c.centre);
    // End e's cover sphere (centre ends[e], radius ρ) grows to hold URDF sphere (c_k, r_k) whole; a
    // point of it is then at most radius + |ends[e] − c_k| − r_k beyond that sphere.
    for (int e = 0; e < 2; ++e) {
      const auto& k = *cs[static_cast<std::size_t>(found[e])];
      const double r = static_cast<const urdf::Sphere&>(*k.geometry).radius;
      const double d = norm(to_motor(k.origin).translation - ends[e]);
      CoverSphere& end = e == 0 ? cover.front() : cover.back();
      end.radius = std::max(end.radius, d + r);
      b = std::max(b, end.radius + d - r);
    }
    if (b > o.max_bulge) continue;  // too far from a capsule: each shape on its own below
    used[i] = used[static_cast<std::size_t>(found[0])] = used[static_cast<std::size_t>(found[1])] = true;
    out.spheres.insert(out.spheres.end(), cover.begin(), cover.end());
    out.bulge = std::max(out.bulge, b);
    ++capsules;
  }
  for (std::size_t i = 0; i < cs.size(); ++i) {
    if (used[i] || !cs[i] || !cs[i]->geometry) continue;
    const Motord pose = to_motor(cs[i]->origin);
    const urdf::Geometry& g = *cs[i]->geometry;
    const std::string at = where + ", <collision> " + std::to_string(i + 1);
    double b = 0;
    try {
      switch (g.type) {
        case urdf::Geometry::SPHERE:
          out.spheres.push_back({pose.translation, static_cast<const urdf::Sphere&>(g).radius});
          if (!(out.spheres.back().radius > 0)) throw Error("a sphere's radius must be > 0");
          break;
        case urdf::Geometry::BOX: {
          const auto& d = static_cast<const urdf::Box&>(g).dim;
          place(cover_box(V(d.x, d.y, d.z), o.max_bulge, o.max_spheres_per_shape, b), pose, out);
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto& c = static_cast<const urdf::Cylinder&>(g);
          place(cover_cylinder(c.radius, c.length, o.max_bulge, o.max_spheres_per_shape, b), pose, out);
          break;
        }
        case urdf::Geometry::MESH: {
          const auto& m = static_cast<const urdf::Mesh&>(g);
          const std::string file = resolve_uri(m.filename, urdf_dir, o.package_paths);
          std::error_code ec;
          if (!fs::is_regular_file(file, ec)) throw Error("the mesh '" + m.filename + "' (" + file + ") does not exist");
          std::vector<V> vertices;
          std::vector<int> triangles;
          detail::read_mesh(file, vertices, triangles);
          for (V& v : vertices) v = V(v.x * m.scale.x, v.y * m.scale.y, v.z * m.scale.z);
          place(cover_mesh(vertices, triangles, o.max_bulge, o.max_spheres_per_shape, b), pose, out);
          out.mesh = true;
          break;
        }
      }
    } catch (const Error& e) {
      throw Error(at + ": " + e.what());
    }
    out.bulge = std::max(out.bulge, b);
  }
  return out;
}

/// Links hanging from chain link `at` by fixed joints only, off the chain, with their pose in
/// `at`'s frame; `notes` gets the links and joints left out below them.
void rigid_children(const urdf::Link& link, const Motord& pose, const std::map<std::string, int>& on_chain,
                    std::vector<std::pair<const urdf::Link*, Motord>>& out, std::vector<std::string>& notes) {
  for (const auto& j : link.child_joints) {
    if (!j || on_chain.count(j->child_link_name)) continue;
    if (j->type != urdf::Joint::FIXED) {
      notes.push_back("joint '" + j->name + "' (" + (j->mimic ? "mimic" : "movable") + ", off the chain) and link '" +
                      j->child_link_name + "' with what hangs from it: left out");
      continue;
    }
    for (const auto& child : link.child_links)
      if (child && child->name == j->child_link_name) {
        const Motord p = pose * to_motor(j->parent_to_joint_origin_transform);
        out.push_back({child.get(), p});
        rigid_children(*child, p, on_chain, out, notes);
      }
  }
}

}  // namespace

bool urdf_supported() { return true; }

UrdfRobot load_urdf(const std::string& path, const UrdfOptions& o) {
  UrdfRobot r;
  r.file = path;
  if (o.tip.empty()) throw Error(path + ": no tip link given");
  const urdf::ModelInterfaceSharedPtr model = parse(path, r.notes);
  r.name = model->getName();
  check_origins(*model, path);
  const urdf::LinkConstSharedPtr root = model->getRoot();
  r.base = o.base.empty() ? (root ? root->name : std::string()) : o.base;
  r.tip = o.tip;
  const auto known = [&](const std::string& which, const std::string& name) {
    if (!model->getLink(name)) throw Error(path + ": no link '" + name + "' (the " + which + ")");
  };
  known("base", r.base);
  known("tip", r.tip);

  // Up from the tip to the base.
  std::vector<urdf::LinkConstSharedPtr> up;
  for (urdf::LinkConstSharedPtr l = model->getLink(r.tip); l; l = l->getParent()) {
    up.push_back(l);
    if (l->name == r.base) break;
    if (up.size() > model->links_.size()) throw Error(path + ": the links above '" + r.tip + "' form a loop");
  }
  if (up.back()->name != r.base) throw Error(path + ": the tip link '" + r.tip + "' is not below the base link '" + r.base + "'");
  std::reverse(up.begin(), up.end());
  if (static_cast<int>(up.size()) > kMaxChainLinks)
    throw Error(path + ": " + std::to_string(up.size()) + " links from '" + r.base + "' to '" + r.tip + "', more than " +
                std::to_string(kMaxChainLinks));

  std::map<std::string, int> on_chain;
  r.chain.num_links = 1;
  r.links.push_back(r.base);
  on_chain[r.base] = 0;
  for (std::size_t i = 1; i < up.size(); ++i) {
    const urdf::Joint& j = *up[i]->parent_joint;
    add_joint(j, r.chain, r.joints, path + ": joint '" + j.name + "'");
    r.links.push_back(up[i]->name);
    on_chain[up[i]->name] = r.chain.num_links++;
  }
  for (const auto& kv : model->joints_)
    if (kv.second && kv.second->mimic && !on_chain.count(kv.second->child_link_name))
      r.notes.push_back("joint '" + kv.first + "' mimics '" + kv.second->mimic->joint_name + "': off the chain, left out");

  // Each chain link's geometry, with what hangs from it rigidly off the chain.
  std::vector<std::vector<std::pair<const urdf::Link*, Motord>>> parts(up.size());
  for (std::size_t i = 0; i < up.size(); ++i) {
    parts[i].push_back({up[i].get(), Motord()});
    rigid_children(*up[i], Motord(), on_chain, parts[i], r.notes);
    for (std::size_t k = 1; k < parts[i].size(); ++k)
      r.notes.push_back("link '" + parts[i][k].first->name + "' is fixed to chain link '" + up[i]->name +
                        "': its geometry counts as that link's");
  }
  // Links neither on the chain, nor fixed to it, nor below a joint a note named already: those
  // above the base and on other branches.
  std::map<std::string, bool> accounted;
  for (const auto& p : parts)
    for (const auto& l : p) accounted[l.first->name] = true;
  std::string others;
  int n_others = 0;
  for (const auto& kv : model->links_) {
    if (accounted.count(kv.first)) continue;
    bool below_noted = false;  // under a movable joint that hangs off a chain or fixed link
    for (urdf::LinkConstSharedPtr l = kv.second; l && l->getParent(); l = l->getParent())
      if (accounted.count(l->getParent()->name) && l->parent_joint && l->parent_joint->type != urdf::Joint::FIXED)
        below_noted = true;
    if (below_noted) continue;
    others += (n_others++ ? ", '" : "'") + kv.first + "'";
  }
  if (n_others > 0) r.notes.push_back("link(s) " + others + ": above the base or on another branch, left out");
  if (!o.spheres) return r;

  const std::string dir = fs::path(path).parent_path().string();
  if (!o.sphere_file.empty()) {
    std::map<std::string, std::pair<int, Motord>> where;  // link name → chain link, pose in it
    for (std::size_t i = 0; i < parts.size(); ++i)
      for (const auto& p : parts[i]) where[p.first->name] = {static_cast<int>(i), p.second};
    std::map<std::string, int> skipped;
    for (const NamedSphere& s : read_sphere_file(o.sphere_file)) {
      if (!model->getLink(s.link)) throw Error(o.sphere_file + ": link '" + s.link + "' is not in " + path);
      const auto w = where.find(s.link);
      if (w == where.end()) {
        ++skipped[s.link];
        continue;
      }
      r.spheres.push_back({w->second.first, w->second.second.act(s.centre), s.radius});
    }
    for (const auto& kv : skipped)
      r.notes.push_back(o.sphere_file + ": " + std::to_string(kv.second) + " sphere(s) of link '" + kv.first +
                        "', which is off the chain: left out");
    r.sphere_source = r.spheres.empty() ? SphereSource::none : SphereSource::sphere_file;
    return r;
  }
  bool meshes = false, primitives = false;
  int capsules = 0;
  for (std::size_t i = 0; i < parts.size(); ++i)
    for (const auto& p : parts[i]) {
      const ShapeSpheres g = link_geometry(*p.first, o, path, dir, capsules);
      for (const CoverSphere& s : g.spheres) r.spheres.push_back({static_cast<int>(i), p.second.act(s.centre), s.radius});
      r.cover_bulge = std::max(r.cover_bulge, g.bulge);
      if (!g.spheres.empty()) (g.mesh ? meshes : primitives) = true;
    }
  if (capsules > 0)
    r.notes.push_back(std::to_string(capsules) + " cylinder(s) with a sphere of their radius on each end covered as capsules");
  r.sphere_source = meshes && primitives ? SphereSource::mixed
                    : meshes             ? SphereSource::meshes
                    : primitives         ? SphereSource::primitives
                                         : SphereSource::none;
  return r;
}

}  // namespace gmapp::robot
