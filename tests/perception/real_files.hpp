// The real sensor files under $GMAPP_DATA_DIR (real/ then check/, each in name order) that the
// perception tests read, and the nominal camera they back-project depth images with.
#pragma once

#include <cctype>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "gmapp/perception/io.hpp"

namespace gmapp::perception::testing {

/// A file's extension, lower case (".ply", ".pcd", ".png", ".tif", ".tiff", ...).
inline std::string lower_extension(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}
inline bool is_cloud_file(const std::filesystem::path& p) {
  const std::string e = lower_extension(p);
  return e == ".ply" || e == ".pcd";
}
inline bool is_depth_file(const std::filesystem::path& p) {
  const std::string e = lower_extension(p);
  return e == ".png" || e == ".tiff" || e == ".tif";
}

/// The cloud and depth files under dir/real and dir/check.
inline std::vector<std::filesystem::path> real_sensor_files(const std::string& dir) {
  std::vector<std::filesystem::path> out;
  for (const char* sub : {"real", "check"}) {
    const std::filesystem::path d = std::filesystem::path(dir) / sub;
    if (!std::filesystem::is_directory(d)) continue;
    std::set<std::filesystem::path> paths;
    for (const auto& e : std::filesystem::directory_iterator(d)) paths.insert(e.path());
    for (const auto& p : paths)
      if (is_cloud_file(p) || is_depth_file(p)) out.push_back(p);
  }
  return out;
}

/// Nominal intrinsics for an image (the voxelization, not the metric accuracy, is checked).
inline Intrinsics nominal_intrinsics(const DepthImage& img) {
  return {525.0f, 525.0f, 0.5f * static_cast<float>(img.width), 0.5f * static_cast<float>(img.height)};
}

}  // namespace gmapp::perception::testing
