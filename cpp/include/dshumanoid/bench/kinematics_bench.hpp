#pragma once
// In-process C++ timing of the kinematics hot path, called by `dshumanoid bench kinematics`
// so that the C++ numbers come from the same run as the Python ones.

#include <Eigen/Core>
#include <vector>

#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

struct KinematicsTimings {
  std::vector<double> fk_us;        // forward_kinematics alone, one entry per configuration [us]
  std::vector<double> fk_jac_us;    // FK + frame Jacobians of `frames` + CoM Jacobian [us]
  double checksum = 0.0;            // sum of outputs, so the work cannot be optimised away
};

/// Times each configuration (rows of `configurations`, N x nq) `repeats` times and keeps the
/// mean per call for that configuration.
KinematicsTimings time_kinematics(const RobotModel& model,
                                  const Eigen::Ref<const Eigen::MatrixXd>& configurations,
                                  const std::vector<int>& frames, int repeats);

}  // namespace dshumanoid
