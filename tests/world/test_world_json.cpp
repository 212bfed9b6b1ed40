#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/world/world_io.hpp"
#include "support.hpp"

namespace gmapp::world {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_world_json(text, "w.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(WorldJson, RoundTrips) {
  const SphereWorld w = test::random_world(50, 5);
  const SphereWorld r = parse_world_json(to_world_json(w));
  ASSERT_EQ(r.size(), w.size());
  for (std::size_t i = 0; i < w.size(); ++i) {
    EXPECT_EQ(r.x()[i], w.x()[i]);
    EXPECT_EQ(r.r()[i], w.r()[i]);
  }
  EXPECT_EQ(parse_world_json("{\"spheres\": []}").size(), 0u);
  // A scene file is a world too: its settings are ignored, its empty primitive lists accepted.
  EXPECT_EQ(parse_world_json("{\"name\": \"x\", \"start\": {\"position\": [0, 0, 0]}, \"boxes\": [], "
                             "\"spheres\": [[1, 2, 3, 0.5]]}")
                .size(),
            1u);
}

TEST(WorldJson, BadInputGetsAClearError) {
  EXPECT_NE(error_of("{\"spheres\": [[1,2,3,0.5]").find("not valid JSON at line 1"), std::string::npos);
  EXPECT_NE(error_of("{\n\"spheres\": [\n[1,2,3,]]}").find("line 3"), std::string::npos);
  EXPECT_NE(error_of("[1,2]").find("top level"), std::string::npos);
  EXPECT_NE(error_of("{}").find("missing \"spheres\""), std::string::npos);
  EXPECT_NE(error_of("{\"spheres\": 3}").find("must be an array"), std::string::npos);
  EXPECT_NE(error_of("{\"spheres\": [[1,2,3]]}").find("spheres[0] must be an array of 4"), std::string::npos);
  EXPECT_NE(error_of("{\"spheres\": [[1,2,3,0.1],[1,\"a\",3,0.1]]}").find("spheres[1][1] is not a number"), std::string::npos);
  EXPECT_NE(error_of("{\"spheres\": [[1,2,3,0]]}").find("radius must be > 0"), std::string::npos);
  EXPECT_NE(error_of("{\"spheres\": [[1e300,2,3,1]]}").find("spheres[0][0] = 1e+300 is outside float's range"),
            std::string::npos);
  EXPECT_NE(error_of("").find("w.json"), std::string::npos);
}

// Issue 24: a number beyond double's range ended the process (json out_of_range.406, exit 134).
// Every nlohmann::json exception is a gmapp::Error naming the key and index.
TEST(WorldJson, NumbersOutOfRangeNameTheirPosition) {
  for (const char* t : {"{\"spheres\": [[1e400, 0, 0, 0.1]]}", "{\"spheres\": [[0, 0, 0, 0.1], [0, -1e999, 0, 0.1]]}",
                        "{\"spheres\": [[0, 0, 0, 1e39]]}", "1e400"})
    EXPECT_THROW(parse_world_json(t, "w.json"), Error) << t;
  EXPECT_EQ(error_of("{\"spheres\": [[1e400, 0, 0, 0.1]]}"), "w.json: spheres[0][0]: the number 1e400 is outside float's range");
  EXPECT_NE(error_of("{\"spheres\": [[0, 0, 0, 0.1],\n [0, -1e999, 0, 0.1]]}").find("w.json: spheres[1][1]: the number -1e999"),
            std::string::npos);
  // An integer literal of 400 digits overflows too.
  EXPECT_NE(error_of("{\"spheres\": [[0, 0, " + std::string(400, '9') + ", 1]]}").find("spheres[0][2]: the number 999"),
            std::string::npos);
  EXPECT_NE(error_of("{\"a\": {\"b\": [1, 2, 1e400]}}").find("a.b[2]: the number 1e400"), std::string::npos);
  EXPECT_NE(error_of("1e400").find("w.json: the top level: the number 1e400"), std::string::npos);
  // Within double's but beyond float's range, or beyond the file bound: named as well.
  EXPECT_NE(error_of("{\"spheres\": [[0, 0, 0, 1e39]]}").find("spheres[0][3] = 1e+39 is outside float's range"),
            std::string::npos);
  EXPECT_NE(error_of("{\"spheres\": [[0, 20000, 0, 1]]}").find("spheres[0][1] = 20000 is beyond ±10000 m"), std::string::npos);
  EXPECT_EQ(parse_world_json("{\"spheres\": [[-10000, 0, 10000, 0.5]]}").size(), 1u);
  // NaN and Infinity are not JSON.
  EXPECT_NE(error_of("{\"spheres\": [[NaN, 0, 0, 1]]}").find("not valid JSON at line 1"), std::string::npos);
  EXPECT_NE(error_of("{\"spheres\": [[0, Infinity, 0, 1]]}").find("not valid JSON at line 1"), std::string::npos);
  // A path a hundred thousand levels deep is cut short in the message.
  const std::string deep = "{\"spheres\": " + std::string(100000, '[') + "1e400" + std::string(100000, ']') + "}";
  const std::string e = error_of(deep);
  EXPECT_NE(e.find("(depth 100001): the number 1e400"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), 300u);
}

// Issue 24: a misspelt key was ignored and the world silently empty.
TEST(WorldJson, UnknownKeysAreErrorsWithTheNearestName) {
  EXPECT_EQ(error_of("{\"sphere\": [[0, 0, 0, 1]]}"), "w.json: unknown key \"sphere\" (did you mean \"spheres\"?)");
  EXPECT_NE(error_of("{\"spheres\": [], \"extra\": 1}").find("unknown key \"extra\" (valid keys: spheres, name"),
            std::string::npos);
  // Primitives need the scene reader; an empty list is harmless.
  EXPECT_NE(error_of("{\"spheres\": [], \"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1, 1, 1]}]}")
                .find("\"boxes\" holds scene primitives"),
            std::string::npos);
  EXPECT_EQ(detail::nearest_name("cnetre", {"centre", "size"}).first, "centre");
  EXPECT_EQ(detail::nearest_name("cnetre", {"centre", "size"}).second, 1u);  // one transposition
  EXPECT_EQ(detail::nearest_name("orientaton", {"centre", "orientation"}).second, 1u);
  EXPECT_NE(detail::unknown_key_message(std::string(100000, 'x'), {"spheres"}).find("xxx...\" (valid keys: spheres)"),
            std::string::npos);
}

TEST(WorldJson, MissingFileNamesThePath) {
  try {
    load_world_json("/nonexistent/world.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/world.json"), std::string::npos);
  }
}

}  // namespace
}  // namespace gmapp::world
