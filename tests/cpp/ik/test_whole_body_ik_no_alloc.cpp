// whole_body_ik.hpp and qp_solver.hpp promise no allocation in a tick after the first: this
// binary links support/allocation_counter.cpp (counting operator new and, on glibc, malloc).
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "dshumanoid/ik/whole_body_ik.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "support/icub_posture.hpp"
#include "support/allocation_counter.hpp"

using namespace dshumanoid;
using dsh_test::AllocationWindow;

// Both QP forms: the default tasks (base eliminated through the left foot) and hard tasks
// relaxed by an unreachable foot target (the full nv QP), each after a first solve.
TEST(IkNoAllocation, SolveAllocatesNothingAfterTheFirstCall) {
  const RobotModel& model = dsh_test::icub_model();
  const Eigen::VectorXd standing = dsh_test::icub_standing_posture(model);
  WholeBodyIk ik(model, default_humanoid_tasks());
  IkData data = ik.create_data();
  ASSERT_GE(ik.base_elimination_task(data), 0);
  Eigen::VectorXd target = standing, out(model.nq);
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int j = 0; j < model.njoints; ++j)
    if (model.joint_names[j].find("shoulder") != std::string::npos || model.joint_names[j].find("elbow") != std::string::npos)
      target[7 + j] += u(gen);
  ik.set_targets_from_configuration(data, target);
  ik.solve(data, standing, out);
  long allocations = 0;
  {
    AllocationWindow window;
    const IkResult& r = ik.solve(data, standing, out);
    window.stop();
    allocations = window.total();
    EXPECT_EQ(r.status, IkStatus::Converged);
  }
  EXPECT_EQ(allocations, 0) << "allocations in one IK solve with the base eliminated";

  const int foot = ik.task_id("left_foot");
  ik.set_position_target(data, foot, data.target_position[foot] + Eigen::Vector3d(0.0, 1.5, 0.0));  // no leg reaches it
  ik.solve(data, standing, out);
  {
    AllocationWindow window;
    const IkResult& r = ik.solve(data, standing, out);
    window.stop();
    allocations = window.total();
    EXPECT_EQ(r.status, IkStatus::HardTasksRelaxed);
  }
  EXPECT_EQ(allocations, 0) << "allocations in one IK solve with the hard tasks relaxed";
}

// Switching contacts (double -> left -> right -> double support) through the runtime flags and
// solving after each switch allocates nothing: the workspaces are sized for every task hard.
TEST(IkNoAllocation, ContactSwitchesAllocateNothing) {
  const RobotModel& model = dsh_test::icub_model();
  const Eigen::VectorXd standing = dsh_test::icub_standing_posture(model);
  WholeBodyIk ik(model, default_humanoid_tasks());
  IkData data = ik.create_data();
  ik.set_targets_from_configuration(data, standing);
  const int left = ik.task_id("left_foot"), right = ik.task_id("right_foot");
  Eigen::VectorXd out(model.nq);
  const Eigen::VectorXd ten = Eigen::VectorXd::Constant(1, 10.0);
  auto cycle = [&] {
    int bases = 0;
    for (int phase = 0; phase < 4; ++phase) {
      const bool left_hard = phase != 2, right_hard = phase != 1;
      ik.set_hard(data, left, left_hard);
      ik.set_hard(data, right, right_hard);
      ik.set_weight(data, left, ten);
      ik.set_active(data, ik.task_id("head"), phase % 2 == 0);
      ik.solve(data, standing, out);
      bases += data.base_task == (left_hard ? left : right);
    }
    return bases;
  };
  cycle();
  long allocations = 0;
  int bases = 0;
  {
    AllocationWindow window;
    bases = cycle();
    window.stop();
    allocations = window.total();
  }
  EXPECT_EQ(bases, 4) << "the base is solved from the hard foot in each phase";
  EXPECT_EQ(allocations, 0) << "allocations in four contact switches and solves";
}

// With pair distance rows (collision_distance): the hands sent to one point stop collision_margin
// apart, and a solve with the rows in its QPs allocates nothing after the first.
TEST(IkNoAllocation, CollisionRowsAllocateNothingAndKeepTheHandsApart) {
  const RobotModel& model = dsh_test::icub_model();
  const Eigen::VectorXd standing = dsh_test::icub_standing_posture(model);
  CollisionSettings cs;
  cs.samples = 300;  // the pair filter's sampling: fewer samples only keep more pairs
  const CollisionModel cmodel = CollisionModel::build(model, cs);
  IkSettings s;
  s.collision_distance = 0.03;
  s.collision_margin = 0.005;
  WholeBodyIk ik(model, default_humanoid_tasks(), s, &cmodel);
  IkData data = ik.create_data();
  ik.set_targets_from_configuration(data, standing);
  const int left = ik.task_id("left_hand"), right = ik.task_id("right_hand");
  const Eigen::Vector3d mid = 0.5 * (data.target_position[left] + data.target_position[right]);
  ik.set_position_target(data, left, mid);
  ik.set_position_target(data, right, mid);
  Eigen::VectorXd out(model.nq);
  ik.solve(data, standing, out);
  long allocations = 0;
  int rows = 0;
  {
    AllocationWindow window;
    const IkResult& r = ik.solve(data, standing, out);
    window.stop();
    allocations = window.total();
    rows = r.collision_rows;
  }
  EXPECT_GE(rows, 1);
  EXPECT_EQ(allocations, 0) << "allocations in one IK solve with collision rows";
  RobotData rd = model.create_data();
  forward_kinematics(model, rd, out);
  CollisionData cd = cmodel.create_data();
  EXPECT_GE(min_distance(cmodel, cd, model, rd, 1), 0.005 - 5e-4);
}
