// URDF loading (urdfdom -> RobotModel) on small hand-written files in tests/cpp/data, its error
// messages, mesh URI resolution, and the iCub collision meshes.

#include <console_bridge/console.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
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

// ---------------------------------------------------------------- topology and raw text (issue 11)
// Inputs that crashed (recursion on cycles, deep chains, deep XML) or were silently wrong.

namespace {

std::string link_xml(const std::string& name, double mass = 1.0) {
  return "<link name='" + name + "'><inertial><mass value='" + std::to_string(mass) +
         "'/><inertia ixx='0.1' ixy='0' ixz='0' iyy='0.1' iyz='0' izz='0.1'/></inertial></link>";
}
std::string joint_xml(const std::string& name, const std::string& parent, const std::string& child,
                      const std::string& type = "fixed") {
  const std::string limit = type == "fixed" ? "" : "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/>";
  return "<joint name='" + name + "' type='" + type + "'><parent link='" + parent + "'/><child link='" + child +
         "'/>" + limit + "</joint>";
}
std::string robot_xml(const std::string& body) { return "<robot name='toy'>" + body + "</robot>"; }

// what() of the std::invalid_argument of load_urdf_string (test failure if none / other).
std::string string_error(const std::string& xml) {
  try {
    dsh::load_urdf_string(xml, {}, "toy_source");
  } catch (const std::invalid_argument& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return "";
  }
  ADD_FAILURE() << "load_urdf_string accepted the URDF";
  return "";
}

// A chain of n joints l0 -> l1 -> ... -> ln.
std::string chain_xml(int n, const std::string& type = "fixed") {
  std::string body = link_xml("l0");
  for (int i = 0; i < n; ++i)
    body += link_xml("l" + std::to_string(i + 1)) +
            joint_xml("j" + std::to_string(i), "l" + std::to_string(i), "l" + std::to_string(i + 1), type);
  return robot_xml(body);
}

// The URDF written to a temporary file, removed at the end of the test.
class TempUrdf {
 public:
  TempUrdf(const std::string& name, const std::string& xml)
      : path_((fs::temp_directory_path() / ("dsh_" + std::to_string(::getpid()) + "_" + name + ".urdf")).string()) {
    std::ofstream(path_, std::ios::binary) << xml;
  }
  ~TempUrdf() { fs::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

std::string tree_error(const std::string& path) {
  try {
    dsh::read_urdf_tree_file(path);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "read_urdf_tree_file accepted " << path;
  return "";
}

}  // namespace

TEST(UrdfTopology, ASelfLoopNamesTheJointAndTheLink) {
  const std::string msg = string_error(robot_xml(link_xml("base") + link_xml("a") + joint_xml("j0", "base", "a") +
                                                 joint_xml("loop", "a", "a")));
  EXPECT_TRUE(contains(msg, "toy_source")) << msg;
  EXPECT_TRUE(contains(msg, "joint 'loop' has link 'a' as both parent and child (a self-loop")) << msg;
}

TEST(UrdfTopology, ACycleIsListedLinkByLink) {
  const std::string msg = string_error(robot_xml(link_xml("base") + link_xml("a") + link_xml("b") +
                                                 joint_xml("j0", "base", "a") + joint_xml("j1", "a", "b") +
                                                 joint_xml("j2", "b", "a")));
  EXPECT_TRUE(contains(msg, "the joints form a cycle: 'a' -(j1)-> 'b' -(j2)-> 'a'")) << msg;
  // A cycle apart from the root (urdfdom's tree would silently drop its links).
  const std::string apart = string_error(robot_xml(link_xml("base") + link_xml("a") + link_xml("b") +
                                                   joint_xml("j1", "a", "b") + joint_xml("j2", "b", "a")));
  EXPECT_TRUE(contains(apart, "the joints form a cycle: 'a' -(j1)-> 'b' -(j2)-> 'a'")) << apart;
  // A long cycle is shortened in the message.
  std::string body = link_xml("base") + link_xml("c0") + joint_xml("in", "base", "c0");
  for (int i = 0; i < 30; ++i)
    body += link_xml("c" + std::to_string(i + 1)) +
            joint_xml("k" + std::to_string(i), "c" + std::to_string(i), "c" + std::to_string(i + 1));
  const std::string longer = string_error(robot_xml(body + joint_xml("back", "c30", "c0")));
  EXPECT_TRUE(contains(longer, "the joints form a cycle: 'c0' -(k0)-> 'c1'")) << longer;
  EXPECT_TRUE(contains(longer, "... (31 joints) -(k29)-> 'c30' -(back)-> 'c0'")) << longer;
}

TEST(UrdfTopology, ALinkWithTwoParentsIsAnErrorNotADuplicate) {
  // Before: link c was added below both a and b, the model weighing 5 kg for 4 links of 1 kg.
  const std::string msg = string_error(robot_xml(link_xml("base") + link_xml("a") + link_xml("b") + link_xml("c") +
                                                 joint_xml("j_a", "base", "a") + joint_xml("j_b", "base", "b") +
                                                 joint_xml("a_c", "a", "c") + joint_xml("b_c", "b", "c")));
  EXPECT_TRUE(contains(msg, "link 'c' has two parents: joint 'a_c' (from link 'a') and joint 'b_c' (from link 'b')"))
      << msg;
}

TEST(UrdfTopology, ALinkOutsideTheTreeIsNamed) {
  const std::string msg = string_error(robot_xml(link_xml("base") + link_xml("arm") + link_xml("stray") +
                                                 joint_xml("j", "base", "arm")));
  EXPECT_TRUE(contains(msg, "2 root links (links that are no joint's child): 'base', 'stray'")) << msg;
}

TEST(UrdfTopology, AnUnknownLinkIsLeftToUrdfdomsMessage) {
  const std::string msg = string_error(robot_xml(link_xml("base") + joint_xml("j", "base", "nowhere", "revolute")));
  EXPECT_TRUE(contains(msg, "child link [nowhere] of joint [j] not found")) << msg;
}

TEST(UrdfTopology, ChainsLoadUpToTheDepthLimitAndAreRefusedBeyond) {
  // Before: the recursive walk overflowed the stack at about 7000 links.
  const dsh::RobotModel deep = dsh::load_urdf_string(chain_xml(dsh::kUrdfMaxTreeDepth, "revolute"));
  EXPECT_EQ(deep.njoints, dsh::kUrdfMaxTreeDepth);
  EXPECT_EQ(deep.nbodies, dsh::kUrdfMaxTreeDepth + 1);
  EXPECT_EQ(deep.body_parent.back(), dsh::kUrdfMaxTreeDepth - 1);
  EXPECT_EQ(deep.jacobian_columns(deep.frame_id("l1000")).size(), 6u + dsh::kUrdfMaxTreeDepth);
  const std::string limit = "is more than " + std::to_string(dsh::kUrdfMaxTreeDepth) + " joints long, the limit";
  std::string msg = string_error(chain_xml(dsh::kUrdfMaxTreeDepth + 1));
  EXPECT_TRUE(contains(msg, "the chain from root link 'l0' to link 'l1001' " + limit)) << msg;
  msg = string_error(chain_xml(7000, "revolute"));
  EXPECT_TRUE(contains(msg, limit)) << msg;
}

TEST(UrdfTopology, TheTreeReaderMakesTheSameChecks) {
  const TempUrdf cycle("cycle", robot_xml(link_xml("base") + link_xml("a") + link_xml("b") +
                                          joint_xml("j0", "base", "a") + joint_xml("j1", "a", "b") +
                                          joint_xml("j2", "b", "a")));
  std::string msg = tree_error(cycle.path());
  EXPECT_TRUE(contains(msg, cycle.path())) << msg;
  EXPECT_TRUE(contains(msg, "the joints form a cycle")) << msg;
  const TempUrdf deep("deep", chain_xml(7000));
  msg = tree_error(deep.path());
  EXPECT_TRUE(contains(msg, "joints long, the limit")) << msg;
  // The tree of a long chain is read without recursion, depth first.
  const TempUrdf ok("ok", chain_xml(dsh::kUrdfMaxTreeDepth));
  const dsh::UrdfTree tree = dsh::read_urdf_tree_file(ok.path());
  ASSERT_EQ(tree.joints.size(), static_cast<size_t>(dsh::kUrdfMaxTreeDepth));
  for (int i = 0; i < dsh::kUrdfMaxTreeDepth; ++i) ASSERT_EQ(tree.joints[i].name, "j" + std::to_string(i));
}

TEST(UrdfRawText, DeeplyNestedXmlIsRefusedBeforeTheXmlParser) {
  // robot + gazebo + n elements: the limit counts every level.
  const auto nested = [](int n) {
    std::string open, close;
    for (int i = 0; i < n; ++i) open += "<a x='>'>", close += "</a>";
    return "<robot name='toy'>" + link_xml("base") + "<gazebo>" + open + close + "</gazebo></robot>";
  };
  EXPECT_NO_THROW(dsh::load_urdf_string(nested(dsh::kUrdfMaxXmlNesting - 2)));
  const std::string limit = "XML elements nested deeper than " + std::to_string(dsh::kUrdfMaxXmlNesting) + " levels";
  std::string msg = string_error(nested(dsh::kUrdfMaxXmlNesting - 1));
  EXPECT_TRUE(contains(msg, limit)) << msg;
  msg = string_error(nested(100000));  // Before: a segfault inside TinyXML.
  EXPECT_TRUE(contains(msg, limit + " at line 1, column")) << msg;
  // Comments, CDATA and self-closed elements do not nest.
  std::string flat = "<robot name='toy'>" + link_xml("base");
  for (int i = 0; i < 500; ++i) flat += "<!-- <a> --><![CDATA[<b>]]><c/>";
  EXPECT_NO_THROW(dsh::load_urdf_string(flat + "</robot>"));
}

TEST(UrdfRawText, DtdsInvalidUtf8AndNulBytesAreRefusedWithTheirPosition) {
  std::string msg = string_error("<?xml version='1.0'?>\n<!DOCTYPE robot [<!ENTITY a 'aaaa'><!ENTITY b '&a;&a;'>]>" +
                                 robot_xml(link_xml("base")));
  EXPECT_TRUE(contains(msg, "the declaration '<!DOCTYPE' at line 2, column 1 is refused")) << msg;
  msg = string_error(robot_xml(link_xml("base") + link_xml("ar\xffm") + joint_xml("j", "base", "ar\xffm")));
  EXPECT_TRUE(contains(msg, "invalid UTF-8 byte \\xFF at line 1, column ")) << msg;
  EXPECT_TRUE(contains(msg, "<link name='ar' (a URDF must be UTF-8)")) << msg;
  // Overlong encodings and surrogates are not UTF-8 either; real multi-byte names are.
  EXPECT_TRUE(contains(string_error(robot_xml(link_xml("a\xc0\xaf"))), "invalid UTF-8 byte \\xC0")) << msg;
  EXPECT_TRUE(contains(string_error(robot_xml(link_xml("a\xed\xa0\x80"))), "invalid UTF-8 byte \\xED")) << msg;
  EXPECT_EQ(dsh::load_urdf_string(robot_xml(link_xml("\xc3\xa9paule"))).root_link, "\xc3\xa9paule");
  msg = string_error(robot_xml(link_xml("base")) + std::string(1, '\0') + "junk");
  EXPECT_TRUE(contains(msg, "NUL byte at line 1, column ")) << msg;
}

TEST(UrdfRawText, MessagesAreValidUtf8) {
  // A file name with a byte that is not UTF-8 is escaped in the message.
  const std::string msg = load_error(data_file("no_such_\xfe.urdf"));
  EXPECT_TRUE(contains(msg, "no_such_\\xFE.urdf")) << msg;
}

// ---------------------------------------------------------------- urdfdom's errors and physical checks

TEST(UrdfPhysics, UrdfdomErrorsAreExceptionsNotMasslessLinks) {
  // urdfdom logs these and goes on with a massless link.
  for (const char* mass : {"nan", "1.0kg", "1e999", "inf"}) {
    const std::string xml = robot_xml(link_xml("base") +
                                      "<link name='arm'><inertial><mass value='" + mass +
                                      "'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>" +
                                      joint_xml("j", "base", "arm"));
    const std::string msg = string_error(xml);
    EXPECT_TRUE(contains(msg, std::string("mass [") + mass + "] is not a float")) << msg;
    EXPECT_TRUE(contains(msg, "Could not parse inertial element for Link [arm]")) << msg;
  }
}

TEST(UrdfPhysics, MassAndInertiaAsMujocosCompiler) {
  const auto with_inertial = [](const std::string& mass, const std::string& moments) {
    return robot_xml(link_xml("base") + "<link name='arm'><inertial><mass value='" + mass + "'/><inertia " + moments +
                     " ixy='0' ixz='0' iyz='0'/></inertial></link>" + joint_xml("j", "base", "arm"));
  };
  const std::string unit = "ixx='0.1' iyy='0.1' izz='0.1'";
  EXPECT_TRUE(contains(string_error(with_inertial("-1", unit)), "link 'arm' <inertial>: mass -1 is negative"));
  EXPECT_TRUE(contains(string_error(with_inertial("0", unit)), "link 'arm' <inertial>: mass 0 with a nonzero inertia"));
  EXPECT_TRUE(contains(string_error(with_inertial("1", "ixx='-0.1' iyy='0.1' izz='0.1'")),
                       "not positive-definite (principal moments -0.1 0.1 0.1 kg.m^2)"));
  EXPECT_TRUE(contains(string_error(with_inertial("1", "ixx='0.1' iyy='0.1' izz='0.5'")),
                       "violates the triangle inequality (principal moments 0.1 0.1 0.5: 0.1 + 0.1 < 0.5)"));
  // A flat plate (A + B = C exactly) passes.
  EXPECT_NO_THROW(dsh::load_urdf_string(with_inertial("1", "ixx='0.1' iyy='0.2' izz='0.3'")));
  // Mass 0 with a zero inertia is a massless frame, like a link without <inertial>.
  const dsh::RobotModel frame = dsh::load_urdf_string(with_inertial("0", "ixx='0' iyy='0' izz='0'"));
  EXPECT_DOUBLE_EQ(frame.total_mass, 1.0);
  EXPECT_EQ(frame.frames.size(), 2u);
  // Finite inputs that overflow in the model.
  const std::string far = robot_xml(link_xml("base") + "<link name='arm'><inertial><origin xyz='1e10 0 0'/>"
                                    "<mass value='1e300'/><inertia " + unit + " ixy='0' ixz='0' iyz='0'/></inertial></link>" +
                                    joint_xml("j", "base", "arm"));
  EXPECT_TRUE(contains(string_error(far), "body 'base': mass, centre of mass or inertia overflow"));
}

TEST(UrdfPhysics, JointLimitsAndDynamics) {
  const auto shoulder = [](const std::string& limit, const std::string& extra = "") {
    return robot_xml(link_xml("base") + link_xml("arm") +
                     "<joint name='shoulder' type='revolute'><parent link='base'/><child link='arm'/>"
                     "<axis xyz='0 0 1'/><limit " + limit + "/>" + extra + "</joint>");
  };
  EXPECT_TRUE(contains(string_error(shoulder("lower='-1' upper='1' effort='10' velocity='-2'")),
                       "joint 'shoulder' <limit> velocity -2 is negative"));
  EXPECT_TRUE(contains(string_error(shoulder("lower='-1' upper='1' effort='-10' velocity='2'")),
                       "joint 'shoulder' <limit> effort -10 is negative"));
  EXPECT_TRUE(contains(string_error(shoulder("lower='1' upper='-1' effort='10' velocity='2'")),
                       "joint 'shoulder' has lower limit 1 above upper limit -1"));
  EXPECT_TRUE(contains(string_error(shoulder("lower='-1' upper='1' effort='10' velocity='2'", "<dynamics damping='-1'/>")),
                       "joint 'shoulder' <dynamics> damping -1 must be finite and non-negative"));
  const dsh::RobotModel still = dsh::load_urdf_string(shoulder("lower='0' upper='0' effort='0' velocity='0'"));
  EXPECT_EQ(still.velocity_limits[0], 0.0);  // zero is a bound, not an error
}

TEST(UrdfPhysics, GeometrySizes) {
  const auto arm = [](const std::string& element) {
    return robot_xml(link_xml("base") + "<link name='arm'>" + element + "</link>" + joint_xml("j", "base", "arm"));
  };
  EXPECT_TRUE(contains(string_error(arm("<collision><geometry><box size='-0.1 0.1 0.1'/></geometry></collision>")),
                       "link 'arm' collision 0: box size -0.1 0.1 0.1 must be finite and non-negative"));
  EXPECT_TRUE(contains(string_error(arm("<collision><geometry><cylinder radius='-0.1' length='1'/></geometry></collision>")),
                       "link 'arm' collision 0: cylinder radius -0.1 must be finite and non-negative"));
  EXPECT_TRUE(contains(string_error(arm("<visual><geometry><sphere radius='-1'/></geometry></visual>")),
                       "link 'arm' visual 0: sphere radius -1 must be finite and non-negative"));
  EXPECT_TRUE(contains(string_error(arm("<visual><geometry><mesh filename='a.stl' scale='0 1 1'/></geometry></visual>")),
                       "link 'arm' visual 0: mesh scale 0 1 1 must be finite and nonzero"));
  EXPECT_TRUE(contains(string_error(arm("<visual><geometry><box size='1 1 1kg'/></geometry></visual>")),
                       "Could not parse visual element for Link [arm]"));
  // A mirrored mesh (negative scale) is fine.
  EXPECT_NO_THROW(dsh::load_urdf_string(arm("<visual><geometry><mesh filename='a.stl' scale='-1 1 1'/></geometry></visual>")));
}

// ---------------------------------------------------------------- console_bridge capture

namespace {
class CountingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string&, console_bridge::LogLevel, const char*, int) override { ++count; }
  std::atomic<int> count{0};
};
}  // namespace

TEST(UrdfLog, TheCallersHandlerIsRestoredAndGetsNoUrdfdomMessages) {
  console_bridge::OutputHandler* const before = console_bridge::getOutputHandler();
  CountingHandler mine;
  console_bridge::useOutputHandler(&mine);
  EXPECT_TRUE(contains(string_error(robot_xml(link_xml("base") + joint_xml("j", "base", "nowhere"))), "nowhere"));
  EXPECT_EQ(console_bridge::getOutputHandler(), &mine);
  EXPECT_EQ(mine.count, 0);
  // console_bridge's "previous" handler does not point at the parse's (destroyed) handler either.
  console_bridge::restorePreviousOutputHandler();
  CONSOLE_BRIDGE_logError("a message after the parse");
  EXPECT_EQ(mine.count, 1);
  console_bridge::useOutputHandler(before);
  console_bridge::useOutputHandler(before);  // and as "previous"
}

TEST(UrdfLog, ParsesInSeveralThreadsGetTheirOwnErrors) {
  // console_bridge has one global handler: each thread must still see only its own urdfdom errors.
  std::vector<std::thread> threads;
  std::vector<std::string> errors(8);
  std::vector<double> masses(8, 0.0);
  for (int t = 0; t < 8; ++t)
    threads.emplace_back([t, &errors, &masses] {
      for (int k = 0; k < 20; ++k) {
        const std::string name = "arm" + std::to_string(t);
        if (t % 2 == 0) {
          try {
            dsh::load_urdf_string(robot_xml(link_xml("base") + "<link name='" + name +
                                            "'><inertial><mass value='nan'/></inertial></link>" +
                                            joint_xml("j", "base", name)));
          } catch (const std::invalid_argument& e) {
            errors[t] = e.what();
          }
        } else {
          masses[t] = dsh::load_urdf_string(chain_xml(5)).total_mass;
        }
      }
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 8; ++t) {
    if (t % 2 == 0) {
      EXPECT_TRUE(contains(errors[t], "Link [arm" + std::to_string(t) + "]")) << errors[t];
      EXPECT_FALSE(contains(errors[t], "Link [arm" + std::to_string((t + 2) % 8) + "]")) << errors[t];
    } else {
      EXPECT_DOUBLE_EQ(masses[t], 6.0);
    }
  }
}

TEST(UrdfTree, IcubLinksWithoutInertialAreMasslessFrames) {
  const dsh::UrdfTree tree = dsh::read_urdf_tree_file(DSH_ICUB_URDF);
  const dsh::RobotModel model = dsh::load_urdf_file(DSH_ICUB_URDF);
  int frames = 0;
  for (const auto& l : tree.links) {
    frames += l.mass == 0.0;
    EXPECT_EQ(model.frame_names[model.frame_id(l.name)], l.name);
  }
  EXPECT_EQ(tree.links.size(), 213u);
  EXPECT_EQ(frames, 174);  // sole, F/T, DH, IMU and skin frames
  EXPECT_EQ(model.frames.size(), tree.links.size());
}
