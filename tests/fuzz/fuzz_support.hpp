// What every fuzz target shares: the input as a file (the readers take paths), and the rule that a
// reader either returns or throws gmapp::Error. Any other exception escapes the target, which
// libFuzzer reports as a crash, as it does a signal, a leak or a sanitizer's finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp::fuzz {

/// The input written to a file of its own in /dev/shm (or /tmp), removed again by the destructor.
class InputFile {
 public:
  InputFile(const std::uint8_t* data, std::size_t size, const char* suffix) {
    const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    path_ = std::string(dir) + "/gmapp-fuzz-" + std::to_string(getpid()) + suffix;
    if (FILE* f = std::fopen(path_.c_str(), "wb")) {
      if (size > 0) std::fwrite(data, 1, size, f);
      std::fclose(f);
    }
  }
  ~InputFile() { std::remove(path_.c_str()); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// Calls f(); a gmapp::Error is a refused input, which is fine.
template <class F>
void refused_or_read(F&& f) {
  try {
    f();
  } catch (const Error&) {
  }
}

}  // namespace gmapp::fuzz
