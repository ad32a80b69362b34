// Floating-base state estimation (see estimator.hpp).
#include "dshumanoid/control/estimator.hpp"

#include <cmath>
#include <stdexcept>

#include "dshumanoid/model/kinematics.hpp"

namespace dshumanoid {

StateEstimator::StateEstimator(const RobotModel& model, EstimatorSettings settings)
    : model_(model),
      settings_(std::move(settings)),
      robot_(model.create_data()),
      J_(6, model.nv),
      J_com_(3, model.nv),
      q_work_(model.nq) {
  auto frame = [&](const std::string& name, const char* field) {
    try {
      return model_.frame_id(name);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("EstimatorSettings.") + field + ": " + e.what());
    }
  };
  imu_frame_ = frame(settings_.imu_frame, "imu_frame");
  for (int f = 0; f < 2; ++f) {
    foot_frame_[f] = frame(settings_.foot_frames[f], "foot_frames");
    ft_frame_[f] = frame(settings_.foot_ft_frames[f], "foot_ft_frames");
  }
  if (!(settings_.contact_on > settings_.contact_off) || !(settings_.contact_off >= 0.0) ||
      !std::isfinite(settings_.contact_on))
    throw std::invalid_argument("EstimatorSettings: need contact_on > contact_off >= 0 [N], got contact_on = " +
                                std::to_string(settings_.contact_on) + ", contact_off = " +
                                std::to_string(settings_.contact_off));
  estimate_.q = model_.neutral();
  estimate_.v = Eigen::VectorXd::Zero(model_.nv);
}

void StateEstimator::reset(const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_configuration(model_, q);
  estimate_ = StateEstimate{};
  estimate_.q = q;
  estimate_.v = Eigen::VectorXd::Zero(model_.nv);
  started_ = false;
}

const StateEstimate& StateEstimator::update(const EstimatorInput& in) {
  const int nj = model_.njoints;
  // validation first: nothing changes on bad input
  if (!std::isfinite(in.time)) throw std::invalid_argument("StateEstimator.update: time is not finite");
  if (in.q.size() != nj || in.dq.size() != nj)
    throw std::invalid_argument("StateEstimator.update: q and dq must have njoints = " + std::to_string(nj) +
                                " entries, got " + std::to_string(in.q.size()) + " and " + std::to_string(in.dq.size()));
  for (int j = 0; j < nj; ++j)
    if (!std::isfinite(in.q[j]) || !std::isfinite(in.dq[j]))
      throw std::invalid_argument("StateEstimator.update: joint " + std::to_string(j) + " ('" + model_.joint_names[j] +
                                  "') position or velocity is not finite");
  if (!in.imu_quat.allFinite() || std::abs(in.imu_quat.norm() - 1.0) > 1e-3)
    throw std::invalid_argument("StateEstimator.update: imu_quat must be a finite unit quaternion (w, x, y, z)");
  if (!in.imu_gyro.allFinite()) throw std::invalid_argument("StateEstimator.update: imu_gyro is not finite");
  for (int f = 0; f < 2; ++f)
    if (!in.foot_force[f].allFinite())
      throw std::invalid_argument(std::string("StateEstimator.update: ") + (f == 0 ? "left" : "right") +
                                  " foot force is not finite");
  StateEstimate& s = estimate_;
  const double dt = started_ ? in.time - s.time : 0.0;

  // 1. orientation: world_R_base = world_R_imu (base_R_imu)', base_R_imu from the kinematics at
  //    the measured joints with the base at the origin and unrotated; the same pass gives the
  //    feet and F/T frames in base axes, rotated into the world below
  q_work_.head<3>().setZero();
  q_work_.segment<4>(3) = Quat(1, 0, 0, 0);
  q_work_.tail(nj) = in.q;
  forward_kinematics(model_, robot_, q_work_);
  const Eigen::Matrix3d base_R_imu = frame_placement(model_, robot_, imu_frame_).linear();
  const Eigen::Matrix3d world_R_base = quat_to_matrix(quat_normalize(in.imu_quat)) * base_R_imu.transpose();
  // 2. contacts: the ground's normal force through each foot (world z of the sensor reading)
  std::array<bool, 2> contact = s.contact;
  std::array<Eigen::Vector3d, 2> foot_rel;  // sole positions relative to the base, world axes [m]
  for (int f = 0; f < 2; ++f) {
    const Eigen::Matrix3d world_R_ft = world_R_base * frame_placement(model_, robot_, ft_frame_[f]).linear();
    s.normal_force[f] = (world_R_ft * in.foot_force[f]).z();
    contact[f] = s.contact[f] ? s.normal_force[f] > settings_.contact_off : s.normal_force[f] > settings_.contact_on;
    foot_rel[f] = world_R_base * frame_placement(model_, robot_, foot_frame_[f]).translation();
  }
  // 3. base position from the feet that were and still are in contact (their anchors)
  Eigen::Vector3d base = s.q.head<3>();
  if (!started_) {
    // anchors from the reset configuration's base position (the localisation fix)
    for (int f = 0; f < 2; ++f) s.anchor[f] = base + foot_rel[f];
  } else {
    double w_sum = 0.0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int f = 0; f < 2; ++f)
      if (s.contact[f] && contact[f]) {
        const double w = std::max(s.normal_force[f], 1e-3);
        p += w * (s.anchor[f] - foot_rel[f]);
        w_sum += w;
      }
    base = w_sum > 0.0 ? Eigen::Vector3d(p / w_sum) : Eigen::Vector3d(base + dt * s.v.head<3>());
    for (int f = 0; f < 2; ++f) {
      if (contact[f] && !s.contact[f]) s.anchor[f] = base + foot_rel[f];  // touch-down
      if (contact[f] != s.contact[f]) ++s.contact_switches;
    }
  }
  s.contact = contact;
  s.q.head<3>() = base;
  s.q.segment<4>(3) = quat_from_matrix(world_R_base);
  s.q.tail(nj) = in.q;
  // 4. velocities: stance feet at rest
  forward_kinematics(model_, robot_, s.q);
  const Eigen::Vector3d omega = quat_to_matrix(quat_normalize(in.imu_quat)) * in.imu_gyro;
  s.v.segment<3>(3) = omega;
  s.v.tail(nj) = in.dq;
  double w_sum = 0.0;
  Eigen::Vector3d v_base = Eigen::Vector3d::Zero();
  for (int f = 0; f < 2; ++f) {
    if (!s.contact[f]) continue;
    frame_jacobian(model_, robot_, foot_frame_[f], J_);
    // J_lin [v_base; omega; dq] = 0 with J_lin's base-linear block = I
    const Eigen::Vector3d v = -(J_.block<3, 3>(0, 3) * omega + J_.block(0, 6, 3, nj) * in.dq);
    const double w = std::max(s.normal_force[f], 1e-3);
    v_base += w * v;
    w_sum += w;
  }
  if (w_sum > 0.0) s.v.head<3>() = v_base / w_sum;
  com_jacobian(model_, robot_, J_com_);
  s.com = robot_.com;
  s.com_velocity = J_com_ * s.v;
  s.time = in.time;
  started_ = true;
  return s;
}

}  // namespace dshumanoid
