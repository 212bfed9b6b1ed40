// libFuzzer target: world::parse_world_json on arbitrary text (seeds: tests/cli's world files).
#include <string>

#include "fuzz_support.hpp"
#include "gmapp/world/world_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  gmapp::fuzz::refused_or_read([&] { (void)gmapp::world::parse_world_json(text, "fuzz"); });
  return 0;
}
