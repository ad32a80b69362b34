#pragma once
// Where each RobotSensors field sits in one flat array of readings (e.g. MuJoCo's mjData.sensordata),
// and where each joint target goes in a flat array of actuator commands (mjData.ctrl): built once,
// then a tick reads and writes through indices with no dictionary, no Python object and no allocation.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "dshumanoid/control/controller.hpp"

namespace dshumanoid {

/// Indices into a flat reading array (0-based). -1 in the object's fields: no object (its pose
/// reads NaN and its velocities zero, as a port without a target object reports them).
struct SensorLayout {
  std::vector<int> q, dq;                           // (njoints) in the model's joint order
  std::array<int, 4> imu_quat{-1, -1, -1, -1};      // w, x, y, z
  std::array<int, 3> imu_gyro{-1, -1, -1};
  std::array<std::array<int, 6>, 2> foot_ft{}, hand_ft{};  // (left, right): force x y z, torque x y z
  double wrench_sign = 1.0;  // -1 for MuJoCo's force/torque sensors (they give the parent's wrench on the child)
  std::array<int, 3> base_pos{-1, -1, -1};
  std::array<int, 4> base_quat{-1, -1, -1, -1};
  std::array<int, 3> object_pos{-1, -1, -1}, object_lin_vel{-1, -1, -1}, object_ang_vel{-1, -1, -1};
  std::array<int, 4> object_quat{-1, -1, -1, -1};
  // the command side: joint i's target goes to command_index[i], clipped to [command_lo, command_hi]
  std::vector<int> command_index;
  Eigen::VectorXd command_lo, command_hi;  // (njoints) [rad]

  /// std::invalid_argument naming the field, the entry and the value when an index is outside
  /// [0, reading_size) (or -1 where absence is allowed), when q, dq or the command fields do not
  /// have njoints entries, when a command index is outside [0, command_size), lo > hi, or
  /// wrench_sign is not +-1.
  void validate(int njoints, Eigen::Index reading_size, Eigen::Index command_size) const;
};

/// Fills `out` from `readings` (taken at `time` [s]) through `layout` (validated beforehand for
/// this size). No allocation once out.q / out.dq have njoints entries.
void read_sensors(const SensorLayout& layout, const Eigen::Ref<const Eigen::VectorXd>& readings, double time,
                  RobotSensors& out);

/// Writes the command's joint targets into `commands` at layout.command_index, clipped to the
/// layout's range (entries not in the layout are left as they are).
void write_command(const SensorLayout& layout, const JointCommand& command, Eigen::Ref<Eigen::VectorXd> commands);

}  // namespace dshumanoid
