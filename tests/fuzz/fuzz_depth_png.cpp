// libFuzzer target: perception::read_depth on arbitrary bytes named .png, and the back-projection of
// what it reads (seeds: the real depth images).
#include "fuzz_support.hpp"
#include "gmapp/perception/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gmapp::fuzz::InputFile in(data, size, ".png");
  gmapp::fuzz::refused_or_read([&] {
    const gmapp::perception::DepthImage d = gmapp::perception::read_depth(in.path());
    gmapp::perception::Intrinsics k;
    k.fx = k.fy = 500.0f;
    k.cx = static_cast<float>(d.width) / 2;
    k.cy = static_cast<float>(d.height) / 2;
    (void)gmapp::perception::back_project(d, k, 0.001f);
  });
  return 0;
}
