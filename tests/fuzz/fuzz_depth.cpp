// libFuzzer target: perception::read_depth on arbitrary bytes in a file named GMAPP_FUZZ_EXT (.png
// for fuzz_depth_png, .tiff for fuzz_depth_tiff), and the back-projection of what it reads.
#include "fuzz_support.hpp"
#include "gmapp/perception/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gmapp::fuzz::InputFile in(data, size, GMAPP_FUZZ_EXT);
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
