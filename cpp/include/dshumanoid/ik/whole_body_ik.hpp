#pragma once
// Whole-body IK of eq. 17: Gauss-Newton re-linearisation of
//   min sum_i w_i |J_i dq - e_i|^2 + damping |dq|^2   s.t.  J_h dq = e_h (hard rows), joint limits,
// where the slack of eq. 17 is eliminated analytically (a soft row with weight w and slack delta
// costs w |delta|^2 with J dq - e = delta). Model/Data split: WholeBodyIk holds the tasks and
// settings (immutable), IkData the targets and all work memory (no allocation in solve()).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/ik/qp_solver.hpp"
#include "dshumanoid/math/quaternion.hpp"
#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

enum class TaskType { FramePose, FramePosition, FrameOrientation, CenterOfMass, CenterOfMassVelocity, RelativePose, Posture };
const char* to_string(TaskType type);

/// One task. Rows: FramePose 6 [position; orientation], FramePosition 3, FrameOrientation 3,
/// CenterOfMass 3, CenterOfMassVelocity 3, RelativePose 6, Posture njoints. Errors e (world
/// axes) and Jacobians J follow e(q (+) dq) = e(q) - J dq + O(dq^2) (exact Jacobians, tested
/// against finite differences):
///   FramePose/Position/Orientation: target position - p_frame [m]; log(R_target R') [rad]
///   CenterOfMass: target - c [m]
///   CenterOfMassVelocity: c(q_start) + v_target dt - c [m]: the CoM moves v_target [m/s] in
///     one control period IkSettings::dt from the configuration the solve starts from
///   RelativePose: `frame` placed at (target position [m], target orientation) in the axes of
///     `reference_frame` (e.g. one hand relative to the other): R_ref p_target - (p - p_ref),
///     log(R_ref R_target R')
///   Posture: target - q_joints [rad]
/// weight, hard and active are the initial values of the runtime task set (IkData).
struct TaskSpec {
  std::string name;
  TaskType type = TaskType::FramePose;
  std::string frame;            // frame and relative tasks
  std::string reference_frame;  // relative tasks only
  Eigen::VectorXd weight;       // per row, >= 0 (ignored on hard rows); size = rows or 1 (broadcast)
  std::vector<bool> hard;       // per row; empty = all soft; size = rows or 1 (broadcast)
  double tolerance = 1e-3;      // residual [m or rad] above which the task is reported unmet
  bool active = true;           // inactive tasks are left out of the QP and of the residuals
};

struct IkSettings {
  // R of eq. 17 on every DoF, adapted Levenberg-Marquardt style: it starts at the reference
  // code's 0.01 and is multiplied by 0.3 (down to damping_min) after each step that lowers the
  // merit (soft energy + 10 |hard error|_1, tried at step 1, 1/2, 1/4, 1/8), by 10 otherwise.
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
  double dt = 0.01;                // control period [s]: velocity limits, CoM velocity tasks
  Eigen::VectorXd lower_limits;    // joint limits used by the IK (empty: the model's)
  Eigen::VectorXd upper_limits;
  // Self-collision as constraints (the WholeBodyIk needs a CollisionModel): at every Gauss-Newton
  // step, each of the collision_rows closest checked body pairs nearer than collision_distance
  // gets the linearised row  d + n'(J_b(p_b) - J_a(p_a)) dq >= collision_margin  (d the signed
  // distance, p the witness points, n the unit direction from body a to body b), so the step
  // keeps the pair apart instead of being refused after it. 0: off.
  double collision_distance = 0.0;  // [m]
  double collision_margin = 0.005;   // [m], < collision_distance
  int collision_rows = 8;            // at most this many pairs per step
};

/// Converged: the step vanished and every active task is within its tolerance; Stationary: the
/// step vanished with tasks unmet (a conflict or an unreachable target, not more iterations);
/// MaxIterations: still moving.
enum class IkStatus { Converged, Stationary, MaxIterations, HardTasksRelaxed, Failed };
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
  int collision_rows = 0;           // pair distance rows in the last step's QP (collision_distance)
  bool collision_rows_dropped = false;  // they could not all hold (with the hard rows and limits): left out
};

class WholeBodyIk;

/// The collision scratch of one IK user: work memory (buffers, warm starts), so a copy of the
/// IkData gets fresh scratch of the same CollisionModel rather than a shared one.
struct IkCollisionScratch {
  const CollisionModel* model = nullptr;
  std::unique_ptr<CollisionData> data;
  IkCollisionScratch() = default;
  explicit IkCollisionScratch(const CollisionModel* m)
      : model(m), data(m ? std::make_unique<CollisionData>(*m) : nullptr) {}
  IkCollisionScratch(const IkCollisionScratch& other) : IkCollisionScratch(other.model) {}
  IkCollisionScratch& operator=(const IkCollisionScratch& other) {
    if (this != &other) *this = IkCollisionScratch(other.model);
    return *this;
  }
  IkCollisionScratch(IkCollisionScratch&&) noexcept = default;
  IkCollisionScratch& operator=(IkCollisionScratch&&) noexcept = default;
};

/// The runtime task set (targets, weights, hard/soft and active flags, set per tick through
/// WholeBodyIk's setters, which validate) and all work memory of one IK user (e.g. one robot,
/// one thread). Sized once for every task hard: switching contacts allocates nothing.
class IkData {
 public:
  explicit IkData(const WholeBodyIk& ik);
  /// WholeBodyIk::id() of the IK that created it; every method taking IkData checks it (data of
  /// another IK has other sizes: using it would write out of bounds).
  uint64_t ik_id = 0;
  // ---- runtime task set (one entry per task; initial values from the TaskSpec)
  std::vector<Eigen::Vector3d> target_position;  // frame, CoM, relative tasks [m]
  std::vector<Quat> target_orientation;          // frame, relative tasks, unit (w, x, y, z)
  std::vector<Eigen::Vector3d> target_velocity;  // CoM velocity tasks [m/s]
  Eigen::VectorXd target_posture;                // njoints [rad or m], for Posture tasks
  std::vector<Eigen::VectorXd> weight;           // per task, one per row (>= 0)
  std::vector<std::vector<bool>> hard;           // per task, one per row
  std::vector<char> active;                      // per task (0/1)
  // per task, which targets were set (bit 0 position, 1 orientation, 2 velocity or posture);
  // solve() refuses an active task whose targets were never set
  std::vector<unsigned char> targets_set;
  RobotData robot;

  // ---- written by solve() / build_qp()
  Eigen::Vector3d com_start = Eigen::Vector3d::Zero();  // CoM at q_start (CoM velocity tasks) [m]
  int base_task = -1;  // task whose hard pose rows gave the base velocity in the last build_qp, or -1
  bool kinematics_valid = false;  // robot holds FK and CoM at robot.q (reset by start())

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
  Eigen::Matrix<double, 6, Eigen::Dynamic> J, J_reference;    // frame Jacobians (6 x nv)
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_task;            // rows of one task (6 x nv)
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_com;
  // collision rows of the last build_qp: C (collision_rows x qp_variables) x >= d
  IkCollisionScratch collision;  // when the IK has a CollisionModel
  Eigen::MatrixXd C;
  Eigen::VectorXd d;
  int collision_rows = 0;
  bool collision_inside_margin = false;  // a row's pair was nearer than collision_margin at q
  std::vector<int> previous_active;
  int previous_base_task = -2, previous_hard_rows = -1;  // previous_active indexes that QP's constraints
  int hard_rows = 0;
  double damping = 0.0;  // current Levenberg-Marquardt damping
  IkResult result;  // of the last solve()
};

class WholeBodyIk {
 public:
  /// Validates the tasks against the model (unknown frame, weight/hard sizes, negative weight):
  /// std::invalid_argument naming the task and field.
  /// With a CollisionModel (built from the same robot; it must outlive the IK) the settings'
  /// collision_distance > 0 turns its pairs into constraints; std::invalid_argument on a
  /// collision_distance > 0 without one, collision_margin outside [0, collision_distance),
  /// collision_rows < 1, or a CollisionModel of another robot.
  WholeBodyIk(const RobotModel& model, std::vector<TaskSpec> tasks, IkSettings settings = {},
              const CollisionModel* collision = nullptr);

  const RobotModel& model() const { return model_; }
  const CollisionModel* collision_model() const { return collision_; }
  /// Unique per constructed IK (copies share it: their data is interchangeable).
  uint64_t id() const { return id_; }
  /// std::invalid_argument unless data was created by this IK (or a copy of it).
  void check_data(const IkData& data) const;
  const std::vector<TaskSpec>& tasks() const { return tasks_; }
  const IkSettings& settings() const { return settings_; }
  int task_id(const std::string& name) const;
  int task_rows(int task) const { return rows_[task]; }
  /// Rows that can be hard at once (every task but the posture): the QP workspaces' size.
  int max_hard_rows() const { return max_hard_rows_; }
  /// The task whose rows build_qp solves for the base velocity with the runtime flags of data:
  /// the first active frame pose with all 6 rows hard (e.g. the stance foot), or -1.
  int base_elimination_task(const IkData& data) const;
  IkData create_data() const { return IkData(*this); }

  // Runtime task set; each validates (std::invalid_argument naming the task) and allocates nothing.
  /// weight: one entry per row or one for all, finite and >= 0.
  void set_weight(IkData& data, int task, const Eigen::Ref<const Eigen::VectorXd>& weight) const;
  /// All rows of a task hard (an equality constraint) or soft; posture tasks cannot be hard.
  void set_hard(IkData& data, int task, bool hard) const;
  void set_hard_row(IkData& data, int task, int row, bool hard) const;
  void set_active(IkData& data, int task, bool active) const;
  /// Target of a CoM velocity task [m/s].
  void set_velocity_target(IkData& data, int task, const Eigen::Vector3d& velocity) const;
  void set_posture_target(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& posture) const;
  /// Error (rows) and Jacobian (rows x nv) of one task at q, as the QP sees them (see TaskSpec;
  /// runs forward kinematics on data.robot; CoM velocity tasks use data.com_start).
  void task_error_jacobian(IkData& data, int task, const Eigen::Ref<const Eigen::VectorXd>& q,
                           Eigen::Ref<Eigen::VectorXd> error, Eigen::Ref<Eigen::MatrixXd> jacobian) const;
  /// Records q_start (clamped into the limits) and its CoM in data, as solve() does first;
  /// for build_qp called on its own.
  void start(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start) const;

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
  /// hard_as_soft, the hard rows of base_elimination_task(data) are solved exactly for the
  /// unbounded base velocity and substituted (data.base_eliminated): a QP over the joints only,
  /// 6 variables and 6 equality rows smaller, with the same solution. Exposed for cross-checks.
  void build_qp(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, bool hard_as_soft = false) const;

 private:
  const RobotModel& model_;
  uint64_t id_;
  std::vector<TaskSpec> tasks_;
  IkSettings settings_;
  std::vector<int> rows_, frames_, reference_frames_;
  const CollisionModel* collision_ = nullptr;
  std::vector<int> body_frames_;  // a frame at each body's origin (its root link), for the collision rows
  // The collision rows at q (after kinematics_at) into data.C / d, in the QP variables of build_qp.
  void collision_rows(IkData& data, bool eliminate, int n) const;
  int max_hard_rows_ = 0;
  std::vector<std::vector<int>> columns_;            // per task: velocity columns its rows touch (sorted)
  std::vector<std::vector<int>> base_task_joints_;   // per frame pose task b: joints it moves
  // joint_qp_columns_[b][t]: joints task t's rows touch once task b's pose gave the base (sorted)
  std::vector<std::vector<std::vector<int>>> joint_qp_columns_;
  Eigen::VectorXd lower_, upper_;
  int check_task(int task) const;
  // FK and CoM at q into data.robot, skipped when it already holds them for exactly this q.
  void kinematics_at(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const;
  // Fills the error e (rows_[t]) of task t; with J_rows also its Jacobian rows into data.J_task.
  void task_error(IkData& data, int t, Eigen::Ref<Eigen::VectorXd> e, bool J_rows) const;
  void residuals(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, IkResult& result) const;
  // Soft energy sum w e^2 plus 10 * |hard errors|_1 at q (runs FK); with collision, plus 10 times
  // how far each of the collision_rows closest pairs is inside collision_margin.
  double merit(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, bool collision = false) const;
  // data.dq (nv) from the QP solution data.x_qp of the last build_qp.
  void expand_qp_solution(IkData& data) const;
};

/// The reference task set (hard CoM x/y and feet; 0.01 CoM z, pelvis, torso, head; 1.0 hands)
/// for frame names of the iCub by default. Task names: com, pelvis, left_foot, right_foot,
/// left_hand, right_hand, torso, head, posture.
std::vector<TaskSpec> default_humanoid_tasks(const std::string& pelvis = "root_link", const std::string& torso = "chest",
                                             const std::string& head = "head", const std::string& left_foot = "l_sole",
                                             const std::string& right_foot = "r_sole", const std::string& left_hand = "l_hand",
                                             const std::string& right_hand = "r_hand", double posture_weight = 1e-4);

}  // namespace dshumanoid
