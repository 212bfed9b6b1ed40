// libFuzzer target: perception::read_pcd on arbitrary bytes (seeds: the real files and tests/cli).
#include "fuzz_support.hpp"
#include "gmapp/perception/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gmapp::fuzz::InputFile in(data, size, ".pcd");
  gmapp::fuzz::refused_or_read([&] { (void)gmapp::perception::read_pcd(in.path()); });
  return 0;
}
