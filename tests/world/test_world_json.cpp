#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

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
  EXPECT_EQ(parse_world_json("{\"spheres\": [[1, 2, 3, 0.5]], \"extra\": 1}").size(), 1u);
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
  EXPECT_NE(error_of("{\"spheres\": [[1e300,2,3,1]]}").find("not a finite number"), std::string::npos);
  EXPECT_NE(error_of("").find("w.json"), std::string::npos);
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
