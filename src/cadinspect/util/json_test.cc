#include "cadinspect/util/json.h"

#include <gtest/gtest.h>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

TEST(JsonNodeTest, KeyPathsInErrors) {
  const JsonNode root = JsonNode::Parse(R"({"a": {"b": [1, "x", 3]}})", "f.json");
  EXPECT_EQ(root["a"]["b"].At(0).AsInt(), 1);
  try {
    root["a"]["b"].At(1).AsDouble();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "f.json");
    EXPECT_EQ(e.key(), "a.b[1]");
    EXPECT_EQ(std::string(e.what()), "f.json: key 'a.b[1]': expected a number");
  }
  try {
    root["a"]["c"];
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "a.c");
  }
  EXPECT_THROW(root["a"]["b"].AsDoubles(4), InputError);
  EXPECT_THROW(root["a"]["b"].At(7), InputError);
}

TEST(JsonNodeTest, BadJsonIsAnInputError) {
  EXPECT_THROW(JsonNode::Parse("{\"a\": ", "f.json"), InputError);
  // Found by views_json_fuzz: nlohmann reports a number too large for a double as
  // out_of_range, not parse_error; it must still be an InputError naming the file.
  try {
    JsonNode::Parse(R"({"width": 7777.7777e777})", "views.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "views.json");
  }
}

TEST(JsonNodeTest, IntegersAndRanges) {
  const JsonNode root = JsonNode::Parse(R"({"i": 3, "f": 3.0, "h": 3.5, "big": 1e12})", "f.json");
  EXPECT_EQ(root["i"].AsInt(), 3);
  EXPECT_EQ(root["f"].AsInt(), 3);
  EXPECT_THROW(root["h"].AsInt(), InputError);
  EXPECT_THROW(root["big"].AsInt(), InputError);
  EXPECT_DOUBLE_EQ(root.GetDouble("missing", 2.5), 2.5);
}

}  // namespace
}  // namespace cadinspect
