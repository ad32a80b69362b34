#include "dshumanoid/model/robot_model.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace dshumanoid {
namespace {

// Levenshtein distance, to suggest the intended name in an "unknown frame" error.
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string closest(const std::string& name, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = std::string::npos;
  for (const auto& c : candidates) {
    const size_t d = edit_distance(name, c);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

}  // namespace

int RobotModel::frame_id(const std::string& frame_name) const {
  const auto it = frame_index.find(frame_name);
  if (it != frame_index.end()) return it->second;
  std::ostringstream msg;
  msg << "unknown frame '" << frame_name << "' in robot '" << name << "'";
  if (!frame_names.empty()) msg << " (closest: '" << closest(frame_name, frame_names) << "')";
  throw std::invalid_argument(msg.str());
}

int RobotModel::joint_id(const std::string& joint_name) const {
  const auto it = std::find(joint_names.begin(), joint_names.end(), joint_name);
  if (it != joint_names.end()) return static_cast<int>(it - joint_names.begin());
  std::ostringstream msg;
  msg << "unknown joint '" << joint_name << "' in robot '" << name << "'";
  if (locked_joints.count(joint_name)) msg << " (it is locked)";
  else if (!joint_names.empty()) msg << " (closest: '" << closest(joint_name, joint_names) << "')";
  throw std::invalid_argument(msg.str());
}

Eigen::VectorXd RobotModel::neutral() const {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(nq);
  q[3] = 1.0;
  for (int i = 0; i < njoints; ++i) q[7 + i] = std::clamp(0.0, lower_limits[i], upper_limits[i]);
  return q;
}

RobotData RobotModel::create_data() const { return RobotData(*this); }

RobotData::RobotData(const RobotModel& model)
    : q(model.neutral()),
      world_R_body(model.nbodies, Eigen::Matrix3d::Identity()),
      world_p_body(model.nbodies, Eigen::Vector3d::Zero()),
      world_axis(model.nbodies, Eigen::Vector3d::Zero()),
      world_R_frame(model.frames.size(), Eigen::Matrix3d::Identity()),
      world_p_frame(model.frames.size(), Eigen::Vector3d::Zero()),
      subtree_mass_com(model.nbodies, Eigen::Vector3d::Zero()),
      subtree_mass(model.nbodies, 0.0),
      J(6, model.nv),
      J_com(3, model.nv) {
  J.setZero();
  J_com.setZero();
}

}  // namespace dshumanoid
