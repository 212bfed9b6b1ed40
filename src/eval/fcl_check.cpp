// Collision of the agent sphere with the scene's true geometry through FCL (built with
// GMAPP_WITH_FCL). The analytic distances of scene.cpp decide L_min; FCL decides contact, so the
// two implementations check each other (tests/eval/test_eval.cpp).
#include <memory>

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>

#include "fcl_check.hpp"

namespace gmapp::eval::detail {

namespace {
fcl::Transform3d to_fcl(const Motorf& m) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  const Eigen::Quaterniond q(m.rotor.w, m.rotor.x, m.rotor.y, m.rotor.z);
  tf.linear() = q.normalized().toRotationMatrix();
  tf.translation() = Eigen::Vector3d(m.translation.x, m.translation.y, m.translation.z);
  return tf;
}
bool hit(const std::shared_ptr<fcl::CollisionGeometryd>& g, const fcl::Transform3d& tf, const fcl::CollisionObjectd& agent) {
  fcl::CollisionObjectd o(g, tf);
  fcl::CollisionRequestd req;
  fcl::CollisionResultd res;
  return fcl::collide(&o, &agent, req, res) > 0;
}
}  // namespace

bool fcl_collides(const Scene& s, float t, const Vec3<float>& p, float r_a) {
  const fcl::CollisionObjectd agent(std::make_shared<fcl::Sphered>(r_a), to_fcl(Motorf::from_translation(p)));
  for (std::size_t i = 0; i < s.boxes.size(); ++i) {
    const world::Box& b = s.boxes[i];
    if (hit(std::make_shared<fcl::Boxd>(b.size.x, b.size.y, b.size.z), to_fcl(posed(b.pose, s.box_motion[i], t)), agent))
      return true;
  }
  for (std::size_t i = 0; i < s.balls.size(); ++i) {
    const Motorf m = posed(Motorf::from_translation(s.balls[i].centre), s.ball_motion[i], t);
    if (hit(std::make_shared<fcl::Sphered>(s.balls[i].radius), to_fcl(m), agent)) return true;
  }
  for (std::size_t i = 0; i < s.cylinders.size(); ++i) {
    const world::Cylinder& c = s.cylinders[i];
    if (hit(std::make_shared<fcl::Cylinderd>(c.radius, c.height), to_fcl(posed(c.pose, s.cylinder_motion[i], t)), agent))
      return true;
  }
  for (std::size_t i = 0; i < s.raw.size(); ++i)
    if (hit(std::make_shared<fcl::Sphered>(s.raw.radius(i)), to_fcl(Motorf::from_translation(s.raw.centre(i))), agent))
      return true;
  return false;
}

}  // namespace gmapp::eval::detail
