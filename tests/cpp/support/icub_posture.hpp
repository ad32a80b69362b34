#pragma once
// The iCub model of DSH_ICUB_URDF (loaded once per binary) and the standing posture the IK and
// controller tests start from (knees bent, arms away from the body).
#include <Eigen/Core>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>

#include "dshumanoid/model/robot_model.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

namespace dsh_test {

inline const dshumanoid::RobotModel& icub_model() {
  static const dshumanoid::RobotModel model = [] {
    const std::string path = DSH_ICUB_URDF;
    if (path.empty() || !std::filesystem::is_regular_file(path))
      throw std::runtime_error("DSH_ICUB_URDF = '" + path + "' is not a file");
    return dshumanoid::load_urdf_file(path);
  }();
  return model;
}

inline Eigen::VectorXd icub_standing_posture(const dshumanoid::RobotModel& model) {
  Eigen::VectorXd q = model.neutral();
  q.segment<4>(3) = Eigen::Vector4d(0, 0, 0, 1);
  for (auto [name, value] : {std::pair<const char*, double>{"l_hip_pitch", 0.35}, {"r_hip_pitch", 0.35}, {"l_knee", -0.7},
                             {"r_knee", -0.7}, {"l_ankle_pitch", -0.35}, {"r_ankle_pitch", -0.35}, {"l_elbow", 0.8},
                             {"r_elbow", 0.8}, {"l_shoulder_roll", 0.4}, {"r_shoulder_roll", 0.4}})
    q[7 + model.joint_id(name)] = value;
  return q;
}

}  // namespace dsh_test
