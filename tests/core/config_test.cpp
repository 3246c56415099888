#include "core/config.h"

#include <gtest/gtest.h>

#include "tests/common/input_error.h"

#include "core/error.h"

namespace cropsim {
namespace {

using cropsim::testing::InputErrorOf;

TEST(YamlMap, ReadsKnownKeysAndKeepsDefaults) {
  auto m = YamlMap::LoadString("radius_m: 0.25\nname: lab\n", "t.yaml");
  double r = 1, other = 3;
  std::string name;
  m.Read("radius_m", &r, 0, 1);
  m.Read("other", &other);
  m.Read("name", &name);
  m.Finish();
  EXPECT_EQ(r, 0.25);
  EXPECT_EQ(other, 3);
  EXPECT_EQ(name, "lab");
}

TEST(YamlMap, UnknownKeyIsAnErrorNamingFileKeyAndLine) {
  auto m = YamlMap::LoadString("crop:\n  stem: 1\n  sten: 2\n", "s.yaml");
  auto crop = m.Child("crop");
  double stem = 0;
  crop->Read("stem", &stem);
  const std::string msg = InputErrorOf([&] { crop->Finish(); });
  EXPECT_NE(msg.find("s.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("crop.sten"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
}

TEST(YamlMap, OutOfRangeValueNamesKeyValueAndRange) {
  auto m = YamlMap::LoadString("diameter_m: -0.01\n", "s.yaml");
  double d = 0.012;
  const std::string msg = InputErrorOf([&] { m.Read("diameter_m", &d, 1e-4, 1); });
  EXPECT_NE(msg.find("diameter_m"), std::string::npos) << msg;
  EXPECT_NE(msg.find("-0.01"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected"), std::string::npos) << msg;
  EXPECT_EQ(d, 0.012);
}

TEST(YamlMap, WrongTypeAndBadEnumAreErrors) {
  auto m = YamlMap::LoadString("n: abc\nplanner: astar\nv: [1, x]\n", "s.yaml");
  double n = 0;
  std::string p = "heuristic";
  std::vector<double> v;
  EXPECT_NE(InputErrorOf([&] { m.Read("n", &n); }).find("not a number"), std::string::npos);
  EXPECT_NE(InputErrorOf([&] {
              m.ReadEnum("planner", &p, {"heuristic", "navfn"});
            }).find("navfn"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([&] { m.ReadVector("v", &v); }).find("element 1"), std::string::npos);
}

TEST(YamlMap, MissingFileAndBadSyntaxNameTheFile) {
  EXPECT_NE(
      InputErrorOf([] { YamlMap::LoadFile("/nonexistent/x.yaml"); }).find("/nonexistent/x.yaml"),
      std::string::npos);
  EXPECT_NE(InputErrorOf([] { YamlMap::LoadString("a: [1, 2", "bad.yaml"); }).find("bad.yaml"),
            std::string::npos);
}

TEST(YamlMap, ADuplicateKeyAnywhereIsRefusedWithBothLines) {
  const std::string why = InputErrorOf(
      [] { YamlMap::LoadString("crop:\n  plants: 2\n  row_x_m: 1\n  plants: 3\n", "d.yaml"); });
  EXPECT_NE(why.find("d.yaml: key 'plants' is given twice (lines 2 and 4)"), std::string::npos)
      << why;
  EXPECT_EQ(InputErrorOf([] { YamlMap::LoadString("a: 1\nb: {a: 2}\n", "ok.yaml"); }), "");
}

TEST(YamlMap, AnEmptyDocumentSaysSo) {
  EXPECT_NE(InputErrorOf([] { YamlMap::LoadString("", "e.yaml"); }).find("the file is empty"),
            std::string::npos);
}

TEST(YamlMap, ListElementsOutOfRangeNameTheElementAndTheRange) {
  auto m = YamlMap::LoadString("xy: [1e308, 0]\n", "v.yaml");
  std::vector<double> v;
  const std::string why = InputErrorOf([&] { m.ReadVector("xy", &v, 2, -100, 100); });
  EXPECT_NE(why.find("key 'xy' (line 1): element 0 = 1e+308 is out of range; expected [-100, 100]"),
            std::string::npos)
      << why;
}

TEST(WithValueAt, ChangesOnlyTheCopyAndKeepsTheLinesOfTheRest) {
  const YAML::Node doc = YAML::Load("a: 1\nb:\n  c: 2\n  d: 3\n");
  const YAML::Node out = WithValueAt(doc, "b.c", YAML::Node(9));
  EXPECT_EQ(out["b"]["c"].as<int>(), 9);
  EXPECT_EQ(doc["b"]["c"].as<int>(), 2);
  EXPECT_EQ(out["b"]["d"].Mark().line + 1, 4);  // shared with doc: its line survives
  EXPECT_EQ(out["a"].as<int>(), 1);
  YAML::Emitter emitted;
  emitted << out;
  EXPECT_EQ(std::string(emitted.c_str()), "a: 1\nb:\n  c: 9\n  d: 3");  // key order kept
  const YAML::Node deeper = WithValueAt(doc, "e.f", YAML::Node(1));
  EXPECT_EQ(deeper["e"]["f"].as<int>(), 1);
  EXPECT_FALSE(doc["e"]);
  EXPECT_NE(InputErrorOf([&] { WithValueAt(doc, "a.x", YAML::Node(1)); }).find("holds a value"),
            std::string::npos);
}

}  // namespace
}  // namespace cropsim
