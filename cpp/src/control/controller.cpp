// The grasp controller (issue 5): one call per tick.
#include "dshumanoid/control/controller.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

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
      estimator_(model),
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
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const auto since = [](Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); };
  // 1. validation (nothing changes on error)
  if (!std::isfinite(in.time)) throw std::invalid_argument("GraspController.step: time must be finite");
  if (in.q.size() != model_.njoints)
    throw std::invalid_argument("GraspController.step: q must have " + std::to_string(model_.njoints) + " joint positions, got " +
                                std::to_string(in.q.size()));
  if (!finite(in.q)) throw std::invalid_argument("GraspController.step: q must be finite");
  if (in.dq.size() != model_.njoints || !finite(in.dq))
    throw std::invalid_argument("GraspController.step: dq must be finite with " + std::to_string(model_.njoints) +
                                " joint velocities, got " + std::to_string(in.dq.size()));
  check_quat(in.imu_quat, "imu_quat");
  check_vec(in.imu_gyro, "imu_gyro");
  check_vec(in.foot_force[0], "l_ankle force");
  check_vec(in.foot_force[1], "r_ankle force");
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
  info_.seconds_estimate = info_.seconds_ds = info_.seconds_feasibility = info_.seconds_ik = info_.seconds_collision = 0.0;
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
      q_new_ = q_standing_;  // the estimator's localisation fix: the measured base pose and joints
      q_new_.head<3>() = in.base_pos;
      q_new_.segment<4>(3) = quat_normalize(in.base_quat);
      q_new_.tail(model_.njoints) = in.q;
      for (int j = 0; j < model_.njoints; ++j)
        q_new_[7 + j] = std::clamp(q_new_[7 + j], model_.lower_limits[j], model_.upper_limits[j]);
      estimator_.reset(q_new_);
    }
    // 2b. state estimate (sensor world)
    const auto te = Clock::now();
    EstimatorInput& ei = estimator_input_;
    ei.time = t;
    ei.q = in.q;
    ei.dq = in.dq;
    ei.imu_quat = in.imu_quat;
    ei.imu_gyro = in.imu_gyro;
    ei.foot_force = in.foot_force;
    const StateEstimate& est = estimator_.update(ei);
    info_.measured_com = R_w_ * est.com + p_w_;
    info_.seconds_estimate = since(te);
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
      const auto tf = Clock::now();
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
      info_.seconds_feasibility = since(tf);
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
    const auto tds = Clock::now();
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

    info_.seconds_ds = since(tds);
    // 7. whole-body IK from the previous command
    const auto tik = Clock::now();
    ik_->set_target(*ik_data_, task_left_, targets[kLeft], ds_state_.hand[kLeft].q);
    ik_->set_target(*ik_data_, task_right_, targets[kRight], ds_state_.hand[kRight].q);
    const IkResult& res = ik_->solve(*ik_data_, q_cmd_, q_new_);
    bool ok = res.status != IkStatus::Failed && res.hard_residual < 1e-3 && q_new_.allFinite();
    info_.seconds_ik = since(tik);
    info_.ik_failed = !ok;
    // 8. self-collision of the result
    info_.collision = false;
    if (ok) {
      forward_kinematics(model_, *robot_, q_new_);
      if (collision_ && s_.collision_check && coll_data_) {
        const auto tc = Clock::now();
        const bool hit = in_collision(*collision_, *coll_data_, model_, *robot_);
        info_.seconds_collision = since(tc);
        if (hit) {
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
    // the measured CoM against the commanded feet of the contacts the estimator sees
    const unsigned contacts = (est.contact[0] ? 1u : 0u) | (est.contact[1] ? 2u : 0u);
    info_.estimate = est;
    info_.measured_com_margin =
        (contacts & 1u) || (contacts & 2u)
            ? checker_->support_margin(*feas_data_, *robot_, info_.measured_com.head<2>(), contacts)
            : -1.0;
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
  info_.seconds = since(t0);
  info_.seconds_rest = std::max(0.0, info_.seconds - info_.seconds_estimate - info_.seconds_ds - info_.seconds_feasibility -
                                         info_.seconds_ik - info_.seconds_collision);
  return joints_out_;
}

// ---- settings from YAML ----------------------------------------------------------------

namespace {

[[noreturn]] void yaml_error(const std::string& key, const std::string& what) {
  throw std::invalid_argument("GraspControllerSettings YAML: key '" + key + "': " + what);
}

std::string yaml_repr(const YAML::Node& n) {
  std::ostringstream os;
  os << n;
  return os.str();
}

bool yaml_is_bool(const YAML::Node& n) {
  if (!n.IsScalar()) return false;
  bool b;
  return YAML::convert<bool>::decode(n, b);
}

double yaml_number(const YAML::Node& n, const std::string& key) {
  double v = 0.0;
  if (!n.IsScalar() || n.Tag() == "!" || yaml_is_bool(n) || !YAML::convert<double>::decode(n, v))
    yaml_error(key, "expected a number, got " + yaml_repr(n));
  if (!std::isfinite(v)) yaml_error(key, "must be finite, got " + yaml_repr(n));
  return v;
}

int yaml_int(const YAML::Node& n, const std::string& key) {
  int v = 0;
  if (!n.IsScalar() || n.Tag() == "!" || yaml_is_bool(n) || !YAML::convert<int>::decode(n, v))
    yaml_error(key, "expected an integer, got " + yaml_repr(n));
  return v;
}

bool yaml_bool(const YAML::Node& n, const std::string& key) {
  bool v = false;
  const std::string s = n.IsScalar() ? n.Scalar() : "";
  // only YAML 1.2 booleans (true/false), not yes/no/on/off or numbers
  if (!n.IsScalar() || n.Tag() == "!" || !(s == "true" || s == "false" || s == "True" || s == "False" ||
                                           s == "TRUE" || s == "FALSE") ||
      !YAML::convert<bool>::decode(n, v))
    yaml_error(key, "expected true or false, got " + yaml_repr(n));
  return v;
}

std::string yaml_string(const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar() || n.Scalar().empty()) yaml_error(key, "expected a non-empty string, got " + yaml_repr(n));
  return n.Scalar();
}

Eigen::Vector3d yaml_vec3(const YAML::Node& n, const std::string& key) {
  if (!n.IsSequence() || n.size() != 3) yaml_error(key, "expected a list of 3 numbers, got " + yaml_repr(n));
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) v(static_cast<Eigen::Index>(i)) = yaml_number(n[i], key + "[" + std::to_string(i) + "]");
  return v;
}

using Setter = std::function<void(GraspControllerSettings&, const YAML::Node&, const std::string&)>;

const std::map<std::string, Setter>& yaml_setters() {
  using S = GraspControllerSettings;
  using N = YAML::Node;
  using K = std::string;
  static const std::map<std::string, Setter> m = {
      {"dt", [](S& s, const N& n, const K& k) { s.dt = yaml_number(n, k); }},
      {"ik_iterations", [](S& s, const N& n, const K& k) { s.ik_iterations = yaml_int(n, k); }},
      {"feasibility_iterations", [](S& s, const N& n, const K& k) { s.feasibility_iterations = yaml_int(n, k); }},
      {"check_period", [](S& s, const N& n, const K& k) { s.check_period = yaml_number(n, k); }},
      {"reach_tolerance", [](S& s, const N& n, const K& k) { s.reach_tolerance = yaml_number(n, k); }},
      {"reach_orientation_tolerance", [](S& s, const N& n, const K& k) { s.reach_orientation_tolerance = yaml_number(n, k); }},
      {"approach_tolerance", [](S& s, const N& n, const K& k) { s.approach_tolerance = yaml_number(n, k); }},
      {"grasp_time", [](S& s, const N& n, const K& k) { s.grasp_time = yaml_number(n, k); }},
      {"lift_height", [](S& s, const N& n, const K& k) { s.lift_height = yaml_number(n, k); }},
      {"lift_duration", [](S& s, const N& n, const K& k) { s.lift_duration = yaml_number(n, k); }},
      {"follow_threshold", [](S& s, const N& n, const K& k) { s.follow_threshold = yaml_number(n, k); }},
      {"release_time", [](S& s, const N& n, const K& k) { s.release_time = yaml_number(n, k); }},
      {"auto_grasp", [](S& s, const N& n, const K& k) { s.auto_grasp = yaml_bool(n, k); }},
      {"auto_lift", [](S& s, const N& n, const K& k) { s.auto_lift = yaml_bool(n, k); }},
      {"collision_check", [](S& s, const N& n, const K& k) { s.collision_check = yaml_bool(n, k); }},
      {"left_hand_frame", [](S& s, const N& n, const K& k) { s.left_hand_frame = yaml_string(n, k); }},
      {"right_hand_frame", [](S& s, const N& n, const K& k) { s.right_hand_frame = yaml_string(n, k); }},
      {"box_size", [](S& s, const N& n, const K& k) { s.box.size = yaml_vec3(n, k); }},
      {"approach_offset", [](S& s, const N& n, const K& k) { s.box.approach_offset = yaml_number(n, k); }},
      {"closing_rate", [](S& s, const N& n, const K& k) { s.box.closing_rate = yaml_number(n, k); }},
      {"sync_rate", [](S& s, const N& n, const K& k) { s.grasp_ds.sync_rate = yaml_number(n, k); }},
      {"F_max", [](S& s, const N& n, const K& k) { s.force.F_max = yaml_number(n, k); }},
      {"k_F", [](S& s, const N& n, const K& k) { s.force.k_F = yaml_number(n, k); }},
      {"k_G", [](S& s, const N& n, const K& k) { s.force.k_G = yaml_number(n, k); }},
      {"max_offset", [](S& s, const N& n, const K& k) { s.force.max_offset = yaml_number(n, k); }},
  };
  return m;
}

}  // namespace

GraspControllerSettings grasp_settings_from_yaml(const std::string& yaml_text, const GraspControllerSettings& base) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(std::string("GraspControllerSettings YAML: does not parse: ") + e.what());
  }
  GraspControllerSettings s = base;
  if (!root || root.IsNull()) return s;
  if (!root.IsMap()) throw std::invalid_argument("GraspControllerSettings YAML: expected a mapping of settings");
  const auto& setters = yaml_setters();
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) throw std::invalid_argument("GraspControllerSettings YAML: keys must be strings");
    const std::string key = kv.first.Scalar();
    const auto it = setters.find(key);
    if (it == setters.end()) {
      std::string known;
      for (const auto& [k, _] : setters) known += (known.empty() ? "" : ", ") + k;
      throw std::invalid_argument("GraspControllerSettings YAML: unknown key '" + key + "' (known: " + known + ")");
    }
    if (!kv.second || kv.second.IsNull()) yaml_error(key, "has no value");
    it->second(s, kv.second, key);
  }
  return s;
}

GraspControllerSettings grasp_settings_from_yaml_file(const std::string& path, const GraspControllerSettings& base) {
  std::ifstream f(path);
  if (!f) throw std::invalid_argument("GraspControllerSettings YAML: cannot read '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  return grasp_settings_from_yaml(ss.str(), base);
}

namespace {
// shortest decimal that reads back to the same double
struct Num {
  double v;
};
YAML::Emitter& operator<<(YAML::Emitter& e, Num n) {
  char buf[40];
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, n.v);
    if (std::strtod(buf, nullptr) == n.v) break;
  }
  std::string str(buf);
  if (str.find_first_of(".eEni") == std::string::npos) str += ".0";  // stays a float
  return e << str;
}
}  // namespace

std::string grasp_settings_to_yaml(const GraspControllerSettings& s) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "dt" << YAML::Value << Num{s.dt};
  e << YAML::Key << "ik_iterations" << YAML::Value << s.ik_iterations;
  e << YAML::Key << "feasibility_iterations" << YAML::Value << s.feasibility_iterations;
  e << YAML::Key << "check_period" << YAML::Value << Num{s.check_period};
  e << YAML::Key << "reach_tolerance" << YAML::Value << Num{s.reach_tolerance};
  e << YAML::Key << "reach_orientation_tolerance" << YAML::Value << Num{s.reach_orientation_tolerance};
  e << YAML::Key << "approach_tolerance" << YAML::Value << Num{s.approach_tolerance};
  e << YAML::Key << "grasp_time" << YAML::Value << Num{s.grasp_time};
  e << YAML::Key << "lift_height" << YAML::Value << Num{s.lift_height};
  e << YAML::Key << "lift_duration" << YAML::Value << Num{s.lift_duration};
  e << YAML::Key << "follow_threshold" << YAML::Value << Num{s.follow_threshold};
  e << YAML::Key << "release_time" << YAML::Value << Num{s.release_time};
  e << YAML::Key << "auto_grasp" << YAML::Value << YAML::TrueFalseBool << s.auto_grasp;
  e << YAML::Key << "auto_lift" << YAML::Value << YAML::TrueFalseBool << s.auto_lift;
  e << YAML::Key << "collision_check" << YAML::Value << YAML::TrueFalseBool << s.collision_check;
  e << YAML::Key << "left_hand_frame" << YAML::Value << s.left_hand_frame;
  e << YAML::Key << "right_hand_frame" << YAML::Value << s.right_hand_frame;
  e << YAML::Key << "box_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << Num{s.box.size(0)} << Num{s.box.size(1)}
    << Num{s.box.size(2)} << YAML::EndSeq;
  e << YAML::Key << "approach_offset" << YAML::Value << Num{s.box.approach_offset};
  e << YAML::Key << "closing_rate" << YAML::Value << Num{s.box.closing_rate};
  e << YAML::Key << "sync_rate" << YAML::Value << Num{s.grasp_ds.sync_rate};
  e << YAML::Key << "F_max" << YAML::Value << Num{s.force.F_max};
  e << YAML::Key << "k_F" << YAML::Value << Num{s.force.k_F};
  e << YAML::Key << "k_G" << YAML::Value << Num{s.force.k_G};
  e << YAML::Key << "max_offset" << YAML::Value << Num{s.force.max_offset};
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace dshumanoid
