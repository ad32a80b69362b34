#pragma once
// The iCub model of DSH_ICUB_URDF (loaded once per binary) and the standing posture the IK and
// controller tests start from (knees bent, arms away from the body).
#include <Eigen/Core>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>

#include <vector>

#include "dshumanoid/ik/feasibility.hpp"
#include "dshumanoid/model/kinematics.hpp"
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

// The standing posture facing +x with the soles on z = 0.
inline Eigen::VectorXd icub_standing_on_floor(const dshumanoid::RobotModel& model) {
  Eigen::VectorXd q = icub_standing_posture(model);
  dshumanoid::RobotData d = model.create_data();
  dshumanoid::forward_kinematics(model, d, q);
  q[2] -= dshumanoid::frame_placement(model, d, model.frame_id("l_sole")).translation().z();
  return q;
}

// The iCub's sole patches (l_sole, r_sole): 16 x 7.2 cm, from 5.4 cm behind the sole frame.
inline std::vector<dshumanoid::FootPatch> icub_feet() {
  std::vector<dshumanoid::FootPatch> out;
  for (const char* frame : {"l_sole", "r_sole"}) {
    dshumanoid::FootPatch p;
    p.frame = frame;
    for (double x : {-0.054, 0.106})
      for (double y : {-0.036, 0.036}) p.corners.emplace_back(x, y, 0.0);
    out.push_back(p);
  }
  return out;
}

}  // namespace dsh_test
