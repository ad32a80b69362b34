#pragma once
// Static joint torques: what each joint must exert to hold the robot still in a configuration
// against gravity and external wrenches (Pinocchio's rnea(q, 0, 0, fext) joint part). Each joint
// carries the subtree of bodies distal of it, the floating base at the root; the base's own
// wrench (what the feet or a support give it) is not returned.

#include <Eigen/Core>

#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

/// An external wrench on one body: `force` [N] acting at `point` [m] plus a pure `moment` [N.m],
/// all in world axes.
struct ExternalWrench {
  int body = 0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
};

/// tau (njoints) [N.m or N] = the joint torques (forces for prismatic joints) holding data's
/// configuration static under gravity g [m/s^2] along world -z and the n wrenches. Needs
/// forward_kinematics and center_of_mass (or com_jacobian) on data; std::invalid_argument when
/// they have not run, tau has the wrong size, or a wrench names no body or is not finite.
/// Allocates nothing.
void static_joint_torques(const RobotModel& model, const RobotData& data, const ExternalWrench* wrenches, int n,
                          double g, Eigen::Ref<Eigen::VectorXd> tau);

}  // namespace dshumanoid
