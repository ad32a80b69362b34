// The grasp controller (issue 5): one call per tick.
#include "dshumanoid/control/controller.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "dshumanoid/model/kinematics.hpp"

namespace dshumanoid {

const char* to_string(GraspPhase phase) {
  switch (phase) {
    case GraspPhase::Stand: return "stand";
    case GraspPhase::Approach: return "approach";
    case GraspPhase::Grasp: return "grasp";
    case GraspPhase::Lift: return "lift";
    case GraspPhase::Hold: return "hold";
    case GraspPhase::Release: return "release";
  }
  return "unknown";
}

namespace {

bool finite(const Eigen::Ref<const Eigen::VectorXd>& v) { return v.allFinite(); }

void check_quat(const Quat& q, const char* name) {
  if (!q.allFinite() || std::abs(q.norm() - 1.0) > 1e-3)
    throw std::invalid_argument(std::string("GraspController.step: ") + name + " must be a finite unit quaternion (w, x, y, z)");
}
void check_vec(const Eigen::Vector3d& v, const char* name) {
  if (!v.allFinite()) throw std::invalid_argument(std::string("GraspController.step: ") + name + " must be finite");
}

IkSettings ik_settings(int iterations) {
  IkSettings s;
  s.max_iterations = std::max(1, iterations);
  return s;
}

double smoothstep(double s) {
  s = std::min(std::max(s, 0.0), 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

}  // namespace

GraspController::GraspController(const RobotModel& model, const CollisionModel* collision, std::vector<FootPatch> feet,
                                 const Eigen::Ref<const Eigen::VectorXd>& q_standing, GraspControllerSettings settings)
    : model_(model),
      collision_(collision),
      s_(std::move(settings)),
      vo_ds_(s_.virtual_object),
      grasp_ds_(s_.grasp_ds),
      force_(s_.force) {
  if (!(s_.dt > 0.0 && std::isfinite(s_.dt))) throw std::invalid_argument("GraspControllerSettings.dt must be > 0");
  if (s_.ik_iterations < 1) throw std::invalid_argument("GraspControllerSettings.ik_iterations must be >= 1");
  if (q_standing.size() != model.nq || !finite(q_standing))
    throw std::invalid_argument("GraspController: q_standing must be finite with nq entries");
  if (s_.box.size.minCoeff() <= 0.0) throw std::invalid_argument("GraspControllerSettings.box.size must be > 0");
  q_standing_ = q_standing;
  ik_ = std::make_unique<WholeBodyIk>(model_, default_humanoid_tasks("root_link", "chest", "head", "l_sole", "r_sole", s_.left_hand_frame, s_.right_hand_frame), ik_settings(s_.ik_iterations));
  feas_ik_ = std::make_unique<WholeBodyIk>(model_, default_humanoid_tasks("root_link", "chest", "head", "l_sole", "r_sole", s_.left_hand_frame, s_.right_hand_frame), ik_settings(s_.feasibility_iterations));
  ik_data_ = std::make_unique<IkData>(*ik_);
  ik_->set_targets_from_configuration(*ik_data_, q_standing_);
  FeasibilitySettings fs;
  fs.position_tolerance = 2.0 * s_.reach_tolerance;
  fs.orientation_tolerance = 2.0 * s_.reach_orientation_tolerance;
  fs.hard_tolerance = 1e-3;
  checker_ = std::make_unique<FeasibilityChecker>(*feas_ik_, std::move(feet), fs, collision_);
  feas_data_ = std::make_unique<FeasibilityData>(*checker_, q_standing_);
  robot_ = std::make_unique<RobotData>(model_);
  if (collision_) coll_data_ = std::make_unique<CollisionData>(*collision_);
  task_left_ = ik_->task_id("left_hand");
  task_right_ = ik_->task_id("right_hand");
  frame_left_ = model_.frame_id(s_.left_hand_frame);
  frame_right_ = model_.frame_id(s_.right_hand_frame);

  forward_kinematics(model_, *robot_, q_standing_);
  for (int h = 0; h < 2; ++h) {
    const Eigen::Isometry3d T = frame_placement(model_, *robot_, h == kLeft ? frame_left_ : frame_right_);
    standing_hand_[h].x = T.translation();
    standing_hand_[h].q = quat_from_matrix(T.linear());
  }
  // Hand orientation on the grasp faces: the standing one for a box aligned with the world in
  // front of the robot (facing +x, left hand at +y), unless given.
  const bool given = !s_.box.grasp_R_hand[0].isIdentity() || !s_.box.grasp_R_hand[1].isIdentity();
  if (!given) {
    const Eigen::Vector3d ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
    for (int h = 0; h < 2; ++h) {
      const double side = h == kLeft ? 1.0 : -1.0;
      Eigen::Matrix3d Rg;
      const Eigen::Vector3d z = -side * ey;
      Rg.col(0) = ex;
      Rg.col(1) = z.cross(ex);
      Rg.col(2) = z;
      // the standing hand orientation rounded to the nearest axis-aligned one (palm square to the face)
      const Eigen::Matrix3d Rs = quat_to_matrix(standing_hand_[h].q);
      Eigen::Matrix3d Ra = Eigen::Matrix3d::Zero();
      bool used[3] = {false, false, false};
      for (int c = 0; c < 3; ++c) {
        int best = -1;
        for (int r = 0; r < 3; ++r)
          if (!used[r] && (best < 0 || std::abs(Rs(r, c)) > std::abs(Rs(best, c)))) best = r;
        used[best] = true;
        Ra(best, c) = Rs(best, c) >= 0.0 ? 1.0 : -1.0;
      }
      if (Ra.determinant() < 0.5) Ra = Rs;
      s_.box.grasp_R_hand[h] = Rg.transpose() * Ra;
    }
  }
  q_cmd_ = q_standing_;
  q_new_ = q_standing_;
  joints_out_ = q_standing_.tail(model_.njoints);
  reset();
}

GraspController::~GraspController() = default;

void GraspController::reset() {
  initialised_ = false;
  phase_ = GraspPhase::Stand;
  phase_start_ = 0.0;
  last_check_ = -1e9;
  reachable_ = grasp_requested_ = lift_requested_ = release_requested_ = false;
  q_cmd_ = q_standing_;
  joints_out_ = q_standing_.tail(model_.njoints);
  box_state_ = BoxGraspState{};
  ds_state_ = GraspDsState{};
  ds_state_.hand = standing_hand_;
  force_.reset(force_state_);
  info_ = GraspTickInfo{};
}

Eigen::Matrix4d GraspController::world_transform() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R_w_;
  T.topRightCorner<3, 1>() = p_w_;
  return T;
}

void GraspController::enter(GraspPhase phase, double t) {
  phase_ = phase;
  phase_start_ = t;
  if (phase == GraspPhase::Grasp || phase == GraspPhase::Release) force_.reset(force_state_);
  if (phase == GraspPhase::Release) hold_pose_ = vobj_;  // open the hands where they are
  if (phase == GraspPhase::Lift) {
    lift_start_ = vobj_.x;
    hold_pose_ = vobj_;
  }
}

void GraspController::targets_from_object(const Pose& target, const Twist& twist, bool closing, double dt,
                                          GraspTargets& gt) {
  const GraspPoints gp = box_grasp_points(s_.box, box_state_, target, twist, ds_state_.hand[kLeft].x,
                                          ds_state_.hand[kRight].x, Eigen::Vector3d::UnitX(), closing, dt);
  gt.grasp = gp.pose;
  gt.grasp_twist = gp.twist;
  gt.standing = standing_hand_;
}

const Eigen::VectorXd& GraspController::step(const GraspSensors& in) {
  const auto t0 = std::chrono::steady_clock::now();
  // 1. validation (nothing changes on error)
  if (!std::isfinite(in.time)) throw std::invalid_argument("GraspController.step: time must be finite");
  if (in.q.size() != model_.njoints)
    throw std::invalid_argument("GraspController.step: q must have " + std::to_string(model_.njoints) + " joint positions, got " +
                                std::to_string(in.q.size()));
  if (!finite(in.q)) throw std::invalid_argument("GraspController.step: q must be finite");
  check_vec(in.base_pos, "base_pos");
  check_quat(in.base_quat, "base_quat");
  check_vec(in.left_wrist_force, "l_wrist force");
  check_vec(in.right_wrist_force, "r_wrist force");
  check_vec(in.object_pos, "object_pos");
  check_quat(in.object_quat, "object_quat");
  check_vec(in.object_lin_vel, "object_lin_vel");

  const double dt = s_.dt;
  const double t = in.time;
  info_.error.clear();
  try {
    // 2. sensor world -> controller world
    if (!initialised_) {
      const Eigen::Matrix3d R_m = quat_to_matrix(quat_normalize(q_standing_.segment<4>(3)));
      const Eigen::Matrix3d R_s = quat_to_matrix(quat_normalize(in.base_quat));
      R_w_ = R_m * R_s.transpose();
      p_w_ = q_standing_.head<3>() - R_w_ * in.base_pos;
      force_bias_[kLeft] = in.left_wrist_force;
      force_bias_[kRight] = in.right_wrist_force;
      phase_start_ = t;
    }
    Pose object;
    object.x = R_w_ * in.object_pos + p_w_;
    object.q = quat_normalize(quat_multiply(quat_from_matrix(R_w_), quat_normalize(in.object_quat)));
    Twist object_twist;
    object_twist.v = R_w_ * in.object_lin_vel;
    if (!initialised_) {
      vobj_ = object;
      initialised_ = true;
    }
    std::array<Eigen::Vector3d, 2> F_m;
    F_m[kLeft] = -(R_w_ * (in.left_wrist_force - force_bias_[kLeft]));
    F_m[kRight] = -(R_w_ * (in.right_wrist_force - force_bias_[kRight]));

    // 3. reachability of the object's grasp poses (on the faces), with hysteresis
    if (t - last_check_ >= s_.check_period - 1e-9 || t < last_check_) {
      last_check_ = t;
      BoxGraspState probe = box_state_;
      probe.expansion = 0.0;
      const GraspPoints gp = box_grasp_points(s_.box, probe, object, Twist{}, ds_state_.hand[kLeft].x,
                                              ds_state_.hand[kRight].x, Eigen::Vector3d::UnitX(), true, dt);
      const FeasibilityResult& r = checker_->check(*feas_data_, q_cmd_, gp.pose[kLeft].x, gp.pose[kLeft].q,
                                                   gp.pose[kRight].x, gp.pose[kRight].q);
      info_.feasibility = r;
      const double k = reachable_ ? 2.0 : 1.0;
      const bool hands = std::max(r.hand_position_error[0], r.hand_position_error[1]) <= k * s_.reach_tolerance &&
                         std::max(r.hand_orientation_error[0], r.hand_orientation_error[1]) <=
                             k * s_.reach_orientation_tolerance;
      reachable_ = hands && r.balanced && r.collision_free;
    }

    // 4. state machine
    const double in_phase = t - phase_start_;
    switch (phase_) {
      case GraspPhase::Stand:
        if (reachable_ && (s_.auto_grasp || grasp_requested_) && in_phase >= 0.5) {
          grasp_requested_ = false;
          enter(GraspPhase::Approach, t);
        }
        break;
      case GraspPhase::Approach: {
        if (!reachable_ || release_requested_) {
          release_requested_ = false;
          enter(GraspPhase::Stand, t);
          break;
        }
        double err = 0.0;
        for (int h = 0; h < 2; ++h)
          err = std::max({err, (info_.commanded_hand[h].x - info_.hand_target[h]).norm(),
                          (info_.desired_hand[h].x - info_.grasp_points[h].x).norm()});
        if (ds_state_.tau_x.tau > 0.95 && err < s_.approach_tolerance) enter(GraspPhase::Grasp, t);
        break;
      }
      case GraspPhase::Grasp:
        if (!reachable_ || release_requested_) {
          release_requested_ = false;
          enter(GraspPhase::Release, t);
        } else if (in_phase >= s_.grasp_time && (s_.auto_lift || lift_requested_)) {
          lift_requested_ = false;
          enter(GraspPhase::Lift, t);
        }
        break;
      case GraspPhase::Lift:
      case GraspPhase::Hold: {
        // the IK cannot follow the object any more (e.g. a person takes it away): let go
        double lag = 0.0;
        for (int h = 0; h < 2; ++h) lag = std::max(lag, (info_.commanded_hand[h].x - info_.hand_target[h]).norm());
        if (!reachable_ || release_requested_ || lag > 2.0 * s_.approach_tolerance) {
          release_requested_ = false;
          enter(GraspPhase::Release, t);
        } else if (phase_ == GraspPhase::Lift && in_phase >= s_.lift_duration) {
          enter(GraspPhase::Hold, t);
        }
        break;
      }
      case GraspPhase::Release:
        if (in_phase >= s_.release_time) enter(GraspPhase::Stand, t);
        break;
    }
    const bool closing = phase_ == GraspPhase::Grasp || phase_ == GraspPhase::Lift || phase_ == GraspPhase::Hold;

    // 5. virtual object toward its target, grasp points, grasp-DS
    Pose target = object;
    Twist target_twist = object_twist;
    if (phase_ == GraspPhase::Lift) {
      const double s = (t - phase_start_) / s_.lift_duration;
      target.x = lift_start_ + Eigen::Vector3d(0, 0, s_.lift_height * smoothstep(s));
      target.q = hold_pose_.q;
      target_twist = Twist{};
      hold_pose_.x = target.x;
    } else if (phase_ == GraspPhase::Release) {
      target = hold_pose_;
      target_twist = Twist{};
    } else if (phase_ == GraspPhase::Hold) {
      Eigen::Vector3d d = object.x - hold_pose_.x;
      d.z() = 0.0;  // a slipping object does not drag the hands down
      const double n = d.norm();
      if (n > s_.follow_threshold) hold_pose_.x += d * (1.0 - s_.follow_threshold / n);
      target = hold_pose_;
      target_twist = Twist{};
    }
    const Twist vtwist = vo_ds_.step(vobj_, target, target_twist, dt);
    GraspTargets gt;
    targets_from_object(vobj_, vtwist, closing, dt, gt);
    gt.reachable = phase_ != GraspPhase::Stand;
    info_.grasp_points = gt.grasp;
    grasp_ds_.step(ds_state_, gt, dt);

    // 6. force tracking
    std::array<Eigen::Vector3d, 2> desired{ds_state_.hand[kLeft].x, ds_state_.hand[kRight].x};
    std::array<Eigen::Vector3d, 2> targets = desired;
    std::array<Eigen::Vector3d, 2> F_proj{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    const Eigen::Vector3d mid = 0.5 * (desired[0] + desired[1]);
    for (int h = 0; h < 2; ++h) {
      Eigen::Vector3d u = mid - desired[h];
      const double n = u.norm();
      u = n > 1e-9 ? Eigen::Vector3d(u / n) : Eigen::Vector3d::Zero();
      F_proj[h] = F_m[h].dot(u) * u;
    }
    if (closing) {
      targets = force_.step(force_state_, desired, F_proj, dt);
    } else {
      const double decay = std::exp(-5.0 * dt);
      for (int h = 0; h < 2; ++h) {
        force_state_.offset[h] *= decay;
        force_state_.desired_force[h].setZero();
        targets[h] = desired[h] + force_state_.offset[h];
      }
    }

    // 7. whole-body IK from the previous command
    ik_->set_target(*ik_data_, task_left_, targets[kLeft], ds_state_.hand[kLeft].q);
    ik_->set_target(*ik_data_, task_right_, targets[kRight], ds_state_.hand[kRight].q);
    const IkResult& res = ik_->solve(*ik_data_, q_cmd_, q_new_);
    bool ok = res.status != IkStatus::Failed && res.hard_residual < 1e-3 && q_new_.allFinite();
    info_.ik_failed = !ok;
    // 8. self-collision of the result
    info_.collision = false;
    if (ok) {
      forward_kinematics(model_, *robot_, q_new_);
      if (collision_ && s_.collision_check && coll_data_) {
        if (in_collision(*collision_, *coll_data_, model_, *robot_)) {
          info_.collision = true;
          ok = false;
        }
      }
    }
    if (ok) q_cmd_ = q_new_;
    forward_kinematics(model_, *robot_, q_cmd_);
    for (int h = 0; h < 2; ++h) {
      const Eigen::Isometry3d T = frame_placement(model_, *robot_, h == kLeft ? frame_left_ : frame_right_);
      info_.commanded_hand[h].x = T.translation();
      info_.commanded_hand[h].q = quat_from_matrix(T.linear());
    }
    info_.com = center_of_mass(model_, *robot_);
    info_.com_margin = checker_->com_margin(*feas_data_, *robot_);
    info_.phase = phase_;
    info_.reachable = reachable_;
    info_.tau_x = ds_state_.tau_x.tau;
    info_.tau_x_dot = ds_state_.tau_x.tau_dot;
    info_.tau_q = ds_state_.tau_q;
    info_.desired_hand = ds_state_.hand;
    info_.hand_target = targets;
    info_.desired_force = force_state_.desired_force;
    info_.measured_force = F_proj;
    info_.virtual_object = vobj_;
    info_.object = object;
    const Eigen::VectorXd joints = q_cmd_.tail(model_.njoints);
    if (joints.allFinite()) joints_out_ = joints;
  } catch (const std::exception& e) {
    // keep the last safe command
    info_.ik_failed = true;
    info_.error = e.what();
  }
  last_time_ = t;
  info_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return joints_out_;
}

}  // namespace dshumanoid
