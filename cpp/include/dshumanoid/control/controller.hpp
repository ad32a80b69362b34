#pragma once
// The grasp controller (issue 5): one call per tick, sensors -> joint position targets.
//
// One tick (GraspController::step):
//   1. validate the sensors (sizes, finiteness, unit quaternions); std::invalid_argument otherwise;
//   2. map the object pose and the wrist forces from the sensor world (e.g. MuJoCo's) into the
//      controller's world, the one of the standing configuration (fixed transform taken from the
//      measured base pose at the first tick, see reset());
//   3. reachability: every check_period the FeasibilityChecker solves the IK toward the object's
//      grasp poses; reachable when both hand errors are within reach_tolerance (x2 while already
//      reachable: hysteresis), balanced and collision free;
//   4. state machine STAND -> APPROACH -> GRASP -> LIFT -> HOLD -> RELEASE -> STAND;
//   5. virtual object DS (eq. 13) toward the target pose (the object; in LIFT/HOLD the lifted
//      pose, dragged along when a person moves the object), box grasp points, grasp-DS (eqs. 3, 6,
//      16) -> desired hand poses;
//   6. force tracking (eq. 18) on the desired hand positions in GRASP/LIFT/HOLD, with the
//      measured squeeze projected on the squeeze direction;
//   7. whole-body IK (settings.ik_iterations Gauss-Newton steps) from the previous command with
//      hard feet and CoM x/y at the standing configuration, standing targets for the rest;
//   8. self-collision check of the result: when colliding (or the IK failed / hard tasks
//      broken), the previous command is kept.
// Never returns NaN: on any internal failure the last safe command is returned.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/control/estimator.hpp"
#include "dshumanoid/ds/grasp_ds.hpp"
#include "dshumanoid/ds/virtual_object_ds.hpp"
#include "dshumanoid/ik/feasibility.hpp"
#include "dshumanoid/ik/force_tracking.hpp"
#include "dshumanoid/ik/whole_body_ik.hpp"
#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

enum class GraspPhase { Stand = 0, Approach, Grasp, Lift, Hold, Release };
const char* to_string(GraspPhase phase);

struct GraspControllerSettings {
  double dt = 0.005;                 // control period [s]
  VirtualObjectParameters virtual_object;  // A_V = -2.5 I, orientation -7.5 I
  GraspDsParameters grasp_ds;              // A = -0.5 I, orientation -1.5 I, sync rate 4 /s
  ForceTrackingParameters force;           // k_F 0.005 m/(N s), F_max 15 N, k_G 2 /s
  BoxGraspParameters box;                  // box size [m], approach offset [m], closing rate
  int ik_iterations = 3;             // Gauss-Newton iterations of the control IK per tick
  int feasibility_iterations = 20;   // of the feasibility IK
  double check_period = 0.05;        // feasibility check period [s]
  double reach_tolerance = 0.02;     // hand position error of the feasibility IK still "reachable" [m]
  double reach_orientation_tolerance = 0.3;  // [rad]
  double approach_tolerance = 0.03;  // hands this close to the (offset) grasp points: start closing [m]
  double grasp_time = 2.0;           // squeeze this long before lifting [s]
  double lift_height = 0.10;         // [m]
  double lift_duration = 2.0;        // [s]
  double follow_threshold = 0.03;    // HOLD: the object further than this from the hold pose drags it [m]
  double release_time = 1.0;         // hands open this long before returning to stand [s]
  bool auto_grasp = true;            // grasp whenever reachable (else wait for request_grasp())
  bool auto_lift = true;             // lift after grasp_time (else wait for request_lift())
  bool collision_check = true;       // self-collision check of every command (needs a model)
  // Hand task frames (iCub: the DH frames at the palm centre; the l_hand frame is at the wrist).
  std::string left_hand_frame = "l_hand_dh_frame", right_hand_frame = "r_hand_dh_frame";
};

/// GraspControllerSettings from YAML: one flat mapping whose keys are the Python attribute names
/// of GraspControllerSettings; keys left out keep their defaults (the values above, or
/// `grasp_settings_to_yaml(GraspControllerSettings{})`):
///   dt: 0.005                       # control period [s]
///   ik_iterations: 3                # control IK Gauss-Newton iterations per tick
///   feasibility_iterations: 20      # reachability IK iterations
///   check_period: 0.05              # reachability check period [s]
///   reach_tolerance: 0.02           # [m] (x2 while reachable)
///   reach_orientation_tolerance: 0.3  # [rad]
///   approach_tolerance: 0.03        # [m]
///   grasp_time: 2.0                 # [s]
///   lift_height: 0.10               # [m]
///   lift_duration: 2.0              # [s]
///   follow_threshold: 0.03          # [m]
///   release_time: 1.0               # [s]
///   auto_grasp: true
///   auto_lift: true
///   collision_check: true
///   left_hand_frame: l_hand_dh_frame
///   right_hand_frame: r_hand_dh_frame
///   box_size: [0.1, 0.1, 0.1]       # box edge lengths [m]
///   approach_offset: 0.05           # [m]
///   closing_rate: 5.0               # [1/s]
///   sync_rate: 4.0                  # tau_x natural frequency [1/s]
///   F_max: 15.0                     # desired squeeze [N]
///   k_F: 0.005                      # force-tracking gain [m/(N s)]
///   k_G: 2.0                        # [1/s]
///   max_offset: 0.2                 # [m]
/// An empty document gives the defaults. std::invalid_argument (Python: ValueError) naming the key
/// on an unknown key, a wrong type (number / integer / bool / string / list of 3 numbers) or a
/// non-finite number, and on a document that is not a mapping or does not parse; the file
/// variant also when the file cannot be read. Ranges are checked by the GraspController.
GraspControllerSettings grasp_settings_from_yaml(const std::string& yaml_text,
                                                 const GraspControllerSettings& base = {});
GraspControllerSettings grasp_settings_from_yaml_file(const std::string& path,
                                                      const GraspControllerSettings& base = {});
/// All the keys above with the values of `s` (loadable again by grasp_settings_from_yaml).
std::string grasp_settings_to_yaml(const GraspControllerSettings& s);

/// Sensor readings of one tick, in the sensor world (e.g. MuJoCo's).
struct GraspSensors {
  double time = 0.0;                 // [s]
  Eigen::VectorXd q;                 // joint positions (njoints, model order) [rad]
  Eigen::VectorXd dq;                // joint velocities (njoints) [rad/s]
  Quat imu_quat = Quat(1, 0, 0, 0);  // world_R_imu (IMU frame: EstimatorSettings::imu_frame)
  Eigen::Vector3d imu_gyro = Eigen::Vector3d::Zero();  // IMU axes [rad/s]
  // ankle F/T forces (left, right), sensor frame, the foot's force on the leg [N]
  std::array<Eigen::Vector3d, 2> foot_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  // base pose: read at the first tick only, as the localisation fix of the state estimator
  Eigen::Vector3d base_pos = Eigen::Vector3d::Zero();
  Quat base_quat = Quat(1, 0, 0, 0);
  Eigen::Vector3d left_wrist_force = Eigen::Vector3d::Zero();   // wrist F/T reading, world axes [N]
  Eigen::Vector3d right_wrist_force = Eigen::Vector3d::Zero();
  Eigen::Vector3d object_pos = Eigen::Vector3d::Zero();
  Quat object_quat = Quat(1, 0, 0, 0);
  Eigen::Vector3d object_lin_vel = Eigen::Vector3d::Zero();
};

/// What one tick did (for plots and metrics); controller world.
struct GraspTickInfo {
  GraspPhase phase = GraspPhase::Stand;
  bool reachable = false;
  FeasibilityResult feasibility;    // of the last reachability check
  bool collision = false;           // the IK result was in self-collision (previous command kept)
  bool ik_failed = false;           // the IK failed or broke hard tasks (previous command kept)
  double tau_x = 0.0, tau_x_dot = 0.0;
  int tau_q = 0;
  std::array<Pose, 2> desired_hand;  // grasp-DS output (eq. 16)
  std::array<Pose, 2> grasp_points;  // on the virtual object (with the approach offset)
  std::array<Eigen::Vector3d, 2> hand_target{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // + force offset
  std::array<Pose, 2> commanded_hand;  // hands at the command (FK)
  std::array<Eigen::Vector3d, 2> desired_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Eigen::Vector3d, 2> measured_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // projected
  Eigen::Vector3d com = Eigen::Vector3d::Zero();   // of the command
  double com_margin = 0.0;                         // of the command's CoM to the support polygon [m]
  StateEstimate estimate;                          // state estimator output (sensor world)
  Eigen::Vector3d measured_com = Eigen::Vector3d::Zero();  // estimated CoM, controller world [m]
  double measured_com_margin = 0.0;  // estimated CoM to the polygon of the feet in contact [m] (< 0 outside)
  Pose virtual_object;
  Pose object;                                     // measured, controller world
  double seconds = 0.0;                            // wall time of the tick [s]
  // Breakdown of `seconds` (std::chrono::steady_clock) [s]: DS = virtual object DS + grasp points
  // + grasp-DS + force tracking; feasibility = the reachability check (only every check_period,
  // 0 otherwise); ik = the control IK solve; collision = the self-collision check of the IK
  // result; rest = everything else (validation, frames, state machine, FK, CoM, info).
  // estimate = the state estimator (every tick).
  double seconds_estimate = 0.0, seconds_ds = 0.0, seconds_feasibility = 0.0, seconds_ik = 0.0, seconds_collision = 0.0,
         seconds_rest = 0.0;
  std::string error;                               // internal failure of the last tick ("" if none)
};

class GraspController {
 public:
  /// model, collision (may be null) must outlive the controller. q_standing (nq): the standing
  /// configuration (feet, CoM x/y and the posture targets come from it); feet: support patches.
  GraspController(const RobotModel& model, const CollisionModel* collision, std::vector<FootPatch> feet,
                  const Eigen::Ref<const Eigen::VectorXd>& q_standing, GraspControllerSettings settings = {});
  ~GraspController();

  const GraspControllerSettings& settings() const { return s_; }
  const RobotModel& model() const { return model_; }

  /// Joint targets (njoints) for this tick. std::invalid_argument on bad sensor input (nothing
  /// changes then).
  const Eigen::VectorXd& step(const GraspSensors& sensors);

  /// Back to STAND at the standing posture; the world transform is taken again at the next tick.
  void reset();
  void request_grasp() { grasp_requested_ = true; }
  void request_lift() { lift_requested_ = true; }
  void request_release() { release_requested_ = true; }

  GraspPhase phase() const { return phase_; }
  const GraspTickInfo& info() const { return info_; }
  const Eigen::VectorXd& command() const { return q_cmd_; }        // nq, controller world
  const Eigen::VectorXd& standing() const { return q_standing_; }  // nq
  /// sensor world -> controller world (4x4).
  Eigen::Matrix4d world_transform() const;

 private:
  void enter(GraspPhase phase, double t);
  void targets_from_object(const Pose& target, const Twist& twist, bool closing, double dt, GraspTargets& gt);

  const RobotModel& model_;
  const CollisionModel* collision_;
  GraspControllerSettings s_;
  Eigen::VectorXd q_standing_, q_cmd_, q_new_, joints_out_;
  std::unique_ptr<WholeBodyIk> ik_, feas_ik_;
  std::unique_ptr<IkData> ik_data_;
  std::unique_ptr<FeasibilityChecker> checker_;
  std::unique_ptr<FeasibilityData> feas_data_;
  std::unique_ptr<CollisionData> coll_data_;
  std::unique_ptr<RobotData> robot_;
  StateEstimator estimator_;
  EstimatorInput estimator_input_;
  VirtualObjectDs vo_ds_;
  GraspDs grasp_ds_;
  ForceTracking force_;
  int task_left_ = -1, task_right_ = -1, frame_left_ = -1, frame_right_ = -1;
  std::array<Pose, 2> standing_hand_;

  // state
  bool initialised_ = false;
  Eigen::Matrix3d R_w_ = Eigen::Matrix3d::Identity();  // controller world <- sensor world
  Eigen::Vector3d p_w_ = Eigen::Vector3d::Zero();
  GraspPhase phase_ = GraspPhase::Stand;
  double phase_start_ = 0.0, last_check_ = -1e9, last_time_ = -1e9;
  bool reachable_ = false, grasp_requested_ = false, lift_requested_ = false, release_requested_ = false;
  Pose vobj_, hold_pose_;
  Eigen::Vector3d lift_start_ = Eigen::Vector3d::Zero();
  BoxGraspState box_state_;
  GraspDsState ds_state_;
  ForceTrackingState force_state_;
  std::array<Eigen::Vector3d, 2> force_bias_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  GraspTickInfo info_;
};

}  // namespace dshumanoid
