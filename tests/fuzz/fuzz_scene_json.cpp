// libFuzzer target: eval::parse_scene_json on arbitrary text, then the scene sampled to spheres
// where it is small (seeds: the built-in scenes as JSON and tests/cli's scene files).
#include <string>

#include "fuzz_support.hpp"
#include "gmapp/eval/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  gmapp::fuzz::refused_or_read([&] {
    const gmapp::eval::Scene s = gmapp::eval::parse_scene_json(text, "fuzz");
    if (gmapp::eval::estimated_spheres(s) < 2e4) (void)gmapp::eval::sample_scene(s, 0.5f);
  });
  return 0;
}
