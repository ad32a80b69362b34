#pragma once
// The controller: one call per tick, robot sensors -> joint position targets, as a staged
// pipeline (docs/architecture.md), each stage timed:
//   1 validate    the typed sensors (sizes, finiteness, unit quaternions); std::invalid_argument,
//                 nothing changes;
//   2 estimate    StateEstimator (stance-leg kinematics + IMU): base, CoM, contacts; the sensor
//                 world mapped into the controller world (fixed at the first tick, see reset());
//                 the object and the hand forces mapped with it;
//   3 feasibility the reachability IK toward the object's grasp poses, amortised: every
//                 check_period a few Gauss-Newton iterations warm-started from the last check's
//                 posture, and on the next tick that posture's hand errors, balance and
//                 self-collision;
//   4 supervise   two orthogonal regions (Locomotion {Stand, Walk} x Manipulation {Idle, Approach,
//                 Grasp, Lift, Hold, Release}); transitions are rows (from, guard, to) of
//                 transition tables, guards functions of ControllerData;
//   5 behaviours  Stand (feet hard at their targets, CoM x/y over the support polygon) or Walk
//                 (behaviours/walk.hpp: stance foot hard, swing foot soft, CoM on the 3LP gait,
//                 footstep feedback), and the grasp behaviour (virtual object, grasp points,
//                 grasp-DS, force tracking) write the IK's runtime task set;
//   6 IK          settings.ik_iterations Gauss-Newton steps from the previous command, the pairs
//                 nearer than ik_collision_distance kept apart as QP rows;
//   7 gate        self-collision of the result; on a collision, an IK failure or a broken hard
//                 task the previous command is kept and the grasp-DS re-synced with its hands;
//   8 command     joint targets; the command's hands, CoM and support margins for the record.
// Never returns NaN: on any internal failure the last safe command is returned, and
// JointCommand::status says why.

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/control/behaviours/grasp.hpp"
#include "dshumanoid/control/behaviours/walk.hpp"
#include "dshumanoid/control/walk_command.hpp"
#include "dshumanoid/control/estimator.hpp"
#include "dshumanoid/control/robot_description.hpp"
#include "dshumanoid/control/supervisor.hpp"
#include "dshumanoid/model/statics.hpp"
#include "dshumanoid/ds/grasp_ds.hpp"
#include "dshumanoid/ds/virtual_object_ds.hpp"
#include "dshumanoid/ik/feasibility.hpp"
#include "dshumanoid/ik/force_tracking.hpp"
#include "dshumanoid/ik/whole_body_ik.hpp"
#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

struct GraspControllerSettings {
  double dt = 0.005;                 // control period [s]
  VirtualObjectParameters virtual_object;  // A_V = -2.5 I, orientation -7.5 I
  GraspDsParameters grasp_ds;              // A = -0.5 I, orientation -1.5 I, sync rate 4 /s
  ForceTrackingParameters force;           // k_F 0.005 m/(N s), F_max 15 N, k_G 2 /s
  BoxGraspParameters box;                  // box size [m], approach offset [m], closing rate
  HoldParameters hold;                     // Lift and Hold: admittance to a pull, slip detection
  WalkParameters walk;                     // step time, lift, speed limits, footstep feedback, start/stop
  // The joints' position-servo stiffness [N.m/rad] (0: off). A PD servo sags by torque / stiffness
  // under the robot's weight and the loads; the command adds the static torques of the commanded
  // posture (gravity, the hands' vertical load while lifting and holding, the feet's share of the
  // ground reaction) divided by it, so the joints settle where the IK put them.
  double servo_stiffness = 0.0;
  // The servos' damping [N.m.s/rad] on the joint velocity itself (a position actuator's kv, not on the
  // velocity error): following a moving target it lags by damping / stiffness. The command leads by that
  // much of its own velocity (needs servo_stiffness; 0: off).
  double servo_damping = 0.0;
  // Gauss-Newton iterations of the control IK per tick: one step from the last command tracks
  // the DS at 200 Hz (the next tick corrects what the linearisation missed, docs/benchmarks.md)
  int ik_iterations = 1;
  // Reachability check, amortised: every check_period (0: as often as possible, every 2nd tick)
  // the feasibility IK runs feasibility_iterations Gauss-Newton steps from the posture the last
  // check reached; the next tick evaluates that posture (reach, balance, self-collision).
  // (1 iteration every 4th tick: 50 iterations/s, the variants measured in docs/benchmarks.md)
  int feasibility_iterations = 1;
  double check_period = 0.02;        // [s]
  double reach_tolerance = 0.02;     // hand position error of the feasibility IK still "reachable" [m]
  double reach_orientation_tolerance = 0.3;  // [rad]
  double approach_tolerance = 0.03;  // hands this close to the (offset) grasp points: start closing [m]
  double grasp_time = 2.0;           // squeeze this long before lifting [s]
  double lift_height = 0.10;         // [m]
  double lift_duration = 2.0;        // [s]
  double release_time = 1.0;         // hands open this long before returning to stand [s]
  bool auto_grasp = true;            // grasp whenever reachable (else wait for request_grasp())
  bool auto_lift = true;             // lift after grasp_time (else wait for request_lift())
  bool collision_check = true;       // self-collision check of every command (needs a model)
  bool collision_hold_chains = true;  // walking, a result in collision: only the joints between the colliding bodies held
  // Self-collision in the control IK itself (needs a collision model): each step keeps the pairs
  // nearer than ik_collision_distance at least ik_collision_margin apart (IkSettings), so a task
  // that pulls a body into another stops at the margin instead of the whole command being held.
  double ik_collision_distance = 0.02;  // [m] (0: off)
  double ik_collision_margin = 0.005;  // [m], below ik_collision_distance
};

/// GraspControllerSettings from YAML: one flat mapping whose keys are the Python attribute names
/// of GraspControllerSettings; keys left out keep their defaults (the values above, or
/// `grasp_settings_to_yaml(GraspControllerSettings{})`):
///   dt: 0.005                       # control period [s]
///   ik_iterations: 1                # control IK Gauss-Newton iterations per tick
///   feasibility_iterations: 1       # reachability IK iterations per check (warm-started)
///   check_period: 0.02              # reachability check period [s] (0: every 2nd tick)
///   reach_tolerance: 0.02           # [m] (x2 while reachable)
///   reach_orientation_tolerance: 0.3  # [rad]
///   approach_tolerance: 0.03        # [m]
///   grasp_time: 2.0                 # [s]
///   lift_height: 0.10               # [m]
///   lift_duration: 2.0              # [s]
///   release_time: 1.0               # [s]
///   auto_grasp: true
///   auto_lift: true
///   collision_check: true
///   collision_hold_chains: true     # walking, a result in collision: hold only the colliding chains (false: all)
///   ik_collision_distance: 0.02     # control IK: pairs nearer than this kept apart as QP rows [m] (0: off)
///   ik_collision_margin: 0.005      # ... at least this far [m]
///   box_size: [0.1, 0.1, 0.1]       # box edge lengths [m]
///   approach_offset: 0.05           # [m]
///   closing_rate: 5.0               # [1/s]
///   sync_rate: 4.0                  # tau_x natural frequency [1/s]
///   F_max: 15.0                     # desired squeeze [N]
///   k_F: 0.005                      # force-tracking gain [m/(N s)]
///   k_G: 2.0                        # [1/s]
///   max_offset: 0.2                 # [m]
///   hold_admittance: 0.02           # Hold: hold-pose rate per newton of pull [m/(N s)]
///   hold_deadband: 3.0              # pull below this is no pull [N]
///   max_pull: 25.0                  # a pull beyond this (for pull_time) takes the object: release [N]
///   pull_time: 0.1                  # ... for this long [s]
///   follow_lag: 0.04                # Hold: hands this far behind the targets: the hold pose yields no further that way [m]
///   max_speed: 0.25                 # the hold pose's speed limit [m/s]
///   max_bow: 0.2                    # Hold: led until the command bows the pelvis forward this much: release [rad]
///   slip_distance: 0.01             # slip that raises the squeeze [m]
///   slip_gain: 1.25                 # F_d multiplier per slip_distance
///   max_squeeze: 40.0               # F_d limit on slip [N]
///   slip_angle: 0.05                # rotation in the grip that raises the squeeze [rad]
///   lost_distance: 0.05             # slip that loses the object [m]
///   lost_angle: 0.35                # rotation in the grip that loses the object [rad]
///   place_speed: 0.05               # Place: the hold pose goes down this fast [m/s]
///   place_depth: 0.25               # ... at most this far [m]
///   place_share: 0.5                # ... until a support carries this share of the held load [-]
///   place_reach: 0.08               # request_place(at): the object moved level toward it at most this far [m]
///   place_level_rate: 0.5           # Place turns the object's tilt back first at this rate (0: not) [rad/s]
///   servo_stiffness: 0.0            # joint servo stiffness [N.m/rad]: sag feed-forward (0: off)
///   servo_damping: 0.0              # joint servo damping on the velocity [N.m.s/rad]: velocity lead (0: off)
///   step_time: 0.4                  # Walk: step period [s]
///   swing_height: 0.03              # Walk: foot lift [m]
///   sideways_lift: 0.4              # Walk: the feet lift at least this share of a step's sideways travel 2 |vy| T [m/m]
///   com_lead: 0.05                  # Walk: the CoM target leads the 3LP's by this times the forward velocity [s]
///   trunk_tilt_gain: 1.0            # Walk: pelvis and torso targets turn against the measured base tilt by this share [-]
///   swing_level_gain: 1.0           # Walk: the swing foot's target turns against the measured base tilt by this share [-]
///   walk_speed_limits: [0.3, 0.3, 1.0]  # Walk: |vx|, |vy| [m/s], |yaw rate| [rad/s] the request saturates at
///   walk_velocity_rate: [0.5, 1.0, 2.0]  # Walk: first-order approach of the request [1/s]
///   footstep_feedback: true         # Walk: time-projection footstep feedback
///   max_footstep_adjustment: 0.1    # Walk: K e clipped per axis [m]
///   feedback_after_steps: 2         # Walk: steps before the feedback is on
///   walk_start_steps: 2             # Walk: steps over which sway and lift ramp up
///   walk_stop_steps: 2              # Walk: and down
///   step_width: 0.0                 # Walk: feet's lateral distance [m] (0: as they stand)
///   swing_weight: 10.0              # Walk: weight of the soft swing-foot task
///   error_bias_rate: 0.05           # Walk: running-mean weight of the CoM error's recurring part (0: off)
///   feedback_deadband: 0.03         # Walk: the landing moves by the feedback beyond this per axis [m]
///   walk_compliance: 0.5            # Walk, the damper: share of a step's CoM velocity error walked along (0: off)
///   walk_compliance_deadband: 0.03  # Walk: the damper's deadband [m/s]
///   walk_landing_correction_rate: 0.3  # Walk: gain of the learnt landing correction per landing (0: off)
/// An empty document gives the defaults. std::invalid_argument (Python: ValueError) naming the key
/// on an unknown key, a wrong type (number / integer / bool / string / list of 3 numbers) or a
/// non-finite number, a repeated key, a value out of its range (validate_grasp_settings), and on
/// a document that is not a mapping or does not parse; the file variant also when the path is
/// missing, a directory or unreadable (the message then starts with the path).
GraspControllerSettings grasp_settings_from_yaml(const std::string& yaml_text,
                                                 const GraspControllerSettings& base = {});
GraspControllerSettings grasp_settings_from_yaml_file(const std::string& path,
                                                      const GraspControllerSettings& base = {});
/// std::invalid_argument naming the field, its range [unit] and the value when a setting is out of
/// range (rates and durations > 0, distances and gains >= 0, ...); the one check the YAML loader,
/// the GraspController and the Python attributes' users share.
void validate_grasp_settings(const GraspControllerSettings& settings);
/// All the keys above with the values of `s` (loadable again by grasp_settings_from_yaml).
std::string grasp_settings_to_yaml(const GraspControllerSettings& s);

/// A six-axis F/T reading in its sensor frame: the distal side's wrench on the proximal side.
struct ForceTorque {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // [N]
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  // [N.m], about the sensor origin
};

/// Sensor readings of one tick, in the sensor world (e.g. MuJoCo's). The F/T sensors are the
/// robot description's (feet: ankle sensors, hands: wrist sensors), each in its ft_frame.
struct RobotSensors {
  double time = 0.0;                 // [s]
  Eigen::VectorXd q;                 // joint positions (njoints, model order) [rad]
  Eigen::VectorXd dq;                // joint velocities (njoints) [rad/s]
  Quat imu_quat = Quat(1, 0, 0, 0);  // world_R_imu (IMU frame: RobotDescription::imu_frame)
  Eigen::Vector3d imu_gyro = Eigen::Vector3d::Zero();  // IMU axes [rad/s]
  std::array<ForceTorque, 2> foot_ft, hand_ft;  // left, right
  // base pose: read at the first tick only, as the localisation fix of the state estimator
  Eigen::Vector3d base_pos = Eigen::Vector3d::Zero();
  Quat base_quat = Quat(1, 0, 0, 0);
  // the object, as a vision or motion-capture system reports it
  Eigen::Vector3d object_pos = Eigen::Vector3d::Zero();
  Quat object_quat = Quat(1, 0, 0, 0);
  Eigen::Vector3d object_lin_vel = Eigen::Vector3d::Zero();  // sensor world [m/s]
  Eigen::Vector3d object_ang_vel = Eigen::Vector3d::Zero();  // sensor world [rad/s] (eq. 13's omega_o)
};

/// Why a tick's command is what it is.
enum class CommandStatus : int {
  kTracking = 0,  // the IK's new posture, collision-free: the tasks are tracked
  kIkFailed,      // the IK failed or broke a hard task: the last safe command is kept
  kCollision,     // the IK's posture was in self-collision: the last safe command is kept
  kError,         // an internal failure (ControllerData::error): the last safe command is kept
  kChainsHeld,    // walking, the IK's posture was in self-collision: the joints between the colliding bodies
                  // kept their last command, the rest (the legs) is the IK's (collision_hold_chains)
};
const char* to_string(CommandStatus status);

/// Why the hands last let go (Release entered; kNone until the first release, and again from each Approach).
enum class ReleaseReason : int {
  kNone = 0,
  kSetDown,        // Place: a support carries the object
  kRequested,      // request_release()
  kUnreachable,    // the reach check failed (carrying: for longer than CarryReachLatch allows)
  kObjectLost,     // it slipped out of the grip (GraspBehaviourOutput::object_lost)
  kObjectTaken,    // pulled or pushed beyond max_pull for pull_time (object_taken)
  kLedTooFar,      // led so far the pelvis bowed beyond max_bow
  kHoldLag,        // the commanded hands fell behind their targets by more than 2 x approach_tolerance
};
const char* to_string(ReleaseReason reason);

/// One tick's output: joint position targets for the robot's position controllers.
struct JointCommand {
  double time = 0.0;                               // of the sensors it answers [s]
  Eigen::VectorXd position;  // joint targets (njoints, model order) [rad], never NaN: the IK's plus the sag feed-forward
  CommandStatus status = CommandStatus::kTracking;
  // the last safe command was kept (chains_held: part of it)
  bool held() const { return status != CommandStatus::kTracking && status != CommandStatus::kChainsHeld; }
};

/// Stages of a tick, in order (ControllerData::stage_seconds).
enum Stage : int { kValidate = 0, kEstimate, kFeasibility, kSupervise, kBehaviours, kIk, kGate, kCommand, kStageCount };
const char* to_string(Stage stage);

/// Reachability while carrying: a failed check lets go of a held object only once the failures have
/// lasted miss_time (the first checks after a stop read the new stance unbalanced for one check, and a
/// held box was let go: walk-to-grasp campaign seed 7, trial 71); with the hands free, at once.
struct CarryReachLatch {
  double miss_time = 0.2;    // [s]
  double miss_since = -1.0;  // the first failed check of the present run of them [s] (-1: none)
  /// This check's verdict at t [s] -> reachable.
  bool update(bool check_ok, bool carrying, bool was_reachable, double t) {
    if (check_ok || !carrying || !was_reachable) {
      miss_since = -1.0;
      return check_ok;
    }
    if (miss_since < 0.0) miss_since = t;
    return t - miss_since < miss_time - 1e-9;
  }
};

/// The controller's per-tick data (controller world unless said), field by field with the stage
/// that writes it, as MuJoCo's mjData.
struct ControllerData {
  // 1 validate
  double time = 0.0;                               // of the sensors [s]
  // 2 estimate
  StateEstimate estimate;                          // sensor world
  Eigen::Vector3d measured_com = Eigen::Vector3d::Zero();  // estimated CoM [m]
  Pose object;                                     // measured object
  Twist object_twist;                              // its linear and angular velocity
  std::array<Eigen::Vector3d, 2> hand_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // hands on the object [N]
  std::array<Pose, 2> measured_hand;  // from the encoders and the estimated base
  Eigen::Vector3d forward = Eigen::Vector3d::UnitX();  // the robot's heading (horizontal unit vector)
  // 3 feasibility
  FeasibilityResult feasibility;                   // of the last reachability check
  bool reachable = false;                          // with hysteresis
  // 4 supervise
  Locomotion locomotion = Locomotion::Stand;
  Manipulation manipulation = Manipulation::Idle;
  double manipulation_since = 0.0;                 // time the manipulation state was entered [s]
  bool grasp_requested = false, lift_requested = false, release_requested = false;  // user requests
  bool place_requested = false;  // request_place() (taken in Hold while standing)
  bool place_at_given = false;   // ... at place_at (the sensors' world) [m]
  Eigen::Vector3d place_at = Eigen::Vector3d::Zero();
  double commanded_bow = 0.0;  // the command's forward pitch of the pelvis from the standing one [rad]
  double approach_stalled = 0.0;  // Approach: time its error has not fallen (by 1 mm) [s] (command stage)
  bool grasp_failed = false;  // the object slipped out, or the hands could not follow it (released); auto_grasp waits for request_grasp()
  bool handed_over = false;   // a person took the held object (pulled, led so the robot bowed, out of reach); as grasp_failed
  bool set_down = false;      // the object was placed (request_place); as grasp_failed
  ReleaseReason release_reason = ReleaseReason::kNone;  // why the hands last let go (Release entered)
  bool walk_requested = false;  // request_walk() since the last stop (taken in Stand x Idle)
  double settled_for = 0.0;     // how long the measured CoM has moved slower than kSettledSpeed (a walk waits) [s]
  Eigen::Vector3d relocalised = Eigen::Vector3d::Zero();  // the last stop's world correction (x, y [m], yaw [rad])
  // 5 behaviours
  GraspBehaviourOutput grasp;                      // hand targets and the DS state
  WalkOutput walk;                                 // walk state, phase, stance, foot and CoM targets, feedback
  WalkCommandOutput walk_command;                  // the walk-DS / guided source's last request (estimate stage)
  std::array<Eigen::Vector3d, 2> arm_offset{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // guided arms' yield [m]
  // 6 IK, 7 gate
  bool ik_failed = false;                          // the IK failed or broke hard tasks (command kept)
  bool collision = false;                          // the IK result was in self-collision (command kept)
  bool chains_held = false;                        // ... walking: only the colliding chains kept (collision_hold_chains)
  // 8 command
  std::array<Pose, 2> commanded_hand;              // hands at the command (FK)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();   // of the command [m]
  double com_margin = 0.0;                         // command's CoM to the support polygon [m]
  double measured_com_margin = 0.0;  // estimated CoM to the polygon of the feet in contact [m] (< 0 outside)
  // timing (steady clock) [s]: the whole tick and each stage on its own clock
  double seconds = 0.0;
  std::array<double, kStageCount> stage_seconds{};
  std::string error;                               // internal failure of the last tick ("" if none)
};

class GraspController {
 public:
  /// model, collision (may be null) must outlive the controller. q_standing (nq): the standing
  /// configuration (feet, CoM x/y and the posture targets come from it); feet: support patches;
  /// description: frames and sensors (checked against the model).
  GraspController(const RobotModel& model, const CollisionModel* collision, std::vector<FootPatch> feet,
                  const Eigen::Ref<const Eigen::VectorXd>& q_standing, GraspControllerSettings settings = {},
                  RobotDescription description = {});
  ~GraspController();

  const GraspControllerSettings& settings() const { return s_; }
  const RobotDescription& description() const { return description_; }
  const RobotModel& model() const { return model_; }

  /// The command (joint targets, njoints) for this tick. std::invalid_argument on bad sensor
  /// input (nothing changes then). Allocates nothing after the first tick.
  const JointCommand& step(const RobotSensors& sensors);

  /// Back to Stand x Idle at the standing posture; the world transform is taken again at the next tick.
  void reset();
  void request_grasp() {
    data_.grasp_requested = true;
    data_.grasp_failed = false;
    data_.handed_over = false;
    data_.set_down = false;
  }
  void request_lift() { data_.lift_requested = true; }
  void request_release() { data_.release_requested = true; }
  /// Set the held object down: from Hold (standing) the hold pose goes down until a support carries
  /// place_share of the load (or place_depth), then Release. Cleared on entering Release or Idle.
  void request_place() {
    data_.place_requested = true;
    data_.place_at_given = false;
  }
  /// The same, at a point: `at` (x, y [m]; z unused) in the sensors' world, as the object pose of the
  /// input; at Place's first tick the object moves level toward it (at most place_reach), then down.
  /// std::invalid_argument when not finite.
  void request_place(const Eigen::Vector3d& at);
  /// Walk at (vx, vy) [m/s] in the robot's axes and turn at yaw_rate [rad/s], saturated at the walk
  /// speed limits; from Stand it starts (stepping in place first) when manipulation is idle or holding; while
  /// walking it changes the velocity. std::invalid_argument when not finite.
  void request_walk(double vx, double vy, double yaw_rate);
  /// Stop walking: the velocity decays, the steps ramp down and the feet come together, then Stand.
  void request_stop();
  /// Walk to a CoM position and heading through the walk-DS (walk_command.hpp), the request recomputed
  /// each tick from the estimate; stops there. request_walk / request_stop end it. std::invalid_argument
  /// naming a bad field.
  void request_walk_to(const WalkToSettings& settings);
  /// Guided walking: the hands pulled from their hold pose set the walk's velocity (walk_command.hpp).
  void request_guided_walk(const GuidedWalkSettings& settings);
  WalkState walk_state() const { return data_.walk.state; }
  const WalkBehaviour& walk() const { return *walk_; }

  Manipulation manipulation() const { return data_.manipulation; }
  Locomotion locomotion() const { return data_.locomotion; }
  const ControllerData& data() const { return data_; }
  const JointCommand& joint_command() const { return out_; }       // the last tick's output
  const Eigen::VectorXd& command() const { return q_cmd_; }        // nq, controller world
  // the static torques at the measured posture [N.m] and the command's offset for the servos' sag [rad] (njoints)
  const Eigen::VectorXd& static_torque() const { return static_torque_; }
  const Eigen::VectorXd& sag_feedforward() const { return sag_feedforward_; }
  const Eigen::VectorXd& standing() const { return q_standing_; }  // nq
  /// sensor world -> controller world (4x4).
  Eigen::Matrix4d world_transform() const;
  /// The supervisor (its transition tables are public data).
  using Supervisor = dshumanoid::Supervisor<GraspController>;
  const Supervisor& supervisor() const { return supervisor_; }

  // Guards of the transition tables read these (the last tick's results).
  double manipulation_time() const { return data_.time - data_.manipulation_since; }
  double approach_error() const;  // hands to their targets and desired hands to the grasp points [m]
  double hold_lag() const;        // commanded hands behind their targets [m]

 private:
  void on_transition(int region, int from, int to);
  ReleaseReason release_reason(bool set_down) const;  // which guard into Release held (on_transition)
  void update_sag_feedforward(const RobotData& at, const std::array<bool, 2>& contact);
  void stand_task_targets();
  void walk_task_targets(const WalkOutput& w);
  void locomotion_frame_hands();
  void feasibility_targets_from_stand();
  bool hold_colliding_chains(const RobotData& at_result);
  void relocalise(const WalkOutput& w);  // at a stop: the controller world's correction to the measured feet  // a world pose in the stance the robot started in
  void apply_walk_command();  // walk_command.cpp
  void update_arm_admittance();  // walk_command.cpp: guided walking's yielding hands

  const RobotModel& model_;
  const CollisionModel* collision_;
  GraspControllerSettings s_;
  RobotDescription description_;
  Eigen::Vector3d fix_base_pos_ = Eigen::Vector3d::Zero();  // this tick's sensed base pose and joints (sensor world)
  Quat fix_base_quat_ = Quat(1, 0, 0, 0);
  std::array<Pose, 2> slip_hand_;  // the measured hands on the sensors' base pose (the slip check's), controller world
  Eigen::VectorXd fix_joints_, q_fix_;
  Eigen::VectorXd q_standing_, q_cmd_, q_new_;
  JointCommand out_;
  std::unique_ptr<WholeBodyIk> ik_, feas_ik_;
  std::unique_ptr<IkData> ik_data_;
  std::unique_ptr<FeasibilityChecker> checker_;
  std::unique_ptr<FeasibilityData> feas_data_;
  std::unique_ptr<CollisionData> coll_data_;
  std::unique_ptr<RobotData> robot_;
  StateEstimator estimator_;
  EstimatorInput estimator_input_;
  std::unique_ptr<GraspBehaviour> grasp_;
  std::unique_ptr<WalkBehaviour> walk_;
  std::unique_ptr<WalkCommandSource> walk_command_;
  Supervisor supervisor_;
  int task_left_ = -1, task_right_ = -1, task_left_foot_ = -1, task_right_foot_ = -1, task_com_ = -1;
  std::array<int, 2> frame_hand_{-1, -1}, frame_hand_ft_{-1, -1};
  // sag feed-forward: the static torques [N.m] at the measured posture, their command offset [rad]
  Eigen::VectorXd static_torque_, sag_feedforward_;
  Eigen::VectorXd previous_command_;  // last tick's joint command (servo damping lead) [rad]
  std::array<ExternalWrench, 4> wrenches_;      // the hands' loads, the feet's reactions
  std::array<int, 2> frame_sole_{-1, -1};
  Eigen::Vector3d standing_forward_ = Eigen::Vector3d::UnitX();
  std::array<Eigen::Vector3d, 2> standing_foot_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Quat, 2> standing_foot_q_{Quat(1, 0, 0, 0), Quat(1, 0, 0, 0)};
  Eigen::Vector3d standing_com_ = Eigen::Vector3d::Zero();
  // Stand's targets: the standing ones until a walk ends, then where it left the feet
  std::array<Eigen::Vector3d, 2> stand_foot_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Quat, 2> stand_foot_q_{Quat(1, 0, 0, 0), Quat(1, 0, 0, 0)};
  Eigen::Vector3d stand_com_ = Eigen::Vector3d::Zero();
  // the robot's displacement by walking (yaw, then the feet's midpoint moved) from standing
  double walked_yaw_ = 0.0;
  Eigen::Vector3d walked_mid_ = Eigen::Vector3d::Zero(), standing_mid_ = Eigen::Vector3d::Zero();
  int task_pelvis_ = -1, task_torso_ = -1, task_head_ = -1;
  std::array<Quat, 3> standing_orientation_{Quat(1, 0, 0, 0), Quat(1, 0, 0, 0), Quat(1, 0, 0, 0)};  // pelvis, torso, head
  Eigen::VectorXd swing_weight_, foot_weight_;  // (1): the swing foot's and a stance foot's task weight

  // state
  bool initialised_ = false;
  Eigen::Matrix3d R_w_ = Eigen::Matrix3d::Identity();  // controller world <- sensor world
  Eigen::Vector3d p_w_ = Eigen::Vector3d::Zero();
  double last_check_ = -1e9;
  CarryReachLatch carry_reach_;
  double approach_best_ = 0.0;  // the approach's least error so far [m]
  bool check_pending_ = false;  // a reachability IK ran last tick; its evaluation runs this one
  std::array<Eigen::Vector3d, 2> force_bias_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Eigen::Vector3d, 2> arm_offset_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // guided [m], world
  ControllerData data_;
};

}  // namespace dshumanoid
