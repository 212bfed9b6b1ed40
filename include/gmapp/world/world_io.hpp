// gmapp/world/world_io.hpp — sphere worlds as JSON files.
//
// Format (docs/scenes.md): {"spheres": [[x, y, z, r], ...]} in metres. Other top-level keys are
// ignored here (the planner's scene format extends this one).
#pragma once

#include <string>

#include "gmapp/world/sphere_world.hpp"

namespace gmapp::world {

/// Parses a world from JSON text. `source` names the input in error messages. Throws gmapp::Error
/// naming the source and the problem (bad JSON with its line and column, missing "spheres", an
/// entry that is not four finite numbers, a radius <= 0).
SphereWorld parse_world_json(const std::string& text, const std::string& source = "<string>");
/// Reads and parses a file. Throws gmapp::Error if it cannot be read.
SphereWorld load_world_json(const std::string& path);
/// The JSON text of a world ({"spheres": [...]}), round-trippable through parse_world_json.
std::string to_world_json(const SphereWorld& w);

}  // namespace gmapp::world
