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

}  // namespace
}  // namespace cropsim
