#include "dshumanoid/model/kinematics.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "dshumanoid/math/quaternion.hpp"

namespace dshumanoid {
namespace {

constexpr double kQuaternionNormTolerance = 1e-6;

void check_data(const RobotModel& model, const RobotData& data) {
  if (static_cast<int>(data.world_R_body.size()) != model.nbodies || data.J.cols() != model.nv ||
      data.world_R_frame.size() != model.frames.size())
    throw std::invalid_argument("RobotData was created for another model (robot '" + model.name +
                                "'): use model.create_data()");
}

void require_kinematics(const RobotModel& model, const RobotData& data) {
  check_data(model, data);
  if (!data.kinematics_valid)
    throw std::runtime_error("forward_kinematics(model, data, q) must be called first");
}

void check_frame(const RobotModel& model, int frame) {
  if (frame < 0 || frame >= static_cast<int>(model.frames.size())) {
    std::ostringstream msg;
    msg << "frame index " << frame << " out of range [0, " << model.frames.size() << ")";
    throw std::invalid_argument(msg.str());
  }
}

std::string q_entry_name(const RobotModel& model, int i) {
  if (i < 3) return std::string("base position ") + "xyz"[i];
  if (i < 7) return std::string("base quaternion ") + "wxyz"[i - 3];
  return "joint '" + model.joint_names[i - 7] + "'";
}

}  // namespace

void check_configuration(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q) {
  if (q.size() != model.nq) {
    std::ostringstream msg;
    msg << "configuration q has size " << q.size() << ", expected nq = " << model.nq
        << " (7 base + " << model.njoints << " joints)";
    throw std::invalid_argument(msg.str());
  }
  for (int i = 0; i < model.nq; ++i) {
    if (!std::isfinite(q[i])) {
      std::ostringstream msg;
      msg << "configuration q[" << i << "] (" << q_entry_name(model, i) << ") is " << q[i];
      throw std::invalid_argument(msg.str());
    }
  }
  const double n = q.segment<4>(3).norm();
  if (std::abs(n - 1.0) > kQuaternionNormTolerance) {
    std::ostringstream msg;
    msg << "base quaternion q[3:7] = (" << q.segment<4>(3).transpose() << ") has norm " << n
        << ", expected a unit quaternion (w, x, y, z) within " << kQuaternionNormTolerance;
    throw std::invalid_argument(msg.str());
  }
}

void check_velocity(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& v) {
  if (v.size() != model.nv) {
    std::ostringstream msg;
    msg << "velocity v has size " << v.size() << ", expected nv = " << model.nv;
    throw std::invalid_argument(msg.str());
  }
  for (int i = 0; i < model.nv; ++i) {
    if (!std::isfinite(v[i])) {
      std::ostringstream msg;
      msg << "velocity v[" << i << "] is " << v[i];
      throw std::invalid_argument(msg.str());
    }
  }
}

void forward_kinematics(const RobotModel& model, RobotData& data,
                        const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_data(model, data);
  check_configuration(model, q);
  data.q = q;
  const Eigen::Vector4d quat = q.segment<4>(3) / q.segment<4>(3).norm();
  data.world_p_body[0] = q.head<3>();
  data.world_R_body[0] = Eigen::Quaterniond(quat[0], quat[1], quat[2], quat[3]).toRotationMatrix();
  for (int b = 1; b < model.nbodies; ++b) {
    const int parent = model.body_parent[b];
    const int j = model.body_joint[b];
    const double qj = q[7 + j];
    const Eigen::Matrix3d& R_parent = data.world_R_body[parent];
    data.world_axis[b].noalias() = R_parent * model.parent_axis[b];
    if (model.joint_types[j] == JointType::Revolute) {
      const double s = std::sin(qj), c = std::cos(qj);
      Eigen::Matrix3d R_local = model.parent_R_joint[b];
      R_local += s * model.rodrigues_R1[b];
      R_local += (1.0 - c) * model.rodrigues_R2[b];
      data.world_R_body[b].noalias() = R_parent * R_local;
      data.world_p_body[b] = data.world_p_body[parent];
      data.world_p_body[b].noalias() += R_parent * model.parent_p_joint[b];
    } else {
      data.world_R_body[b].noalias() = R_parent * model.parent_R_joint[b];
      data.world_p_body[b] = data.world_p_body[parent];
      data.world_p_body[b].noalias() += R_parent * model.parent_p_joint[b];
      data.world_p_body[b] += qj * data.world_axis[b];
    }
  }
  data.kinematics_valid = true;
  data.frames_valid = false;
  data.com_valid = false;
}

Eigen::Isometry3d frame_placement(const RobotModel& model, const RobotData& data, int frame) {
  require_kinematics(model, data);
  check_frame(model, frame);
  const Frame& f = model.frames[frame];
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().noalias() = data.world_R_body[f.body] * f.body_R_frame;
  T.translation() = data.world_p_body[f.body];
  T.translation().noalias() += data.world_R_body[f.body] * f.body_p_frame;
  return T;
}

Eigen::Vector3d frame_position(const RobotModel& model, const RobotData& data, int frame) {
  require_kinematics(model, data);
  check_frame(model, frame);
  const Frame& f = model.frames[frame];
  return data.world_p_body[f.body] + data.world_R_body[f.body] * f.body_p_frame;
}

void update_frame_placements(const RobotModel& model, RobotData& data) {
  require_kinematics(model, data);
  for (size_t i = 0; i < model.frames.size(); ++i) {
    const Frame& f = model.frames[i];
    data.world_R_frame[i].noalias() = data.world_R_body[f.body] * f.body_R_frame;
    data.world_p_frame[i] = data.world_p_body[f.body];
    data.world_p_frame[i].noalias() += data.world_R_body[f.body] * f.body_p_frame;
  }
  data.frames_valid = true;
}

ReferenceFrame reference_frame_from_string(const std::string& name) {
  for (ReferenceFrame r : {ReferenceFrame::LocalWorldAligned, ReferenceFrame::World, ReferenceFrame::Local})
    if (name == to_string(r)) return r;
  throw std::invalid_argument("reference must be 'local_world_aligned', 'world' or 'local', got '" + name + "'");
}

const char* to_string(ReferenceFrame reference) {
  switch (reference) {
    case ReferenceFrame::LocalWorldAligned: return "local_world_aligned";
    case ReferenceFrame::World: return "world";
    case ReferenceFrame::Local: return "local";
  }
  return "unknown";
}

void frame_jacobian(const RobotModel& model, const RobotData& data, int frame,
                    Eigen::Ref<Eigen::Matrix<double, 6, Eigen::Dynamic>> J, ReferenceFrame reference) {
  require_kinematics(model, data);
  check_frame(model, frame);
  if (J.cols() != model.nv) {
    std::ostringstream msg;
    msg << "frame_jacobian: output has " << J.cols() << " columns, expected nv = " << model.nv;
    throw std::invalid_argument(msg.str());
  }
  const Frame& f = model.frames[frame];
  const Eigen::Vector3d p = data.world_p_body[f.body] + data.world_R_body[f.body] * f.body_p_frame;
  J.setZero();
  // Base: world-aligned twist of the base origin, so d p / d w_base = -S(p - p_base).
  J.block<3, 3>(0, 0).setIdentity();
  J.block<3, 3>(0, 3) = -skew(p - data.world_p_body[0]);
  J.block<3, 3>(3, 3).setIdentity();
  // Walk up the tree from the frame's body: each ancestor joint contributes one column.
  for (int b = f.body; b > 0; b = model.body_parent[b]) {
    const int col = 6 + model.body_joint[b];
    const Eigen::Vector3d& a = data.world_axis[b];
    if (model.joint_types[model.body_joint[b]] == JointType::Revolute) {
      J.col(col).head<3>() = a.cross(p - data.world_p_body[b]);
      J.col(col).tail<3>() = a;
    } else {
      J.col(col).head<3>() = a;
    }
  }
  if (reference == ReferenceFrame::LocalWorldAligned) return;
  // Column by column with fixed-size vectors: a whole-block product would need a heap temporary.
  const std::vector<int>& columns = model.jacobian_columns(frame);
  if (reference == ReferenceFrame::World) {
    // Velocity of the body point at the world origin: v_o = v_p + w x (0 - p) = v_p + p x w.
    for (int c : columns) J.col(c).head<3>() += p.cross(Eigen::Vector3d(J.col(c).tail<3>()));
    return;
  }
  const Eigen::Matrix3d world_R_frame = data.world_R_body[f.body] * f.body_R_frame;
  for (int c : columns) {
    const Eigen::Vector3d linear = world_R_frame.transpose() * J.col(c).head<3>();
    const Eigen::Vector3d angular = world_R_frame.transpose() * J.col(c).tail<3>();
    J.col(c).head<3>() = linear;
    J.col(c).tail<3>() = angular;
  }
}

const Eigen::Vector3d& center_of_mass(const RobotModel& model, RobotData& data) {
  require_kinematics(model, data);
  if (data.com_valid) return data.com;
  // Backward pass: accumulate subtree mass and first moment, reused by com_jacobian.
  for (int b = model.nbodies - 1; b >= 0; --b) {
    data.subtree_mass[b] = model.body_mass[b];
    data.subtree_mass_com[b] = model.body_mass[b] * data.world_p_body[b];
    data.subtree_mass_com[b].noalias() += model.body_mass[b] * (data.world_R_body[b] * model.body_com[b]);
  }
  for (int b = model.nbodies - 1; b > 0; --b) {
    const int parent = model.body_parent[b];
    data.subtree_mass[parent] += data.subtree_mass[b];
    data.subtree_mass_com[parent] += data.subtree_mass_com[b];
  }
  data.com = data.subtree_mass_com[0] / model.total_mass;
  data.com_valid = true;
  return data.com;
}

void com_jacobian(const RobotModel& model, RobotData& data,
                  Eigen::Ref<Eigen::Matrix<double, 3, Eigen::Dynamic>> J) {
  if (J.cols() != model.nv) {
    std::ostringstream msg;
    msg << "com_jacobian: output has " << J.cols() << " columns, expected nv = " << model.nv;
    throw std::invalid_argument(msg.str());
  }
  const Eigen::Vector3d& com = center_of_mass(model, data);
  J.block<3, 3>(0, 0).setIdentity();
  J.block<3, 3>(0, 3) = -skew(com - data.world_p_body[0]);
  const double inv_mass = 1.0 / model.total_mass;
  for (int b = 1; b < model.nbodies; ++b) {
    const int col = 6 + model.body_joint[b];
    const Eigen::Vector3d& a = data.world_axis[b];
    // A joint moves its whole subtree: d com = a x (m_sub c_sub - m_sub p_joint) / M.
    if (model.joint_types[model.body_joint[b]] == JointType::Revolute)
      J.col(col) = inv_mass * a.cross(data.subtree_mass_com[b] - data.subtree_mass[b] * data.world_p_body[b]);
    else
      J.col(col) = (inv_mass * data.subtree_mass[b]) * a;
  }
}

void integrate(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& v, double dt,
               Eigen::Ref<Eigen::VectorXd> q_out) {
  check_configuration(model, q);
  check_velocity(model, v);
  if (!std::isfinite(dt)) throw std::invalid_argument("integrate: dt is not finite");
  if (q_out.size() != model.nq) throw std::invalid_argument("integrate: q_out has the wrong size");
  const Quat quat = quat_integrate(q.segment<4>(3).normalized(), v.segment<3>(3), dt);
  q_out.head<3>() = q.head<3>() + dt * v.head<3>();
  q_out.tail(model.njoints) = q.tail(model.njoints) + dt * v.tail(model.njoints);
  q_out.segment<4>(3) = quat;
}

}  // namespace dshumanoid
