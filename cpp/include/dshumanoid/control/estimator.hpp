#pragma once
// Floating-base state estimation from stance-leg kinematics fused with the IMU orientation
// (stage 2 of a controller tick, docs/architecture.md).
//
// Each update:
//   1. base orientation from the IMU (world_R_base = world_R_imu imu_R_base, imu_R_base from the
//      kinematics at the measured joints);
//   2. contacts from the ankle F/T sensors: the normal (world z) component of the force the
//      ground exerts through each foot, with hysteresis (contact_on / contact_off);
//   3. base position: every foot in contact holds a world anchor (its sole frame's position when
//      it touched down); the base is placed so that the kinematics put each stance foot on its
//      anchor, averaged with the feet's normal forces as weights. A foot touching down takes its
//      anchor from the estimate of that instant, so a contact switch adds no jump;
//   4. velocities: the stance feet do not move, so v_base = -(J_foot,lin,w w + J_foot,lin,q dq)
//      (force-weighted over the stance feet), w = world_R_imu gyro; CoM and its velocity J_com v.
// Without any contact (a jump, a fall) the base keeps its last linear velocity.

#include <Eigen/Core>
#include <array>
#include <string>

#include "dshumanoid/math/quaternion.hpp"
#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

struct EstimatorSettings {
  std::string imu_frame = "root_link";                           // the IMU's frame in the model
  std::array<std::string, 2> foot_frames{"l_sole", "r_sole"};    // contact anchors (left, right)
  std::array<std::string, 2> foot_ft_frames{"l_foot", "r_foot"};  // frames of the ankle F/T sensors
  // iCub (33 kg, 324 N standing): a foot carrying less than ~6 % of the weight is not a stance foot.
  double contact_on = 40.0;   // normal force above which a foot enters contact [N]
  double contact_off = 20.0;  // normal force below which it leaves contact [N]
};

/// Sensor readings the estimator uses (a part of the robot's sensors).
struct EstimatorInput {
  double time = 0.0;                   // [s]
  Eigen::VectorXd q, dq;               // joint positions [rad] and velocities [rad/s] (njoints, model order)
  Quat imu_quat = Quat(1, 0, 0, 0);    // world_R_imu, unit (w, x, y, z)
  Eigen::Vector3d imu_gyro = Eigen::Vector3d::Zero();  // angular velocity, IMU axes [rad/s]
  // Ankle F/T force in the sensor frame [N]: the foot's (distal side's) force on the leg, so the
  // ground's push on a stance foot shows as a positive normal component (left, right).
  std::array<Eigen::Vector3d, 2> foot_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
};

/// The estimate, world frame (field: stage that writes it = update()).
struct StateEstimate {
  double time = 0.0;                     // of the input [s]
  Eigen::VectorXd q;                     // configuration (nq): base position [m], quaternion (w, x, y, z), joints
  Eigen::VectorXd v;                     // velocity (nv): base linear [m/s] and angular [rad/s] (world axes), joints
  Eigen::Vector3d com = Eigen::Vector3d::Zero();           // [m]
  Eigen::Vector3d com_velocity = Eigen::Vector3d::Zero();  // [m/s]
  std::array<bool, 2> contact{false, false};               // left, right foot in contact
  std::array<double, 2> normal_force{0.0, 0.0};            // [N]
  std::array<Eigen::Vector3d, 2> anchor{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // stance soles [m]
  int contact_switches = 0;              // touch-downs and lift-offs since reset
};

class StateEstimator {
 public:
  /// model must outlive the estimator; frames are checked (std::invalid_argument naming them).
  StateEstimator(const RobotModel& model, EstimatorSettings settings = {});

  const EstimatorSettings& settings() const { return settings_; }
  /// Starts over from configuration q (nq), e.g. the standing posture placed where the robot is
  /// (a localisation fix): the first update takes the feet in contact as anchors from it.
  void reset(const Eigen::Ref<const Eigen::VectorXd>& q);
  /// One estimate; std::invalid_argument on bad input (sizes, NaN, non-unit quaternion), nothing
  /// changes then. Allocates nothing.
  const StateEstimate& update(const EstimatorInput& input);
  const StateEstimate& estimate() const { return estimate_; }
  /// Kinematics at estimate().q (forward kinematics and CoM of the last update), for callers
  /// that need frames of the estimated robot, e.g. to rotate F/T readings into the world.
  const RobotData& robot() const { return robot_; }

 private:
  const RobotModel& model_;
  EstimatorSettings settings_;
  int imu_frame_ = -1;
  std::array<int, 2> foot_frame_{-1, -1}, ft_frame_{-1, -1};
  RobotData robot_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_com_;
  Eigen::VectorXd q_work_;
  StateEstimate estimate_;
  bool started_ = false;
};

}  // namespace dshumanoid
