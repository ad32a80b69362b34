// URDF loading (urdfdom -> RobotModel) on small hand-written files in tests/cpp/data, its error
// messages, mesh URI resolution, and the iCub collision meshes.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "dshumanoid/math/quaternion.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/robot_model.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

namespace {

namespace dsh = dshumanoid;
namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

std::string data_file(const std::string& name) { return std::string(DSH_TEST_DATA_DIR) + "/" + name; }

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// what() of the std::invalid_argument thrown by load_urdf_file (test failure if none / other).
std::string load_error(const std::string& path, const dsh::UrdfOptions& options = {}) {
  try {
    dsh::load_urdf_file(path, options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << path << ": " << e.what();
    return "";
  }
  ADD_FAILURE() << "load_urdf_file accepted " << path;
  return "";
}

Eigen::Matrix3d Rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d Ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

// Inertia of a point-mass offset d (parallel axis term).
Eigen::Matrix3d parallel_axis(double m, const Eigen::Vector3d& d) {
  return m * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  return fs::equivalent(a, b, ec);
}

}  // namespace

// ---------------------------------------------------------------- valid chain

class ChainUrdf : public ::testing::Test {
 protected:
  void SetUp() override { model = dsh::load_urdf_file(data_file("chain.urdf")); }
  dsh::RobotModel model;
};

TEST_F(ChainUrdf, SizesNamesAndJointOrder) {
  EXPECT_EQ(model.name, "test_chain");
  EXPECT_EQ(model.root_link, "base");
  EXPECT_TRUE(same_file(model.urdf_path, data_file("chain.urdf"))) << model.urdf_path;
  EXPECT_TRUE(fs::path(model.urdf_path).is_absolute());
  EXPECT_EQ(model.njoints, 3);  // the fixed joint is not a degree of freedom
  EXPECT_EQ(model.nq, 10);      // 7 + 3
  EXPECT_EQ(model.nv, 9);       // 6 + 3
  EXPECT_EQ(model.nbodies, 4);  // base (+ fixed tip), link1, link2, link3
  EXPECT_EQ(model.joint_names, (std::vector<std::string>{"j1", "j2", "j3"}));
  EXPECT_EQ(model.joint_types, (std::vector<dsh::JointType>{dsh::JointType::Revolute,
                                                            dsh::JointType::Prismatic,
                                                            dsh::JointType::Revolute}));
  EXPECT_EQ(model.joint_id("j2"), 1);
  EXPECT_EQ(model.body_names, (std::vector<std::string>{"base", "link1", "link2", "link3"}));
  EXPECT_EQ(model.body_parent, (std::vector<int>{-1, 0, 1, 2}));
  EXPECT_EQ(model.body_joint, (std::vector<int>{-1, 0, 1, 2}));
  EXPECT_TRUE(model.locked_joints.empty());
  for (int b = 1; b < model.nbodies; ++b) EXPECT_LT(model.body_parent[b], b);
}

TEST_F(ChainUrdf, EveryLinkIsAFrameAndTheFixedChildSitsOnItsParentBody) {
  ASSERT_EQ(model.frames.size(), 5u);
  ASSERT_EQ(model.frame_names.size(), 5u);
  for (const char* name : {"base", "base_tip", "link1", "link2", "link3"}) {
    const int f = model.frame_id(name);
    EXPECT_EQ(model.frames[f].name, name);
    EXPECT_EQ(model.frame_names[f], name);
  }
  const dsh::Frame& tip = model.frames[model.frame_id("base_tip")];
  EXPECT_EQ(tip.body, 0);
  EXPECT_LT((tip.body_p_frame - Eigen::Vector3d(0, 0, 0.2)).norm(), 1e-15);
  EXPECT_LT((tip.body_R_frame - Rz(kPi / 2)).cwiseAbs().maxCoeff(), 1e-15);
  // Links moved by a joint are the origin of their own body.
  for (const char* name : {"base", "link1", "link2", "link3"}) {
    const dsh::Frame& f = model.frames[model.frame_id(name)];
    EXPECT_EQ(model.body_names[f.body], name);
    EXPECT_EQ(f.body_p_frame, Eigen::Vector3d::Zero());
    EXPECT_EQ(f.body_R_frame, Eigen::Matrix3d::Identity());
  }
  // Jacobian supports follow the chain.
  EXPECT_EQ(model.jacobian_columns(model.frame_id("base_tip")), (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(model.jacobian_columns(model.frame_id("link1")), (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(model.jacobian_columns(model.frame_id("link3")),
            (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
}

TEST_F(ChainUrdf, LimitsAxesAndJointOrigins) {
  const double inf = std::numeric_limits<double>::infinity();
  ASSERT_EQ(model.lower_limits.size(), 3);
  EXPECT_EQ(model.lower_limits[0], -1.0);
  EXPECT_EQ(model.upper_limits[0], 2.0);
  EXPECT_EQ(model.lower_limits[1], 0.0);
  EXPECT_EQ(model.upper_limits[1], 0.25);
  EXPECT_EQ(model.lower_limits[2], -inf);  // continuous: unbounded
  EXPECT_EQ(model.upper_limits[2], inf);
  EXPECT_EQ(model.velocity_limits, Eigen::Vector3d(3.0, 0.5, 4.0));
  EXPECT_EQ(model.effort_limits, Eigen::Vector3d(10.0, 50.0, 5.0));
  EXPECT_EQ(model.joint_axis[1], Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(model.joint_axis[2], Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(model.joint_axis[3], Eigen::Vector3d(0, 1, 0));
  EXPECT_LT((model.parent_p_joint[1] - Eigen::Vector3d(0, 0, 0.5)).norm(), 1e-15);
  EXPECT_LT((model.parent_p_joint[2] - Eigen::Vector3d(0.3, 0, 0)).norm(), 1e-15);
  EXPECT_LT((model.parent_p_joint[3] - Eigen::Vector3d(0, 0, 0.4)).norm(), 1e-15);
  // Neutral: base at the origin, joints at 0 (inside every limit here).
  Eigen::VectorXd expected = Eigen::VectorXd::Zero(10);
  expected[3] = 1.0;
  EXPECT_EQ(model.neutral(), expected);
}

TEST_F(ChainUrdf, MassesCentresOfMassAndInertias) {
  ASSERT_EQ(model.body_mass.size(), 4u);
  EXPECT_DOUBLE_EQ(model.body_mass[0], 2.5);  // base 2.0 + fixed tip 0.5
  EXPECT_DOUBLE_EQ(model.body_mass[1], 1.0);
  EXPECT_DOUBLE_EQ(model.body_mass[2], 1.5);
  EXPECT_DOUBLE_EQ(model.body_mass[3], 0.25);
  EXPECT_DOUBLE_EQ(model.total_mass, 5.25);
  // Base body: base CoM (0.1, 0, 0); tip CoM Rz(90) (0, 0.1, 0) + (0, 0, 0.2) = (-0.1, 0, 0.2).
  const Eigen::Vector3d ca(0.1, 0, 0), cb(-0.1, 0, 0.2);
  const Eigen::Vector3d c0 = (2.0 * ca + 0.5 * cb) / 2.5;
  EXPECT_LT((model.body_com[0] - c0).norm(), 1e-15);
  EXPECT_LT((model.body_com[1] - Eigen::Vector3d(0.2, 0, 0)).norm(), 1e-15);
  EXPECT_LT((model.body_com[2] - Eigen::Vector3d(0, 0, 0.1)).norm(), 1e-15);
  EXPECT_LT((model.body_com[3] - Eigen::Vector3d(0, 0, 0.05)).norm(), 1e-15);
  // Inertia of the base body about its CoM (parallel axis theorem, tip inertia rotated).
  const Eigen::Matrix3d Ia = Eigen::Vector3d(0.01, 0.02, 0.03).asDiagonal();
  const Eigen::Matrix3d Ib = Eigen::Vector3d(0.001, 0.002, 0.003).asDiagonal();
  const Eigen::Matrix3d I0 = Ia + parallel_axis(2.0, ca - c0) + Rz(kPi / 2) * Ib * Rz(kPi / 2).transpose() +
                             parallel_axis(0.5, cb - c0);
  EXPECT_LT((model.body_inertia[0] - I0).cwiseAbs().maxCoeff(), 1e-15);
  const Eigen::Matrix3d I1 = Eigen::Vector3d(0.004, 0.005, 0.006).asDiagonal();
  EXPECT_LT((model.body_inertia[1] - I1).cwiseAbs().maxCoeff(), 1e-15);
}

TEST_F(ChainUrdf, PlacementsAndCentreOfMassComputedByHand) {
  // Base at the origin; j1 = 90 deg about z, j2 = 0.1 m along x, j3 = 90 deg about y.
  Eigen::VectorXd q = model.neutral();
  q[7] = kPi / 2;
  q[8] = 0.1;
  q[9] = kPi / 2;
  dsh::RobotData data = model.create_data();
  dsh::forward_kinematics(model, data, q);
  // link1 at (0,0,0.5) rotated Rz90; link2 at (0,0,0.5) + Rz90 (0.3 + 0.1, 0, 0) = (0, 0.4, 0.5);
  // link3 at (0, 0.4, 0.5) + Rz90 (0, 0, 0.4) = (0, 0.4, 0.9), rotation Rz90 Ry90.
  const auto T = [&](const char* name) { return dsh::frame_placement(model, data, model.frame_id(name)); };
  EXPECT_LT((T("link1").translation() - Eigen::Vector3d(0, 0, 0.5)).norm(), 1e-15);
  EXPECT_LT((T("link1").linear() - Rz(kPi / 2)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((T("link2").translation() - Eigen::Vector3d(0, 0.4, 0.5)).norm(), 1e-15);
  EXPECT_LT((T("link2").linear() - Rz(kPi / 2)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((T("link3").translation() - Eigen::Vector3d(0, 0.4, 0.9)).norm(), 1e-15);
  EXPECT_LT((T("link3").linear() - Rz(kPi / 2) * Ry(kPi / 2)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((T("base_tip").translation() - Eigen::Vector3d(0, 0, 0.2)).norm(), 1e-15);

  // CoMs in the world: base (0.1,0,0) m=2; tip (-0.1,0,0.2) m=0.5; link1 (0,0.2,0.5) m=1;
  // link2 (0,0.4,0.6) m=1.5; link3 (0,0.4,0.9) + Rz90 Ry90 (0,0,0.05) = (0,0.45,0.9) m=0.25.
  const Eigen::Vector3d expected =
      (2.0 * Eigen::Vector3d(0.1, 0, 0) + 0.5 * Eigen::Vector3d(-0.1, 0, 0.2) +
       1.0 * Eigen::Vector3d(0, 0.2, 0.5) + 1.5 * Eigen::Vector3d(0, 0.4, 0.6) +
       0.25 * Eigen::Vector3d(0, 0.45, 0.9)) / 5.25;
  EXPECT_LT((dsh::center_of_mass(model, data) - expected).norm(), 1e-15);

  // With a base pose: com = p + R com_local.
  const Eigen::Vector3d p(0.3, -1.2, 0.7);
  const Eigen::Quaterniond qb(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()));
  q.head<3>() = p;
  q.segment<4>(3) = dsh::from_eigen(qb);
  dsh::forward_kinematics(model, data, q);
  EXPECT_LT((dsh::center_of_mass(model, data) - (p + qb.toRotationMatrix() * expected)).norm(), 1e-14);

  // Jacobian of link3 at the first configuration, by hand: j1 column = z x ((0,0.4,0.9) - (0,0,0.5)),
  // j2 column = world x axis of link1 = (0,1,0), j3 column = axis Rz90 (0,1,0) = (-1,0,0).
  q.head<3>().setZero();
  q.segment<4>(3) = dsh::quat_identity();
  dsh::forward_kinematics(model, data, q);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  dsh::frame_jacobian(model, data, model.frame_id("link3"), J);
  Eigen::Matrix<double, 6, 1> c1, c2, c3;
  c1 << -0.4, 0, 0, 0, 0, 1;
  c2 << 0, 1, 0, 0, 0, 0;
  c3 << 0, 0, 0, -1, 0, 0;
  EXPECT_LT((J.col(6) - c1).cwiseAbs().maxCoeff(), 1e-15) << J.col(6).transpose();
  EXPECT_LT((J.col(7) - c2).cwiseAbs().maxCoeff(), 1e-15) << J.col(7).transpose();
  EXPECT_LT((J.col(8) - c3).cwiseAbs().maxCoeff(), 1e-15) << J.col(8).transpose();
}

TEST_F(ChainUrdf, LockingAJointFoldsItsChildIntoTheParentBody) {
  dsh::UrdfOptions options;
  options.locked_joints = {{"j2", 0.1}};
  const dsh::RobotModel locked = dsh::load_urdf_file(data_file("chain.urdf"), options);
  EXPECT_EQ(locked.njoints, 2);
  EXPECT_EQ(locked.nq, 9);
  EXPECT_EQ(locked.nv, 8);
  EXPECT_EQ(locked.nbodies, 3);
  EXPECT_EQ(locked.joint_names, (std::vector<std::string>{"j1", "j3"}));
  EXPECT_DOUBLE_EQ(locked.body_mass[1], 2.5);  // link1 + link2
  EXPECT_EQ(locked.frames[locked.frame_id("link2")].body, 1);
  try {
    locked.joint_id("j2");
    FAIL() << "locked joint still listed";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "locked")) << e.what();
  }
  std::mt19937_64 gen(3u);
  std::uniform_real_distribution<double> u(-1.0, 2.0);
  dsh::RobotData df = model.create_data(), dl = locked.create_data();
  for (int k = 0; k < 10; ++k) {
    Eigen::VectorXd qf = model.neutral(), ql = locked.neutral();
    qf[7] = ql[7] = u(gen);
    qf[9] = ql[8] = 3.0 * u(gen);
    qf[8] = 0.1;
    dsh::forward_kinematics(model, df, qf);
    dsh::forward_kinematics(locked, dl, ql);
    for (const char* name : {"base", "base_tip", "link1", "link2", "link3"}) {
      const Eigen::Isometry3d a = dsh::frame_placement(model, df, model.frame_id(name));
      const Eigen::Isometry3d b = dsh::frame_placement(locked, dl, locked.frame_id(name));
      EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-14) << name;
    }
    EXPECT_LT((dsh::center_of_mass(model, df) - dsh::center_of_mass(locked, dl)).norm(), 1e-14);
  }
}

TEST(UrdfString, LoadsFromAStringAndNamesTheSourceInErrors) {
  const std::string xml =
      "<robot name='one_link'><link name='only'><inertial><mass value='3'/>"
      "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link></robot>";
  const dsh::RobotModel m = dsh::load_urdf_string(xml);
  EXPECT_EQ(m.nq, 7);
  EXPECT_EQ(m.nv, 6);
  EXPECT_EQ(m.njoints, 0);
  EXPECT_EQ(m.urdf_path, "");
  EXPECT_DOUBLE_EQ(m.total_mass, 3.0);
  try {
    dsh::load_urdf_string("<robot name='x'><link name='a'>", {}, "my_source_name");
    FAIL() << "malformed XML accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "my_source_name")) << e.what();
  }
  // A robot without any mass is rejected.
  try {
    dsh::load_urdf_string("<robot name='massless'><link name='a'/></robot>", {}, "massless_source");
    FAIL() << "massless robot accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "massless_source")) << e.what();
    EXPECT_TRUE(contains(e.what(), "mass")) << e.what();
  }
}

// ---------------------------------------------------------------- errors

TEST(UrdfErrors, MissingFile) {
  const std::string path = data_file("no_such_robot_file.urdf");
  const std::string msg = load_error(path);
  EXPECT_TRUE(contains(msg, "no_such_robot_file.urdf")) << msg;
}

TEST(UrdfErrors, DirectoryInsteadOfFile) {
  const std::string msg = load_error(std::string(DSH_TEST_DATA_DIR) + "/meshes");
  EXPECT_TRUE(contains(msg, "meshes")) << msg;
}

TEST(UrdfErrors, MalformedXml) {
  const std::string msg = load_error(data_file("malformed.urdf"));
  EXPECT_TRUE(contains(msg, "malformed.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "malformed XML at line ")) << msg;
}

TEST(UrdfErrors, TwoRootLinks) {
  const std::string msg = load_error(data_file("two_roots.urdf"));
  EXPECT_TRUE(contains(msg, "two_roots.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "first_root")) << msg;
  EXPECT_TRUE(contains(msg, "second_root")) << msg;
}

TEST(UrdfErrors, RevoluteJointWithoutLimit) {
  const std::string msg = load_error(data_file("revolute_no_limit.urdf"));
  EXPECT_TRUE(contains(msg, "revolute_no_limit.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "elbow_without_limit")) << msg;
}

TEST(UrdfErrors, LockingAnUnknownJoint) {
  dsh::UrdfOptions options;
  options.locked_joints = {{"no_such_joint_to_lock", 0.0}};
  const std::string msg = load_error(data_file("chain.urdf"), options);
  EXPECT_TRUE(contains(msg, "chain.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "no_such_joint_to_lock")) << msg;
}

TEST(UrdfErrors, LockingAFixedJointOrWithANonFiniteValue) {
  dsh::UrdfOptions options;
  options.locked_joints = {{"base_to_tip", 0.0}};
  std::string msg = load_error(data_file("chain.urdf"), options);
  EXPECT_TRUE(contains(msg, "chain.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "base_to_tip")) << msg;
  EXPECT_TRUE(contains(msg, "fixed")) << msg;
  options.locked_joints = {{"j1", std::numeric_limits<double>::quiet_NaN()}};
  msg = load_error(data_file("chain.urdf"), options);
  EXPECT_TRUE(contains(msg, "chain.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "j1")) << msg;
}

TEST(UrdfErrors, FloatingJoint) {
  const std::string msg = load_error(data_file("floating_joint.urdf"));
  EXPECT_TRUE(contains(msg, "floating_joint.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "free_flyer_joint")) << msg;
  EXPECT_TRUE(contains(msg, "floating")) << msg;
}

// ---------------------------------------------------------------- geometry and mesh resolution

TEST_F(ChainUrdf, GeometryIsKeptAsWritten) {
  ASSERT_EQ(model.collision_geometry.size(), 4u);  // box, mesh, cylinder, sphere
  const dsh::GeometrySpec& box = model.collision_geometry[0];
  EXPECT_EQ(box.link, "base");
  EXPECT_EQ(box.frame, model.frame_id("base"));
  EXPECT_EQ(box.type, dsh::GeometryType::Box);
  EXPECT_LT((box.size - Eigen::Vector3d(0.2, 0.1, 0.05)).norm(), 1e-15);
  EXPECT_LT((box.frame_T_geometry.translation() - Eigen::Vector3d(0, 0, 0.05)).norm(), 1e-15);
  const dsh::GeometrySpec& mesh = model.collision_geometry[1];
  EXPECT_EQ(mesh.link, "link1");
  EXPECT_EQ(mesh.type, dsh::GeometryType::Mesh);
  EXPECT_EQ(mesh.mesh_uri, "meshes/dummy_mesh.stl");
  EXPECT_EQ(mesh.mesh_scale, Eigen::Vector3d(0.5, 0.5, 0.5));
  const dsh::GeometrySpec& cyl = model.collision_geometry[2];
  EXPECT_EQ(cyl.link, "link2");
  EXPECT_EQ(cyl.index, 0);
  EXPECT_EQ(cyl.type, dsh::GeometryType::Cylinder);
  EXPECT_LT((cyl.size - Eigen::Vector3d(0.03, 0.2, 0)).norm(), 1e-15);
  const dsh::GeometrySpec& sph = model.collision_geometry[3];
  EXPECT_EQ(sph.link, "link2");
  EXPECT_EQ(sph.index, 1);
  EXPECT_EQ(sph.type, dsh::GeometryType::Sphere);
  EXPECT_LT((sph.size - Eigen::Vector3d(0.04, 0, 0)).norm(), 1e-15);
  ASSERT_EQ(model.visual_geometry.size(), 1u);
  EXPECT_EQ(model.visual_geometry[0].mesh_uri, "dummy_mesh.stl");
  EXPECT_EQ(model.visual_geometry[0].mesh_scale, Eigen::Vector3d::Ones());
}

TEST_F(ChainUrdf, RelativeMeshPathsResolveNextToTheUrdf) {
  const std::vector<dsh::GeometrySpec> collision = dsh::resolve_geometry(model, true);
  ASSERT_EQ(collision.size(), model.collision_geometry.size());
  const std::string resolved = collision[1].mesh_uri;
  EXPECT_TRUE(fs::path(resolved).is_absolute()) << resolved;
  EXPECT_TRUE(same_file(resolved, data_file("meshes/dummy_mesh.stl"))) << resolved;
  EXPECT_EQ(collision[1].mesh_scale, Eigen::Vector3d(0.5, 0.5, 0.5));
  EXPECT_EQ(collision[0].type, dsh::GeometryType::Box);  // non-mesh entries untouched
  EXPECT_EQ(collision[0].mesh_uri, "");
  // The model itself keeps the URI as written.
  EXPECT_EQ(model.collision_geometry[1].mesh_uri, "meshes/dummy_mesh.stl");

  const std::vector<dsh::GeometrySpec> visual = dsh::resolve_geometry(model, false);
  ASSERT_EQ(visual.size(), 1u);
  EXPECT_TRUE(same_file(visual[0].mesh_uri, data_file("dummy_mesh.stl"))) << visual[0].mesh_uri;
  // The two dummy files are different files.
  EXPECT_FALSE(same_file(visual[0].mesh_uri, resolved));
}

TEST_F(ChainUrdf, MeshUriSchemes) {
  const std::string abs = fs::absolute(data_file("dummy_mesh.stl")).string();
  EXPECT_TRUE(same_file(dsh::resolve_mesh_uri(model, abs), abs));
  EXPECT_TRUE(same_file(dsh::resolve_mesh_uri(model, "file://" + abs), abs));
  // package://PKG/... is searched in the ancestors of the URDF folder (PKG = data/dsh_test_pkg).
  const std::string part = data_file("dsh_test_pkg/meshes/part.stl");
  EXPECT_TRUE(same_file(dsh::resolve_mesh_uri(model, "package://dsh_test_pkg/meshes/part.stl"), part));
  EXPECT_THROW(dsh::resolve_mesh_uri(model, "package://dsh_test_pkg/meshes/absent.stl"),
               std::invalid_argument);
  EXPECT_THROW(dsh::resolve_mesh_uri(model, "package://"), std::invalid_argument);
  EXPECT_THROW(dsh::resolve_mesh_uri(model, "no_such_dir/dummy_mesh.stl"), std::invalid_argument);

  // A model built from a string has no folder: package_dirs are searched.
  const std::string xml =
      "<robot name='pkg'><link name='only'><inertial><mass value='1'/>"
      "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial>"
      "<collision><geometry><mesh filename='package://dsh_test_pkg/meshes/part.stl'/></geometry>"
      "</collision></link></robot>";
  dsh::UrdfOptions options;
  options.package_dirs = {std::string(DSH_TEST_DATA_DIR)};
  const dsh::RobotModel with_dirs = dsh::load_urdf_string(xml, options);
  EXPECT_EQ(with_dirs.package_dirs, options.package_dirs);
  const std::vector<dsh::GeometrySpec> g = dsh::resolve_geometry(with_dirs);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_TRUE(same_file(g[0].mesh_uri, part)) << g[0].mesh_uri;
}

TEST(MeshResolution, UnresolvableMeshFailsOnlyWhenGeometryIsResolved) {
  // Loading without asking for geometry works.
  dsh::RobotModel model;
  ASSERT_NO_THROW(model = dsh::load_urdf_file(data_file("unresolvable_mesh.urdf")));
  EXPECT_EQ(model.njoints, 1);
  ASSERT_EQ(model.collision_geometry.size(), 2u);
  EXPECT_EQ(model.collision_geometry[1].mesh_uri, "package://dsh_no_such_package/meshes/missing_part.stl");
  try {
    dsh::resolve_geometry(model, true);
    FAIL() << "unresolvable mesh accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_TRUE(contains(msg, "arm_with_missing_mesh")) << msg;
    EXPECT_TRUE(contains(msg, "missing_part.stl")) << msg;
  }
  // No visual geometry: nothing to resolve.
  EXPECT_TRUE(dsh::resolve_geometry(model, false).empty());
}

TEST(MeshResolution, IcubCollisionMeshesAllResolveWithMillimetreScale) {
  const std::string urdf = DSH_ICUB_URDF;
  ASSERT_FALSE(urdf.empty()) << "DSH_ICUB_URDF is empty: configure with -DDSH_ICUB_URDF=<path of "
                                "icub-models' iCubGazeboV2_5/model.urdf>";
  ASSERT_TRUE(fs::is_regular_file(urdf)) << "DSH_ICUB_URDF = '" << urdf << "' does not exist";
  const dsh::RobotModel model = dsh::load_urdf_file(urdf);
  const std::vector<dsh::GeometrySpec> resolved = dsh::resolve_geometry(model, true);
  ASSERT_EQ(resolved.size(), model.collision_geometry.size());
  const std::string prefix = "package://iCub/";
  int meshes = 0;
  for (size_t i = 0; i < resolved.size(); ++i) {
    const dsh::GeometrySpec& raw = model.collision_geometry[i];
    if (raw.type != dsh::GeometryType::Mesh) continue;
    ++meshes;
    ASSERT_EQ(raw.mesh_uri.rfind(prefix, 0), 0u) << raw.link << ": " << raw.mesh_uri;
    EXPECT_EQ(raw.mesh_scale, Eigen::Vector3d::Constant(0.001)) << raw.link;
    const std::string& path = resolved[i].mesh_uri;
    EXPECT_EQ(resolved[i].link, raw.link);
    EXPECT_TRUE(fs::path(path).is_absolute()) << path;
    EXPECT_TRUE(fs::is_regular_file(path)) << raw.link << ": " << path;
    const std::string tail = "/iCub/" + raw.mesh_uri.substr(prefix.size());
    EXPECT_EQ(path.size() >= tail.size() ? path.substr(path.size() - tail.size()) : path, tail)
        << raw.link;
    EXPECT_EQ(resolved[i].mesh_scale, raw.mesh_scale);
  }
  EXPECT_GT(meshes, 20);  // every iCub body has a collision mesh
}

// The raw tree for the sim: every link (the fixed one too), joints depth first with their data.
TEST(UrdfTree, KeepsEveryLinkAndJointAsUrdfdomReadsThem) {
  const dsh::UrdfTree tree = dsh::read_urdf_tree_file(data_file("chain.urdf"));
  const dsh::RobotModel model = dsh::load_urdf_file(data_file("chain.urdf"));
  EXPECT_EQ(tree.links.size(), 5u);
  ASSERT_EQ(tree.joints.size(), 4u);
  double mass = 0.0;
  for (const auto& l : tree.links) mass += l.mass;
  EXPECT_NEAR(mass, model.total_mass, 1e-12) << "the model merges the fixed link's mass, the tree keeps it apart";
  std::vector<std::string> movable;
  for (const auto& j : tree.joints) {
    if (j.type != "fixed") movable.push_back(j.name);
    EXPECT_NEAR(j.axis.norm(), 1.0, 1e-12) << j.name;
  }
  EXPECT_EQ(movable, model.joint_names);
  for (const auto& j : tree.joints)
    if (j.type == "revolute") {
      const int k = model.joint_id(j.name);
      EXPECT_EQ(j.lower, model.lower_limits[k]);
      EXPECT_EQ(j.upper, model.upper_limits[k]);
    }
  EXPECT_THROW(dsh::read_urdf_tree_file(data_file("two_roots.urdf")), std::invalid_argument);
  EXPECT_THROW(dsh::read_urdf_tree_file(data_file("missing.urdf")), std::invalid_argument);
}
