// Static joint torques (model/statics.hpp) on the iCub: gravity's are the gradient of the
// potential energy (M g dz_com/dq from the CoM Jacobian); a force adds J^T f; bad input is named.
// (Against Pinocchio's rnea with external forces: tests/python/model/test_pinocchio_crosscheck.py.)
#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <stdexcept>

#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/statics.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

namespace {

namespace dsh = dshumanoid;

class IcubStatics : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(std::filesystem::is_regular_file(DSH_ICUB_URDF)) << "DSH_ICUB_URDF: " << DSH_ICUB_URDF;
    model_ = std::make_unique<dsh::RobotModel>(dsh::load_urdf_file(DSH_ICUB_URDF));
  }
  Eigen::VectorXd random_configuration(std::mt19937_64& gen) const {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Eigen::VectorXd q = model_->neutral();
    q.segment<4>(3) = Eigen::Vector4d(0.9, 0.1, -0.3, 0.2).normalized();
    for (int j = 0; j < model_->njoints; ++j)
      q[7 + j] = model_->lower_limits[j] + (model_->upper_limits[j] - model_->lower_limits[j]) * u(gen);
    return q;
  }
  std::unique_ptr<dsh::RobotModel> model_;
};

TEST_F(IcubStatics, GravityTorquesAreThePotentialEnergysGradientAndAForceAddsJTransposeF) {
  const dsh::RobotModel& m = *model_;
  dsh::RobotData d = m.create_data();
  std::mt19937_64 gen(11);
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_com(3, m.nv);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, m.nv);
  Eigen::VectorXd tau(m.njoints), tau_f(m.njoints);
  const int hand = m.frame_id("l_hand");
  for (int trial = 0; trial < 20; ++trial) {
    forward_kinematics(m, d, random_configuration(gen));
    dsh::com_jacobian(m, d, J_com);
    dsh::static_joint_torques(m, d, nullptr, 0, 9.81, tau);
    const Eigen::VectorXd expected = m.total_mass * 9.81 * J_com.row(2).tail(m.njoints).transpose();
    EXPECT_LT((tau - expected).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    // a force f on the hand: the joints hold it with -J^T f more (the force does work J^T f)
    dsh::ExternalWrench w;
    w.body = m.frames[hand].body;
    w.point = dsh::frame_position(m, d, hand);
    w.force = Eigen::Vector3d(3.0, -5.0, 20.0);
    dsh::static_joint_torques(m, d, &w, 1, 9.81, tau_f);
    dsh::frame_jacobian(m, d, hand, J);
    const Eigen::VectorXd JTf = J.topRows<3>().rightCols(m.njoints).transpose() * w.force;
    EXPECT_LT((tau_f - tau + JTf).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
  }
}

TEST_F(IcubStatics, BadInputIsNamed) {
  const dsh::RobotModel& m = *model_;
  dsh::RobotData d = m.create_data();
  Eigen::VectorXd tau(m.njoints), short_tau(3);
  EXPECT_THROW(
      {
        try {
          dsh::static_joint_torques(m, d, nullptr, 0, 9.81, tau);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("run forward_kinematics and center_of_mass"), std::string::npos);
          throw;
        }
      },
      std::invalid_argument);
  forward_kinematics(m, d, m.neutral());
  dsh::center_of_mass(m, d);
  EXPECT_THROW(dsh::static_joint_torques(m, d, nullptr, 0, 9.81, short_tau), std::invalid_argument);
  dsh::ExternalWrench w;
  w.body = 1000;
  try {
    dsh::static_joint_torques(m, d, &w, 1, 9.81, tau);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("wrench 0 names body 1000"), std::string::npos) << e.what();
  }
  w.body = 1;
  w.force.x() = std::nan("");
  EXPECT_THROW(dsh::static_joint_torques(m, d, &w, 1, 9.81, tau), std::invalid_argument);
}

}  // namespace
