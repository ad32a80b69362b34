// Static joint torques (see model/statics.hpp).
#include "dshumanoid/model/statics.hpp"

#include <stdexcept>
#include <string>

namespace dshumanoid {

void static_joint_torques(const RobotModel& model, const RobotData& data, const ExternalWrench* wrenches, int n,
                          double g, Eigen::Ref<Eigen::VectorXd> tau) {
  if (!data.kinematics_valid || !data.com_valid)
    throw std::invalid_argument("static_joint_torques: run forward_kinematics and center_of_mass on data first");
  if (tau.size() != model.njoints)
    throw std::invalid_argument("static_joint_torques: tau must have " + std::to_string(model.njoints) +
                                " entries, got " + std::to_string(tau.size()));
  if (!std::isfinite(g)) throw std::invalid_argument("static_joint_torques: g must be finite");
  const int nb = static_cast<int>(model.body_mass.size());
  for (int k = 0; k < n; ++k) {
    const ExternalWrench& w = wrenches[k];
    if (w.body < 0 || w.body >= nb)
      throw std::invalid_argument("static_joint_torques: wrench " + std::to_string(k) + " names body " +
                                  std::to_string(w.body) + ", the model has " + std::to_string(nb));
    if (!w.point.allFinite() || !w.force.allFinite() || !w.moment.allFinite())
      throw std::invalid_argument("static_joint_torques: wrench " + std::to_string(k) + " is not finite");
  }
  const Eigen::Vector3d gravity(0.0, 0.0, -g);
  // moment about the joint of everything acting on the subtree; the joint holds it along its axis
  auto carry = [&](int b, const Eigen::Vector3d& moment) {
    const int j = model.body_joint[b];
    if (j < 0) return;
    const Eigen::Vector3d& a = data.world_axis[b];
    tau(j) -= model.joint_types[j] == JointType::Prismatic ? 0.0 : a.dot(moment);
  };
  tau.setZero();
  for (int b = 1; b < nb; ++b) {
    const int j = model.body_joint[b];
    if (j < 0) continue;
    if (model.joint_types[j] == JointType::Prismatic) {
      tau(j) = -data.world_axis[b].dot(data.subtree_mass[b] * gravity);
      continue;
    }
    carry(b, (data.subtree_mass_com[b] - data.subtree_mass[b] * data.world_p_body[b]).cross(gravity));
  }
  for (int k = 0; k < n; ++k) {
    const ExternalWrench& w = wrenches[k];
    for (int b = w.body; b > 0; b = model.body_parent[b]) {
      const int j = model.body_joint[b];
      if (j < 0) continue;
      if (model.joint_types[j] == JointType::Prismatic) {
        tau(j) -= data.world_axis[b].dot(w.force);
      } else {
        carry(b, (w.point - data.world_p_body[b]).cross(w.force) + w.moment);
      }
    }
  }
}

}  // namespace dshumanoid
