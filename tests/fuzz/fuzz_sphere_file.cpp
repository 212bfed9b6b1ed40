// libFuzzer target: robot::read_sphere_file (cuRobo's collision-sphere YAML) on arbitrary text
// (seeds: tests/fuzz/seeds/sphere_file).
#include "fuzz_support.hpp"
#include "gmapp/robot/urdf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gmapp::fuzz::InputFile file(data, size, ".yml");
  gmapp::fuzz::refused_or_read([&] { (void)gmapp::robot::read_sphere_file(file.path()); });
  return 0;
}
