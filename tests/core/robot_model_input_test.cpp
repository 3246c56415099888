// Bad robot input: each a clear InputError naming the file and the link, joint or value.
#include <gtest/gtest.h>

#include "tests/common/input_error.h"

#include <string>

#include "core/error.h"
#include "core/robot_model.h"

namespace cropsim {
namespace {

using cropsim::testing::InputErrorOf;

constexpr const char* kTwoLinks = R"(<robot name="r">
  <link name="a"/><link name="b"/>
  <joint name="ab" type="%TYPE%"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
</robot>)";

std::string TwoLinks(const std::string& type) {
  std::string s = kTwoLinks;
  s.replace(s.find("%TYPE%"), 6, type);
  return s;
}

TEST(RobotModelInput, MalformedUrdfNamesTheFile) {
  const std::string m = InputErrorOf(
      [] { LoadRobotModelFromString("<robot name='r'><link name='a'>", "broken.urdf", "a", "a"); });
  EXPECT_NE(m.find("broken.urdf"), std::string::npos) << m;
  EXPECT_NE(m.find("not a valid URDF"), std::string::npos) << m;
}

TEST(RobotModelInput, EmptyUrdfNamesTheFile) {
  const std::string m =
      InputErrorOf([] { LoadRobotModelFromString("  \n", "empty.urdf", "a", "b"); });
  EXPECT_NE(m.find("empty.urdf: the URDF is empty"), std::string::npos) << m;
}

TEST(RobotModelInput, MissingFileNamesThePath) {
  const std::string m = InputErrorOf([] { LoadRobotModel("/nonexistent/arm.urdf", "a", "b"); });
  EXPECT_NE(m.find("/nonexistent/arm.urdf: no such URDF file"), std::string::npos) << m;
}

TEST(RobotModelInput, UnknownBaseLinkIsNamed) {
  const std::string m = InputErrorOf(
      [] { LoadRobotModelFromString(TwoLinks("revolute"), "two.urdf", "plinth", "b"); });
  EXPECT_NE(m.find("two.urdf: unknown base link 'plinth'"), std::string::npos) << m;
}

TEST(RobotModelInput, UnknownTipLinkIsNamed) {
  const std::string m = InputErrorOf(
      [] { LoadRobotModelFromString(TwoLinks("revolute"), "two.urdf", "a", "gripper"); });
  EXPECT_NE(m.find("two.urdf: unknown tip link 'gripper'"), std::string::npos) << m;
}

TEST(RobotModelInput, TipAboveBaseIsRejected) {
  const std::string m =
      InputErrorOf([] { LoadRobotModelFromString(TwoLinks("revolute"), "two.urdf", "b", "a"); });
  EXPECT_NE(m.find("tip link 'a' is not below base link 'b'"), std::string::npos) << m;
}

TEST(RobotModelInput, FloatingJointOnTheChainIsNamed) {
  const std::string m =
      InputErrorOf([] { LoadRobotModelFromString(TwoLinks("floating"), "float.urdf", "a", "b"); });
  EXPECT_NE(m.find("float.urdf: joint 'ab' is floating"), std::string::npos) << m;
}

TEST(RobotModelInput, PlanarJointOnTheChainIsNamed) {
  const std::string m =
      InputErrorOf([] { LoadRobotModelFromString(TwoLinks("planar"), "planar.urdf", "a", "b"); });
  EXPECT_NE(m.find("planar.urdf: joint 'ab' is planar"), std::string::npos) << m;
}

TEST(RobotModelInput, BuiltInArmIsAValidNineDofChain) {
  // The positive control for the tests above: the same loader accepts a good URDF.
  const RobotModel model = BuiltInArm();
  EXPECT_EQ(model.dof(), 9);
  EXPECT_EQ(model.joints[0].type, JointType::kPrismatic);
  EXPECT_FALSE(model.collision_pairs.empty());
}

}  // namespace
}  // namespace cropsim
