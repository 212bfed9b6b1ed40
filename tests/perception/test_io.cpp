// The perception readers: the real sensor files (read in place from $GMAPP_DATA_DIR, never copied),
// small files written here for every format variant, and malformed files.
#include <gtest/gtest.h>
#include <png.h>
#if GMAPP_HAVE_TIFF
#include <tiffio.h>
#endif
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/perception/io.hpp"
#include "io_test_support.hpp"

namespace gmapp::perception {
namespace {

namespace fs = std::filesystem;

// ---- helpers -------------------------------------------------------------------------------------

/// $GMAPP_DATA_DIR/<rel>, or nullopt with the reason when the data set is not there.
std::optional<std::string> data_file(const std::string& rel, std::string& why) {
  const char* d = std::getenv("GMAPP_DATA_DIR");
  if (!d || !*d) {
    why = "GMAPP_DATA_DIR is not set (it names the folder holding real/ and check/); real-data test skipped";
    return std::nullopt;
  }
  const fs::path p = fs::path(d) / rel;
  if (!fs::exists(p)) {
    why = "real-data file " + p.string() + " is missing; test skipped";
    return std::nullopt;
  }
  return p.string();
}
#define GMAPP_DATA(var, rel)              \
  std::string var;                        \
  {                                       \
    std::string why_;                     \
    const auto p_ = data_file(rel, why_); \
    if (!p_) GTEST_SKIP() << why_;        \
    var = *p_;                            \
  }

using test::error_of;
using test::put;
using test::TempDir;

/// LZF "compression" made of literal runs only (a valid LZF stream: control byte n < 32 = n+1 literals).
std::string lzf_literals(const std::string& raw) {
  std::string out;
  for (std::size_t i = 0; i < raw.size(); i += 32) {
    const std::size_t n = std::min<std::size_t>(32, raw.size() - i);
    out.push_back(static_cast<char>(n - 1));
    out.append(raw, i, n);
  }
  return out;
}

struct Stats {
  std::size_t n = 0, nan = 0, nonfinite = 0;
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
};
Stats stats(const PointCloud& c) {
  Stats s;
  s.n = c.size();
  const std::vector<float>* a[3] = {&c.x, &c.y, &c.z};
  for (std::size_t i = 0; i < c.size(); ++i) {
    bool finite = true;
    for (int k = 0; k < 3; ++k) {
      const float v = (*a[k])[i];
      if (std::isnan(v)) {
        ++s.nan;
        finite = false;
        break;
      }
      if (!std::isfinite(v)) finite = false;
    }
    if (!finite) {
      ++s.nonfinite;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      s.lo[k] = std::min(s.lo[k], (*a[k])[i]);
      s.hi[k] = std::max(s.hi[k], (*a[k])[i]);
    }
  }
  return s;
}

/// Counts and ranges as the data READMEs state them (rounded there, hence tol).
void expect_cloud(const PointCloud& c, std::size_t n, std::size_t nan, const float (&lo)[3], const float (&hi)[3], float tol) {
  const Stats s = stats(c);
  EXPECT_EQ(s.n, n);
  EXPECT_EQ(c.y.size(), n);
  EXPECT_EQ(c.z.size(), n);
  EXPECT_EQ(s.nan, nan);
  EXPECT_EQ(s.nonfinite, nan);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(s.lo[k], lo[k], tol) << "min of "
                                     << "xyz"[k];
    EXPECT_NEAR(s.hi[k], hi[k], tol) << "max of "
                                     << "xyz"[k];
  }
}

// ---- real point clouds ---------------------------------------------------------------------------

TEST(PlyRead, Hdl32BinaryLittleEndian) {
  GMAPP_DATA(p, "real/hdl32_scan_251370668.ply");
  const PointCloud c = read_ply(p);
  expect_cloud(c, 69088, 0, {-23.34f, -74.68f, -2.96f}, {19.03f, 8.92f, 10.80f}, 0.006f);
  EXPECT_EQ(c.width, 69088u);
  EXPECT_EQ(c.height, 1u);
  EXPECT_FALSE(c.organised());
}

TEST(PlyRead, StanfordBunnyAsciiWithListElement) {
  GMAPP_DATA(p, "real/stanford_bunny_bun000.ply");
  const PointCloud c = read_ply(p);
  expect_cloud(c, 40256, 0, {-0.0948f, 0.0357f, -0.0587f}, {0.0610f, 0.1879f, 0.0587f}, 6e-5f);
  EXPECT_FLOAT_EQ(c.x[0], -0.06325f);  // first data line: -0.06325 0.0359793 0.0420873
  EXPECT_FLOAT_EQ(c.y[0], 0.0359793f);
  EXPECT_FLOAT_EQ(c.z[0], 0.0420873f);
}

TEST(PlyRead, CheckSetHdl32Source) {
  GMAPP_DATA(p, "check/hdl32_scan_251371071.ply");
  const PointCloud c = read_cloud(p);
  expect_cloud(c, 69792, 0, {-23.76f, -52.00f, -3.02f}, {18.48f, 6.51f, 9.17f}, 0.006f);
}

TEST(PcdRead, Hdl32Binary) {
  GMAPP_DATA(p, "real/hdl32_scan_251370668.pcd");
  const PointCloud c = read_pcd(p);
  expect_cloud(c, 69088, 0, {-23.34f, -74.68f, -2.96f}, {19.03f, 8.92f, 10.80f}, 0.006f);
  EXPECT_EQ(c.width, 69088u);
  EXPECT_EQ(c.height, 1u);
  EXPECT_EQ(c.viewpoint.rotor.w, 1.0f);
  EXPECT_EQ(c.viewpoint.translation.x, 0.0f);
}

TEST(PcdRead, Hdl32PcdAndPlyGiveIdenticalArrays) {
  GMAPP_DATA(pcd, "real/hdl32_scan_251370668.pcd");
  GMAPP_DATA(ply, "real/hdl32_scan_251370668.ply");
  const PointCloud a = read_cloud(pcd), b = read_cloud(ply);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.x.data(), b.x.data(), a.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(a.y.data(), b.y.data(), a.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(a.z.data(), b.z.data(), a.size() * sizeof(float)), 0);
}

TEST(PcdRead, PclOpenniBinaryCompressedOrganised) {
  GMAPP_DATA(p, "real/pcl_openni_frame_20121214T142255.814212.pcd");
  const PointCloud c = read_pcd(p);
  expect_cloud(c, 307200, 35625, {-0.910f, -0.724f, 0.671f}, {0.618f, 0.322f, 1.713f}, 6e-4f);
  EXPECT_EQ(c.width, 640u);
  EXPECT_EQ(c.height, 480u);
  EXPECT_TRUE(c.organised());
  // VIEWPOINT 0 0 0 0 1 0 0: 180 degrees about x.
  EXPECT_EQ(c.viewpoint.rotor.w, 0.0f);
  EXPECT_EQ(c.viewpoint.rotor.x, 1.0f);
  EXPECT_EQ(c.viewpoint.rotor.y, 0.0f);
  EXPECT_EQ(c.viewpoint.rotor.z, 0.0f);
}

TEST(PcdRead, CheckSetPclOpenniBinaryCompressed) {
  GMAPP_DATA(p, "check/pcl_openni_frame_20121214T142256.332395.pcd");
  const PointCloud c = read_cloud(p);
  expect_cloud(c, 307200, 35872, {-0.909f, -0.724f, 0.666f}, {0.606f, 0.322f, 1.713f}, 6e-4f);
  EXPECT_EQ(c.width, 640u);
  EXPECT_EQ(c.height, 480u);
}

TEST(PcdRead, MinCutAsciiOldVersionSpelling) {
  GMAPP_DATA(p, "real/pcl_min_cut_segmentation_tutorial.pcd");
  const PointCloud c = read_pcd(p);
  expect_cloud(c, 9311, 0, {64.80f, -22.19f, -0.10f}, {72.80f, -14.93f, 1.68f}, 0.006f);
}

// ---- real depth images ---------------------------------------------------------------------------

struct DepthStats {
  std::size_t valid = 0;
  std::uint16_t lo = 0, hi = 0;
  double median_raw = 0;
};
DepthStats depth_stats(const DepthImage& d) {
  DepthStats s;
  std::vector<std::uint16_t> v;
  for (std::uint16_t r : d.data)
    if (r != 0) v.push_back(r);
  s.valid = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.lo = v.front();
  s.hi = v.back();
  s.median_raw = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  return s;
}
/// README values: valid count, depth min / max / median in metres (3 decimals).
void expect_depth(const DepthImage& d, std::size_t valid, double scale, double lo, double hi, double median) {
  EXPECT_EQ(d.width, 640u);
  EXPECT_EQ(d.height, 480u);
  ASSERT_EQ(d.data.size(), 640u * 480u);
  const DepthStats s = depth_stats(d);
  EXPECT_EQ(s.valid, valid);
  EXPECT_EQ(d.data.size() - s.valid, 640u * 480u - valid);
  EXPECT_NEAR(s.lo * scale, lo, 0.0006);
  EXPECT_NEAR(s.hi * scale, hi, 0.0006);
  EXPECT_NEAR(s.median_raw * scale, median, 0.0015);
}

TEST(DepthRead, SevenScenesPng) {
  GMAPP_DATA(p, "real/7scenes_redkitchen_frame-000150.depth.png");
  expect_depth(read_depth(p), 270326, 0.001, 0.939, 2.857, 1.800);
}
TEST(DepthRead, Sun3dPng) {
  GMAPP_DATA(p, "real/sun3d_mit76studyroom_frame-000000.depth.png");
  const DepthImage d = read_depth(p);
  expect_depth(d, 266305, 0.001, 1.445, 7.835, 3.120);
  std::vector<std::uint16_t> v(d.data);
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  EXPECT_EQ(v.size(), 186u + 1u);  // 186 distinct depths, and 0
}
TEST(DepthRead, TumPng) {
  GMAPP_DATA(p, "real/tum_rgbd_open3d_TUM_depth.png");
  const DepthImage d = read_depth(p);
  expect_depth(d, 248250, 1.0 / 5000.0, 1.464, 9.331, 2.415);
  const DepthStats s = depth_stats(d);
  EXPECT_EQ(s.lo, 7320);
  EXPECT_EQ(s.hi, 46655);
}
TEST(DepthRead, PclOpenniPackBitsTiff) {
  GMAPP_DATA(p, "real/pcl_openni_frame_20121214T142255.814212_depth.tiff");
  expect_depth(read_depth(p), 271575, 0.001, 0.671, 1.713, 0.878);
}
TEST(DepthRead, CheckSetNvbloxPng) {
  GMAPP_DATA(p, "check/nvblox_human_depth_image_1.png");
  expect_depth(read_depth(p), 280951, 0.001, 0.570, 32.307, 2.189);
}
TEST(DepthRead, CheckSetPclOpenniTiff) {
  GMAPP_DATA(p, "check/pcl_openni_frame_20121214T142256.332395_depth.tiff");
  expect_depth(read_depth(p), 271328, 0.001, 0.666, 1.713, 0.875);
}

void expect_reproduces(const std::string& tiff, const std::string& pcd) {
  const DepthImage d = read_depth(tiff);
  const PointCloud b = back_project(d, parse_intrinsics("525,525,320,240"), 0.001f);
  const PointCloud c = read_pcd(pcd);
  ASSERT_EQ(b.width, c.width);
  ASSERT_EQ(b.height, c.height);
  ASSERT_EQ(b.size(), c.size());
  double worst = 0;
  std::size_t nan_mismatch = 0, nan = 0;
  const std::vector<float>* pb[3] = {&b.x, &b.y, &b.z};
  const std::vector<float>* pc[3] = {&c.x, &c.y, &c.z};
  for (std::size_t i = 0; i < b.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const float u = (*pb[k])[i], v = (*pc[k])[i];
      if (std::isnan(u) != std::isnan(v)) ++nan_mismatch;
      if (std::isnan(u)) {
        nan += k == 0;
        continue;
      }
      if (!std::isnan(v)) worst = std::max(worst, std::fabs(static_cast<double>(u) - v));
    }
  EXPECT_EQ(nan_mismatch, 0u);
  EXPECT_EQ(nan, b.size() - depth_stats(d).valid);
  EXPECT_LE(worst, 1e-6) << "max |depth→cloud − PCD| = " << worst << " m";
  std::printf("  %s: max |back_project - pcd| = %.3g m over %zu points, %zu NaN\n", fs::path(tiff).filename().c_str(), worst,
              b.size(), nan);
}

TEST(DepthCloud, ReproducesBothPclPairs) {
  GMAPP_DATA(t1, "real/pcl_openni_frame_20121214T142255.814212_depth.tiff");
  GMAPP_DATA(c1, "real/pcl_openni_frame_20121214T142255.814212.pcd");
  GMAPP_DATA(t2, "check/pcl_openni_frame_20121214T142256.332395_depth.tiff");
  GMAPP_DATA(c2, "check/pcl_openni_frame_20121214T142256.332395.pcd");
  expect_reproduces(t1, c1);
  expect_reproduces(t2, c2);
}

// ---- synthetic files: format variants ---------------------------------------------------------

TEST(PlyRead, AsciiPropertyOrderListsAndTypes) {
  TempDir dir;
  const std::string p = dir.write("a.ply",
                                  "ply\r\nformat ascii 1.0\r\ncomment hi\r\nobj_info x\r\n"
                                  "element face 2\r\nproperty list uchar int vertex_indices\r\nproperty float q\r\n"
                                  "element vertex 3\r\nproperty double z\r\nproperty uchar red\r\n"
                                  "property list ushort float junk\r\nproperty float x\r\nproperty int y\r\n"
                                  "element edge 1\r\nproperty int a\r\n"
                                  "end_header\r\n"
                                  "3 0 1 2 7.5\r\n0 1\r\n"
                                  "1.5 255 2 9 9 -1 4\r\n"
                                  "+2.5e0 0 0 3.25 -5\r\n"
                                  "nan 1 1 7 0.5 6\r\n"
                                  "not-read-at-all\r\n");
  const PointCloud c = read_ply(p);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.x[0], -1.0f);
  EXPECT_EQ(c.y[0], 4.0f);
  EXPECT_EQ(c.z[0], 1.5f);
  EXPECT_EQ(c.x[1], 3.25f);
  EXPECT_EQ(c.y[1], -5.0f);
  EXPECT_EQ(c.z[1], 2.5f);
  EXPECT_EQ(c.x[2], 0.5f);
  EXPECT_TRUE(std::isnan(c.z[2]));  // readers keep invalid points
}

std::string binary_ply(bool big) {
  std::string h = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\nelement face 2\nproperty list uchar int vertex_indices\nproperty short s\n"
                  "element vertex 2\nproperty float nx\nproperty double y\nproperty list int uchar l\n"
                  "property float x\nproperty float z\nend_header\n";
  put<std::uint8_t>(h, 3);
  for (int i = 0; i < 3; ++i) put<std::int32_t>(h, i, big);
  put<std::int16_t>(h, -7, big);
  put<std::uint8_t>(h, 0);
  put<std::int16_t>(h, 9, big);
  for (int v = 0; v < 2; ++v) {
    put<float>(h, 100.0f, big);
    put<double>(h, 0.25 + v, big);
    put<std::int32_t>(h, v + 1, big);
    for (int k = 0; k <= v; ++k) put<std::uint8_t>(h, 0xAB);
    put<float>(h, -1.5f - v, big);
    put<float>(h, 8.0f * (v + 1), big);
  }
  return h;
}

TEST(PlyRead, BinaryBothEndiansWithListsBeforeAndInVertex) {
  TempDir dir;
  for (bool big : {false, true}) {
    const PointCloud c = read_ply(dir.write(big ? "be.ply" : "le.ply", binary_ply(big)));
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.x[0], -1.5f);
    EXPECT_EQ(c.y[0], 0.25f);
    EXPECT_EQ(c.z[0], 8.0f);
    EXPECT_EQ(c.x[1], -2.5f);
    EXPECT_EQ(c.y[1], 1.25f);
    EXPECT_EQ(c.z[1], 16.0f);
  }
}

TEST(PcdRead, AsciiFieldOrderCountsOrganisedViewpoint) {
  TempDir dir;
  const std::string p = dir.write("a.pcd",
                                  "# .PCD v0.7\nVERSION 0.7\nFIELDS normal z rgb x y\nSIZE 4 8 4 4 2\nTYPE F F U F I\n"
                                  "COUNT 3 1 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 1 2 3 0 0 0 2\nPOINTS 4\nDATA ascii\n"
                                  "0 0 1  5   42 1 2\n0 0 1 6 42 3 4\n"
                                  "0 0 1 nan 0 nan nan\n"
                                  "0 0 1 7e-1 1 -1 -2\n");
  const PointCloud c = read_pcd(p);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c.width, 2u);
  EXPECT_EQ(c.height, 2u);
  EXPECT_EQ(c.x[0], 1.0f);
  EXPECT_EQ(c.y[0], 2.0f);
  EXPECT_EQ(c.z[0], 5.0f);
  EXPECT_EQ(c.x[1], 3.0f);
  EXPECT_TRUE(std::isnan(c.x[2]));
  EXPECT_FLOAT_EQ(c.z[3], 0.7f);
  EXPECT_EQ(c.y[3], -2.0f);
  EXPECT_EQ(c.viewpoint.translation.x, 1.0f);
  EXPECT_EQ(c.viewpoint.translation.z, 3.0f);
  EXPECT_EQ(c.viewpoint.rotor.z, 1.0f);  // normalised
}

TEST(PcdRead, Version05HeaderWithoutSizeTypeWidth) {
  TempDir dir;
  const PointCloud c = read_pcd(dir.write("old.pcd", "VERSION .5\nCOLUMNS x y z\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n"));
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.width, 2u);
  EXPECT_EQ(c.height, 1u);
  EXPECT_EQ(c.z[1], 6.0f);
}

/// 3 points with fields y (F8), pad (U1, COUNT 3), x (F4), z (I2).
std::string pcd_header(const char* data, std::uint64_t points = 3) {
  return "VERSION 0.7\nFIELDS y _ x z\nSIZE 8 1 4 2\nTYPE F U F I\nCOUNT 1 3 1 1\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nPOINTS " + std::to_string(points) + "\nDATA " + data + "\n";
}
const double kY[3] = {0.5, -1.25, 1e3};
const float kX[3] = {1.0f, 2.0f, -3.5f};
const std::int16_t kZ[3] = {-4, 0, 32000};

TEST(PcdRead, BinaryMixedTypes) {
  TempDir dir;
  std::string s = pcd_header("binary");
  for (int i = 0; i < 3; ++i) {
    put<double>(s, kY[i]);
    s += "abc";
    put<float>(s, kX[i]);
    put<std::int16_t>(s, kZ[i]);
  }
  const PointCloud c = read_pcd(dir.write("b.pcd", s));
  ASSERT_EQ(c.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(c.x[i], kX[i]);
    EXPECT_EQ(c.y[i], static_cast<float>(kY[i]));
    EXPECT_EQ(c.z[i], static_cast<float>(kZ[i]));
  }
}

std::string compressed_payload() {
  std::string raw;
  for (int i = 0; i < 3; ++i) put<double>(raw, kY[i]);
  for (int i = 0; i < 9; ++i) raw += static_cast<char>('a' + i);
  for (int i = 0; i < 3; ++i) put<float>(raw, kX[i]);
  for (int i = 0; i < 3; ++i) put<std::int16_t>(raw, kZ[i]);
  return raw;
}

TEST(PcdRead, BinaryCompressedFieldsOneAfterAnother) {
  TempDir dir;
  const std::string raw = compressed_payload();
  const std::string z = lzf_literals(raw);
  std::string s = pcd_header("binary_compressed");
  put<std::uint32_t>(s, static_cast<std::uint32_t>(z.size()));
  put<std::uint32_t>(s, static_cast<std::uint32_t>(raw.size()));
  s += z;
#if !GMAPP_HAVE_LZF
  const std::string p = dir.write("c.pcd", s);
  EXPECT_IO_ERROR(read_pcd(p), p, "built without liblzf (GMAPP_WITH_LZF=OFF)");
  return;
#endif
  const PointCloud c = read_pcd(dir.write("c.pcd", s));
  ASSERT_EQ(c.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(c.x[i], kX[i]);
    EXPECT_EQ(c.y[i], static_cast<float>(kY[i]));
    EXPECT_EQ(c.z[i], static_cast<float>(kZ[i]));
  }
}

TEST(PcdRead, ReadCloudByExtension) {
  TempDir dir;
  const std::string body =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
      "POINTS 1\nDATA ascii\n1 2 3\n";
  EXPECT_EQ(read_cloud(dir.write("UP.PCD", body)).size(), 1u);
  EXPECT_EQ(read_cloud(dir.write("v.Ply",
                                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                 "property float y\nproperty float z\nend_header\n1 2 3\n"))
                .z[0],
            3.0f);
  const std::string other = dir.write("cloud.xyz", body);
  EXPECT_IO_ERROR(read_cloud(other), other, "extension");
}

// ---- synthetic depth images ------------------------------------------------------------------

void write_png(const std::string& path, std::uint32_t w, std::uint32_t h, png_uint_32 format,
               const std::vector<std::uint16_t>& px) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  img.width = w;
  img.height = h;
  img.format = format;
  ASSERT_NE(png_image_write_to_file(&img, path.c_str(), 0, px.data(), 0, nullptr), 0) << img.message;
}

TEST(DepthRead, SixteenBitPngRoundTrip) {
  TempDir dir;
  // png_image writes 16-bit "linear" gray as-is (sBIT/gAMA aside): the raw values must come back.
  std::vector<std::uint16_t> px(5 * 3);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint16_t>(i * 4099u + (i == 3 ? 0 : 1));
  px[3] = 0;
  const std::string p = dir.path("d.png");
  write_png(p, 5, 3, PNG_FORMAT_LINEAR_Y, px);
  const DepthImage d = read_depth(p);
  ASSERT_EQ(d.width, 5u);
  ASSERT_EQ(d.height, 3u);
  EXPECT_EQ(d.data, px);
  EXPECT_EQ(d.at(3, 0), 0);
  EXPECT_EQ(d.at(1, 2), px[11]);
}

#if GMAPP_HAVE_TIFF
void write_tiff(const std::string& path, std::uint32_t w, std::uint32_t h, int bits, bool tiled, std::uint16_t compression,
                const std::vector<std::uint16_t>& px) {
  TIFF* t = TIFFOpen(path.c_str(), "w");
  ASSERT_NE(t, nullptr);
  TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
  TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
  TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, bits);
  TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
  TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
  TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
  TIFFSetField(t, TIFFTAG_COMPRESSION, compression);
  if (tiled) {
    TIFFSetField(t, TIFFTAG_TILEWIDTH, 16);
    TIFFSetField(t, TIFFTAG_TILELENGTH, 16);
    std::vector<std::uint16_t> tile(16 * 16);
    for (std::uint32_t y0 = 0; y0 < h; y0 += 16)
      for (std::uint32_t x0 = 0; x0 < w; x0 += 16) {
        std::fill(tile.begin(), tile.end(), 0);
        for (std::uint32_t y = y0; y < std::min(h, y0 + 16); ++y)
          for (std::uint32_t x = x0; x < std::min(w, x0 + 16); ++x) tile[(y - y0) * 16 + (x - x0)] = px[y * w + x];
        TIFFWriteTile(t, tile.data(), x0, y0, 0, 0);
      }
  } else {
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 2);
    std::vector<unsigned char> row(static_cast<std::size_t>(w) * 2);
    for (std::uint32_t v = 0; v < h; ++v) {
      if (bits == 16)
        std::memcpy(row.data(), px.data() + static_cast<std::size_t>(v) * w, row.size());
      else
        for (std::uint32_t u = 0; u < w; ++u) row[u] = static_cast<unsigned char>(px[v * w + u]);
      TIFFWriteScanline(t, row.data(), v, 0);
    }
  }
  TIFFClose(t);
}

TEST(DepthRead, TiffStripsAndTilesAnyCompression) {
  TempDir dir;
  const std::uint32_t w = 37, h = 21;
  std::vector<std::uint16_t> px(w * h);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint16_t>((i * 7919u) % 65536u);
  px[5] = 0;
  struct Case {
    const char* name;
    bool tiled;
    std::uint16_t compression;
  } cases[] = {{"none.tif", false, COMPRESSION_NONE},
               {"packbits.tiff", false, COMPRESSION_PACKBITS},
               {"lzw.TIF", false, COMPRESSION_LZW},
               {"deflate_tiled.tiff", true, COMPRESSION_ADOBE_DEFLATE}};
  for (const Case& k : cases) {
    const std::string p = dir.path(k.name);
    write_tiff(p, w, h, 16, k.tiled, k.compression, px);
    const DepthImage d = read_depth(p);
    EXPECT_EQ(d.width, w) << k.name;
    EXPECT_EQ(d.height, h) << k.name;
    EXPECT_EQ(d.data, px) << k.name;
  }
}

#else
TEST(DepthRead, TiffWithoutLibtiffSaysSo) {
  TempDir dir;
  const std::string p = dir.write("depth.tiff", "II*\0");
  EXPECT_IO_ERROR(read_depth(p), p, "built without libtiff (GMAPP_WITH_TIFF=OFF)");
}
#endif

TEST(DepthCloud, BackProjectFormulaAndNaN) {
  DepthImage d;
  d.width = 3;
  d.height = 2;
  d.data = {1000, 0, 2000, 500, 1500, 0};
  const PointCloud c = back_project(d, Intrinsics{500.0f, 250.0f, 1.0f, 0.5f}, 0.001f);
  ASSERT_EQ(c.size(), 6u);
  EXPECT_EQ(c.width, 3u);
  EXPECT_EQ(c.height, 2u);
  EXPECT_TRUE(c.organised());
  EXPECT_FLOAT_EQ(c.z[0], 1.0f);
  EXPECT_FLOAT_EQ(c.x[0], (0 - 1.0f) * 1.0f / 500.0f);
  EXPECT_FLOAT_EQ(c.y[0], (0 - 0.5f) * 1.0f / 250.0f);
  EXPECT_TRUE(std::isnan(c.x[1]) && std::isnan(c.y[1]) && std::isnan(c.z[1]));
  EXPECT_FLOAT_EQ(c.x[2], (2 - 1.0f) * 2.0f / 500.0f);
  EXPECT_FLOAT_EQ(c.y[4], (1 - 0.5f) * 1.5f / 250.0f);
  EXPECT_TRUE(std::isnan(c.z[5]));
  EXPECT_THROW(back_project(d, Intrinsics{0, 1, 0, 0}, 0.001f), Error);
  EXPECT_THROW(back_project(d, Intrinsics{1, 1, 0, 0}, 0.0f), Error);
}

TEST(DepthCloud, ParseIntrinsics) {
  const Intrinsics k = parse_intrinsics("525, 525.5,319.5 ,2.4e2");
  EXPECT_EQ(k.fx, 525.0f);
  EXPECT_EQ(k.fy, 525.5f);
  EXPECT_EQ(k.cx, 319.5f);
  EXPECT_EQ(k.cy, 240.0f);
  for (const char* bad : {"", "525,525,320", "525,525,320,240,1", "a,525,320,240", "525,,320,240", "0,525,320,240",
                          "525,-1,320,240", "525,525,nan,240", "525,525,320,240x"}) {
    const std::string m = error_of([&] { parse_intrinsics(bad); });
    EXPECT_FALSE(m.empty()) << bad;
    EXPECT_NE(m.find("\"" + std::string(bad) + "\""), std::string::npos) << m;
  }
}

// ---- malformed files ---------------------------------------------------------------------------

TEST(ReaderErrors, MissingFile) {
  for (const char* f : {"/nonexistent/a.ply", "/nonexistent/a.pcd"}) EXPECT_IO_ERROR(read_cloud(f), f, "cannot open");
  for (const char* f : {"/nonexistent/a.png", "/nonexistent/a.tiff"}) EXPECT_IO_ERROR(read_depth(f), f, "cannot");
}

TEST(ReaderErrors, PlyMalformed) {
  TempDir dir;
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  struct Case {
    const char* name;
    std::string bytes;
    const char* words;
  };
  std::string trunc = "ply\nformat binary_little_endian 1.0\nelement vertex 10\n" + xyz + "end_header\n";
  trunc += std::string(5 * 12, '\0');
  std::string list_trunc =
      "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uchar int i\n"
      "element vertex 1\n" +
      xyz + "end_header\n";
  list_trunc += '\xff';
  list_trunc += std::string(40, '\0');
  const std::vector<Case> cases = {
      {"empty.ply", "", "not a PLY"},
      {"magic.ply", "plx\nformat ascii 1.0\nend_header\n", "not a PLY"},
      {"noformat.ply", "ply\nelement vertex 1\n" + xyz + "end_header\n1 2 3\n", "no format"},
      {"noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz, "end_header"},
      {"badformat.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"},
      {"badtype.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n", "property type"},
      {"orphan.ply", "ply\nformat ascii 1.0\nproperty float x\nend_header\n", "before any element"},
      {"badline.ply", "ply\nformat ascii 1.0\nelemnt vertex 1\nend_header\n", "unknown header line"},
      {"badcount.ply", "ply\nformat ascii 1.0\nelement vertex -3\n" + xyz + "end_header\n", "element <name> <count>"},
      {"novertex.ply", "ply\nformat ascii 1.0\nelement face 0\nend_header\n", "no vertex element"},
      {"noz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
       "no z property"},
      {"trunc.ply", trunc, "10 vertices"},
      {"listtrunc.ply", list_trunc, "truncated"},
      {"fewlines.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz + "end_header\n1 2 3\n4 5 6\n7 8\n",
       "ends in element \"vertex\" at item 2 of 3"},
      {"nan.ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz + "end_header\n1 two 3\n", "not a number"},
      {"huge.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n" + xyz + "end_header\n" + std::string(24, '\0'),
       "4000000000 vertices"},
      {"huge2.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000000000\n" + xyz + "end_header\n",
       "more than 2^32"},
      {"hugeelem.ply",
       "ply\nformat binary_little_endian 1.0\nelement junk 18446744073709551615\nproperty int a\n"
       "element vertex 1\n" +
           xyz + "end_header\n" + std::string(12, '\0'),
       "only"},
      {"hugeascii.ply", "ply\nformat ascii 1.0\nelement vertex 3000000000\n" + xyz + "end_header\n1 2 3\n",
       "3000000000 vertices"},
  };
  for (const Case& k : cases) {
    const std::string p = dir.write(k.name, k.bytes);
    EXPECT_IO_ERROR(read_ply(p), p, k.words);
  }
}

TEST(ReaderErrors, PcdMalformed) {
  TempDir dir;
  const std::string ok = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  std::string trunc = ok + "WIDTH 10\nHEIGHT 1\nPOINTS 10\nDATA binary\n" + std::string(119, '\0');
  const std::string raw = compressed_payload();
  const std::string z = lzf_literals(raw);
  auto compressed = [&](std::uint32_t csize, std::uint32_t usize, const std::string& body) {
    std::string s = pcd_header("binary_compressed");
    put<std::uint32_t>(s, csize);
    put<std::uint32_t>(s, usize);
    return s + body;
  };
  const auto zs = static_cast<std::uint32_t>(z.size()), rs = static_cast<std::uint32_t>(raw.size());
  std::string bad_lzf = z;
  bad_lzf[0] = static_cast<char>(0xE0);  // a back-reference before the start of the output
  struct Case {
    const char* name;
    std::string bytes;
    const char* words;
  };
  const std::vector<Case> cases = {
    {"empty.pcd", "", "not a PCD"},
    {"nodata.pcd", ok + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", "no DATA line"},
    {"nofields.pcd", "VERSION 0.7\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n", "no FIELDS"},
    {"version.pcd", "VERSION 0.9\n" + ok.substr(12) + "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n", "version"},
    {"garbage.pcd", "VERSION 0.7\nFIELDS x y z\nhello world\nDATA ascii\n", "unknown header line"},
    {"datatype.pcd", ok + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary_lz4\n", "unknown DATA type"},
    {"sizes.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n", "SIZE has 2"},
    {"size3.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n", "SIZE"},
    {"f2.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n", "TYPE F and SIZE 2"},
    {"type.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nWIDTH 1\nPOINTS 1\nDATA binary\n", "TYPE"},
    {"noy.pcd", "VERSION 0.7\nFIELDS x z\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA binary\n" + std::string(8, 0),
     "no y field"},
    {"count.pcd", ok + "WIDTH 3\nHEIGHT 2\nPOINTS 5\nDATA ascii\n", "not WIDTH x HEIGHT"},
    {"width.pcd", ok + "WIDTH -1\nPOINTS 1\nDATA ascii\n", "WIDTH <non-negative integer>"},
    {"viewpoint.pcd", ok + "WIDTH 1\nVIEWPOINT 0 0 0 1 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n", "VIEWPOINT"},
    {"zeroq.pcd", ok + "WIDTH 1\nVIEWPOINT 0 0 0 0 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n", "quaternion"},
    {"trunc.pcd", trunc, "truncated payload"},
    {"asciishort.pcd", ok + "WIDTH 3\nPOINTS 3\nDATA ascii\n1 2 3\n4 5 6\n7 8\n", "ends at point 2 of 3"},
    {"asciinum.pcd", ok + "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3x\n", "not a number"},
    {"huge.pcd", ok + "WIDTH 4000000000\nHEIGHT 4000000000\nPOINTS 16000000000000000000\nDATA binary\n" + std::string(12, '\0'),
     "truncated payload"},
    {"hugeascii.pcd", ok + "WIDTH 100000000\nPOINTS 100000000\nDATA ascii\n1 2 3\n", "only"},
    {"nosizes.pcd", pcd_header("binary_compressed") + "abc", "no size words"},
    {"usize.pcd", compressed(zs, rs + 4, z), "LZF size mismatch"},
    {"csize.pcd", compressed(zs + 100, rs, z), "truncated payload"},
#if GMAPP_HAVE_LZF
    {"corrupt.pcd", compressed(zs, rs, bad_lzf), "corrupt LZF"},
    {"shortlzf.pcd", compressed(zs - 10, rs, z), "decompresses to"},
#endif
    {"ratio.pcd",
     "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000000\nPOINTS 100000000\nDATA binary_compressed\n" +
         [] {
           std::string s;
           put<std::uint32_t>(s, 4);
           put<std::uint32_t>(s, 1200000000u);
           return s + "abcd";
         }(),
     "more than LZF can produce"},
  };
  for (const Case& k : cases) {
    const std::string p = dir.write(k.name, k.bytes);
    EXPECT_IO_ERROR(read_pcd(p), p, k.words);
  }
}

TEST(ReaderErrors, DepthMalformed) {
  TempDir dir;
  // 8-bit gray and 16-bit RGB PNGs are not depth images.
  const std::string p8 = dir.path("eight.png");
  write_png(p8, 4, 4, PNG_FORMAT_GRAY, std::vector<std::uint16_t>(16, 0));  // 16 bytes are enough for 8-bit
  EXPECT_IO_ERROR(read_depth(p8), p8, "not a 16-bit single-channel PNG (bit depth 8");
  const std::string prgb = dir.path("rgb.png");
  write_png(prgb, 4, 4, PNG_FORMAT_LINEAR_RGB, std::vector<std::uint16_t>(48, 7));
  EXPECT_IO_ERROR(read_depth(prgb), prgb, "not a 16-bit single-channel PNG");
  // A good 16-bit PNG cut short, and one with a corrupt byte in the image data.
  const std::string good = dir.path("good.png");
  std::vector<std::uint16_t> px(64 * 64);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint16_t>(i * 2654435761u >> 16);
  write_png(good, 64, 64, PNG_FORMAT_LINEAR_Y, px);
  std::string bytes;
  {
    std::ifstream f(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  ASSERT_GT(bytes.size(), 200u);
  const std::string cut = dir.write("cut.png", bytes.substr(0, bytes.size() / 2));
  EXPECT_IO_ERROR(read_depth(cut), cut, "cannot decode PNG");
  const std::string hdr = dir.write("hdr.png", bytes.substr(0, 20));
  EXPECT_IO_ERROR(read_depth(hdr), hdr, "cannot decode PNG");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x5a);
  const std::string crcp = dir.write("crc.png", flipped);
  EXPECT_IO_ERROR(read_depth(crcp), crcp, "cannot decode PNG");
  const std::string notpng = dir.write("text.png", "hello, this is not a PNG at all");
  EXPECT_IO_ERROR(read_depth(notpng), notpng, "not a PNG");
  // A PNG header declaring 1e6 x 1e6 pixels (valid CRC): refused before any allocation.
  std::string huge = bytes.substr(0, 33);
  const unsigned char dims[8] = {0x00, 0x0F, 0x42, 0x40, 0x00, 0x0F, 0x42, 0x40};
  std::memcpy(huge.data() + 16, dims, 8);
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(huge.data() + 12), 17);
  for (int i = 0; i < 4; ++i) huge[29 + i] = static_cast<char>((crc >> (24 - 8 * i)) & 0xff);
  huge += bytes.substr(33);  // the original chunks after IHDR
  const std::string hugep = dir.write("huge.png", huge);
  EXPECT_IO_ERROR(read_depth(hugep), hugep, "1000000 x 1000000 pixels");
#if GMAPP_HAVE_TIFF
  // TIFF: 8-bit, truncated, not a TIFF.
  const std::string t8 = dir.path("eight.tiff");
  write_tiff(t8, 8, 4, 8, false, COMPRESSION_NONE, std::vector<std::uint16_t>(32, 3));
  EXPECT_IO_ERROR(read_depth(t8), t8, "not a 16-bit unsigned single-channel TIFF (8 bits");
  const std::string tgood = dir.path("good.tiff");
  write_tiff(tgood, 64, 64, 16, false, COMPRESSION_PACKBITS, px);
  std::string tb;
  {
    std::ifstream f(tgood, std::ios::binary);
    tb.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  const std::string tcut = dir.write("cut.tiff", tb.substr(0, tb.size() / 3));
  EXPECT_IO_ERROR(read_depth(tcut), tcut, "TIFF");
  const std::string ttext = dir.write("text.tif", "this is not a TIFF file");
  EXPECT_IO_ERROR(read_depth(ttext), ttext, "cannot read TIFF");
#endif
  const std::string other = dir.write("depth.jpg", "x");
  EXPECT_IO_ERROR(read_depth(other), other, "extension");
}

}  // namespace
}  // namespace gmapp::perception
