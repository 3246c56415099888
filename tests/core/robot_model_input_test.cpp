// Bad robot input: each a clear InputError naming the file and the link, joint or value.
#include <gtest/gtest.h>

#include "tests/common/input_error.h"

#include <cmath>
#include <fstream>
#include <sstream>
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

namespace cropsim {
namespace {

// A one-joint URDF whose moving link's collision is the mesh `mesh`, with a uniform-box
// inertia of mass 2 kg and extents 0.4 × 0.1 × 0.1 m.
std::string MeshUrdf(const std::string& mesh) {
  const double m = 2, a = 0.4, b = 0.1, c = 0.1;
  std::ostringstream s;
  s.precision(17);
  s << "<robot name='r'><link name='a'/><link name='b'><inertial><origin xyz='0.2 0 0'/>"
    << "<mass value='" << m << "'/><inertia ixx='" << m * (b * b + c * c) / 12 << "' iyy='"
    << m * (a * a + c * c) / 12 << "' izz='" << m * (a * a + b * b) / 12
    << "' ixy='0' ixz='0' iyz='0'/></inertial><collision><geometry><mesh filename='" << mesh
    << "'/></geometry></collision></link><joint name='j' type='revolute'><parent link='a'/>"
    << "<child link='b'/><axis xyz='0 0 1'/><limit lower='-1' upper='1' velocity='1' "
    << "effort='1'/></joint></robot>";
  return s.str();
}

TEST(RobotModelMesh, ReadableStlBecomesItsBoundingCapsule) {
  const std::string stl = ::testing::TempDir() + "/cropsim_box.stl";
  {
    // Two triangles spanning x ∈ [0, 0.3], y ∈ [-0.02, 0.02], z = 0.
    std::ofstream out(stl);
    out << "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 -0.02 0\nvertex 0.3 -0.02 0\n"
        << "vertex 0.3 0.02 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\n"
        << "vertex 0 -0.02 0\nvertex 0.3 0.02 0\nvertex 0 0.02 0\nendloop\nendfacet\nendsolid t\n";
  }
  const RobotModel model = LoadRobotModelFromString(MeshUrdf(stl), "mesh.urdf", "a", "b");
  ASSERT_EQ(model.capsules.size(), 1u);
  const auto& c = model.capsules[0];
  EXPECT_NEAR(c.radius_m, 0.02, 1e-9);
  EXPECT_NEAR((c.b_F - c.a_F).norm(), 0.3 - 2 * 0.02, 1e-9);  // segment along x, ends inset by r
  EXPECT_NEAR((0.5 * (c.a_F + c.b_F) - Eigen::Vector3d(0.15, 0, 0)).norm(), 0, 1e-9);
  ASSERT_EQ(model.warnings.size(), 1u);
  EXPECT_NE(model.warnings[0].find("bounding capsule"), std::string::npos) << model.warnings[0];
}

TEST(RobotModelMesh, UnreadableMeshBecomesTheCapsuleOfItsEquivalentInertiaBox) {
  const RobotModel model =
      LoadRobotModelFromString(MeshUrdf("package://nowhere/arm.dae"), "mesh.urdf", "a", "b");
  ASSERT_EQ(model.capsules.size(), 1u);
  const auto& c = model.capsules[0];
  // The equivalent box is 0.4 × 0.1 × 0.1 m at the inertial origin: a capsule along x with the
  // cross-section's half-diagonal as radius.
  EXPECT_NEAR(c.radius_m, std::hypot(0.05, 0.05), 1e-9);
  EXPECT_NEAR((0.5 * (c.a_F + c.b_F) - Eigen::Vector3d(0.2, 0, 0)).norm(), 0, 1e-9);
  EXPECT_NEAR(std::abs((c.b_F - c.a_F).normalized().x()), 1.0, 1e-9);
  ASSERT_EQ(model.warnings.size(), 1u);
  EXPECT_NE(model.warnings[0].find("equivalent-inertia box"), std::string::npos)
      << model.warnings[0];
  EXPECT_NE(model.warnings[0].find("arm.dae"), std::string::npos) << model.warnings[0];
}

}  // namespace
}  // namespace cropsim
