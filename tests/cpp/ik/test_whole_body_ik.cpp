// QP solver (KKT conditions checked directly) and whole-body IK on the iCub.
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>
#include <random>
#include <string>

#include "dshumanoid/ik/force_tracking.hpp"
#include "dshumanoid/ik/qp_solver.hpp"
#include "dshumanoid/ik/whole_body_ik.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

using namespace dshumanoid;

TEST(QpSolver, SolutionsSatisfyTheKktConditions) {
  std::mt19937 gen(11);
  std::normal_distribution<double> n;
  std::uniform_real_distribution<double> u(0.05, 1.0);
  int optimal = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const int nv = 2 + trial % 30, m = trial % std::min(nv, 10);
    Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(nv, nv, [&] { return n(gen); });
    const Eigen::MatrixXd H = M * M.transpose() + 0.01 * Eigen::MatrixXd::Identity(nv, nv);
    const Eigen::VectorXd g = Eigen::VectorXd::NullaryExpr(nv, [&] { return 3.0 * n(gen); });
    const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(m, nv, [&] { return n(gen); });
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(m, [&] { return 0.3 * n(gen); });
    const Eigen::VectorXd lo = -Eigen::VectorXd::NullaryExpr(nv, [&] { return u(gen); });
    const Eigen::VectorXd hi = Eigen::VectorXd::NullaryExpr(nv, [&] { return u(gen); });
    QpWorkspace w(nv, std::max(m, 1));
    Eigen::VectorXd x(nv);
    if (solve_qp(H, g, A, b, lo, hi, w, x) != QpStatus::Optimal) continue;
    ++optimal;
    // Primal feasibility.
    if (m > 0) ASSERT_LT((A * x - b).cwiseAbs().maxCoeff(), 1e-9);
    ASSERT_TRUE(((x - lo).array() >= -1e-12).all() && ((hi - x).array() >= -1e-12).all());
    // Stationarity with the reported multipliers: H x + g = sum u_i n_i, u >= 0 on bounds.
    Eigen::VectorXd residual = H * x + g;
    for (size_t k = 0; k < w.active.size(); ++k) {
      const int c = w.active[k];
      const double u_k = w.multipliers[k];
      if (c < m) {
        residual -= u_k * A.row(c).transpose();
      } else {
        const int i = (c - m) / 2;
        ASSERT_GE(u_k, -1e-10) << "bound multiplier of variable " << i;
        residual[i] -= (c - m) % 2 == 0 ? u_k : -u_k;
        ASSERT_NEAR(x[i], (c - m) % 2 == 0 ? lo[i] : hi[i], 1e-12);  // complementarity
      }
    }
    ASSERT_LT(residual.cwiseAbs().maxCoeff(), 1e-8 * (1.0 + g.cwiseAbs().maxCoeff())) << "trial " << trial;
  }
  EXPECT_GT(optimal, 300);
}

TEST(QpSolver, ReportsInfeasibleAndNotConvex) {
  QpWorkspace w(2, 2);
  Eigen::VectorXd x(2);
  Eigen::MatrixXd A(1, 2);
  A << 1.0, 1.0;
  EXPECT_EQ(solve_qp(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero(), A, Eigen::VectorXd::Constant(1, 5.0),
                     -Eigen::Vector2d::Ones(), Eigen::Vector2d::Ones(), w, x),
            QpStatus::Infeasible);
  EXPECT_EQ(solve_qp(-Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero(), Eigen::MatrixXd(0, 2), Eigen::VectorXd(0),
                     -Eigen::Vector2d::Ones(), Eigen::Vector2d::Ones(), w, x),
            QpStatus::NotConvex);
}

class IcubIk : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string path = DSH_ICUB_URDF;
    ASSERT_TRUE(!path.empty() && std::filesystem::is_regular_file(path))
        << "DSH_ICUB_URDF = '" << path << "': configure with -DDSH_ICUB_URDF=<icub-models iCubGazeboV2_5/model.urdf>";
    model = load_urdf_file(path);
    standing = model.neutral();
    standing.segment<4>(3) = Eigen::Vector4d(0, 0, 0, 1);
    for (auto [name, value] : {std::pair<const char*, double>{"l_hip_pitch", 0.35}, {"r_hip_pitch", 0.35}, {"l_knee", -0.7},
                               {"r_knee", -0.7}, {"l_ankle_pitch", -0.35}, {"r_ankle_pitch", -0.35}, {"l_elbow", 0.8},
                               {"r_elbow", 0.8}, {"l_shoulder_roll", 0.4}, {"r_shoulder_roll", 0.4}})
      standing[7 + model.joint_id(name)] = value;
  }
  RobotModel model;
  Eigen::VectorXd standing;
};

TEST_F(IcubIk, ReachableTargetsAreMetAndLimitsHold) {
  WholeBodyIk ik(model, default_humanoid_tasks());
  IkData data = ik.create_data();
  std::mt19937 gen(12);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd out(model.nq);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd target = standing;
    for (int j = 0; j < model.njoints; ++j) {
      const std::string& name = model.joint_names[j];
      if (name.find("shoulder") == std::string::npos && name.find("elbow") == std::string::npos &&
          name.find("wrist") == std::string::npos && name.find("torso") == std::string::npos)
        continue;
      const double r = model.lower_limits[j] + u(gen) * (model.upper_limits[j] - model.lower_limits[j]);
      target[7 + j] = 0.5 * standing[7 + j] + 0.5 * r;
    }
    ik.set_targets_from_configuration(data, target);
    const IkResult& r = ik.solve(data, standing, out);
    ASSERT_EQ(r.status, IkStatus::Converged) << "trial " << trial;
    ASSERT_TRUE(r.hard_met);
    ASSERT_LT(r.residuals[ik.task_id("left_hand")], 1e-6);
    ASSERT_LT(r.residuals[ik.task_id("right_hand")], 1e-6);
    ASSERT_LT(r.residuals[ik.task_id("left_foot")], 1e-8);
    for (int j = 0; j < model.njoints; ++j) {
      ASSERT_GE(out[7 + j], model.lower_limits[j]);
      ASSERT_LE(out[7 + j], model.upper_limits[j]);
    }
  }
}

TEST_F(IcubIk, BadTasksAreNamed) {
  std::vector<TaskSpec> tasks = default_humanoid_tasks();
  tasks[4].frame = "l_hadn";
  try {
    WholeBodyIk ik(model, tasks);
    FAIL() << "an unknown frame was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'left_hand'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("l_hadn"), std::string::npos) << e.what();
  }
  tasks = default_humanoid_tasks();
  tasks[0].weight = Eigen::VectorXd::Ones(2);
  EXPECT_THROW(WholeBodyIk(model, tasks), std::invalid_argument);
  WholeBodyIk ik(model, default_humanoid_tasks());
  IkData data = ik.create_data();
  EXPECT_THROW(ik.set_orientation_target(data, 4, Quat(1.0, 1.0, 0.0, 0.0)), std::invalid_argument);
  EXPECT_THROW(ik.set_position_target(data, 4, Eigen::Vector3d(std::nan(""), 0.0, 0.0)), std::invalid_argument);
}

TEST(ForceTracking, SqueezeOfASpringConvergesToTheDesiredForce) {
  const ForceTracking ft;
  ForceTrackingState state;
  const std::array<Eigen::Vector3d, 2> desired{Eigen::Vector3d(0.3, 0.1, 0.6), Eigen::Vector3d(0.3, -0.1, 0.6)};
  std::array<Eigen::Vector3d, 2> hands = desired, force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  const double stiffness = 2000.0, width = 0.2;
  for (int k = 0; k < 4000; ++k) {
    const double compression = std::max(0.0, width - (hands[0] - hands[1]).norm());
    const Eigen::Vector3d mid = 0.5 * (hands[0] + hands[1]);
    for (int h = 0; h < 2; ++h) force[h] = stiffness * compression * (mid - hands[h]).normalized();
    hands = ft.step(state, desired, force, 0.005);
  }
  for (int h = 0; h < 2; ++h) EXPECT_NEAR(force[h].norm(), ft.parameters().F_max, 0.02);
}
