// The readers against hostile files (issue 24): counts of empty PLY items, element counts, points,
// pixels and PNG chunks beyond the file or beyond ReadLimits, PNG chunk lengths that lie, text
// chunks libpng would decompress, TIFF tiles and strips beyond the file, paths that are not files,
// and allocations that fail. Every file is written here, byte by byte; the cases that took seconds
// or gigabytes before the limits run in a child process with a bounded address space (RLIMIT_AS)
// and an alarm, so that a regression fails the test instead of taking the machine with it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/perception/io.hpp"
#include "io_test_support.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define GMAPP_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define GMAPP_TEST_SANITIZED 1
#endif
#endif
#ifndef GMAPP_TEST_SANITIZED
#define GMAPP_TEST_SANITIZED 0
#endif

namespace gmapp::perception {
namespace {

using test::error_of;
using test::put;
using test::TempDir;

// ---- a child process with a bounded address space ------------------------------------------------

struct Outcome {
  std::string error;  // "gmapp::Error: <what>", "other exception: <what>", "no error", or how the child died
  double seconds = -1;
  bool is_gmapp() const { return error.rfind("gmapp::Error: ", 0) == 0; }
};

/// The address space this process has mapped now (VmSize), 0 if unknown.
std::size_t mapped_bytes() {
  std::ifstream f("/proc/self/status");
  std::string key;
  while (f >> key) {
    if (key == "VmSize:") {
      std::size_t kb = 0;
      f >> kb;
      return kb * 1024;
    }
    f.ignore(1 << 20, '\n');
  }
  return 0;
}

/// Runs f in a forked child that may map at most `extra` bytes more than it has (RLIMIT_AS; not
/// under a sanitizer, whose shadow memory needs terabytes of address space) and that is killed
/// after `alarm_s` seconds; returns what f threw and how long it took.
Outcome run_bounded(const std::function<void()>& f, std::size_t extra, unsigned alarm_s = 30) {
  int fd[2];
  if (::pipe(fd) != 0) return {"pipe failed", -1};
  const pid_t pid = ::fork();
  if (pid < 0) return {"fork failed", -1};
  if (pid == 0) {
    ::close(fd[0]);
    ::alarm(alarm_s);
    if (!GMAPP_TEST_SANITIZED) {
      const std::size_t now = mapped_bytes();
      if (now > 0) {
        rlimit r{};
        r.rlim_cur = r.rlim_max = static_cast<rlim_t>(now + extra);
        ::setrlimit(RLIMIT_AS, &r);
      }
    }
    std::string out;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      f();
      out = "no error";
    } catch (const Error& e) {
      out = std::string("gmapp::Error: ") + e.what();
    } catch (const std::exception& e) {
      out = std::string("other exception: ") + e.what();
    } catch (...) {
      out = "other exception";
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out = std::to_string(s) + "\n" + out;
    for (std::size_t done = 0; done < out.size();) {
      const ssize_t w = ::write(fd[1], out.data() + done, out.size() - done);
      if (w <= 0) break;
      done += static_cast<std::size_t>(w);
    }
    ::_exit(0);
  }
  ::close(fd[1]);
  std::string got;
  char buf[4096];
  for (;;) {
    const ssize_t r = ::read(fd[0], buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    got.append(buf, static_cast<std::size_t>(r));
  }
  ::close(fd[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status))
    return {"child killed by signal " + std::to_string(WTERMSIG(status)) +
                (WTERMSIG(status) == SIGALRM ? " (alarm: it ran " + std::to_string(alarm_s) + " s)" : ""),
            -1};
  const std::size_t nl = got.find('\n');
  if (nl == std::string::npos) return {"child said nothing", -1};
  return {got.substr(nl + 1), std::atof(got.substr(0, nl).c_str())};
}

#define EXPECT_BOUNDED_ERROR(outcome, file, words)                                                             \
  do {                                                                                                         \
    const Outcome& o_ = (outcome);                                                                             \
    EXPECT_TRUE(o_.is_gmapp()) << (file) << ": " << o_.error;                                                  \
    EXPECT_NE(o_.error.find(file), std::string::npos) << "message does not name the file: " << o_.error;       \
    EXPECT_NE(o_.error.find(words), std::string::npos) << "message lacks \"" << (words) << "\": " << o_.error; \
  } while (0)

constexpr std::size_t kMiB = std::size_t{1} << 20;

// ---- PLY and PCD ---------------------------------------------------------------------------------

const std::string kXyz = "property float x\nproperty float y\nproperty float z\n";

TEST(ReaderLimits, PlyItemsWithoutPropertiesAreBoundedByTheFileSize) {
  TempDir dir;
  // 10^10 items of nothing before the vertex element: the ascii reader counted through all of them
  // (a hang at -O0 to -O2; -O3 removed the empty loop and read the file).
  const std::string ascii = "ply\nformat ascii 1.0\nelement e 10000000000\nelement vertex 1\n" + kXyz + "end_header\n1 2 3\n";
  std::string binary = "ply\nformat binary_little_endian 1.0\nelement e 10000000000\nelement vertex 1\n" + kXyz + "end_header\n";
  for (float v : {1.0f, 2.0f, 3.0f}) put<float>(binary, v);
  for (const auto& [name, bytes] :
       {std::pair<const char*, std::string>{"empty_ascii.ply", ascii}, {"empty_binary.ply", binary}}) {
    const std::string p = dir.write(name, bytes);
    const Outcome o = run_bounded([&] { read_ply(p); }, 256 * kMiB, 20);
    EXPECT_BOUNDED_ERROR(o, p, "PLY element \"e\" declares 10000000000 items without properties");
    EXPECT_NE(o.error.find("one such item per byte of the file"), std::string::npos) << o.error;
  }
  // As many as the file has bytes are accepted (and cost nothing).
  std::string few = ascii;
  few.replace(few.find("10000000000"), 11, "40");
  const PointCloud c = read_ply(dir.write("few.ply", few));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.z[0], 3.0f);
}

TEST(ReaderLimits, PlyElementCountsAreCheckedBeforeAnyItemIsRead) {
  TempDir dir;
  // A face element of 10^6 items (a list each, at least one value) in a few bytes of ascii data: it
  // was found out only when the data ran out.
  const std::string faces =
      "ply\nformat ascii 1.0\nelement face 1000000\nproperty list uchar int vertex_indices\nelement vertex 1\n" + kXyz +
      "end_header\n3 0 0 0\n1 2 3\n";
  const std::string p = dir.write("faces.ply", faces);
  EXPECT_IO_ERROR(read_ply(p), p, "PLY element \"face\" declares 1000000 items of 1 values but the file holds only");
  // The elements together: each fits alone, not both (ascii: 3 + 2 x 3 values need 18 bytes).
  const std::string both =
      "ply\nformat ascii 1.0\nelement a 3\nproperty int i\nelement vertex 2\n" + kXyz + "end_header\n1 2 3 4 5 6 7\n";
  const std::string pb = dir.write("both.ply", both);
  EXPECT_IO_ERROR(read_ply(pb), pb,
                  "PLY declares 2 vertices of 3 values but the file holds only 14 bytes of ascii data for all its elements");
}

std::string pcd(const std::string& fields, const std::string& size, const std::string& type, std::uint64_t points,
                const std::string& data) {
  return "VERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT 1 1 1\nWIDTH " +
         std::to_string(points) + "\nHEIGHT 1\nPOINTS " + std::to_string(points) + "\nDATA " + data + "\n";
}

TEST(ReaderLimits, CloudPointLimit) {
  TempDir dir;
  ReadLimits two;
  two.max_points = 2;
  std::string ply_bin = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + kXyz + "end_header\n";
  for (int i = 0; i < 9; ++i) put<float>(ply_bin, static_cast<float>(i));
  std::string pcd_bin = pcd("x y z", "4 4 4", "F F F", 3, "binary");
  for (int i = 0; i < 9; ++i) put<float>(pcd_bin, static_cast<float>(i));
  struct File {
    const char* name;
    std::string bytes;
    const char* words;
  };
  const std::vector<File> files = {
      {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + kXyz + "end_header\n0 1 2\n3 4 5\n6 7 8\n",
       "PLY declares 3 vertices"},
      {"b.ply", ply_bin, "PLY declares 3 vertices"},
      {"a.pcd", pcd("x y z", "4 4 4", "F F F", 3, "ascii") + "0 1 2\n3 4 5\n6 7 8\n", "PCD declares 3 points"},
      {"b.pcd", pcd_bin, "PCD declares 3 points"},
  };
  for (const File& f : files) {
    const std::string p = dir.write(f.name, f.bytes);
    EXPECT_EQ(read_cloud(p).size(), 3u) << f.name;  // the default limit
    EXPECT_IO_ERROR(read_cloud(p, two), p, std::string(f.words) + ", more than the 2 ");
    EXPECT_IO_ERROR(read_cloud(p, two), p, "(ReadLimits::max_points)");
  }
}

TEST(ReaderLimits, PcdCompressedPointsBeyondTheDefaultLimit) {
  TempDir dir;
  // 2^28 + 1 points of three 1-byte fields: 805 MB of LZF output, which 9.2 MB of compressed bytes
  // may claim (LZF expands up to 88:1), then 3 GB of cloud. The raw buffer was allocated first.
  const std::uint64_t n = (std::uint64_t{1} << 28) + 1;
  std::string s = pcd("x y z", "1 1 1", "U U U", n, "binary_compressed");
  const std::uint32_t usize = static_cast<std::uint32_t>(n * 3), csize = usize / 88 + 64;
  put<std::uint32_t>(s, csize);
  put<std::uint32_t>(s, usize);
  s.append(csize, '\0');
  const std::string p = dir.write("big.pcd", s);
  const Outcome o = run_bounded([&] { read_pcd(p); }, 256 * kMiB);
  EXPECT_BOUNDED_ERROR(o, p, "PCD declares 268435457 points, more than the 268435456 a cloud may have (ReadLimits::max_points)");
}

// ---- PNG -----------------------------------------------------------------------------------------

std::string png_chunk(const char* type, const std::string& data) {
  std::string c;
  put<std::uint32_t>(c, static_cast<std::uint32_t>(data.size()), true);
  c += std::string(type, 4) + data;
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(c.data() + 4), static_cast<uInt>(c.size() - 4));
  put<std::uint32_t>(c, static_cast<std::uint32_t>(crc), true);
  return c;
}

std::string zlib_compress(const std::string& raw) {
  uLongf n = compressBound(static_cast<uLong>(raw.size()));
  std::string out(n, '\0');
  EXPECT_EQ(compress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(raw.data()),
                      static_cast<uLong>(raw.size()), 9),
            Z_OK);
  out.resize(n);
  return out;
}

const std::string kPngSignature = "\x89PNG\r\n\x1a\n";

/// IHDR of a w x h 16-bit grayscale image.
std::string png_ihdr(std::uint32_t w, std::uint32_t h) {
  std::string d;
  put<std::uint32_t>(d, w, true);
  put<std::uint32_t>(d, h, true);
  d += std::string("\x10\x00\x00\x00\x00", 5);
  return png_chunk("IHDR", d);
}

/// A w x h 16-bit grayscale PNG of value 7, with `extra` chunks after IHDR.
std::string png_file(std::uint32_t w, std::uint32_t h, const std::string& extra = "") {
  std::string raw;
  for (std::uint32_t v = 0; v < h; ++v) {
    raw += '\0';
    for (std::uint32_t u = 0; u < w; ++u) raw += std::string("\x00\x07", 2);
  }
  return kPngSignature + png_ihdr(w, h) + extra + png_chunk("IDAT", zlib_compress(raw)) + png_chunk("IEND", "");
}

TEST(ReaderLimits, PngChunkLongerThanTheFile) {
  TempDir dir;
  // 41 bytes: a text chunk's header declaring 2 x 10^9 bytes. libpng allocated and zeroed them
  // (1.9 GB, 4.7 s) before finding the file ended; png_set_chunk_malloc_max did not stop it, "chunk
  // data is too large" being a benign error, which the reader's warning handler silenced.
  for (const char* type : {"zTXt", "tEXt", "iTXt"}) {
    std::string bytes = kPngSignature + png_ihdr(4, 4);
    put<std::uint32_t>(bytes, 2000000000u, true);
    bytes += type;
    ASSERT_EQ(bytes.size(), 41u);
    const std::string p = dir.write(std::string("lie_") + type + ".png", bytes);
    const Outcome o = run_bounded([&] { read_depth(p); }, 256 * kMiB);
    EXPECT_BOUNDED_ERROR(o, p, "cannot decode PNG: chunk " + std::string(type) + " at byte 33 declares 2000000000 bytes");
    EXPECT_NE(o.error.find("truncated"), std::string::npos) << o.error;
    EXPECT_LT(o.seconds, 1.0) << o.error;
  }
  // The image data itself cut short says which chunk, too.
  const std::string good = png_file(64, 64);
  const std::string cut = dir.write("cut.png", good.substr(0, good.size() - 20));
  EXPECT_IO_ERROR(read_depth(cut), cut, "cannot decode PNG: chunk IDAT at byte 33 declares");
}

TEST(ReaderLimits, PngChunkLimit) {
  TempDir dir;
  const std::string p =
      dir.write("text.png", png_file(4, 4, png_chunk("tEXt", "Comment" + std::string(1, '\0') + std::string(2000, 'a'))));
  EXPECT_EQ(read_depth(p).width, 4u);  // default: 8 MiB
  ReadLimits small;
  small.max_png_chunk_bytes = 1000;
  EXPECT_IO_ERROR(read_depth(p, small), p,
                  "chunk tEXt at byte 33 declares 2008 bytes, more than the 1000 a chunk other than IDAT may hold "
                  "(ReadLimits::max_png_chunk_bytes)");
  // IDAT is bounded by the image, not by this limit: 64 rows of a filter byte and 64 noisy pixels.
  std::string raw;
  for (std::uint32_t i = 0; i < 64 * 129; ++i) raw += i % 129 == 0 ? '\0' : static_cast<char>((i * 2654435761u) >> 24);
  const std::string big_idat = kPngSignature + png_ihdr(64, 64) + png_chunk("IDAT", zlib_compress(raw)) + png_chunk("IEND", "");
  ASSERT_GT(big_idat.size(), 2000u);
  const std::string pi = dir.write("idat.png", big_idat);
  EXPECT_EQ(read_depth(pi, small).height, 64u);
}

TEST(ReaderLimits, PngTextChunksAreNotDecompressed) {
  TempDir dir;
  // 128 zTXt chunks of 16 KB, each inflating to 16 MiB: libpng decompressed every one (up to its
  // chunk limit) though the reader wants none of them, 10 s for a 2 MB file. Now every ancillary
  // chunk is skipped unread.
  const std::string z = zlib_compress(std::string(16 * kMiB, '\0'));
  const std::string one = png_chunk("zTXt", "Comment" + std::string(2, '\0') + z);
  std::string chunks;
  for (int i = 0; i < 128; ++i) chunks += one;
  const std::string p = dir.write("ztxt.png", png_file(4, 4, chunks));
  const Outcome o = run_bounded(
      [&] {
        const DepthImage d = read_depth(p);
        if (d.width != 4 || d.at(3, 3) != 7) throw std::runtime_error("wrong image");
      },
      256 * kMiB);
  EXPECT_EQ(o.error, "no error");
  EXPECT_LT(o.seconds, 1.0) << "a 2 MB PNG of text chunks took " << o.seconds << " s";
}

TEST(ReaderLimits, PngPixelLimit) {
  TempDir dir;
  const std::string p = dir.write("px.png", png_file(16, 16));
  EXPECT_EQ(read_depth(p).width, 16u);
  ReadLimits small;
  small.max_pixels = 100;
  EXPECT_IO_ERROR(read_depth(p, small), p,
                  "PNG declares 16 x 16 pixels, more than the 100 pixels this reader accepts (ReadLimits::max_pixels)");
}

// ---- TIFF ----------------------------------------------------------------------------------------
#if GMAPP_HAVE_TIFF

struct Tag {
  std::uint16_t tag, type;  // type 3 = SHORT, 4 = LONG
  std::uint32_t value;  // kAtData: the offset of the data after the IFD
};
constexpr std::uint32_t kAtData = 0xffffffffu;

/// A little-endian 16-bit grayscale TIFF: the IFD at byte 8, one value a tag, then `data`.
std::string tiff_file(std::uint32_t w, std::uint32_t h, std::uint16_t compression, std::vector<Tag> tags,
                      const std::string& data) {
  for (const Tag& t : std::vector<Tag>{{256, 4, w}, {257, 4, h}, {258, 3, 16}, {259, 3, compression}, {262, 3, 1}, {277, 3, 1}})
    tags.push_back(t);
  std::sort(tags.begin(), tags.end(), [](const Tag& a, const Tag& b) { return a.tag < b.tag; });
  const auto at_data = static_cast<std::uint32_t>(8 + 2 + 12 * tags.size() + 4);
  std::string s = "II*";
  s += '\0';
  put<std::uint32_t>(s, 8);
  put<std::uint16_t>(s, static_cast<std::uint16_t>(tags.size()));
  for (const Tag& t : tags) {
    put<std::uint16_t>(s, t.tag);
    put<std::uint16_t>(s, t.type);
    put<std::uint32_t>(s, 1);
    const std::uint32_t v = t.value == kAtData ? at_data : t.value;
    if (t.type == 3) {
      put<std::uint16_t>(s, static_cast<std::uint16_t>(v));
      put<std::uint16_t>(s, 0);
    } else {
      put<std::uint32_t>(s, v);
    }
  }
  put<std::uint32_t>(s, 0);
  return s + data;
}

TEST(ReaderLimits, TiffTilesBeyondTheLimits) {
  TempDir dir;
  // A 646-byte 16 x 16 image in one 65536 x 65536 tile: the tile buffer (8 GiB, zeroed) was
  // allocated before a byte was decoded (27 s and 8 GB resident); 16384 x 16384 took 512 MiB.
  auto tiled = [](std::uint32_t t) {
    return tiff_file(16, 16, 1, {{322, 4, t}, {323, 4, t}, {324, 4, kAtData}, {325, 4, 512}}, std::string(512, '\0'));
  };
  const std::string p1 = dir.write("tile64k.tiff", tiled(65536));
  EXPECT_BOUNDED_ERROR(run_bounded([&] { read_depth(p1); }, 256 * kMiB), p1,
                       "TIFF declares tiles of 65536 x 65536 pixels, more than the 268435456 pixels this reader accepts");
  const std::string p2 = dir.write("tile16k.tiff", tiled(16384));
  EXPECT_BOUNDED_ERROR(run_bounded([&] { read_depth(p2); }, 256 * kMiB), p2,
                       "TIFF declares tiles of 16384 x 16384 pixels, more than a 646-byte file can hold");
  // A 16 x 16 tile is read.
  const std::string p3 = dir.write("tile16.tiff", tiled(16));
  const DepthImage d = read_depth(p3);
  EXPECT_EQ(d.width, 16u);
  EXPECT_EQ(d.at(15, 15), 0);
  // The pixel limit holds for tiles as for the image.
  ReadLimits small;
  small.max_pixels = 300;
  const std::string p4 =
      dir.write("tile32.tiff",
                tiff_file(16, 16, 1, {{322, 4, 32}, {323, 4, 32}, {324, 4, kAtData}, {325, 4, 2048}}, std::string(2048, '\0')));
  EXPECT_EQ(read_depth(p4).height, 16u);
  EXPECT_IO_ERROR(read_depth(p4, small), p4, "TIFF declares tiles of 32 x 32 pixels, more than the 300 pixels");
}

TEST(ReaderLimits, TiffStripsAndTilesPastTheEnd) {
  TempDir dir;
  // Strip byte counts of 4 GB in a 222-byte file: libtiff "limited" them and tried.
  for (const std::uint16_t comp : {std::uint16_t{5}, std::uint16_t{32773}}) {
    const std::string p =
        dir.write("strip" + std::to_string(comp) + ".tiff",
                  tiff_file(64, 64, comp, {{273, 4, kAtData}, {278, 4, 64}, {279, 4, 0xfffffff0u}}, std::string(100, '\0')));
    EXPECT_IO_ERROR(read_depth(p), p,
                    "TIFF strip 0 of 1 declares 4294967280 bytes at offset 122, past the end of the 222-byte file");
  }
  const std::string pt = dir.write(
      "tile.tiff",
      tiff_file(16, 16, 32773, {{322, 4, 16}, {323, 4, 16}, {324, 4, kAtData}, {325, 4, 100000}}, std::string(100, '\0')));
  EXPECT_IO_ERROR(read_depth(pt), pt, "TIFF tile 0 of 1 declares 100000 bytes at offset");
  // A PackBits strip that decodes to fewer rows than it should: refused, naming the strip.
  const std::string ps =
      dir.write("short.tiff", tiff_file(64, 4, 32773, {{273, 4, kAtData}, {278, 4, 4}, {279, 4, 2}}, std::string("\x00\x07", 2)));
  EXPECT_IO_ERROR(read_depth(ps), ps, "cannot decode TIFF strip 0 of 1 (rows 0 to 3)");
}

TEST(ReaderLimits, TiffPixelLimit) {
  TempDir dir;
  const std::string p =
      dir.write("px.tiff", tiff_file(16, 16, 1, {{273, 4, kAtData}, {278, 4, 16}, {279, 4, 512}}, std::string(512, '\1')));
  EXPECT_EQ(read_depth(p).at(3, 3), 0x0101);
  ReadLimits small;
  small.max_pixels = 255;
  EXPECT_IO_ERROR(read_depth(p, small), p, "TIFF declares 16 x 16 pixels, more than the 255 pixels this reader accepts");
}
#endif

// ---- not files, and no memory --------------------------------------------------------------------

TEST(ReaderLimits, PathsThatAreNotRegularFiles) {
  TempDir dir;
  // A directory read as 2^63 - 1 bytes (ext4): std::length_error left the reader.
  for (const std::string name : {"d.ply", "d.pcd", "d.png", "d.tiff"}) {
    const std::string p = dir.path(name);
    std::filesystem::create_directory(p);
    const bool cloud = name == "d.ply" || name == "d.pcd";
    const std::string m = error_of([&] {
      if (cloud)
        read_cloud(p);
      else
        read_depth(p);
    });
    EXPECT_NE(m.find(p + ": cannot read"), std::string::npos) << m;
    EXPECT_NE(m.find("not a regular file (a directory)"), std::string::npos) << m;
  }
  // A FIFO: opening it waited for a writer, for ever.
  const std::string fifo = dir.path("f.pcd");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_BOUNDED_ERROR(run_bounded([&] { read_cloud(fifo); }, 256 * kMiB, 10), fifo,
                       "not a regular file (a device, pipe or socket)");
}

TEST(ReaderLimits, OutOfMemoryIsAGmappError) {
  if (GMAPP_TEST_SANITIZED) GTEST_SKIP() << "needs RLIMIT_AS, which a sanitizer's shadow memory does not allow";
  TempDir dir;
  // 4 GiB files (sparse: a valid header, then a hole) read by a process that may map 256 MiB more:
  // std::bad_alloc left the reader.
  const std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 100\n" + kXyz + "end_header\n";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"big.ply", ply}, {"big.pcd", pcd("x y z", "4 4 4", "F F F", 100, "binary")}, {"big.png", png_file(4, 4)}};
  for (const auto& [name, head] : files) {
    const std::string p = dir.write(name, head);
    std::filesystem::resize_file(p, std::uintmax_t{4} << 30);
    const Outcome o = run_bounded(
        [&] {
          if (name == "big.png")
            read_depth(p);
          else
            read_cloud(p);
        },
        256 * kMiB);
    const std::string kind = name == "big.ply" ? "PLY" : name == "big.pcd" ? "PCD" : "PNG";
    EXPECT_BOUNDED_ERROR(o, p, "out of memory reading the " + kind + " file");
  }
}

}  // namespace
}  // namespace gmapp::perception
