// Kinematics on the iCub URDF (icub-models, iCubGazeboV2_5): finite-difference checks of the
// frame and CoM Jacobians, mass, locked joints, integrate() and input validation.
// The URDF path comes from the DSH_ICUB_URDF compile definition; the tests FAIL (not skip)
// when it is empty or missing.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "dshumanoid/math/quaternion.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/robot_model.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

namespace {

namespace dsh = dshumanoid;
using Matrix6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Matrix3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;
constexpr double kPi = 3.14159265358979323846;

// Returns "" when the iCub URDF is usable, otherwise the reason.
std::string icub_urdf_problem() {
  const std::string path = DSH_ICUB_URDF;
  if (path.empty())
    return "DSH_ICUB_URDF is empty: configure with -DDSH_ICUB_URDF=<icub-models>/share/iCub/robots/"
           "iCubGazeboV2_5/model.urdf";
  if (!std::filesystem::is_regular_file(path))
    return "DSH_ICUB_URDF = '" + path + "' does not exist or is not a file";
  return "";
}

class IcubKinematics : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string problem = icub_urdf_problem();
    ASSERT_TRUE(problem.empty()) << problem;
    model_ = std::make_unique<dsh::RobotModel>(dsh::load_urdf_file(DSH_ICUB_URDF));
    ASSERT_GT(model_->njoints, 0);
  }

  const dsh::RobotModel& model() const { return *model_; }

  // Random configuration: base position in [-1, 1]^3, uniform random base orientation,
  // joints uniform within their limits (or [-pi, pi] when unbounded).
  Eigen::VectorXd random_configuration(std::mt19937_64& gen) const {
    const dsh::RobotModel& m = model();
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::VectorXd q(m.nq);
    for (int i = 0; i < 3; ++i) q[i] = u(gen);
    Eigen::Vector4d quat(n(gen), n(gen), n(gen), n(gen));
    q.segment<4>(3) = quat / quat.norm();
    for (int j = 0; j < m.njoints; ++j) {
      double lo = m.lower_limits[j], hi = m.upper_limits[j];
      if (!std::isfinite(lo)) lo = -kPi;
      if (!std::isfinite(hi)) hi = kPi;
      q[7 + j] = lo + (hi - lo) * 0.5 * (u(gen) + 1.0);
    }
    return q;
  }

  std::unique_ptr<dsh::RobotModel> model_;
};

std::vector<int> frames_under_test(const dsh::RobotModel& m, std::mt19937_64& gen) {
  std::vector<int> frames;
  for (const char* name : {"l_hand", "r_hand", "l_sole", "r_sole", "chest", "head", "root_link"})
    frames.push_back(m.frame_id(name));
  std::uniform_int_distribution<int> pick(0, static_cast<int>(m.frames.size()) - 1);
  while (frames.size() < 13) {
    const int f = pick(gen);
    if (std::find(frames.begin(), frames.end(), f) == frames.end()) frames.push_back(f);
  }
  return frames;
}

}  // namespace

// ---------------------------------------------------------------- Jacobians by finite differences

namespace {

constexpr dsh::ReferenceFrame kReferences[] = {dsh::ReferenceFrame::LocalWorldAligned, dsh::ReferenceFrame::World,
                                               dsh::ReferenceFrame::Local};

// The frame's twist [linear; angular] in `reference` by central differences of its placements Tp,
// Tm at q+, q- (step h), with T0 its placement at q: LocalWorldAligned: origin velocity and
// rotation_log(Rp Rm^T) / (2h), world axes; World: velocity of the body point at the world origin
// (that point's positions at q+ and q-), world axes; Local: R0^T origin velocity and
// rotation_log(Rm^T Rp) / (2h), frame axes.
Eigen::Matrix<double, 6, 1> finite_difference_twist(const Eigen::Isometry3d& T0, const Eigen::Isometry3d& Tp,
                                                    const Eigen::Isometry3d& Tm, double h,
                                                    dsh::ReferenceFrame reference) {
  Eigen::Matrix<double, 6, 1> twist;
  const Eigen::Vector3d origin_velocity = (Tp.translation() - Tm.translation()) / (2.0 * h);
  const Eigen::Vector3d world_w = dsh::rotation_log(Tp.linear() * Tm.linear().transpose()) / (2.0 * h);
  switch (reference) {
    case dsh::ReferenceFrame::LocalWorldAligned:
      twist << origin_velocity, world_w;
      break;
    case dsh::ReferenceFrame::World: {
      const Eigen::Vector3d point_in_frame = T0.inverse() * Eigen::Vector3d::Zero();
      twist << (Tp * point_in_frame - Tm * point_in_frame) / (2.0 * h), world_w;
      break;
    }
    case dsh::ReferenceFrame::Local:
      twist << T0.linear().transpose() * origin_velocity,
          dsh::rotation_log(Tm.linear().transpose() * Tp.linear()) / (2.0 * h);
      break;
  }
  return twist;
}

// Central differences (step h) of the frame Jacobians of `frames`, in every ReferenceFrame, and of
// the CoM Jacobian at q: q is perturbed with dshumanoid::integrate along each velocity unit vector
// e_i and each Jacobian column compared with finite_difference_twist. Returns the number of
// (column, frame, reference) triples checked, -1 at the first mismatch.
int check_jacobians_by_finite_differences(const dsh::RobotModel& m, const Eigen::VectorXd& q,
                                          const std::vector<int>& frames, double h, double tol,
                                          const std::string& label) {
  dsh::RobotData data = m.create_data();
  dsh::RobotData data_plus = m.create_data(), data_minus = m.create_data();
  Matrix6X J(6, m.nv);
  Matrix3X Jcom(3, m.nv);
  Eigen::VectorXd q_plus(m.nq), q_minus(m.nq), e(m.nv);
  dsh::forward_kinematics(m, data, q);
  std::vector<std::vector<Matrix6X>> jacobians(std::size(kReferences));  // [reference][frame]
  std::vector<Eigen::Isometry3d> placements;
  for (int f : frames) placements.push_back(dsh::frame_placement(m, data, f));
  for (size_t r = 0; r < std::size(kReferences); ++r)
    for (int f : frames) {
      dsh::frame_jacobian(m, data, f, J, kReferences[r]);
      jacobians[r].push_back(J);
    }
  dsh::com_jacobian(m, data, Jcom);
  int checked = 0;
  for (int i = 0; i < m.nv; ++i) {
    e.setZero();
    e[i] = 1.0;
    dsh::integrate(m, q, e, h, q_plus);
    dsh::integrate(m, q, e, -h, q_minus);
    dsh::forward_kinematics(m, data_plus, q_plus);
    dsh::forward_kinematics(m, data_minus, q_minus);
    for (size_t k = 0; k < frames.size(); ++k) {
      const int f = frames[k];
      const Eigen::Isometry3d Tp = dsh::frame_placement(m, data_plus, f);
      const Eigen::Isometry3d Tm = dsh::frame_placement(m, data_minus, f);
      for (size_t r = 0; r < std::size(kReferences); ++r) {
        const Eigen::Matrix<double, 6, 1> fd = finite_difference_twist(placements[k], Tp, Tm, h, kReferences[r]);
        const Eigen::Matrix<double, 6, 1> analytic = jacobians[r][k].col(i);
        const double lin_error = (analytic.head<3>() - fd.head<3>()).cwiseAbs().maxCoeff();
        const double ang_error = (analytic.tail<3>() - fd.tail<3>()).cwiseAbs().maxCoeff();
        EXPECT_LT(lin_error, tol) << label << ", frame '" << m.frames[f].name << "', " << dsh::to_string(kReferences[r])
                                  << ", column " << i << " (linear): analytic " << analytic.head<3>().transpose()
                                  << " vs finite difference " << fd.head<3>().transpose();
        EXPECT_LT(ang_error, tol) << label << ", frame '" << m.frames[f].name << "', " << dsh::to_string(kReferences[r])
                                  << ", column " << i << " (angular): analytic " << analytic.tail<3>().transpose()
                                  << " vs finite difference " << fd.tail<3>().transpose();
        if (!(lin_error < tol) || !(ang_error < tol)) return -1;  // stop at the first mismatch (one clear message)
        ++checked;
      }
    }
    const Eigen::Vector3d dcom =
        (dsh::center_of_mass(m, data_plus) - dsh::center_of_mass(m, data_minus)) / (2.0 * h);
    EXPECT_LT((Jcom.col(i) - dcom).cwiseAbs().maxCoeff(), tol)
        << label << ", CoM Jacobian column " << i << ": analytic " << Jcom.col(i).transpose()
        << " vs finite difference " << dcom.transpose();
    if ((Jcom.col(i) - dcom).cwiseAbs().maxCoeff() >= tol) return -1;
  }
  return checked;
}

}  // namespace

TEST_F(IcubKinematics, FrameAndComJacobiansMatchCentralDifferences) {
  const dsh::RobotModel& m = model();
  std::mt19937_64 gen(7u);
  const std::vector<int> frames = frames_under_test(m, gen);
  const int n_configurations = 20;
  int columns_checked = 0;
  for (int c = 0; c < n_configurations; ++c) {
    const Eigen::VectorXd q = random_configuration(gen);
    const int checked = check_jacobians_by_finite_differences(
        m, q, frames, 1e-6, 1e-7, "iCub configuration " + std::to_string(c));
    ASSERT_GE(checked, 0);
    columns_checked += checked;
  }
  EXPECT_EQ(columns_checked, n_configurations * m.nv * static_cast<int>(frames.size() * std::size(kReferences)));
}

// The iCub has only revolute joints: the small test chain (revolute, prismatic, continuous and a
// fixed link with a rotated origin) covers the prismatic columns.
TEST(ChainKinematics, FrameAndComJacobiansMatchCentralDifferences) {
  const dsh::RobotModel m = dsh::load_urdf_file(std::string(DSH_TEST_DATA_DIR) + "/chain.urdf");
  ASSERT_EQ(m.joint_types[1], dsh::JointType::Prismatic);
  std::vector<int> frames;
  for (int f = 0; f < static_cast<int>(m.frames.size()); ++f) frames.push_back(f);
  std::mt19937_64 gen(31u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int c = 0; c < 20; ++c) {
    Eigen::VectorXd q(m.nq);
    for (int i = 0; i < 3; ++i) q[i] = u(gen);
    const Eigen::Vector4d quat(n(gen), n(gen), n(gen), n(gen));
    q.segment<4>(3) = quat.normalized();
    q[7] = -1.0 + 1.5 * (u(gen) + 1.0);   // j1 in [-1, 2]
    q[8] = 0.125 * (u(gen) + 1.0);        // j2 in [0, 0.25]
    q[9] = 3.0 * kPi * u(gen);            // j3 continuous, beyond +-pi
    const int checked =
        check_jacobians_by_finite_differences(m, q, frames, 1e-6, 1e-7, "chain configuration " + std::to_string(c));
    ASSERT_EQ(checked, m.nv * static_cast<int>(frames.size() * std::size(kReferences)));
  }
}

TEST_F(IcubKinematics, JacobianColumnsOutsideSupportAreExactlyZero) {
  const dsh::RobotModel& m = model();
  std::mt19937_64 gen(11u);
  dsh::RobotData data = m.create_data();
  Matrix6X J(6, m.nv);
  for (int c = 0; c < 5; ++c) {
    dsh::forward_kinematics(m, data, random_configuration(gen));
    for (int f = 0; f < static_cast<int>(m.frames.size()); ++f) {
      const std::vector<int>& cols = m.jacobian_columns(f);
      ASSERT_TRUE(std::is_sorted(cols.begin(), cols.end())) << m.frames[f].name;
      ASSERT_GE(cols.size(), 6u);
      for (int k = 0; k < 6; ++k) ASSERT_EQ(cols[k], k) << m.frames[f].name;
      const std::set<int> support(cols.begin(), cols.end());
      for (dsh::ReferenceFrame reference : kReferences) {
        J.setConstant(std::numeric_limits<double>::quiet_NaN());  // must be overwritten
        dsh::frame_jacobian(m, data, f, J, reference);
        ASSERT_TRUE(J.allFinite()) << m.frames[f].name << " " << dsh::to_string(reference);
        for (int col = 0; col < m.nv; ++col) {
          if (support.count(col)) continue;
          for (int r = 0; r < 6; ++r)
            ASSERT_EQ(J(r, col), 0.0) << "frame '" << m.frames[f].name << "' column " << col << " "
                                      << dsh::to_string(reference);
        }
      }
    }
  }
  // Support sets follow the tree: the left hand depends on the left elbow and the torso, not
  // on the right arm or the legs; the root link only on the base.
  const auto has = [&](const char* frame, const char* joint) {
    const auto& cols = m.jacobian_columns(m.frame_id(frame));
    return std::find(cols.begin(), cols.end(), 6 + m.joint_id(joint)) != cols.end();
  };
  EXPECT_TRUE(has("l_hand", "l_elbow"));
  EXPECT_TRUE(has("l_hand", "torso_yaw"));
  EXPECT_FALSE(has("l_hand", "r_elbow"));
  EXPECT_FALSE(has("l_hand", "l_knee"));
  EXPECT_TRUE(has("r_sole", "r_knee"));
  EXPECT_FALSE(has("r_sole", "l_knee"));
  EXPECT_FALSE(has("r_sole", "torso_pitch"));
  EXPECT_TRUE(has("head", "neck_yaw"));
  EXPECT_EQ(m.jacobian_columns(m.frame_id("root_link")).size(), 6u);
}

TEST(ReferenceFrameNames, RoundTripAndUnknownNamesListTheAcceptedOnes) {
  for (dsh::ReferenceFrame reference : kReferences)
    EXPECT_EQ(dsh::reference_frame_from_string(dsh::to_string(reference)), reference);
  EXPECT_STREQ(dsh::to_string(dsh::ReferenceFrame::LocalWorldAligned), "local_world_aligned");
  for (const char* bad : {"LOCAL", "world_aligned", ""}) {
    try {
      dsh::reference_frame_from_string(bad);
      ADD_FAILURE() << "accepted reference '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()),
                std::string("reference must be 'local_world_aligned', 'world' or 'local', got '") + bad + "'");
    }
  }
}

// The three references are one twist seen three ways: Local = blockdiag(R^T, R^T) LWA and
// World = [I, S(p); 0, I] LWA, with (R, p) the frame's placement (and LWA itself unchanged).
TEST_F(IcubKinematics, ReferencesAreRelatedByTheFramePlacement) {
  const dsh::RobotModel& m = model();
  std::mt19937_64 gen(3u);
  dsh::RobotData data = m.create_data();
  Matrix6X lwa(6, m.nv), world(6, m.nv), local(6, m.nv), expected(6, m.nv);
  for (int c = 0; c < 5; ++c) {
    dsh::forward_kinematics(m, data, random_configuration(gen));
    for (const char* name : {"l_hand", "r_sole", "head", "root_link"}) {
      const int f = m.frame_id(name);
      dsh::frame_jacobian(m, data, f, lwa);
      dsh::frame_jacobian(m, data, f, world, dsh::ReferenceFrame::World);
      dsh::frame_jacobian(m, data, f, local, dsh::ReferenceFrame::Local);
      const Eigen::Isometry3d T = dsh::frame_placement(m, data, f);
      expected.topRows<3>() = T.linear().transpose() * lwa.topRows<3>();
      expected.bottomRows<3>() = T.linear().transpose() * lwa.bottomRows<3>();
      EXPECT_LT((local - expected).cwiseAbs().maxCoeff(), 1e-12) << name;
      expected.topRows<3>() = lwa.topRows<3>() + dsh::skew(T.translation()) * lwa.bottomRows<3>();
      expected.bottomRows<3>() = lwa.bottomRows<3>();
      EXPECT_LT((world - expected).cwiseAbs().maxCoeff(), 1e-12) << name;
      EXPECT_GT((world - lwa).cwiseAbs().maxCoeff(), 1e-3) << name << ": World must differ from LWA off the origin";
      EXPECT_GT((local - lwa).cwiseAbs().maxCoeff(), 1e-3) << name << ": Local must differ from LWA when rotated";
    }
  }
}

// ---------------------------------------------------------------- mass, CoM

TEST_F(IcubKinematics, TotalMassIsThatOfTheUrdf) {
  const dsh::RobotModel& m = model();
  EXPECT_NEAR(m.total_mass, 33.06, 0.01);
  ASSERT_EQ(static_cast<int>(m.body_mass.size()), m.nbodies);
  const double sum = std::accumulate(m.body_mass.begin(), m.body_mass.end(), 0.0);
  EXPECT_NEAR(sum, m.total_mass, 1e-12);
  for (double mb : m.body_mass) EXPECT_GE(mb, 0.0);
}

TEST_F(IcubKinematics, CenterOfMassFollowsTheBasePose) {
  // com(base pose T, joints) = T * com(identity base, joints), and it is the mass-weighted mean
  // of the body CoMs.
  const dsh::RobotModel& m = model();
  std::mt19937_64 gen(13u);
  dsh::RobotData data = m.create_data();
  for (int c = 0; c < 10; ++c) {
    Eigen::VectorXd q = random_configuration(gen);
    dsh::forward_kinematics(m, data, q);
    const Eigen::Vector3d com = dsh::center_of_mass(m, data);
    EXPECT_EQ(com, data.com);
    Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
    for (int b = 0; b < m.nbodies; ++b)
      weighted += m.body_mass[b] * (data.world_p_body[b] + data.world_R_body[b] * m.body_com[b]);
    EXPECT_LT((com - weighted / m.total_mass).norm(), 1e-12);

    const Eigen::Vector3d p = q.head<3>();
    const Eigen::Matrix3d R = dsh::quat_to_matrix(q.segment<4>(3));
    q.head<3>().setZero();
    q.segment<4>(3) = dsh::quat_identity();
    dsh::forward_kinematics(m, data, q);
    const Eigen::Vector3d com_local = dsh::center_of_mass(m, data);
    EXPECT_LT((com - (p + R * com_local)).norm(), 1e-12);
  }
}

// ---------------------------------------------------------------- locked joints

TEST_F(IcubKinematics, LockedJointsGiveTheSamePlacementsAsTheFullModel) {
  const dsh::RobotModel& full = model();
  dsh::UrdfOptions options;
  options.locked_joints = {{"l_elbow", 0.5}, {"torso_yaw", -0.2}};
  const dsh::RobotModel locked = dsh::load_urdf_file(DSH_ICUB_URDF, options);
  EXPECT_EQ(locked.nq, full.nq - 2);
  EXPECT_EQ(locked.nv, full.nv - 2);
  EXPECT_EQ(locked.njoints, full.njoints - 2);
  EXPECT_EQ(locked.locked_joints, options.locked_joints);
  EXPECT_THROW(locked.joint_id("l_elbow"), std::invalid_argument);
  EXPECT_THROW(locked.joint_id("torso_yaw"), std::invalid_argument);
  ASSERT_EQ(locked.frames.size(), full.frames.size());
  EXPECT_NEAR(locked.total_mass, full.total_mass, 1e-12);

  std::mt19937_64 gen(17u);
  dsh::RobotData data_full = full.create_data();
  dsh::RobotData data_locked = locked.create_data();
  for (int c = 0; c < 10; ++c) {
    const Eigen::VectorXd q_full_random = random_configuration(gen);
    // Locked configuration: same base, the remaining joints at random values within limits.
    Eigen::VectorXd q_locked(locked.nq);
    q_locked.head<7>() = q_full_random.head<7>();
    for (int j = 0; j < locked.njoints; ++j)
      q_locked[7 + j] = q_full_random[7 + full.joint_id(locked.joint_names[j])];
    Eigen::VectorXd q_full = q_full_random;
    q_full[7 + full.joint_id("l_elbow")] = 0.5;
    q_full[7 + full.joint_id("torso_yaw")] = -0.2;

    dsh::forward_kinematics(full, data_full, q_full);
    dsh::forward_kinematics(locked, data_locked, q_locked);
    for (size_t f = 0; f < full.frames.size(); ++f) {
      const std::string& name = full.frames[f].name;
      const Eigen::Isometry3d Tf = dsh::frame_placement(full, data_full, static_cast<int>(f));
      const Eigen::Isometry3d Tl = dsh::frame_placement(locked, data_locked, locked.frame_id(name));
      ASSERT_LT((Tf.translation() - Tl.translation()).cwiseAbs().maxCoeff(), 1e-12) << name;
      ASSERT_LT((Tf.linear() - Tl.linear()).cwiseAbs().maxCoeff(), 1e-12) << name;
    }
    EXPECT_LT((dsh::center_of_mass(full, data_full) - dsh::center_of_mass(locked, data_locked))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
  }
}

// ---------------------------------------------------------------- integrate

TEST_F(IcubKinematics, IntegrateOfZeroVelocityIsIdentity) {
  const dsh::RobotModel& m = model();
  std::mt19937_64 gen(19u);
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv);
  Eigen::VectorXd out(m.nq);
  for (int c = 0; c < 20; ++c) {
    const Eigen::VectorXd q = random_configuration(gen);
    for (double dt : {0.0, 1e-3, 0.5, -2.0}) {
      out.setConstant(std::numeric_limits<double>::quiet_NaN());
      dsh::integrate(m, q, v, dt, out);
      EXPECT_EQ(out.head<3>(), q.head<3>());
      EXPECT_EQ(out.tail(m.njoints), q.tail(m.njoints));
      EXPECT_LT((out.segment<4>(3) - q.segment<4>(3)).cwiseAbs().maxCoeff(), 1e-15);
    }
  }
}

TEST_F(IcubKinematics, IntegrateFollowsTheWorldFrameBaseTwist) {
  const dsh::RobotModel& m = model();
  std::mt19937_64 gen(23u);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int c = 0; c < 10; ++c) {
    const Eigen::VectorXd q = random_configuration(gen);
    Eigen::VectorXd v(m.nv);
    for (int i = 0; i < m.nv; ++i) v[i] = n(gen);
    const double dt = 0.01;
    Eigen::VectorXd out(m.nq);
    dsh::integrate(m, q, v, dt, out);
    EXPECT_LT((out.head<3>() - (q.head<3>() + dt * v.head<3>())).norm(), 1e-15);
    EXPECT_LT((out.tail(m.njoints) - (q.tail(m.njoints) + dt * v.tail(m.njoints))).norm(), 1e-14);
    const Eigen::Matrix3d expected =
        Eigen::AngleAxisd(v.segment<3>(3).norm() * dt, v.segment<3>(3).normalized()).toRotationMatrix() *
        dsh::quat_to_matrix(q.segment<4>(3));
    EXPECT_LT((dsh::quat_to_matrix(out.segment<4>(3)) - expected).cwiseAbs().maxCoeff(), 1e-14);
    // q_out may alias q.
    Eigen::VectorXd q_alias = q;
    dsh::integrate(m, q_alias, v, dt, q_alias);
    EXPECT_LT((q_alias - out).cwiseAbs().maxCoeff(), 1e-15);
  }
}

// ---------------------------------------------------------------- errors

TEST_F(IcubKinematics, QueriesBeforeForwardKinematicsThrowRuntimeError) {
  const dsh::RobotModel& m = model();
  dsh::RobotData data = m.create_data();
  const int f = m.frame_id("l_sole");
  EXPECT_THROW(dsh::frame_placement(m, data, f), std::runtime_error);
  EXPECT_THROW(dsh::frame_position(m, data, f), std::runtime_error);
  Matrix6X J(6, m.nv);
  EXPECT_THROW(dsh::frame_jacobian(m, data, f, J), std::runtime_error);
  EXPECT_THROW(dsh::center_of_mass(m, data), std::runtime_error);
  EXPECT_THROW(dsh::update_frame_placements(m, data), std::runtime_error);
  // and they work afterwards
  dsh::forward_kinematics(m, data, m.neutral());
  EXPECT_NO_THROW(dsh::frame_placement(m, data, f));
}

namespace {
// Runs forward_kinematics and returns what() of the std::invalid_argument it must throw.
std::string fk_error(const dsh::RobotModel& m, const Eigen::VectorXd& q) {
  dsh::RobotData data = m.create_data();
  try {
    dsh::forward_kinematics(m, data, q);
  } catch (const std::invalid_argument& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return "";
  }
  ADD_FAILURE() << "forward_kinematics accepted the bad configuration " << q.transpose();
  return "";
}
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST_F(IcubKinematics, ForwardKinematicsRejectsBadConfigurations) {
  const dsh::RobotModel& m = model();
  const Eigen::VectorXd q0 = m.neutral();

  // Wrong sizes.
  for (int size : {0, m.nq - 1, m.nq + 1, m.nv}) {
    const std::string msg = fk_error(m, Eigen::VectorXd::Zero(size));
    EXPECT_TRUE(contains(msg, "size " + std::to_string(size))) << msg;
    EXPECT_TRUE(contains(msg, std::to_string(m.nq))) << msg;
  }
  // NaN / Inf in a joint: the message names the index and the joint.
  const int knee = m.joint_id("r_knee");
  Eigen::VectorXd q = q0;
  q[7 + knee] = std::numeric_limits<double>::quiet_NaN();
  std::string msg = fk_error(m, q);
  EXPECT_TRUE(contains(msg, "q[" + std::to_string(7 + knee) + "]")) << msg;
  EXPECT_TRUE(contains(msg, "r_knee")) << msg;
  q = q0;
  q[m.nq - 1] = std::numeric_limits<double>::infinity();
  msg = fk_error(m, q);
  EXPECT_TRUE(contains(msg, "q[" + std::to_string(m.nq - 1) + "]")) << msg;
  EXPECT_TRUE(contains(msg, m.joint_names.back())) << msg;
  // NaN in the base position and in the base quaternion.
  q = q0;
  q[1] = std::numeric_limits<double>::quiet_NaN();
  msg = fk_error(m, q);
  EXPECT_TRUE(contains(msg, "q[1]")) << msg;
  EXPECT_TRUE(contains(msg, "base position")) << msg;
  q = q0;
  q[4] = std::numeric_limits<double>::quiet_NaN();
  msg = fk_error(m, q);
  EXPECT_TRUE(contains(msg, "q[4]")) << msg;
  EXPECT_TRUE(contains(msg, "quaternion")) << msg;
  // Non-unit base quaternions.
  for (const Eigen::Vector4d& bad : {Eigen::Vector4d(0, 0, 0, 0), Eigen::Vector4d(2, 0, 0, 0),
                                     Eigen::Vector4d(1, 1, 0, 0), Eigen::Vector4d(1 + 1e-4, 0, 0, 0)}) {
    q = q0;
    q.segment<4>(3) = bad;
    msg = fk_error(m, q);
    EXPECT_TRUE(contains(msg, "quaternion")) << msg;
    EXPECT_TRUE(contains(msg, "norm")) << msg;
  }
  // Within the documented tolerance (1e-6) the quaternion is accepted.
  q = q0;
  q[3] = 1.0 + 1e-8;
  dsh::RobotData data = m.create_data();
  EXPECT_NO_THROW(dsh::forward_kinematics(m, data, q));
}

TEST_F(IcubKinematics, RejectsMismatchedOutputsDataAndVelocities) {
  const dsh::RobotModel& m = model();
  dsh::RobotData data = m.create_data();
  dsh::forward_kinematics(m, data, m.neutral());
  const int f = m.frame_id("r_hand");
  Matrix6X J_small(6, m.nv - 1);
  EXPECT_THROW(dsh::frame_jacobian(m, data, f, J_small), std::invalid_argument);
  Matrix3X Jc_small(3, m.nv + 1);
  EXPECT_THROW(dsh::com_jacobian(m, data, Jc_small), std::invalid_argument);
  // RobotData of another model.
  const dsh::RobotModel chain = dsh::load_urdf_file(std::string(DSH_TEST_DATA_DIR) + "/chain.urdf");
  dsh::RobotData chain_data = chain.create_data();
  EXPECT_THROW(dsh::forward_kinematics(m, chain_data, m.neutral()), std::invalid_argument);
  // integrate: bad velocity size, NaN velocity (named by index), wrong q_out size, non-finite dt.
  Eigen::VectorXd out(m.nq);
  EXPECT_THROW(dsh::integrate(m, m.neutral(), Eigen::VectorXd::Zero(m.nv + 1), 0.1, out),
               std::invalid_argument);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv);
  v[9] = std::numeric_limits<double>::quiet_NaN();
  try {
    dsh::integrate(m, m.neutral(), v, 0.1, out);
    ADD_FAILURE() << "integrate accepted a NaN velocity";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "v[9]")) << e.what();
  }
  Eigen::VectorXd short_out(m.nq - 1);
  EXPECT_THROW(dsh::integrate(m, m.neutral(), Eigen::VectorXd::Zero(m.nv), 0.1, short_out),
               std::invalid_argument);
  EXPECT_THROW(dsh::integrate(m, m.neutral(), Eigen::VectorXd::Zero(m.nv),
                              std::numeric_limits<double>::infinity(), out),
               std::invalid_argument);
}

TEST_F(IcubKinematics, UnknownFrameNameIsReported) {
  const dsh::RobotModel& m = model();
  try {
    m.frame_id("no_such_frame");
    FAIL() << "frame_id accepted an unknown name";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "no_such_frame")) << e.what();
  }
  // The closest match is suggested.
  try {
    m.frame_id("l_hnad");
    FAIL() << "frame_id accepted an unknown name";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "l_hnad")) << e.what();
    EXPECT_TRUE(contains(e.what(), "'l_hand'")) << e.what();
  }
  EXPECT_THROW(m.joint_id("no_such_joint"), std::invalid_argument);
  // Frame indices out of range are rejected too.
  dsh::RobotData data = m.create_data();
  dsh::forward_kinematics(m, data, m.neutral());
  EXPECT_THROW(dsh::frame_placement(m, data, -1), std::invalid_argument);
  EXPECT_THROW(dsh::frame_placement(m, data, static_cast<int>(m.frames.size())), std::invalid_argument);
}

TEST_F(IcubKinematics, FramePlacementsAgreeBetweenAccessors) {
  // frame_placement, frame_position and update_frame_placements describe the same placement,
  // and every frame placement is a proper rotation.
  const dsh::RobotModel& m = model();
  std::mt19937_64 gen(29u);
  dsh::RobotData data = m.create_data();
  dsh::forward_kinematics(m, data, random_configuration(gen));
  dsh::update_frame_placements(m, data);
  EXPECT_TRUE(data.frames_valid);
  for (int f = 0; f < static_cast<int>(m.frames.size()); ++f) {
    const Eigen::Isometry3d T = dsh::frame_placement(m, data, f);
    EXPECT_LT((T.translation() - dsh::frame_position(m, data, f)).norm(), 1e-15);
    EXPECT_LT((T.translation() - data.world_p_frame[f]).norm(), 1e-15);
    EXPECT_LT((T.linear() - data.world_R_frame[f]).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((T.linear() * T.linear().transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  }
  // root_link is the base: its placement is the base pose of q.
  const Eigen::Isometry3d Tb = dsh::frame_placement(m, data, m.frame_id(m.root_link));
  EXPECT_LT((Tb.translation() - data.q.head<3>()).norm(), 1e-15);
  EXPECT_LT((Tb.linear() - dsh::quat_to_matrix(data.q.segment<4>(3))).cwiseAbs().maxCoeff(), 1e-15);
}
