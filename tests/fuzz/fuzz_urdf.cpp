// libFuzzer target: robot::load_urdf on arbitrary text. The first line names the tip link, the rest
// is the URDF (seeds: tests/fuzz/seeds/urdf); the chain, its frames at q = 0 and the covers of the
// primitive shapes are built. Inputs naming a mesh are skipped: a mesh file name could point the
// reader at any file of the machine.
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "gmapp/robot/urdf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::size_t eol = text.find('\n');
  if (eol == std::string::npos || text.find("mesh") != std::string::npos) return 0;
  const std::string urdf = text.substr(eol + 1);
  gmapp::fuzz::InputFile file(reinterpret_cast<const std::uint8_t*>(urdf.data()), urdf.size(), ".urdf");
  gmapp::fuzz::refused_or_read([&] {
    gmapp::robot::UrdfOptions o;
    o.tip = text.substr(0, eol);
    o.max_bulge = 0.05;
    o.max_spheres_per_shape = 256;
    const gmapp::robot::UrdfRobot r = gmapp::robot::load_urdf(file.path(), o);
    (void)r.posed_spheres(std::vector<double>(r.joints.size(), 0.0));
  });
  return 0;
}
