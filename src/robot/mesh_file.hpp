// Reading a collision mesh (assimp) into plain triangles; private to src/robot.
#pragma once

#include <string>
#include <vector>

#include "gmapp/core/vec3.hpp"

namespace gmapp::robot::detail {

/// Every triangle of every mesh in `path` (node transforms applied), in the file's units. Throws
/// gmapp::Error naming the file when assimp cannot read it or it holds no triangle.
void read_mesh(const std::string& path, std::vector<Vec3<double>>& vertices, std::vector<int>& triangles);

}  // namespace gmapp::robot::detail
