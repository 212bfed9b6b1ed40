// gmapp/world/world_io.hpp — sphere worlds as JSON files.
//
// Format (docs/scenes.md): {"spheres": [[x, y, z, r], ...]} in metres. A scene file is also read
// as a world: its other keys (name, start, goal, ...) are ignored, but a non-empty "boxes",
// "balls" or "cylinders" is refused (those need the scene reader, eval::load_scene). Any other key
// is an error naming it and the nearest valid key.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "gmapp/world/sphere_world.hpp"

namespace gmapp::world {

/// Coordinates, radii and sizes in world and scene files are within ±kMaxFileCoordinate m: beyond
/// 10 km float's spacing (1 mm there) would blur the sphere lattice.
constexpr double kMaxFileCoordinate = 1e4;

/// Parses a world from JSON text. `source` names the input in error messages. Throws gmapp::Error
/// naming the source and the problem: bad JSON (its line and column), a number beyond double's
/// range (its key and index, e.g. spheres[3][0]), missing "spheres", an unknown key, an entry that
/// is not four finite numbers within ±kMaxFileCoordinate, a radius <= 0, too little memory.
SphereWorld parse_world_json(const std::string& text, const std::string& source = "<string>");
/// Reads and parses a file. Throws gmapp::Error if it cannot be read.
SphereWorld load_world_json(const std::string& path);
/// The JSON text of a world ({"spheres": [...]}), round-trippable through parse_world_json.
std::string to_world_json(const SphereWorld& w);

namespace detail {
/// The message for JSON text that nlohmann::json::parse rejected, starting with `source`: the line
/// and column of a syntax error; the key path (e.g. `start.position[1]`) and the text of a number
/// beyond double's range. For the world and scene readers.
std::string json_error(const std::string& text, const std::string& source);
/// The name in `valid` nearest to `key` (optimal string alignment distance) and that distance.
std::pair<std::string, std::size_t> nearest_name(const std::string& key, const std::vector<std::string>& valid);
/// "unknown key "k" (did you mean "x"?)" when a valid name is near, else the valid names listed.
std::string unknown_key_message(const std::string& key, const std::vector<std::string>& valid);
}  // namespace detail

}  // namespace gmapp::world
