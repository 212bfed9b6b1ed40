// Helpers of the reader tests (test_io.cpp, test_io_limits.cpp): temporary folders, little-endian
// bytes, and the gmapp::Error a reader throws.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <system_error>

#include "gmapp/core/error.hpp"

namespace gmapp::perception::test {

/// A fresh temporary folder, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("gmapp_io_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string write(const std::string& name, const std::string& bytes) const {
    const std::string p = (dir_ / name).string();
    std::ofstream f(p, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return p;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

 private:
  std::filesystem::path dir_;
};

template <class T>
void put(std::string& s, T v, bool big = false) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big) std::reverse(b, b + sizeof(T));
  s.append(reinterpret_cast<const char*>(b), sizeof(T));
}

/// The message of the gmapp::Error that f throws ("" if none; a different exception fails the test).
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a gmapp::Error: " << e.what();
    return std::string("non-gmapp exception: ") + e.what();
  }
  return "";
}

}  // namespace gmapp::perception::test

#define EXPECT_IO_ERROR(call, file, words)                                                         \
  do {                                                                                             \
    const std::string m_ = ::gmapp::perception::test::error_of([&] { (void)(call); });             \
    EXPECT_FALSE(m_.empty()) << "no error for " << (file);                                         \
    EXPECT_NE(m_.find(file), std::string::npos) << "message does not name the file: " << m_;       \
    EXPECT_NE(m_.find(words), std::string::npos) << "message lacks \"" << (words) << "\": " << m_; \
  } while (0)
