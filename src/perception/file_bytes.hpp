// src/perception/file_bytes.hpp — internal helpers of the file readers (ply.cpp, pcd.cpp, depth.cpp).
#pragma once

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "gmapp/core/error.hpp"

namespace gmapp::perception::detail {

/// Throws gmapp::Error when path exists but is not a regular file (a directory, whose size reads
/// as 2^63 - 1 on ext4; a FIFO, whose opening would block; a device): nothing else is read.
inline void require_regular_file(const std::string& path, const char* what) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) return;  // the open reports it, with errno's reason
  if (!std::filesystem::is_regular_file(st))
    throw Error(path + ": cannot read " + what + " file: not a regular file (" +
                (std::filesystem::is_directory(st) ? "a directory" : "a device, pipe or socket") + ")");
}

/// The whole file; throws gmapp::Error naming it when it cannot be opened or read.
inline std::string read_file_bytes(const std::string& path, const char* what) {
  require_regular_file(path, what);
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw Error(path + ": cannot open " + what + " file (" + std::strerror(errno) + ")");
  const std::streamoff size = f.tellg();
  if (size < 0) throw Error(path + ": cannot read " + what + " file (size unknown)");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  f.seekg(0);
  if (size > 0 && !f.read(bytes.data(), size)) throw Error(path + ": cannot read " + what + " file");
  return bytes;
}

/// Runs a reader's body; every exception other than gmapp::Error (std::bad_alloc or
/// std::length_error from a buffer the file's sizes asked for, anything else) leaves as gmapp::Error
/// naming the file.
template <class F>
auto guard_reader(const std::string& path, const char* what, F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw Error(path + ": out of memory reading the " + what + " file (it, or what it declares, needs more than is available)");
  } catch (const std::length_error& e) {
    throw Error(path + ": " + what + " file needs a buffer larger than this machine can hold (" + e.what() + ")");
  } catch (const std::exception& e) {
    throw Error(path + ": cannot read " + what + " file: " + e.what());
  }
}

/// Lower-case file extension without the dot ("" if none).
inline std::string extension_lower(const std::string& path) {
  const std::size_t slash = path.find_last_of("/\\");
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot + 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

/// Whitespace-separated words of one header line.
inline std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> w;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t b = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > b) w.push_back(line.substr(b, i - b));
  }
  return w;
}

/// A whole word as an unsigned integer (no sign, no trailing characters).
inline bool parse_u64(std::string_view s, std::uint64_t& v) {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// A whole word as a double: decimal or exponent form, nan / inf accepted (as in PCD files).
inline bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec == std::errc::result_out_of_range) {  // denormal or beyond double: keep the sign, saturate
    v = 0.0;
    return r.ptr == s.data() + s.size();
  }
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// Sequential reader of whitespace-separated tokens (ascii payloads).
class Tokens {
 public:
  Tokens(const char* b, const char* e) : p_(b), e_(e) {}
  bool next(std::string_view& t) {
    while (p_ < e_ && is_space(*p_)) ++p_;
    if (p_ == e_) return false;
    const char* b = p_;
    while (p_ < e_ && !is_space(*p_)) ++p_;
    t = std::string_view(b, static_cast<std::size_t>(p_ - b));
    return true;
  }
  /// 1-based line number of the read position (for messages; counts newlines, so O(n): errors only).
  std::size_t line_of(const char* begin) const { return 1 + static_cast<std::size_t>(std::count(begin, p_, '\n')); }

 private:
  const char* p_;
  const char* e_;
};

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
inline constexpr bool kHostBigEndian = true;
#else
inline constexpr bool kHostBigEndian = false;
#endif

/// A scalar stored little- or big-endian in raw bytes, in host order.
template <class T>
inline T load(const unsigned char* p, bool big_endian) {
  unsigned char b[sizeof(T)];
  if (big_endian != kHostBigEndian)
    for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
  else
    std::memcpy(b, p, sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

}  // namespace gmapp::perception::detail
