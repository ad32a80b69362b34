// The controller (see controller.hpp): one staged tick.
#include "dshumanoid/control/controller.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "dshumanoid/io/yaml_checks.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/walking/three_lp.hpp"

namespace dshumanoid {

const char* to_string(Stage stage) {
  switch (stage) {
    case kValidate: return "validate";
    case kEstimate: return "estimate";
    case kFeasibility: return "feasibility";
    case kSupervise: return "supervise";
    case kBehaviours: return "behaviours";
    case kIk: return "ik";
    case kGate: return "gate";
    case kCommand: return "command";
    case kStageCount: break;
  }
  return "unknown";
}

const char* to_string(ReleaseReason reason) {
  switch (reason) {
    case ReleaseReason::kNone: return "";
    case ReleaseReason::kSetDown: return "set_down";
    case ReleaseReason::kRequested: return "requested";
    case ReleaseReason::kUnreachable: return "unreachable";
    case ReleaseReason::kObjectLost: return "object_lost";
    case ReleaseReason::kObjectTaken: return "object_taken";
    case ReleaseReason::kLedTooFar: return "led_too_far";
    case ReleaseReason::kHoldLag: return "hold_lag";
  }
  return "unknown";
}

const char* to_string(CommandStatus status) {
  switch (status) {
    case CommandStatus::kTracking: return "tracking";
    case CommandStatus::kIkFailed: return "ik_failed";
    case CommandStatus::kCollision: return "collision";
    case CommandStatus::kError: return "error";
    case CommandStatus::kChainsHeld: return "chains_held";
  }
  return "unknown";
}

namespace {

// a walking IK step whose hard tasks are this close to their targets is taken [m or rad]
constexpr double kWalkRecovery = 0.05;
constexpr int kCollisionHoldRounds = 2;  // hold_colliding_chains: holds, each followed by a check

using Controller = GraspController;
// Wrist F/T bias: re-taken while idle with the hands this close to standing (tau_x), low-passed
// with this time constant [s] so a brief touch does not become the new zero.
constexpr double kFreeHandsTau = 0.05, kForceBiasTime = 0.2;
// sag feed-forward: gravity [m/s^2], its low-pass time constant [s], its bound per joint [rad]
constexpr double kGravity = 9.81, kSagFilterTime = 0.05, kMaxSagFeedforward = 0.15;
// an approach whose error has not fallen by kApproachProgress [m] for kApproachStallTime [s] has stalled
constexpr double kApproachProgress = 1e-3, kApproachStallTime = 0.5;
// settled: the measured CoM slower than kSettledSpeed [m/s] (horizontal) for kSettledTime [s]
constexpr double kSettledSpeed = 0.03, kSettledTime = 0.3;
constexpr int kIdle = static_cast<int>(Manipulation::Idle), kApproach = static_cast<int>(Manipulation::Approach),
              kGrasp = static_cast<int>(Manipulation::Grasp), kLift = static_cast<int>(Manipulation::Lift),
              kHold = static_cast<int>(Manipulation::Hold), kRelease = static_cast<int>(Manipulation::Release),
              kPlace = static_cast<int>(Manipulation::Place);
// the hands carry an object (Lift, Hold, Place)
bool carrying(Manipulation m) { return m == Manipulation::Lift || m == Manipulation::Hold || m == Manipulation::Place; }
// a guide's arm offset moves the IK's hand targets (locomotion_frame_hands): idle hands, or an object held
bool arm_offset_applies(Manipulation m) { return m == Manipulation::Idle || m == Manipulation::Hold; }

// ---- guards of the manipulation region (functions of the last tick's data)
// no wait: tau_x rises from the tick the object is reachable (Sec. II-A); after a failed grasp
// or a handover auto_grasp waits for request_grasp() (no retry loop on an object it cannot hold, no
// reaching after one a person took)
bool start_grasp(const Controller& c) {
  const bool armed = c.settings().auto_grasp && !c.data().grasp_failed && !c.data().handed_over && !c.data().set_down;
  return c.data().locomotion == Locomotion::Stand && c.data().reachable && (armed || c.data().grasp_requested);
}
bool lost_or_released(const Controller& c) { return !c.data().reachable || c.data().release_requested; }
// at the grasp points, or as close as the IK brings the hands: no progress for kApproachStallTime within
// twice the tolerance (a box at the edge of reach: the far hand stood 3.2 cm short for 8 s, never closing)
bool hands_at_grasp_points(const Controller& c) {
  const double err = c.approach_error(), tol = c.settings().approach_tolerance;
  return c.data().grasp.tau_x > 0.95 &&
         (err < tol || (err < 2.0 * tol && c.data().approach_stalled >= kApproachStallTime));
}
bool squeezed_long_enough(const Controller& c) {
  return c.manipulation_time() >= c.settings().grasp_time && (c.settings().auto_lift || c.data().lift_requested);
}
// the commanded hands too far behind the hold's targets to be holding the object
bool hands_left_behind(const Controller& c) { return c.hold_lag() > 2.0 * c.settings().approach_tolerance; }
// the IK cannot follow the object any more (e.g. a person takes it away): let go
bool cannot_hold(const Controller& c) {
  return lost_or_released(c) || c.data().grasp.object_lost || c.data().grasp.object_taken || hands_left_behind(c);
}
// a person leads the held object so far that the robot bows after it: the person takes it
bool led_too_far(const Controller& c) {
  return c.data().commanded_bow > c.settings().hold.max_bow;
}
// the lift's own clock: it waits while a slip's raised squeeze builds up (behaviours/grasp.cpp)
bool lifted(const Controller& c) { return c.data().grasp.lift_progress >= 1.0; }
bool opened(const Controller& c) { return c.manipulation_time() >= c.settings().release_time; }
// set down: asked, and standing (walking, the support would not be where the object is put)
bool place_requested(const Controller& c) {
  return c.data().place_requested && c.data().locomotion == Locomotion::Stand;
}
bool placed(const Controller& c) { return c.data().grasp.placed; }

// ---- guards of the locomotion region: walking with the hands idle or holding (the grasp is carried along)
// a walk starts from a settled stance: started while the body still swayed from a reach given up (the CoM
// at ~0.1 m/s, the base tilted 0.15 rad), the first steps tipped the robot over (walk-to-grasp campaign)
bool walk_requested(const Controller& c) {
  const Manipulation m = c.data().manipulation;
  return c.data().walk_requested && (m == Manipulation::Idle || m == Manipulation::Hold) &&
         c.data().settled_for >= kSettledTime - 1e-9;
}
bool walk_finished(const Controller& c) { return c.walk_state() == WalkState::Idle; }
constexpr int kStand = static_cast<int>(Locomotion::Stand), kWalk = static_cast<int>(Locomotion::Walk);

std::array<Controller::Supervisor::Table, 2> transition_tables() {
  Controller::Supervisor::Table locomotion = {
      {kStand, walk_requested, kWalk, "walk requested"},
      {kWalk, walk_finished, kStand, "walk stopped"},
  };
  Controller::Supervisor::Table manipulation = {
      {kIdle, start_grasp, kApproach, "object reachable"},
      {kApproach, lost_or_released, kIdle, "object lost or release requested"},
      {kApproach, hands_at_grasp_points, kGrasp, "hands at the grasp points"},
      {kGrasp, lost_or_released, kRelease, "object lost or release requested"},
      {kGrasp, squeezed_long_enough, kLift, "squeezed grasp_time"},
      {kLift, cannot_hold, kRelease, "object slipped out, taken away or released"},
      {kLift, lifted, kHold, "lifted"},
      {kHold, cannot_hold, kRelease, "object slipped out, taken away or released"},
      {kHold, led_too_far, kRelease, "led so far the robot bows: taken away"},
      {kHold, place_requested, kPlace, "place requested"},
      {kPlace, placed, kRelease, "set down on a support"},
      {kPlace, cannot_hold, kRelease, "object slipped out, taken away or released"},
      {kRelease, opened, kIdle, "hands open"},
  };
  return {locomotion, manipulation};
}

void check_quat(const Quat& q, const char* name) {
  if (!q.allFinite() || std::abs(q.norm() - 1.0) > 1e-3)
    throw std::invalid_argument(std::string("GraspController.step: ") + name + " must be a finite unit quaternion (w, x, y, z)");
}
void check_vec(const Eigen::Vector3d& v, const std::string& name) {
  if (!v.allFinite()) throw std::invalid_argument("GraspController.step: " + name + " must be finite");
}

IkSettings ik_settings(int iterations, double step_tolerance, double collision_distance = 0.0, double collision_margin = 0.0) {
  IkSettings s;
  s.max_iterations = std::max(1, iterations);
  s.step_tolerance = step_tolerance;
  s.collision_distance = collision_distance;
  s.collision_margin = collision_margin;
  return s;
}

// The estimator's frames from a description checked against the model (std::invalid_argument naming the field).
EstimatorSettings estimator_settings(const RobotModel& model, const RobotDescription& d) {
  d.check(model);
  EstimatorSettings s;
  s.imu_frame = d.imu_frame;
  for (int f = 0; f < 2; ++f) {
    s.foot_frames[f] = d.feet[f].frame;
    s.foot_ft_frames[f] = d.feet[f].ft_frame;
  }
  return s;
}

GraspBehaviourSettings grasp_settings(const GraspControllerSettings& s) {
  GraspBehaviourSettings g;
  g.virtual_object = s.virtual_object;
  g.grasp_ds = s.grasp_ds;
  g.force = s.force;
  g.box = s.box;
  g.lift_height = s.lift_height;
  g.lift_duration = s.lift_duration;
  g.hold = s.hold;
  return g;
}

// Horizontal unit vector of the base's facing direction at configuration q.
Quat yaw_quat(double yaw) { return Quat(std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw)); }

Eigen::Vector3d heading(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& base_forward) {
  Eigen::Vector3d f = quat_to_matrix(quat_normalize(q.segment<4>(3))) * base_forward;
  f.z() = 0.0;
  const double n = f.norm();
  return n > 1e-6 ? Eigen::Vector3d(f / n) : Eigen::Vector3d::UnitX();
}

}  // namespace

GraspController::GraspController(const RobotModel& model, const CollisionModel* collision, std::vector<FootPatch> feet,
                                 const Eigen::Ref<const Eigen::VectorXd>& q_standing, GraspControllerSettings settings,
                                 RobotDescription description)
    : model_(model),
      collision_(collision),
      s_(std::move(settings)),
      description_(std::move(description)),
      estimator_(model, estimator_settings(model, description_)),
      supervisor_(transition_tables(), {static_cast<int>(Locomotion::Stand), kIdle}) {
  validate_grasp_settings(s_);
  if (q_standing.size() != model.nq || !q_standing.allFinite())
    throw std::invalid_argument("GraspController: q_standing must be finite with nq entries");
  q_standing_ = q_standing;
  const RobotDescription& d = description_;
  const auto tasks = default_humanoid_tasks(d.pelvis_frame, d.torso_frame, d.head_frame, d.feet[kLeft].frame,
                                            d.feet[kRight].frame, d.hands[kLeft].frame, d.hands[kRight].frame);
  // A tick stops iterating once a step is below these: 1e-6 rad for the command (sub-encoder), 1e-4
  // for the reachability posture (its question is answered at cm); warm-started near the
  // solution, a tick then costs one Gauss-Newton iteration.
  const bool ik_collision = collision_ && s_.ik_collision_distance > 0.0;
  ik_ = std::make_unique<WholeBodyIk>(
      model_, tasks,
      ik_settings(s_.ik_iterations, 1e-6, ik_collision ? s_.ik_collision_distance : 0.0, s_.ik_collision_margin),
      ik_collision ? collision_ : nullptr);
  feas_ik_ = std::make_unique<WholeBodyIk>(model_, tasks, ik_settings(s_.feasibility_iterations, 1e-4));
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
  task_left_foot_ = ik_->task_id("left_foot");
  task_right_foot_ = ik_->task_id("right_foot");
  task_com_ = ik_->task_id("com");
  for (int h = 0; h < 2; ++h) {
    frame_hand_[h] = model_.frame_id(d.hands[h].frame);
    frame_hand_ft_[h] = model_.frame_id(d.hands[h].ft_frame);
  }
  for (int f = 0; f < 2; ++f) frame_sole_[f] = model_.frame_id(d.feet[f].frame);
  static_torque_ = Eigen::VectorXd::Zero(model_.njoints);
  sag_feedforward_ = Eigen::VectorXd::Zero(model_.njoints);
  previous_command_ = q_standing_.tail(model_.njoints);
  standing_foot_ = {ik_data_->target_position[task_left_foot_], ik_data_->target_position[task_right_foot_]};
  standing_foot_q_ = {ik_data_->target_orientation[task_left_foot_], ik_data_->target_orientation[task_right_foot_]};
  standing_com_ = ik_data_->target_position[task_com_];
  standing_forward_ = heading(q_standing_, d.base_forward);

  forward_kinematics(model_, *robot_, q_standing_);
  std::array<Pose, 2> standing_hand;
  for (int h = 0; h < 2; ++h) {
    const Eigen::Isometry3d T = frame_placement(model_, *robot_, frame_hand_[h]);
    standing_hand[h].x = T.translation();
    standing_hand[h].q = quat_from_matrix(T.linear());
  }
  // Hand orientation on the grasp faces: the standing one for a box aligned with the robot's
  // heading in front of it (left hand on its left), unless given.
  const bool given = !s_.box.grasp_R_hand[0].isIdentity() || !s_.box.grasp_R_hand[1].isIdentity();
  if (!given) {
    const Eigen::Vector3d ex = standing_forward_, ez(0, 0, 1);
    const Eigen::Vector3d ey = ez.cross(ex);  // the robot's left
    for (int h = 0; h < 2; ++h) {
      const double side = h == kLeft ? 1.0 : -1.0;
      Eigen::Matrix3d Rg;
      const Eigen::Vector3d z = -side * ey;
      Rg.col(0) = ex;
      Rg.col(1) = z.cross(ex);
      Rg.col(2) = z;
      // the standing hand orientation rounded to the nearest axis-aligned one (palm square to the face)
      const Eigen::Matrix3d Rs = quat_to_matrix(standing_hand[h].q);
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
  grasp_ = std::make_unique<GraspBehaviour>(grasp_settings(s_), standing_hand);
  task_pelvis_ = ik_->task_id("pelvis");
  task_torso_ = ik_->task_id("torso");
  task_head_ = ik_->task_id("head");
  standing_orientation_ = {ik_data_->target_orientation[task_pelvis_], ik_data_->target_orientation[task_torso_],
                           ik_data_->target_orientation[task_head_]};
  standing_mid_ = 0.5 * (standing_foot_[kLeft] + standing_foot_[kRight]);
  {
    // the walk's 3LP model: the refit of this robot standing; its step width: the feet's distance
    // across the heading
    const ThreeLpParameters lp = three_lp_parameters_from_robot(model_, q_standing_, d.feet[kLeft].frame, d.feet[kRight].frame);
    const Eigen::Vector3d left = standing_forward_.cross(Eigen::Vector3d::UnitZ()) * -1.0;
    const double width = std::abs((standing_foot_[kLeft] - standing_foot_[kRight]).dot(left));
    walk_ = std::make_unique<WalkBehaviour>(s_.walk, lp, s_.dt, width);
    walk_command_ = std::make_unique<WalkCommandSource>(s_.walk.speed_limits, s_.dt);
  }
  swing_weight_ = Eigen::VectorXd::Constant(1, s_.walk.swing_weight);
  foot_weight_ = Eigen::VectorXd::Constant(1, 1.0);
  q_cmd_ = q_standing_;
  q_new_ = q_standing_;
  q_fix_ = q_standing_;
  fix_joints_ = q_standing_.tail(model_.njoints);
  out_.position = q_standing_.tail(model_.njoints);
  reset();
}

GraspController::~GraspController() = default;

void GraspController::reset() {
  initialised_ = false;
  last_check_ = -1e9;
  carry_reach_ = CarryReachLatch{};
  check_pending_ = false;
  q_cmd_ = q_standing_;
  out_.time = 0.0;
  out_.position = q_standing_.tail(model_.njoints);
  out_.status = CommandStatus::kTracking;
  feas_data_->q = q_standing_;
  feas_ik_->set_targets_from_configuration(feas_data_->ik, q_standing_);  // a walk moved them
  supervisor_.reset(0.0);
  grasp_->reset(Pose{});
  data_ = ControllerData{};
  data_.settled_for = kSettledTime;  // the first stance is taken as settled (a walk asked at once starts at once)
  data_.estimate.q = q_standing_;  // sized before the first tick: info() reads the base from it
  data_.estimate.v = Eigen::VectorXd::Zero(model_.nv);
  static_torque_.setZero();
  sag_feedforward_.setZero();
  previous_command_ = q_standing_.tail(model_.njoints);
  data_.commanded_hand = grasp_->output().desired_hand;
  walk_->reset();
  walk_command_->clear();
  stand_foot_ = standing_foot_;
  stand_foot_q_ = standing_foot_q_;
  stand_com_ = standing_com_;
  walked_yaw_ = 0.0;
  arm_offset_ = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  walked_mid_ = standing_mid_;
  ik_->set_orientation_target(*ik_data_, task_pelvis_, standing_orientation_[0]);
  ik_->set_orientation_target(*ik_data_, task_torso_, standing_orientation_[1]);
  ik_->set_orientation_target(*ik_data_, task_head_, standing_orientation_[2]);
  stand_task_targets();
}

void GraspController::request_walk(double vx, double vy, double yaw_rate) {
  walk_->request(Eigen::Vector3d(vx, vy, yaw_rate));  // checks finiteness first: nothing changes on error
  walk_command_->clear();
  data_.walk_requested = true;
}

void GraspController::request_place(const Eigen::Vector3d& at) {
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(at[k]))
      throw std::invalid_argument("request_place: at[" + std::to_string(k) + "] = " + std::to_string(at[k]) +
                                  " is not finite");
  data_.place_requested = true;
  data_.place_at_given = true;
  data_.place_at = at;
}

void GraspController::request_stop() {
  walk_->request_stop();
  data_.walk_requested = false;
  walk_command_->clear();
}

Eigen::Matrix4d GraspController::world_transform() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R_w_;
  T.topRightCorner<3, 1>() = p_w_;
  return T;
}

double GraspController::approach_error() const {
  double err = 0.0;
  for (int h = 0; h < 2; ++h)
    err = std::max({err, (data_.commanded_hand[h].x - data_.grasp.hand_target[h]).norm(),
                    (data_.grasp.desired_hand[h].x - data_.grasp.grasp_points[h].x).norm()});
  return err;
}

double GraspController::hold_lag() const {
  double lag = 0.0;
  // against the IK's targets: the hold's plus a guide's arm offset where it is applied (locomotion_frame_hands)
  const bool offset = arm_offset_applies(data_.manipulation);
  for (int h = 0; h < 2; ++h) {
    const Eigen::Vector3d target = data_.grasp.hand_target[h] + (offset ? arm_offset_[h] : Eigen::Vector3d::Zero());
    lag = std::max(lag, (data_.commanded_hand[h].x - target).norm());
  }
  return lag;
}

// The servos' sag: the static torques of the commanded posture over the servo stiffness. The
// loads: gravity; while lifting and holding the object's vertical load on each hand (wrist F/T, its
// squeeze left out: fed forward it would push the hands into the object); the ground's reaction,
// the total weight shared between the feet in contact by where the loads' centroid falls between
// them (feet measured through the ankle F/T and fed back rocked the robot standing). All from the
// command, so nothing measured but the hands' loads and the contacts feeds back.
void GraspController::update_sag_feedforward(const RobotData& at, const std::array<bool, 2>& contact) {
  const bool loaded = carrying(data_.manipulation);
  double weight = model_.total_mass * kGravity;   // [N]
  Eigen::Vector3d centroid = weight * at.com;      // weighted [N.m]
  int n = 0;
  for (int h = 0; h < 2 && loaded; ++h) {
    ExternalWrench& w = wrenches_[n++];
    w.body = model_.frames[frame_hand_[h]].body;
    w.point = frame_position(model_, at, frame_hand_[h]);
    // the object's force on the hand (the hand's on it, negated), its downward part
    w.force = Eigen::Vector3d(0.0, 0.0, std::min(-data_.hand_force[h].z(), 0.0));
    w.moment.setZero();
    weight -= w.force.z();
    centroid -= w.force.z() * w.point;
  }
  centroid /= weight;
  std::array<Eigen::Vector3d, 2> sole;
  for (int f = 0; f < 2; ++f) sole[f] = frame_position(model_, at, frame_sole_[f]);
  Eigen::Vector2d d = (sole[kLeft] - sole[kRight]).head<2>();
  double share_left = contact[kLeft] == contact[kRight]
                          ? std::clamp((centroid.head<2>() - sole[kRight].head<2>()).dot(d) / d.squaredNorm(), 0.0, 1.0)
                          : (contact[kLeft] ? 1.0 : 0.0);
  const Eigen::Vector2d off = centroid.head<2>() - (sole[kRight].head<2>() + share_left * d);  // centroid off the feet's line
  for (int f = 0; f < 2; ++f) {
    const double share = f == kLeft ? share_left : 1.0 - share_left;
    ExternalWrench& w = wrenches_[n++];
    w.body = model_.frames[frame_sole_[f]].body;
    w.point = sole[f];
    w.point.head<2>() += off;
    w.force = Eigen::Vector3d(0.0, 0.0, share * weight);
    w.moment.setZero();
  }
  static_joint_torques(model_, at, wrenches_.data(), n, kGravity, static_torque_);
  const double a = s_.dt / (kSagFilterTime + s_.dt);
  for (int j = 0; j < model_.njoints; ++j) {
    const double target = std::clamp(static_torque_(j) / s_.servo_stiffness, -kMaxSagFeedforward, kMaxSagFeedforward);
    sag_feedforward_(j) += a * (target - sag_feedforward_(j));
  }
}

void GraspController::on_transition(int region, int from, int to) {
  if (region == kLocomotion) {
    data_.locomotion = static_cast<Locomotion>(to);
    if (to == kWalk) {
      const Eigen::Vector3d f = data_.forward;
      walk_->start(data_.time, stand_foot_, stand_foot_q_, std::atan2(f.y(), f.x()), stand_com_);
      data_.walk_requested = false;
    } else {
      // stand where the walk left the feet, the CoM over them as it stood
      const WalkOutput& w = walk_->output();
      stand_foot_ = w.foot;
      stand_foot_q_ = w.foot_q;
      const Eigen::Vector3d mid = 0.5 * (w.foot[kLeft] + w.foot[kRight]);
      Eigen::Vector3d c = quat_to_matrix(yaw_quat(walked_yaw_)) * (standing_com_ - standing_mid_);
      stand_com_ = mid + c;
      stand_com_.z() = standing_com_.z();
      relocalise(w);
      feasibility_targets_from_stand();
      if (carrying(data_.manipulation)) grasp_->regrip();
    }
    return;
  }
  if (region != kManipulation) return;
  const bool was_holding = carrying(data_.manipulation);
  const bool set_down = from == kPlace && data_.grasp.placed;
  // read before the state changes: the guards saw the state being left (hold_lag's targets depend on it)
  if (to == kRelease) data_.release_reason = release_reason(set_down);
  data_.manipulation = static_cast<Manipulation>(to);
  data_.manipulation_since = data_.time;
  if (to == kApproach) {
    data_.release_reason = ReleaseReason::kNone;
    data_.grasp_requested = false;
    data_.approach_stalled = 0.0;
    approach_best_ = std::numeric_limits<double>::infinity();
  }
  if (to == kRelease && data_.grasp.object_lost) data_.grasp_failed = true;
  // let go while holding, unasked: taken (pulled, led, out of reach) or not holdable (slipped out, the
  // hands could not follow it); either way no auto re-grasp (it reached for a box the person now held)
  if (set_down) data_.set_down = true;  // no auto re-grasp of what it just put down
  if (to == kRelease && was_holding && !data_.release_requested && !set_down) {
    if (data_.grasp.object_taken || led_too_far(*this) || !data_.reachable)
      data_.handed_over = true;
    else
      data_.grasp_failed = true;
  }
  if (to == kLift) data_.lift_requested = false;
  if (to == kIdle || to == kRelease) data_.release_requested = data_.place_requested = data_.place_at_given = false;
  if (to == kPlace) {  // the point in the controller's world now (standing: no relocalisation until Place ends)
    const Eigen::Vector3d at = R_w_ * data_.place_at + p_w_;
    grasp_->set_place_point(data_.place_at_given ? &at : nullptr);
  }
  grasp_->enter(data_.manipulation, data_.time);
}

// Which of the guards into Release held (the last tick's data, as the supervisor read them), in the order of the
// table's rows and of the terms of cannot_hold: the first that holds is the one the supervisor took.
ReleaseReason GraspController::release_reason(bool set_down) const {
  if (set_down) return ReleaseReason::kSetDown;
  if (data_.release_requested) return ReleaseReason::kRequested;
  if (!data_.reachable) return ReleaseReason::kUnreachable;
  if (data_.grasp.object_lost) return ReleaseReason::kObjectLost;
  if (data_.grasp.object_taken) return ReleaseReason::kObjectTaken;
  if (hands_left_behind(*this)) return ReleaseReason::kHoldLag;
  return ReleaseReason::kLedTooFar;
}

// The Stand behaviour: both feet hard at their standing targets, CoM x/y hard at the standing
// CoM (over the support polygon), the rest soft. (Walk will switch the swing foot soft.)
void GraspController::stand_task_targets() {
  for (int f = 0; f < 2; ++f) {
    const int task = f == kLeft ? task_left_foot_ : task_right_foot_;
    ik_->set_hard(*ik_data_, task, true);
    ik_->set_target(*ik_data_, task, stand_foot_[f], stand_foot_q_[f]);
  }
  ik_->set_position_target(*ik_data_, task_com_, stand_com_);
}

// The Walk behaviour's targets: the stance foot hard, the swing foot soft (both hard once it
// stopped), the CoM x/y on the 3LP gait, the pelvis, torso and head turned with the walk; the pelvis, torso
// and swing foot also turned back against the measured base tilt (trunk_tilt_gain, swing_level_gain).
void GraspController::walk_task_targets(const WalkOutput& w) {
  // the measured base's tilt against the command's (controller world): the rotation vector taking the
  // command's z axis onto the measured one [rad]; zero while carrying (Lift, Hold, Place): campaigns at seed 7
  // with it on while carrying: walk-to-grasp 21 of 40 (25 with this rule), follow-person 17 of 20 (20 with it)
  Eigen::Vector3d tilt = Eigen::Vector3d::Zero();
  if (!carrying(data_.manipulation)) {
    const Eigen::Vector3d zc = quat_to_matrix(quat_normalize(q_cmd_.segment<4>(3))).col(2);
    const Eigen::Vector3d zm = R_w_ * quat_to_matrix(quat_normalize(data_.estimate.q.segment<4>(3))).col(2);
    const Eigen::Vector3d axis = zc.cross(zm);
    const double s = axis.norm();
    if (s > 1e-12) tilt = axis / s * std::atan2(s, zc.dot(zm));
  }
  for (int f = 0; f < 2; ++f) {
    const int task = f == kLeft ? task_left_foot_ : task_right_foot_;
    const bool hard = !w.swing_lifted || f == w.stance;
    ik_->set_hard(*ik_data_, task, hard);
    ik_->set_weight(*ik_data_, task, hard ? foot_weight_ : swing_weight_);
    Quat q = w.foot_q[f];
    if (!hard) q = quat_normalize(quat_multiply(quat_exp(-0.5 * s_.walk.swing_level_gain * WalkBehaviour::lift(w.phase) * tilt), q));
    ik_->set_target(*ik_data_, task, w.foot[f], q);
  }
  ik_->set_position_target(*ik_data_, task_com_, Eigen::Vector3d(w.com.x(), w.com.y(), standing_com_.z()));
  const Eigen::Vector3d f0 = standing_forward_;
  walked_yaw_ = w.yaw - std::atan2(f0.y(), f0.x());
  walked_mid_ = 0.5 * (w.foot[kLeft] + w.foot[kRight]);
  const Quat turn = yaw_quat(walked_yaw_);
  const Quat lean = quat_exp(-0.5 * s_.walk.trunk_tilt_gain * tilt);  // exp of half the rotation vector (eq. 26)
  ik_->set_orientation_target(*ik_data_, task_pelvis_, quat_normalize(quat_multiply(lean, quat_multiply(turn, standing_orientation_[0]))));
  ik_->set_orientation_target(*ik_data_, task_torso_, quat_normalize(quat_multiply(lean, quat_multiply(turn, standing_orientation_[1]))));
  ik_->set_orientation_target(*ik_data_, task_head_, quat_normalize(quat_multiply(turn, standing_orientation_[2])));
}

// Idle or holding hands yield to a guide's pull (the arm admittance's offset; the grasp itself is carried
// by the walk).
void GraspController::locomotion_frame_hands() {
  if (!arm_offset_applies(data_.manipulation)) return;
  if (arm_offset_[kLeft].isZero() && arm_offset_[kRight].isZero()) return;
  const int tasks[2] = {task_left_, task_right_};
  for (int h = 0; h < 2; ++h)
    ik_->set_target(*ik_data_, tasks[h], data_.grasp.hand_target[h] + arm_offset_[h], data_.grasp.desired_hand[h].q);
}

// The walk's command drifts from where the feet really are (their landings differ by ~1-2 cm a step; 9 cm
// over 0.5 m measured in MuJoCo): stopped, the controller world is moved (planar: yaw and shift) so the
// measured feet sit on the commanded ones, and the object, measured, is seen where it is relative to the
// command's robot; else the hands reach by the drift beside it.
void GraspController::relocalise(const WalkOutput& w) {
  // the estimate's own drift first: a localisation fix (the base pose of the sensors, as at the first tick;
  // leg odometry carried 6 cm into the measured hands over 3 m, and a held box read as slipped that far)
  q_fix_.head<3>() = fix_base_pos_;
  q_fix_.segment<4>(3) = quat_normalize(fix_base_quat_);
  for (int j = 0; j < model_.njoints; ++j)
    q_fix_[7 + j] = std::clamp(fix_joints_[j], model_.lower_limits[j], model_.upper_limits[j]);
  estimator_.reset(q_fix_);
  forward_kinematics(model_, *robot_, q_fix_);
  Eigen::Vector3d mid_meas = Eigen::Vector3d::Zero(), mid_cmd = Eigen::Vector3d::Zero();
  double dyaw = 0.0;
  for (int f = 0; f < 2; ++f) {
    const Eigen::Isometry3d sole = frame_placement(model_, *robot_, frame_sole_[f]);  // sensor world, fixed
    const Eigen::Vector3d p = R_w_ * sole.translation() + p_w_;
    const Eigen::Matrix3d Rm = R_w_ * sole.linear(), Rc = quat_to_matrix(w.foot_q[f]);
    mid_meas += 0.5 * p;
    mid_cmd += 0.5 * w.foot[f];
    dyaw += 0.5 * std::remainder(std::atan2(Rc(1, 0), Rc(0, 0)) - std::atan2(Rm(1, 0), Rm(0, 0)), 6.283185307179586);  // 2 pi
  }
  const Eigen::Matrix3d D = quat_to_matrix(yaw_quat(dyaw));
  Eigen::Vector3d shift = mid_cmd - D * mid_meas;
  shift.z() = 0.0;
  R_w_ = D * R_w_;
  p_w_ = D * p_w_ + shift;
  data_.relocalised = Eigen::Vector3d(shift.x(), shift.y(), dyaw);
}

// The IK's result (kinematics in at_result) in collision while walking: the joints between the bodies of each
// colliding pair (up to their common ancestor) go back to the last command's, which was collision-free, so that
// pair's relative pose is the last command's again; the rest (the walking legs) is taken. A few rounds (holding
// one chain may bring another pair into contact); true when the result is then collision-free (kinematics in robot_).
bool GraspController::hold_colliding_chains(const RobotData& at_result) {
  collision_pairs(*collision_, *coll_data_, model_, at_result);
  for (int round = 0; round < kCollisionHoldRounds; ++round) {
    for (const auto& [a0, b0] : coll_data_->colliding) {
      int a = a0, b = b0;
      while (a != b) {  // topological order (parent < child): the deeper body steps up to its parent
        int& deeper = a > b ? a : b;
        const int j = model_.body_joint[deeper];
        if (j >= 0) q_new_[7 + j] = q_cmd_[7 + j];
        deeper = model_.body_parent[deeper];
      }
    }
    forward_kinematics(model_, *robot_, q_new_);
    if (collision_pairs(*collision_, *coll_data_, model_, *robot_) == 0) {
      center_of_mass(model_, *robot_);
      return true;
    }
  }
  return false;
}

// Stopped somewhere new: the reachability check's posture targets where the robot now stands (feet, CoM,
// the turned trunk: a walk's last steps leave the feet as they land, not in the standing stance, and a check
// in the standing frame then read unbalanced and let a held box go), from the command; the next check is due
// now and, with the hands free, nothing is reachable until it.
void GraspController::feasibility_targets_from_stand() {
  IkData& d = feas_data_->ik;
  feas_ik_->set_target(d, task_left_foot_, stand_foot_[kLeft], stand_foot_q_[kLeft]);
  feas_ik_->set_target(d, task_right_foot_, stand_foot_[kRight], stand_foot_q_[kRight]);
  feas_ik_->set_position_target(d, task_com_, stand_com_);
  const Quat turn = yaw_quat(walked_yaw_);
  feas_ik_->set_orientation_target(d, task_pelvis_, quat_normalize(quat_multiply(turn, standing_orientation_[0])));
  feas_ik_->set_orientation_target(d, task_torso_, quat_normalize(quat_multiply(turn, standing_orientation_[1])));
  feas_ik_->set_orientation_target(d, task_head_, quat_normalize(quat_multiply(turn, standing_orientation_[2])));
  feas_data_->q = q_cmd_;
  check_pending_ = false;
  last_check_ = -1e9;
  if (data_.manipulation == Manipulation::Idle) data_.reachable = false;
}

const JointCommand& GraspController::step(const RobotSensors& in) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto stage_start = t0;
  // closes the running stage: its time into stage_seconds, the next one starts now
  auto lap = [&](Stage stage) {
    const auto now = Clock::now();
    data_.stage_seconds[stage] = std::chrono::duration<double>(now - stage_start).count();
    stage_start = now;
  };
  // 1. validate (nothing changes on error)
  const int nj = model_.njoints;
  if (!std::isfinite(in.time)) throw std::invalid_argument("GraspController.step: time must be finite");
  if (in.q.size() != nj || in.dq.size() != nj)
    throw std::invalid_argument("GraspController.step: q and dq must have " + std::to_string(nj) +
                                " entries (joint positions / velocities), got " + std::to_string(in.q.size()) + " and " +
                                std::to_string(in.dq.size()));
  if (!in.q.allFinite()) throw std::invalid_argument("GraspController.step: q must be finite");
  if (!in.dq.allFinite()) throw std::invalid_argument("GraspController.step: dq must be finite");
  check_quat(in.imu_quat, "imu_quat");
  check_vec(in.imu_gyro, "imu_gyro");
  for (int f = 0; f < 2; ++f) {
    check_vec(in.foot_ft[f].force, description_.feet[f].ft_sensor + " force");
    check_vec(in.hand_ft[f].force, description_.hands[f].ft_sensor + " force");
  }
  check_vec(in.base_pos, "base_pos");
  check_quat(in.base_quat, "base_quat");
  check_vec(in.object_pos, "object_pos");
  check_quat(in.object_quat, "object_quat");
  check_vec(in.object_lin_vel, "object_lin_vel");
  check_vec(in.object_ang_vel, "object_ang_vel");

  const double dt = s_.dt;
  const double t = in.time;
  data_.time = t;
  fix_base_pos_ = in.base_pos;  // for a localisation fix at a stop (relocalise)
  fix_base_quat_ = in.base_quat;
  fix_joints_ = in.q;
  data_.error.clear();
  data_.stage_seconds.fill(0.0);
  lap(kValidate);
  try {
    // 2. estimate; the sensor world -> controller world transform (fixed at the first tick)
    if (!initialised_) {
      const Eigen::Matrix3d R_m = quat_to_matrix(quat_normalize(q_standing_.segment<4>(3)));
      const Eigen::Matrix3d R_s = quat_to_matrix(quat_normalize(in.base_quat));
      R_w_ = R_m * R_s.transpose();
      p_w_ = q_standing_.head<3>() - R_w_ * in.base_pos;
      q_new_ = q_standing_;  // the estimator's localisation fix: the measured base pose and joints
      q_new_.head<3>() = in.base_pos;
      q_new_.segment<4>(3) = quat_normalize(in.base_quat);
      q_new_.tail(nj) = in.q;
      for (int j = 0; j < nj; ++j) q_new_[7 + j] = std::clamp(q_new_[7 + j], model_.lower_limits[j], model_.upper_limits[j]);
      estimator_.reset(q_new_);
      supervisor_.reset(t);
      data_.manipulation_since = t;
    }
    EstimatorInput& ei = estimator_input_;
    ei.time = t;
    ei.q = in.q;
    ei.dq = in.dq;
    ei.imu_quat = in.imu_quat;
    ei.imu_gyro = in.imu_gyro;
    for (int f = 0; f < 2; ++f) ei.foot_force[f] = in.foot_ft[f].force;
    const StateEstimate& est = estimator_.update(ei);
    data_.estimate = est;
    data_.measured_com = R_w_ * est.com + p_w_;
    data_.object.x = R_w_ * in.object_pos + p_w_;
    data_.object.q = quat_normalize(quat_multiply(quat_from_matrix(R_w_), quat_normalize(in.object_quat)));
    data_.object_twist = Twist{};
    data_.object_twist.v = R_w_ * in.object_lin_vel;
    data_.object_twist.w = R_w_ * in.object_ang_vel;
    // wrist forces into the world with the estimated orientation and the measured joints
    std::array<Eigen::Vector3d, 2> F_world;
    for (int h = 0; h < 2; ++h)
      F_world[h] = frame_placement(model_, estimator_.robot(), frame_hand_ft_[h]).linear() * in.hand_ft[h].force;
    if (!initialised_) {
      force_bias_ = F_world;  // the hands' own weight as the sensors see it standing
      grasp_->reset(data_.object);
      initialised_ = true;
    } else if (data_.manipulation == Manipulation::Idle && data_.grasp.tau_x < kFreeHandsTau &&
               walk_command_->mode() != WalkCommandMode::Guided) {
      // hands free at the standing pose: the bias follows the sensors' drift and the posture (not while a
      // person leads the robot by them: the pull would become the bias within kForceBiasTime)
      const double a = dt / (kForceBiasTime + dt);
      for (int h = 0; h < 2; ++h) force_bias_[h] += a * (F_world[h] - force_bias_[h]);
    }
    // the hands for the slip check: relative to the base, placed on the sensors' base pose (the frame the
    // object's pose is measured in): the leg odometry's drift (10 cm in 14 s led around a corner, MuJoCo)
    // is no slip
    const Eigen::Matrix3d R_est = quat_to_matrix(quat_normalize(est.q.segment<4>(3)));
    const Eigen::Matrix3d R_fix = quat_to_matrix(quat_normalize(fix_base_quat_));
    const Eigen::Matrix3d R_slip = R_w_ * R_fix * R_est.transpose();
    const Eigen::Vector3d p_slip = R_w_ * (fix_base_pos_ - R_fix * R_est.transpose() * est.q.head<3>()) + p_w_;
    for (int h = 0; h < 2; ++h) {
      data_.hand_force[h] = -(R_w_ * (F_world[h] - force_bias_[h]));
      const Eigen::Isometry3d T = frame_placement(model_, estimator_.robot(), frame_hand_[h]);
      data_.measured_hand[h].x = R_w_ * T.translation() + p_w_;
      data_.measured_hand[h].q = quat_from_matrix(R_w_ * T.linear());
      slip_hand_[h].x = R_slip * T.translation() + p_slip;
      slip_hand_[h].q = quat_from_matrix(R_slip * T.linear());
    }
    data_.forward = heading(q_cmd_, description_.base_forward);
    data_.settled_for = (R_w_ * est.com_velocity).head<2>().norm() < kSettledSpeed ? data_.settled_for + dt : 0.0;
    update_arm_admittance();
    if (walk_command_->mode() != WalkCommandMode::Manual) apply_walk_command();
    lap(kEstimate);

    // 3. reachability, amortised: every check_period a few IK iterations from the last check's
    // posture; that posture's hand errors, balance and self-collision on the next tick
    if (data_.locomotion == Locomotion::Walk) {
      // walking, the check's stance is not the robot's: none (a held object stays held, the hands free
      // stay unreachable; on stopping the check restarts from the new stance)
    } else if (check_pending_) {
      check_pending_ = false;
      const FeasibilityResult& r = checker_->evaluate(*feas_data_);
      data_.feasibility = r;
      const double k = data_.reachable ? 2.0 : 1.0;
      const bool hands = std::max(r.hand_position_error[0], r.hand_position_error[1]) <= k * s_.reach_tolerance &&
                         std::max(r.hand_orientation_error[0], r.hand_orientation_error[1]) <=
                             k * s_.reach_orientation_tolerance;
      // hands on the object (squeezing, lifting, holding), the tick's own gate keeps every command
      // collision-free: the check's posture in collision is the checker's, not the grasp's (a box
      // pulled against the chest was let go of; a squeezed one released for one check's collision)
      const Manipulation m = data_.manipulation;
      const bool hands_on = m == Manipulation::Grasp || carrying(m);
      data_.reachable = carry_reach_.update(hands && r.balanced && (r.collision_free || hands_on), carrying(m),
                                            data_.reachable, t);
    } else if (t - last_check_ >= s_.check_period - 1e-9 || t < last_check_) {
      last_check_ = t;
      const std::array<Pose, 2> gp = grasp_->grasp_poses(data_.object, data_.forward, dt);
      // the command's hands on the object (Grasp, Lift, Hold, at its grasp poses), the check starts from
      // the command: its own posture, one iteration per check, lagged a box a person moved and called it
      // out of reach (6 cm behind); hands that slid off the object do not say where it is
      const Manipulation m = data_.manipulation;
      bool from_command = m == Manipulation::Grasp || carrying(m);
      for (int h = 0; h < 2; ++h)
        from_command = from_command && (data_.commanded_hand[h].x - gp[h].x).norm() <= 2.0 * s_.reach_tolerance;
      checker_->solve(*feas_data_, from_command ? q_cmd_ : feas_data_->q, gp[kLeft].x, gp[kLeft].q, gp[kRight].x,
                      gp[kRight].q);
      check_pending_ = true;
    }
    lap(kFeasibility);

    // 4. supervise
    supervisor_.step(*this, t, [this](int region, int from, int to) { on_transition(region, from, to); });
    data_.locomotion = static_cast<Locomotion>(supervisor_.state(kLocomotion));
    lap(kSupervise);

    // 5. behaviours -> task set
    if (data_.locomotion == Locomotion::Walk) {
      WalkMeasurement wm;
      wm.com = data_.measured_com;
      wm.com_velocity = R_w_ * est.com_velocity;
      for (int f = 0; f < 2; ++f) {
        const Eigen::Isometry3d sole = frame_placement(model_, estimator_.robot(), frame_sole_[f]);
        wm.sole[f] = R_w_ * sole.translation() + p_w_;
        wm.sole_rotation[f] = R_w_ * sole.linear();
      }
      data_.walk = walk_->update(t, wm);
      const double yaw0 = walked_yaw_;
      const Eigen::Vector3d mid0 = walked_mid_;
      walk_task_targets(data_.walk);
      // the grasp (hands at rest or holding) moves with the walked frame: the feet's midpoint and the yaw
      const Eigen::Matrix3d R = quat_to_matrix(yaw_quat(walked_yaw_ - yaw0));
      Eigen::Vector3d shift = walked_mid_ - R * mid0;
      shift.z() = 0.0;
      grasp_->carry(R, shift);
    } else {
      data_.walk = walk_->output();
      stand_task_targets();
    }
    grasp_->set_walking(data_.locomotion == Locomotion::Walk);
    grasp_->set_led(walk_command_->mode() == WalkCommandMode::Guided);
    const GraspBehaviourOutput& g = grasp_->update(data_.manipulation, t, dt, data_.object, data_.object_twist,
                                                   data_.reachable, data_.hand_force, data_.forward,
                                                   &slip_hand_, &data_.commanded_hand);
    data_.grasp = g;
    ik_->set_target(*ik_data_, task_left_, g.hand_target[kLeft], g.desired_hand[kLeft].q);
    ik_->set_target(*ik_data_, task_right_, g.hand_target[kRight], g.desired_hand[kRight].q);
    locomotion_frame_hands();
    lap(kBehaviours);

    // 6. whole-body IK from the previous command
    const IkResult& res = ik_->solve(*ik_data_, q_cmd_, q_new_);
    // walking, a held command (a collision) leaves the feet behind targets that went on, and one Gauss-Newton
    // step does not close that to 1e-3: refusing every such step froze the swing foot in the air until the
    // robot fell (a 5 N.s push, MuJoCo). A step within kWalkRecovery of the hard targets is taken (collision
    // checked below), so the command catches up over a few ticks.
    const double hard_tolerance = data_.locomotion == Locomotion::Walk ? kWalkRecovery : 1e-3;
    bool ok = res.status != IkStatus::Failed && res.hard_residual < hard_tolerance && q_new_.allFinite();
    data_.ik_failed = !ok;
    lap(kIk);
    // 7. gate: self-collision of the result, on the kinematics the IK left at it (no second FK)
    RobotData* at_new = robot_.get();
    if (ik_data_->kinematics_valid && ik_data_->robot.q == q_new_) {
      at_new = &ik_data_->robot;
    } else {
      forward_kinematics(model_, *robot_, q_new_);
      center_of_mass(model_, *robot_);
    }
    data_.collision = data_.chains_held = false;
    if (ok && collision_ && s_.collision_check && coll_data_) {
      if (in_collision(*collision_, *coll_data_, model_, *at_new)) {
        data_.collision = true;
        ok = false;
        // walking, a held command leaves the legs behind the gait and the robot froze mid-step (a box creeping in
        // the grip brought the forearm onto the chest: walk-to-grasp seed 7 trial 82); standing, holding is safe
        if (data_.locomotion == Locomotion::Walk && s_.collision_hold_chains && hold_colliding_chains(*at_new)) {
          ok = data_.chains_held = true;
          at_new = robot_.get();
        }
      }
    }
    if (ok) q_cmd_ = q_new_;
    lap(kGate);
    // 8. command
    RobotData* at_cmd = at_new;
    if (!ok) {
      at_cmd = robot_.get();
      forward_kinematics(model_, *robot_, q_cmd_);
      center_of_mass(model_, *robot_);
    }
    for (int h = 0; h < 2; ++h) {
      const Eigen::Isometry3d T = frame_placement(model_, *at_cmd, frame_hand_[h]);
      data_.commanded_hand[h].x = T.translation();
      data_.commanded_hand[h].q = quat_from_matrix(T.linear());
    }
    data_.com = at_cmd->com;
    if (data_.manipulation == Manipulation::Approach) {
      const double err = approach_error();
      if (err < approach_best_ - kApproachProgress) {
        approach_best_ = err;
        data_.approach_stalled = 0.0;
      } else {
        data_.approach_stalled += dt;
      }
    }
    if (s_.servo_stiffness > 0.0) update_sag_feedforward(*at_cmd, est.contact);
    {
      // forward pitch of the base's z axis (a sideways lean to reach across is not a bow)
      const Eigen::Vector3d up = Eigen::Vector3d::UnitZ(), f = data_.forward;
      const Eigen::Vector3d z = quat_to_matrix(quat_normalize(q_cmd_.segment<4>(3))).col(2);
      const Eigen::Vector3d z0 = quat_to_matrix(quat_normalize(q_standing_.segment<4>(3))).col(2);
      data_.commanded_bow = std::atan2(z.dot(f), z.dot(up)) - std::atan2(z0.dot(f), z0.dot(up));
    }
    // the command's CoM against the feet the control IK holds hard (its contacts)
    const unsigned commanded = checker_->contact_mask(*ik_data_);
    data_.com_margin = commanded ? checker_->support_margin(*feas_data_, *at_cmd, data_.com.head<2>(), commanded) : -1.0;
    // the measured CoM against the commanded feet of the contacts the estimator sees
    const unsigned contacts = (est.contact[0] ? 1u : 0u) | (est.contact[1] ? 2u : 0u);
    data_.measured_com_margin =
        contacts ? checker_->support_margin(*feas_data_, *at_cmd, data_.measured_com.head<2>(), contacts) : -1.0;
    if (!ok) grasp_->resync(data_.commanded_hand);  // the DS goes on from the kept command, not open loop
    if (q_cmd_.tail(nj).allFinite()) {
      out_.position = q_cmd_.tail(nj) + sag_feedforward_;
      if (s_.servo_damping > 0.0 && s_.servo_stiffness > 0.0)  // lead: the servo's lag behind a moving target
        out_.position += (s_.servo_damping / s_.servo_stiffness / dt) * (q_cmd_.tail(nj) - previous_command_);
      previous_command_ = q_cmd_.tail(nj);
      out_.position = out_.position.cwiseMax(model_.lower_limits).cwiseMin(model_.upper_limits);
    }
    out_.status = data_.ik_failed ? CommandStatus::kIkFailed
                  : data_.chains_held ? CommandStatus::kChainsHeld
                  : data_.collision ? CommandStatus::kCollision
                                    : CommandStatus::kTracking;
    lap(kCommand);
  } catch (const std::exception& e) {
    // keep the last safe command; the DS goes on from it (commanded_hand: its hands, from the last full tick)
    data_.ik_failed = true;
    data_.error = e.what();
    out_.status = CommandStatus::kError;
    if (initialised_) grasp_->resync(data_.commanded_hand);
  }
  out_.time = t;
  data_.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return out_;
}

// ---- settings: one field table for the range check, the YAML loader and the writer --------

namespace {

using S = GraspControllerSettings;

// One setting: its YAML key (= Python attribute), where it lives in the struct, its allowed range.
struct SettingField {
  enum class Kind { Number, Integer, Bool, Vec3 } kind;
  const char* key;
  double* (*number)(S&) = nullptr;
  int* (*integer)(S&) = nullptr;
  bool* (*flag)(S&) = nullptr;
  Eigen::Vector3d* (*vec)(S&) = nullptr;
  double lo = 0.0, hi = 0.0;  // allowed [lo, hi] (numbers, integers, each vector entry)
  bool lo_open = false;       // lo itself excluded
  const char* unit = "";
};

SettingField num(const char* key, double* (*f)(S&), double lo, double hi, bool lo_open, const char* unit) {
  SettingField x{SettingField::Kind::Number, key};
  x.number = f;
  x.lo = lo;
  x.hi = hi;
  x.lo_open = lo_open;
  x.unit = unit;
  return x;
}
SettingField integer(const char* key, int* (*f)(S&), int lo, int hi) {
  SettingField x{SettingField::Kind::Integer, key};
  x.integer = f;
  x.lo = lo;
  x.hi = hi;
  return x;
}
SettingField flag(const char* key, bool* (*f)(S&)) {
  SettingField x{SettingField::Kind::Bool, key};
  x.flag = f;
  return x;
}
SettingField vec3(const char* key, Eigen::Vector3d* (*f)(S&), double lo, double hi, bool lo_open, const char* unit) {
  SettingField x = num(key, nullptr, lo, hi, lo_open, unit);
  x.kind = SettingField::Kind::Vec3;
  x.vec = f;
  return x;
}

// The ranges: what a controller can run with (rates and durations positive, tolerances and
// distances non-negative or positive), upper ends far above any sensible value.
const std::vector<SettingField>& setting_fields() {
  constexpr bool open = true, closed = false;
  static const std::vector<SettingField> f = {
      num("dt", [](S& s) { return &s.dt; }, 0.0, 1.0, open, "[s]"),
      integer("ik_iterations", [](S& s) { return &s.ik_iterations; }, 1, 1000),
      integer("feasibility_iterations", [](S& s) { return &s.feasibility_iterations; }, 1, 1000),
      num("check_period", [](S& s) { return &s.check_period; }, 0.0, 60.0, closed, "[s]"),
      num("reach_tolerance", [](S& s) { return &s.reach_tolerance; }, 0.0, 1.0, open, "[m]"),
      num("reach_orientation_tolerance", [](S& s) { return &s.reach_orientation_tolerance; }, 0.0, 3.14159265358979, open, "[rad]"),
      num("approach_tolerance", [](S& s) { return &s.approach_tolerance; }, 0.0, 1.0, open, "[m]"),
      num("grasp_time", [](S& s) { return &s.grasp_time; }, 0.0, 3600.0, open, "[s]"),
      num("lift_height", [](S& s) { return &s.lift_height; }, 0.0, 2.0, closed, "[m]"),
      num("lift_duration", [](S& s) { return &s.lift_duration; }, 0.0, 3600.0, open, "[s]"),
      num("release_time", [](S& s) { return &s.release_time; }, 0.0, 3600.0, open, "[s]"),
      flag("auto_grasp", [](S& s) { return &s.auto_grasp; }),
      flag("auto_lift", [](S& s) { return &s.auto_lift; }),
      flag("collision_check", [](S& s) { return &s.collision_check; }),
      flag("collision_hold_chains", [](S& s) { return &s.collision_hold_chains; }),
      num("ik_collision_distance", [](S& s) { return &s.ik_collision_distance; }, 0.0, 1.0, closed, "[m]"),
      num("ik_collision_margin", [](S& s) { return &s.ik_collision_margin; }, 0.0, 1.0, closed, "[m]"),
      vec3("box_size", [](S& s) { return &s.box.size; }, 0.0, 10.0, open, "[m]"),
      num("approach_offset", [](S& s) { return &s.box.approach_offset; }, 0.0, 1.0, closed, "[m]"),
      num("hand_drop", [](S& s) { return &s.box.hand_drop; }, -0.5, 0.5, closed, "[m]"),
      num("support_clearance", [](S& s) { return &s.box.support_clearance; }, 0.0, 0.5, closed, "[m]"),
      num("closing_rate", [](S& s) { return &s.box.closing_rate; }, 0.0, 1000.0, open, "[1/s]"),
      num("sync_rate", [](S& s) { return &s.grasp_ds.sync_rate; }, 0.0, 1000.0, open, "[1/s]"),
      num("F_max", [](S& s) { return &s.force.F_max; }, 0.0, 1000.0, closed, "[N]"),
      num("k_F", [](S& s) { return &s.force.k_F; }, 0.0, 1.0, closed, "[m/(N s)]"),
      num("k_G", [](S& s) { return &s.force.k_G; }, 0.0, 1000.0, open, "[1/s]"),
      num("max_offset", [](S& s) { return &s.force.max_offset; }, 0.0, 1.0, closed, "[m]"),
      num("hold_admittance", [](S& s) { return &s.hold.admittance; }, 0.0, 10.0, closed, "[m/(N s)]"),
      num("hold_deadband", [](S& s) { return &s.hold.deadband; }, 0.0, 1000.0, closed, "[N]"),
      num("max_pull", [](S& s) { return &s.hold.max_pull; }, 0.0, 10000.0, open, "[N]"),
      num("pull_time", [](S& s) { return &s.hold.pull_time; }, 0.0, 100.0, closed, "[s]"),
      num("follow_lag", [](S& s) { return &s.hold.follow_lag; }, 0.0, 1.0, open, "[m]"),
      num("max_speed", [](S& s) { return &s.hold.max_speed; }, 0.0, 100.0, open, "[m/s]"),
      num("max_bow", [](S& s) { return &s.hold.max_bow; }, 0.0, 3.14159265358979, open, "[rad]"),
      num("slip_distance", [](S& s) { return &s.hold.slip_distance; }, 0.0, 1.0, open, "[m]"),
      num("slip_gain", [](S& s) { return &s.hold.slip_gain; }, 1.0, 10.0, closed, "[-]"),
      num("max_squeeze", [](S& s) { return &s.hold.max_squeeze; }, 0.0, 1000.0, closed, "[N]"),
      num("slip_angle", [](S& s) { return &s.hold.slip_angle; }, 0.0, 3.14159265358979, open, "[rad]"),
      num("lost_distance", [](S& s) { return &s.hold.lost_distance; }, 0.0, 10.0, open, "[m]"),
      num("lost_angle", [](S& s) { return &s.hold.lost_angle; }, 0.0, 3.14159265358979, open, "[rad]"),
      num("place_speed", [](S& s) { return &s.hold.place_speed; }, 0.0, 10.0, open, "[m/s]"),
      num("place_depth", [](S& s) { return &s.hold.place_depth; }, 0.0, 2.0, closed, "[m]"),
      num("place_share", [](S& s) { return &s.hold.place_share; }, 0.0, 1.0, open, "[-]"),
      num("place_reach", [](S& s) { return &s.hold.place_reach; }, 0.0, 0.5, closed, "[m]"),
      num("place_level_rate", [](S& s) { return &s.hold.place_level_rate; }, 0.0, 10.0, closed, "[rad/s]"),
      num("servo_stiffness", [](S& s) { return &s.servo_stiffness; }, 0.0, 1e6, closed, "[N.m/rad]"),
      num("servo_damping", [](S& s) { return &s.servo_damping; }, 0.0, 1e6, closed, "[N.m.s/rad]"),
      num("step_time", [](S& s) { return &s.walk.step_time; }, 0.05, 5.0, closed, "[s]"),
      num("swing_height", [](S& s) { return &s.walk.swing_height; }, 0.0, 0.2, closed, "[m]"),
      num("sideways_lift", [](S& s) { return &s.walk.sideways_lift; }, 0.0, 1.0, closed, "[m/m]"),
      num("com_lead", [](S& s) { return &s.walk.com_lead; }, -1.0, 1.0, closed, "[s]"),
      num("trunk_tilt_gain", [](S& s) { return &s.walk.trunk_tilt_gain; }, 0.0, 5.0, closed, "[-]"),
      num("swing_level_gain", [](S& s) { return &s.walk.swing_level_gain; }, 0.0, 5.0, closed, "[-]"),
      vec3("walk_speed_limits", [](S& s) { return &s.walk.speed_limits; }, 0.0, 2.0, closed, "[m/s, m/s, rad/s]"),
      vec3("walk_velocity_rate", [](S& s) { return &s.walk.velocity_rate; }, 0.0, 1000.0, open, "[1/s]"),
      flag("footstep_feedback", [](S& s) { return &s.walk.footstep_feedback; }),
      num("max_footstep_adjustment", [](S& s) { return &s.walk.max_footstep_adjustment; }, 0.0, 1.0, closed, "[m]"),
      integer("feedback_after_steps", [](S& s) { return &s.walk.feedback_after_steps; }, 0, 1000),
      integer("walk_start_steps", [](S& s) { return &s.walk.start_steps; }, 0, 100),
      integer("walk_stop_steps", [](S& s) { return &s.walk.stop_steps; }, 1, 100),
      num("step_width", [](S& s) { return &s.walk.step_width; }, 0.0, 1.0, closed, "[m]"),
      num("swing_weight", [](S& s) { return &s.walk.swing_weight; }, 0.0, 1e6, open, "[-]"),
      num("error_bias_rate", [](S& s) { return &s.walk.error_bias_rate; }, 0.0, 1.0, closed, "[-]"),
      num("feedback_deadband", [](S& s) { return &s.walk.feedback_deadband; }, 0.0, 1.0, closed, "[m]"),
      num("walk_compliance", [](S& s) { return &s.walk.compliance; }, 0.0, 1.0, closed, "[-]"),
      num("walk_compliance_deadband", [](S& s) { return &s.walk.compliance_deadband; }, 0.0, 1.0, closed, "[m/s]"),
      num("walk_landing_correction_rate", [](S& s) { return &s.walk.landing_correction_rate; }, 0.0, 1.0, closed, "[-]"),
  };
  return f;
}

std::string format_double(double v) {
  char buf[40];
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15) {  // whole numbers without an exponent
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  for (int p = 1; p <= 17; ++p) {  // shortest decimal that reads back to the same double
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

void check_value(const SettingField& f, double v, const std::string& name) {
  const bool below = f.lo_open ? !(v > f.lo) : !(v >= f.lo);
  if (!std::isfinite(v) || below || v > f.hi) {
    std::string range = (f.lo_open ? "(" : "[") + format_double(f.lo) + ", " + format_double(f.hi) + "]";
    throw std::invalid_argument("GraspControllerSettings." + name + " must be in " + range + " " + f.unit + ", got " +
                                format_double(v));
  }
}

[[noreturn]] void yaml_error(const std::string& key, const std::string& what) {
  throw std::invalid_argument("GraspControllerSettings YAML: key '" + key + "': " + what);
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

Eigen::Vector3d yaml_vec3(const YAML::Node& n, const std::string& key) {
  if (!n.IsSequence() || n.size() != 3) yaml_error(key, "expected a list of 3 numbers, got " + yaml_repr(n));
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) v(static_cast<Eigen::Index>(i)) = yaml_number(n[i], key + "[" + std::to_string(i) + "]");
  return v;
}

// shortest decimal that reads back to the same double, kept a float in YAML
struct Num {
  double v;
};
YAML::Emitter& operator<<(YAML::Emitter& e, Num n) {
  std::string str = format_double(n.v);
  if (str.find_first_of(".eEni") == std::string::npos) str += ".0";
  return e << str;
}

}  // namespace

void validate_grasp_settings(const GraspControllerSettings& settings) {
  S s = settings;  // the table's accessors are the loader's (mutable); read a copy
  for (const SettingField& f : setting_fields()) {
    switch (f.kind) {
      case SettingField::Kind::Number: check_value(f, *f.number(s), f.key); break;
      case SettingField::Kind::Integer: check_value(f, *f.integer(s), f.key); break;
      case SettingField::Kind::Vec3:
        for (int i = 0; i < 3; ++i) check_value(f, (*f.vec(s))(i), std::string(f.key) + "[" + std::to_string(i) + "]");
        break;
      case SettingField::Kind::Bool: break;
    }
  }
  if (s.ik_collision_distance > 0.0 && !(s.ik_collision_margin < s.ik_collision_distance))
    throw std::invalid_argument("ik_collision_margin must be below ik_collision_distance = " +
                                std::to_string(s.ik_collision_distance) + " [m], got " + std::to_string(s.ik_collision_margin));
}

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
  reject_duplicate_keys(root, "GraspControllerSettings YAML");
  const auto& fields = setting_fields();
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) throw std::invalid_argument("GraspControllerSettings YAML: keys must be strings");
    const std::string key = kv.first.Scalar();
    const auto it = std::find_if(fields.begin(), fields.end(), [&](const SettingField& f) { return key == f.key; });
    if (it == fields.end()) {
      std::string known;
      for (const auto& f : fields) known += (known.empty() ? "" : ", ") + std::string(f.key);
      throw std::invalid_argument("GraspControllerSettings YAML: unknown key '" + key + "' (known: " + known + ")");
    }
    const YAML::Node& n = kv.second;
    if (!n || n.IsNull()) yaml_error(key, "has no value");
    switch (it->kind) {
      case SettingField::Kind::Number: *it->number(s) = yaml_number(n, key); break;
      case SettingField::Kind::Integer: *it->integer(s) = yaml_int(n, key); break;
      case SettingField::Kind::Bool: *it->flag(s) = yaml_bool(n, key); break;
      case SettingField::Kind::Vec3: *it->vec(s) = yaml_vec3(n, key); break;
    }
  }
  try {
    validate_grasp_settings(s);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("GraspControllerSettings YAML: ") + e.what());
  }
  return s;
}

GraspControllerSettings grasp_settings_from_yaml_file(const std::string& path, const GraspControllerSettings& base) {
  const std::string text = read_yaml_file(path, "GraspControllerSettings YAML");
  try {
    return grasp_settings_from_yaml(text, base);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("'" + path + "': " + e.what());
  }
}

std::string grasp_settings_to_yaml(const GraspControllerSettings& settings) {
  S s = settings;
  YAML::Emitter e;
  e << YAML::BeginMap;
  for (const SettingField& f : setting_fields()) {
    e << YAML::Key << f.key << YAML::Value;
    switch (f.kind) {
      case SettingField::Kind::Number: e << Num{*f.number(s)}; break;
      case SettingField::Kind::Integer: e << *f.integer(s); break;
      case SettingField::Kind::Bool: e << YAML::TrueFalseBool << *f.flag(s); break;
      case SettingField::Kind::Vec3: {
        const Eigen::Vector3d& v = *f.vec(s);
        e << YAML::Flow << YAML::BeginSeq << Num{v(0)} << Num{v(1)} << Num{v(2)} << YAML::EndSeq;
        break;
      }
    }
  }
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace dshumanoid
