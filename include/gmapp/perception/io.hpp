// gmapp/perception/io.hpp — point clouds and depth images from files.
//
//   PointCloud c = perception::read_cloud("scan.pcd");           // .ply or .pcd by extension
//   DepthImage d = perception::read_depth("frame.png");          // 16-bit PNG or TIFF
//   PointCloud p = perception::back_project(d, {525, 525, 320, 240}, 0.001f);
//
// Every reader throws gmapp::Error naming the file and the problem (missing, truncated, bad header,
// counts that do not match, sizes beyond what the file can hold or ReadLimits allows, out of
// memory) and never reads past its data; no other exception leaves a reader.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gmapp/perception/point_cloud.hpp"

namespace gmapp::perception {

/// What a file may declare, checked from its header before anything is allocated or decoded; a file
/// beyond a limit is refused with a gmapp::Error naming the file, the declared value and the limit.
/// The defaults accept every real sensor file of the data set by a wide margin (docs/perception.md,
/// "Limits"). Besides these, fixed rules tie every declared size to the file's own size: the PLY
/// elements up to the vertex element, and the PCD points, only as many items as the bytes after
/// the header can hold (an ascii value takes at least 2 bytes, a binary item its size); a PLY
/// element whose items have no properties (0 bytes each) at most one item per byte of the file; an
/// image (and a TIFF tile) at most 4096 decoded bytes per byte of the file, plus 64 KiB; a PCD
/// binary_compressed block at most what LZF can expand its bytes to (88:1); every PNG chunk and
/// every TIFF strip or tile within the file.
struct ReadLimits {
  /// Points a cloud may have (PLY vertices, PCD POINTS): 2^28, 3 GiB as float x, y, z.
  std::uint64_t max_points = std::uint64_t{1} << 28;
  /// Pixels a depth image may have (width x height; also the pixels of one TIFF tile): 2^28,
  /// 512 MiB of uint16.
  std::uint64_t max_pixels = std::uint64_t{1} << 28;
  /// Bytes a PNG chunk other than IDAT may declare: 8 MiB (libpng's default is 8,000,000). The
  /// reader skips every ancillary chunk (text, ICC profile, EXIF, ...) without reading it into memory
  /// or decompressing it; a longer one is refused, as is any chunk longer than the rest of the file.
  std::uint32_t max_png_chunk_bytes = 8u << 20;
};

/// PLY: ascii, binary_little_endian, binary_big_endian; the vertex element's x, y, z (float or
/// double, any position among its properties); other properties and elements are skipped.
PointCloud read_ply(const std::string& path, const ReadLimits& limits = {});
/// PCD v0.7 (and the 0.5/0.6 headers): DATA ascii, binary, binary_compressed (LZF); any field
/// order, COUNT > 1 fields, organised or not; VIEWPOINT into PointCloud::viewpoint.
PointCloud read_pcd(const std::string& path, const ReadLimits& limits = {});
/// By extension (.ply, .pcd; case-insensitive).
PointCloud read_cloud(const std::string& path, const ReadLimits& limits = {});

/// A 16-bit depth image: raw values, row-major; 0 = no measurement.
struct DepthImage {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint16_t> data;
  std::uint16_t at(std::uint32_t u, std::uint32_t v) const { return data[static_cast<std::size_t>(v) * width + u]; }
};
/// 16-bit single-channel PNG (libpng) or TIFF (libtiff; any compression it decodes), by extension.
DepthImage read_depth(const std::string& path, const ReadLimits& limits = {});

/// Pinhole intrinsics, pixels.
struct Intrinsics {
  float fx = 0, fy = 0, cx = 0, cy = 0;
};
/// Parses "fx,fy,cx,cy". Throws gmapp::Error naming the text.
Intrinsics parse_intrinsics(const std::string& text);

/// z = raw · scale, x = (u − cx) z / fx, y = (v − cy) z / fy, in the camera frame; an organised
/// cloud with NaN where raw = 0. Throws on fx, fy <= 0 or scale <= 0.
PointCloud back_project(const DepthImage& d, const Intrinsics& k, float scale);

}  // namespace gmapp::perception
