#pragma once
// What the controller needs to know of a robot beyond its URDF: which frames are the base, IMU,
// torso, head, feet and hands, which F/T sensor sits where, and which way the base faces.
// Loaded from YAML (the iCub's: python/dshumanoid/data/robots/icub.yaml); the defaults below are
// the same iCub description, for C++ users and tests.
#include <Eigen/Core>
#include <array>
#include <string>

#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

/// A foot or a hand: its task frame and its F/T sensor.
struct LimbDescription {
  std::string frame;      // task frame (sole, palm)
  std::string ft_sensor;  // name of its F/T sensor (sensor key prefix, e.g. "l_ankle")
  std::string ft_frame;   // frame the F/T sensor reads in
};

struct RobotDescription {
  std::string name = "iCub";
  std::string base_frame = "root_link";
  Eigen::Vector3d base_forward = Eigen::Vector3d(-1.0, 0.0, 0.0);  // facing direction, base axes (unit)
  std::string imu_frame = "root_link";
  std::string pelvis_frame = "root_link", torso_frame = "chest", head_frame = "head";
  std::array<LimbDescription, 2> feet{LimbDescription{"l_sole", "l_ankle", "l_foot"},
                                      LimbDescription{"r_sole", "r_ankle", "r_foot"}};  // left, right
  std::array<LimbDescription, 2> hands{LimbDescription{"l_hand_dh_frame", "l_wrist", "l_hand"},
                                       LimbDescription{"r_hand_dh_frame", "r_wrist", "r_hand"}};

  /// std::invalid_argument naming the field when a frame is not in the model (or the base frame
  /// is not its floating base) or base_forward is not a horizontal unit vector.
  void check(const RobotModel& model) const;
};

/// From YAML (keys as in icub.yaml; keys left out keep the iCub defaults). std::invalid_argument
/// naming the key on an unknown key, a wrong type or a document that does not parse; the file
/// variant names the file.
RobotDescription robot_description_from_yaml(const std::string& yaml_text);
RobotDescription robot_description_from_yaml_file(const std::string& path);

}  // namespace dshumanoid
