// A main for the fuzz targets in builds without libFuzzer: feeds every file named on the command
// line (or found in a folder named there) to LLVMFuzzerTestOneInput once, and with `--data EXT`
// every file ending in EXT under $GMAPP_DATA_DIR (the real sensor files). CI runs it over the
// seeds and the regression inputs (tests/fuzz/regressions), so every input a fuzzer once crashed
// on is replayed on every build, sanitizers or not.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::size_t fed = 0;
  auto feed = [&](const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    ++fed;
  };
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--data" && i + 1 < argc) {
      const std::string ext = argv[++i];
      const char* dir = std::getenv("GMAPP_DATA_DIR");
      if (dir && fs::is_directory(dir))
        for (const auto& e : fs::recursive_directory_iterator(dir)) {
          const std::string name = e.path().string();
          if (e.is_regular_file() && name.size() >= ext.size() && name.compare(name.size() - ext.size(), ext.size(), ext) == 0)
            feed(e.path());
        }
      continue;
    }
    const fs::path p = argv[i];
    if (fs::is_directory(p)) {
      for (const auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file()) feed(e.path());
    } else if (fs::is_regular_file(p)) {
      feed(p);
    }
  }
  std::printf("replayed %zu inputs\n", fed);
  return fed > 0 ? 0 : 1;  // a replay of nothing says nothing: an error
}
