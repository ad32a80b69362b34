// SensorLayout: flat readings into RobotSensors and a command into a flat array (sign, absent object,
// clipping, the wording of bad layouts, no allocation per tick).
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "dshumanoid/control/sensor_layout.hpp"
#include "support/allocation_counter.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

constexpr int kJoints = 3;

// Readings r(i) = i + 0.5 laid out field after field; object fields absent unless `object`.
SensorLayout make_layout(bool object) {
  SensorLayout l;
  int next = 0;
  auto take = [&next](auto& field) {
    for (auto& v : field) v = next++;
  };
  l.q.resize(kJoints);
  l.dq.resize(kJoints);
  take(l.q);
  take(l.dq);
  take(l.imu_quat);
  take(l.imu_gyro);
  for (int f = 0; f < 2; ++f) take(l.foot_ft[f]), take(l.hand_ft[f]);
  take(l.base_pos);
  take(l.base_quat);
  if (object) take(l.object_pos), take(l.object_quat), take(l.object_lin_vel), take(l.object_ang_vel);
  l.command_index = {4, 0, 2};
  l.command_lo = Eigen::Vector3d(-1, -1, -1);
  l.command_hi = Eigen::Vector3d(1, 1, 0.25);
  return l;
}

Eigen::VectorXd readings(int n) {
  Eigen::VectorXd r(n);
  for (int i = 0; i < n; ++i) r(i) = i + 0.5;
  return r;
}

}  // namespace

TEST(SensorLayout, ReadsEveryFieldAtItsIndexWithTheWrenchSign) {
  SensorLayout l = make_layout(true);
  l.wrench_sign = -1.0;
  const Eigen::VectorXd r = readings(80);
  l.validate(kJoints, r.size(), 5);
  RobotSensors s;
  read_sensors(l, r, 2.5, s);
  EXPECT_EQ(s.time, 2.5);
  EXPECT_EQ(s.q(2), l.q[2] + 0.5);
  EXPECT_EQ(s.dq(0), l.dq[0] + 0.5);
  EXPECT_EQ(s.imu_quat(3), l.imu_quat[3] + 0.5);
  EXPECT_EQ(s.imu_gyro(1), l.imu_gyro[1] + 0.5);
  EXPECT_EQ(s.foot_ft[1].force(2), -(l.foot_ft[1][2] + 0.5));
  EXPECT_EQ(s.hand_ft[0].torque(0), -(l.hand_ft[0][3] + 0.5));
  EXPECT_EQ(s.base_quat(0), l.base_quat[0] + 0.5);
  EXPECT_EQ(s.object_quat(2), l.object_quat[2] + 0.5);
  EXPECT_EQ(s.object_ang_vel(2), l.object_ang_vel[2] + 0.5);
}

TEST(SensorLayout, WithoutAnObjectItsPoseIsNanAndItsVelocityZero) {
  const SensorLayout l = make_layout(false);
  const Eigen::VectorXd r = readings(44);  // exactly the fields without the object
  l.validate(kJoints, r.size(), 5);
  RobotSensors s;
  read_sensors(l, r, 0.0, s);
  EXPECT_TRUE(std::isnan(s.object_pos(0)) && std::isnan(s.object_quat(3)));
  EXPECT_EQ(s.object_lin_vel.norm(), 0.0);
  EXPECT_EQ(s.object_ang_vel.norm(), 0.0);
}

TEST(SensorLayout, TheCommandGoesToItsIndicesClippedAndNothingElseIsTouched) {
  const SensorLayout l = make_layout(false);
  JointCommand c;
  c.position = Eigen::Vector3d(0.5, -3.0, 0.5);
  Eigen::VectorXd out = Eigen::VectorXd::Constant(5, 9.0);
  write_command(l, c, out);
  EXPECT_EQ(out(4), 0.5);
  EXPECT_EQ(out(0), -1.0);   // clipped to lo
  EXPECT_EQ(out(2), 0.25);   // clipped to hi
  EXPECT_EQ(out(1), 9.0);
  EXPECT_EQ(out(3), 9.0);
}

TEST(SensorLayout, BadLayoutsAreNamed) {
  auto bad = [](auto change, std::initializer_list<std::string> pieces, Eigen::Index n = 80) {
    SensorLayout l = make_layout(true);
    change(l);
    expect_error([&] { l.validate(kJoints, n, 5); }, pieces);
  };
  bad([](SensorLayout& l) { l.q[1] = 80; }, {"SensorLayout.q[1] = 80 is outside the 80 readings"});
  bad([](SensorLayout& l) { l.dq.pop_back(); }, {"SensorLayout.dq has 2 entries, the model has 3 joints"});
  bad([](SensorLayout& l) { l.imu_gyro[2] = -1; }, {"SensorLayout.imu_gyro[2] = -1 is outside"});
  bad([](SensorLayout& l) { l.foot_ft[1][5] = 1000; }, {"SensorLayout.foot_ft[1] (right)[5] = 1000"});
  bad([](SensorLayout& l) { l.object_quat[0] = -1; }, {"SensorLayout.object_quat: either every index is -1"});
  bad([](SensorLayout& l) { l.object_pos[0] = 500; }, {"SensorLayout.object_pos[0] = 500", "(use -1 for no object)"});
  bad([](SensorLayout& l) { l.wrench_sign = 0.0; }, {"wrench_sign must be 1 or -1"});
  bad([](SensorLayout& l) { l.command_index[2] = 5; }, {"SensorLayout.command_index[2] = 5 is outside the 5 commands"});
  bad([](SensorLayout& l) { l.command_lo(1) = 2.0; }, {"command range of joint 1 is [2"});
  bad([](SensorLayout& l) { l.command_hi.resize(2); }, {"command_lo / command_hi have 3 / 2 entries"});
}

TEST(SensorLayout, ValidatingReadingAndWritingAllocateNothing) {
  const SensorLayout l = make_layout(true);
  const Eigen::VectorXd r = readings(80);
  RobotSensors s;
  read_sensors(l, r, 0.0, s);  // sizes q and dq once
  JointCommand c;
  c.position = Eigen::Vector3d(0.1, 0.2, 0.3);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(5);
  long allocations = 0;
  {
    dsh_test::AllocationWindow window;
    for (int k = 0; k < 10; ++k) {
      l.validate(kJoints, r.size(), out.size());
      read_sensors(l, r, 0.01 * k, s);
      write_command(l, c, out);
    }
    allocations = window.total();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(s.time, 0.09);
}
