// libFuzzer target: perception::read_ply on arbitrary bytes (seeds: the real files and tests/cli).
#include "fuzz_support.hpp"
#include "gmapp/perception/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gmapp::fuzz::InputFile in(data, size, ".ply");
  gmapp::fuzz::refused_or_read([&] { (void)gmapp::perception::read_ply(in.path()); });
  return 0;
}
