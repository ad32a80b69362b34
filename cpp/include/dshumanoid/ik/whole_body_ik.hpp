#pragma once
// Whole-body IK of eq. 17: Gauss-Newton re-linearisation of
//   min sum_i w_i |J_i dq - e_i|^2 + damping |dq|^2   s.t.  J_h dq = e_h (hard rows), joint limits,
// where the slack of eq. 17 is eliminated analytically (a soft row with weight w and slack delta
// costs w |delta|^2 with J dq - e = delta). Model/Data split: WholeBodyIk holds the tasks and
// settings (immutable), IkData the targets and all work memory (no allocation in solve()).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dshumanoid/ik/qp_solver.hpp"
#include "dshumanoid/math/quaternion.hpp"
#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

enum class TaskType { FramePose, FramePosition, FrameOrientation, CenterOfMass, Posture };

/// One Cartesian (or posture) task. Rows: FramePose 6 [position; orientation], FramePosition 3,
/// FrameOrientation 3, CenterOfMass 3, Posture njoints. Errors are world-aligned:
/// position target - current [m], rotation_log(R_target R') [rad], posture target - q [rad].
struct TaskSpec {
  std::string name;
  TaskType type = TaskType::FramePose;
  std::string frame;          // frame tasks only
  Eigen::VectorXd weight;     // per row, >= 0 (ignored on hard rows); size = rows or 1 (broadcast)
  std::vector<bool> hard;     // per row; empty = all soft; size = rows or 1 (broadcast)
  double tolerance = 1e-3;    // residual [m or rad] above which the task is reported unmet
};

struct IkSettings {
  // R of eq. 17 on every DoF, adapted Levenberg-Marquardt style: it starts at the reference
  // code's 0.01 and is multiplied by 0.3 (down to damping_min) after each step that lowers the
  // merit (soft energy + 1e3 |hard error|_1, tried at step 1, 1/2, 1/4, 1/8), by 10 otherwise.
  // A constant 0.01 would slow Gauss-Newton in the directions only weak tasks control (rate
  // damping / (w s^2 + damping) per iteration); the merit test keeps unreachable targets from
  // making it diverge.
  double damping = 0.01;
  double damping_min = 1e-6;
  int max_iterations = 50;         // Gauss-Newton re-linearisations
  double max_step = 0.2;           // trust region: a step with max |dq_i| above it is scaled down
                                   // [rad or m]; keeps the linearisation valid
  double step_tolerance = 1e-10;   // stop when max |dq| falls below [rad or m]
  double hard_weight_fallback = 1e6;  // hard rows become soft with this weight when infeasible
  bool velocity_limits = false;    // also bound |q - q_start| <= v_max dt per joint
  double dt = 0.01;                // tick for the velocity limits [s]
  Eigen::VectorXd lower_limits;    // joint limits used by the IK (empty: the model's)
  Eigen::VectorXd upper_limits;
};

enum class IkStatus { Converged, MaxIterations, HardTasksRelaxed, Failed };
const char* to_string(IkStatus status);

struct IkResult {
  IkStatus status = IkStatus::Failed;
  int iterations = 0;       // Gauss-Newton iterations
  int qp_iterations = 0;    // summed over them
  bool hard_met = false;    // every hard row within 1e-8 at the end
  double hard_residual = 0.0;  // largest |error| over the hard rows [m or rad]
  Eigen::VectorXd residuals;        // per task: norm of the final error [m, rad]
  std::vector<int> unmet_tasks;     // residual above the task's tolerance
  std::vector<int> active_limits;   // joints (index into joint_names) at a limit at the end
};

class WholeBodyIk;

/// Targets and work memory of one IK user (e.g. one robot, one thread).
class IkData {
 public:
  explicit IkData(const WholeBodyIk& ik);
  std::vector<Eigen::Vector3d> target_position;  // per task (frame/CoM tasks) [m]
  std::vector<Quat> target_orientation;          // per task (frame tasks), unit (w, x, y, z)
  Eigen::VectorXd target_posture;                // njoints [rad or m], for Posture tasks
  RobotData robot;

  // work memory
  QpWorkspace qp;                // QPs over all nv velocities (hard tasks relaxed, no hard foot)
  QpWorkspace qp_joints;         // QPs over the njoints joint velocities (base eliminated)
  // The QP of the last build_qp: its leading qp_variables x qp_variables block of H, head of g,
  // lower, upper and hard_rows x qp_variables block of A / head of b; the variables are dq
  // (nv) or, with base_eliminated, dq's joint part (njoints) with the base velocity
  // dq_base = base_offset + base_from_joints dq_joints solving the eliminated foot's rows.
  Eigen::MatrixXd H, A;
  Eigen::VectorXd g, b, lower, upper, x_qp, dq, q, q_start, q_trial, error;
  int qp_variables = 0;
  bool base_eliminated = false;
  Eigen::Matrix<double, 6, 1> base_offset;                    // [m, rad]
  Eigen::Matrix<double, 6, Eigen::Dynamic> base_from_joints;  // 6 x njoints
  Eigen::VectorXd task_row;                                   // one task row in QP variables
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_com;
  std::vector<int> previous_active;
  bool previous_base_eliminated = false;  // previous_active indexes that QP's variables
  int hard_rows = 0;
  double damping = 0.0;  // current Levenberg-Marquardt damping
  IkResult result;  // of the last solve()
};

class WholeBodyIk {
 public:
  /// Validates the tasks against the model (unknown frame, weight/hard sizes, negative weight):
  /// std::invalid_argument naming the task and field.
  WholeBodyIk(const RobotModel& model, std::vector<TaskSpec> tasks, IkSettings settings = {});

  const RobotModel& model() const { return model_; }
  const std::vector<TaskSpec>& tasks() const { return tasks_; }
  const IkSettings& settings() const { return settings_; }
  int task_id(const std::string& name) const;
  int task_rows(int task) const { return rows_[task]; }
  int total_hard_rows() const { return total_hard_rows_; }
  /// The task (a frame pose with all 6 rows hard, e.g. a foot) whose rows build_qp solves for
  /// the base velocity, or -1 when there is none.
  int base_elimination_task() const { return base_task_; }
  IkData create_data() const { return IkData(*this); }

  /// Sets the target of a frame/CoM task; validates finiteness and the unit quaternion.
  void set_target(IkData& data, int task, const Eigen::Vector3d& position, const Quat& orientation) const;
  void set_position_target(IkData& data, int task, const Eigen::Vector3d& position) const;
  void set_orientation_target(IkData& data, int task, const Quat& orientation) const;
  /// Targets of every task from the placement at configuration q (the posture target too).
  void set_targets_from_configuration(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const;

  /// Solves from q_start (nq) into q_out (nq); never returns NaN: on failure q_out = q_start
  /// clamped into the limits, status Failed.
  const IkResult& solve(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start,
                        Eigen::Ref<Eigen::VectorXd> q_out) const;

  /// The QP of one Gauss-Newton step at configuration q (runs forward kinematics on data.robot):
  /// fills data.H, g, A (hard rows), b, lower, upper (see IkData for the blocks used). Unless
  /// hard_as_soft, the hard rows of base_elimination_task() are solved exactly for the
  /// unbounded base velocity and substituted (data.base_eliminated): a QP over the joints only,
  /// 6 variables and 6 equality rows smaller, with the same solution. Exposed for cross-checks.
  void build_qp(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, bool hard_as_soft = false) const;

 private:
  const RobotModel& model_;
  std::vector<TaskSpec> tasks_;
  IkSettings settings_;
  std::vector<int> rows_, frames_;
  int total_hard_rows_ = 0;
  int base_task_ = -1;
  std::vector<int> base_task_joints_;                // joints the base-eliminating task moves
  std::vector<std::vector<int>> joint_qp_columns_;   // per task: joints its rows touch after
                                                     // the base elimination (sorted)
  Eigen::VectorXd lower_, upper_;
  // Fills the error of task t (rows_[t]) into e and its Jacobian rows into data (J or J_com).
  void task_error(const IkData& data, int t, Eigen::Ref<Eigen::VectorXd> e) const;
  void residuals(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, IkResult& result) const;
  // Soft energy sum w e^2 plus 1e3 * |hard errors|_1 at q (runs FK).
  double merit(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const;
  // data.dq (nv) from the QP solution data.x_qp of the last build_qp.
  void expand_qp_solution(IkData& data) const;
};

/// The reference task set (hard CoM x/y and feet; 0.01 CoM z, pelvis, torso, head; 1.0 hands)
/// for frame names of the iCub by default.
std::vector<TaskSpec> default_humanoid_tasks(const std::string& pelvis = "root_link", const std::string& torso = "chest",
                                             const std::string& head = "head", const std::string& left_foot = "l_sole",
                                             const std::string& right_foot = "r_sole", const std::string& left_hand = "l_hand",
                                             const std::string& right_hand = "r_hand", double posture_weight = 1e-4);

}  // namespace dshumanoid
