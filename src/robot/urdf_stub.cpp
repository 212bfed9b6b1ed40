// urdf.hpp in a build without GMAPP_WITH_URDF: every reader says so.
#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"

namespace gmapp::robot {
namespace {
[[noreturn]] void unsupported(const std::string& what) {
  throw Error("cannot read '" + what +
              "': this gmapp was built without URDF support (configure with -DGMAPP_WITH_URDF=ON and urdfdom, "
              "yaml-cpp and assimp installed)");
}
}  // namespace

bool urdf_supported() { return false; }
UrdfRobot load_urdf(const std::string& path, const UrdfOptions&) { unsupported(path); }
std::vector<NamedSphere> read_sphere_file(const std::string& path) { unsupported(path); }

}  // namespace gmapp::robot
