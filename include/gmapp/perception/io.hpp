// gmapp/perception/io.hpp — point clouds and depth images from files.
//
//   PointCloud c = perception::read_cloud("scan.pcd");           // .ply or .pcd by extension
//   DepthImage d = perception::read_depth("frame.png");          // 16-bit PNG or TIFF
//   PointCloud p = perception::back_project(d, {525, 525, 320, 240}, 0.001f);
//
// Every reader throws gmapp::Error naming the file and the problem (missing, truncated, bad header,
// counts that do not match, sizes beyond what the file can hold) and never reads past its data.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gmapp/perception/point_cloud.hpp"

namespace gmapp::perception {

/// PLY: ascii, binary_little_endian, binary_big_endian; the vertex element's x, y, z (float or
/// double, any position among its properties); other properties and elements are skipped.
PointCloud read_ply(const std::string& path);
/// PCD v0.7 (and the 0.5/0.6 headers): DATA ascii, binary, binary_compressed (LZF); any field
/// order, COUNT > 1 fields, organised or not; VIEWPOINT into PointCloud::viewpoint.
PointCloud read_pcd(const std::string& path);
/// By extension (.ply, .pcd; case-insensitive).
PointCloud read_cloud(const std::string& path);

/// A 16-bit depth image: raw values, row-major; 0 = no measurement.
struct DepthImage {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint16_t> data;
  std::uint16_t at(std::uint32_t u, std::uint32_t v) const { return data[static_cast<std::size_t>(v) * width + u]; }
};
/// 16-bit single-channel PNG (libpng) or TIFF (libtiff; any compression it decodes), by extension.
DepthImage read_depth(const std::string& path);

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
