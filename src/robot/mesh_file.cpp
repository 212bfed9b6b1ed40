// Collision meshes through assimp (STL, OBJ, DAE, PLY and the rest it reads).
#include "mesh_file.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "gmapp/core/error.hpp"

namespace gmapp::robot::detail {

void read_mesh(const std::string& path, std::vector<Vec3<double>>& vertices, std::vector<int>& triangles) {
  Assimp::Importer importer;
  // A COLLADA file's up axis is a viewer's convention: URDF meshes are in the link frame as written.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices);
  if (scene == nullptr) throw Error("cannot read the mesh '" + path + "': " + importer.GetErrorString());
  vertices.clear();
  triangles.clear();
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    const int base = static_cast<int>(vertices.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v)
      vertices.emplace_back(mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z);
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines have no surface
      for (int k = 0; k < 3; ++k) triangles.push_back(base + static_cast<int>(face.mIndices[k]));
    }
  }
  if (triangles.empty()) throw Error("the mesh '" + path + "' holds no triangle");
}

}  // namespace gmapp::robot::detail
