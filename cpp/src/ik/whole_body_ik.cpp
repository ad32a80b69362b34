#include "dshumanoid/ik/whole_body_ik.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

#include "dshumanoid/model/kinematics.hpp"

namespace dshumanoid {
namespace {

constexpr double kHardTolerance = 1e-8;
// Relative merit decrease below which an iteration counts as stalled.
constexpr double kStallRelative = 1e-10;
// L1 penalty on hard-row errors in the step-acceptance merit (exact for multipliers below it).
constexpr double kHardPenalty = 10.0;
// Steps shorter than this are always taken: near the solution Gauss-Newton converges
// quadratically and the merit test would only stall it (Maratos effect).
constexpr double kAlwaysAcceptStep = 1e-3;

bool is_frame_task(TaskType t) {
  return t == TaskType::FramePose || t == TaskType::FramePosition || t == TaskType::FrameOrientation;
}
bool is_com_task(TaskType t) { return t == TaskType::CenterOfMass || t == TaskType::CenterOfMassVelocity; }

// IkData::targets_set bits, and the ones each task type needs
constexpr unsigned char kPositionSet = 1, kOrientationSet = 2, kValueSet = 4;
unsigned char targets_needed(TaskType t) {
  switch (t) {
    case TaskType::FramePose:
    case TaskType::RelativePose: return kPositionSet | kOrientationSet;
    case TaskType::FramePosition:
    case TaskType::CenterOfMass: return kPositionSet;
    case TaskType::FrameOrientation: return kOrientationSet;
    case TaskType::CenterOfMassVelocity:
    case TaskType::Posture: return kValueSet;
  }
  return 0;
}

std::atomic<uint64_t> g_next_ik_id{1};

}  // namespace

const char* to_string(IkStatus status) {
  switch (status) {
    case IkStatus::Converged: return "converged";
    case IkStatus::Stationary: return "stationary";
    case IkStatus::MaxIterations: return "max_iterations";
    case IkStatus::HardTasksRelaxed: return "hard_tasks_relaxed";
    case IkStatus::Failed: return "failed";
  }
  return "unknown";
}

const char* to_string(TaskType type) {
  switch (type) {
    case TaskType::FramePose: return "frame_pose";
    case TaskType::FramePosition: return "frame_position";
    case TaskType::FrameOrientation: return "frame_orientation";
    case TaskType::CenterOfMass: return "com";
    case TaskType::CenterOfMassVelocity: return "com_velocity";
    case TaskType::RelativePose: return "relative_pose";
    case TaskType::Posture: return "posture";
  }
  return "unknown";
}

WholeBodyIk::WholeBodyIk(const RobotModel& model, std::vector<TaskSpec> tasks, IkSettings settings,
                         const CollisionModel* collision)
    : model_(model), id_(g_next_ik_id.fetch_add(1)), tasks_(std::move(tasks)), settings_(std::move(settings)),
      collision_(collision) {
  if (tasks_.empty()) throw std::invalid_argument("WholeBodyIk: no task given");
  const IkSettings& cs = settings_;
  if (!std::isfinite(cs.collision_distance) || cs.collision_distance < 0.0)
    throw std::invalid_argument("IkSettings.collision_distance must be finite and >= 0 [m], got " +
                                std::to_string(cs.collision_distance));
  if (cs.collision_distance > 0.0) {
    if (!collision_)
      throw std::invalid_argument("IkSettings.collision_distance = " + std::to_string(cs.collision_distance) +
                                  " > 0 needs a CollisionModel given to the WholeBodyIk");
    if (!(cs.collision_margin >= 0.0 && cs.collision_margin < cs.collision_distance))
      throw std::invalid_argument("IkSettings.collision_margin must be in [0, collision_distance = " +
                                  std::to_string(cs.collision_distance) + ") [m], got " + std::to_string(cs.collision_margin));
    if (cs.collision_rows < 1)
      throw std::invalid_argument("IkSettings.collision_rows must be >= 1, got " + std::to_string(cs.collision_rows));
  }
  if (collision_) {
    if (collision_->nbodies != model_.nbodies || collision_->body_names != model_.body_names)
      throw std::invalid_argument("WholeBodyIk: the CollisionModel was built for another robot ('" +
                                  collision_->robot_name + "', " + std::to_string(collision_->nbodies) +
                                  " bodies; the model has " + std::to_string(model_.nbodies) + ")");
    for (int b = 0; b < model_.nbodies; ++b) body_frames_.push_back(model_.frame_id(model_.body_names[b]));
  }
  const int nv = model_.nv;
  for (size_t t = 0; t < tasks_.size(); ++t) {
    TaskSpec& task = tasks_[t];
    const std::string where = "IK task " + std::to_string(t) + " '" + task.name + "'";
    for (size_t u = 0; u < t; ++u)
      if (tasks_[u].name == task.name) throw std::invalid_argument(where + ": duplicate task name");
    int rows = 0;
    switch (task.type) {
      case TaskType::FramePose:
      case TaskType::RelativePose: rows = 6; break;
      case TaskType::FramePosition:
      case TaskType::FrameOrientation:
      case TaskType::CenterOfMass:
      case TaskType::CenterOfMassVelocity: rows = 3; break;
      case TaskType::Posture: rows = model_.njoints; break;
    }
    auto frame_of = [&](const std::string& name, const char* field) {
      try {
        return model_.frame_id(name);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(where + ": " + field + ": " + e.what());
      }
    };
    int frame = -1, reference = -1;
    if (is_frame_task(task.type) || task.type == TaskType::RelativePose) frame = frame_of(task.frame, "frame");
    if (task.type == TaskType::RelativePose) {
      reference = frame_of(task.reference_frame, "reference_frame");
      if (reference == frame) throw std::invalid_argument(where + ": frame and reference_frame are the same");
    }
    if (task.weight.size() == 0) task.weight = Eigen::VectorXd::Ones(1);
    if (task.weight.size() == 1) task.weight = Eigen::VectorXd::Constant(rows, task.weight[0]);
    if (task.weight.size() != rows)
      throw std::invalid_argument(where + ": weight has " + std::to_string(task.weight.size()) + " entries, expected 1 or " +
                                  std::to_string(rows));
    for (int r = 0; r < rows; ++r)
      if (!(task.weight[r] >= 0.0) || !std::isfinite(task.weight[r]))
        throw std::invalid_argument(where + ": weight[" + std::to_string(r) + "] = " + std::to_string(task.weight[r]) +
                                    " must be finite and >= 0");
    if (task.hard.empty()) task.hard.assign(rows, false);
    if (task.hard.size() == 1) task.hard.assign(rows, task.hard[0]);
    if (static_cast<int>(task.hard.size()) != rows)
      throw std::invalid_argument(where + ": hard has " + std::to_string(task.hard.size()) + " entries, expected 1 or " +
                                  std::to_string(rows));
    if (task.type == TaskType::Posture && std::count(task.hard.begin(), task.hard.end(), true))
      throw std::invalid_argument(where + ": a posture task cannot be hard");
    if (!(task.tolerance > 0.0)) throw std::invalid_argument(where + ": tolerance must be positive");
    rows_.push_back(rows);
    frames_.push_back(frame);
    reference_frames_.push_back(reference);
    if (task.type != TaskType::Posture) max_hard_rows_ += rows;
    // Velocity columns the task's rows can touch.
    std::vector<int> columns;
    if (frame >= 0) columns = model_.jacobian_columns(frame);
    if (reference >= 0) {
      const auto& c = model_.jacobian_columns(reference);
      columns.insert(columns.end(), c.begin(), c.end());
    }
    if (is_com_task(task.type))
      for (int c = 0; c < nv; ++c) columns.push_back(c);
    std::sort(columns.begin(), columns.end());
    columns.erase(std::unique(columns.begin(), columns.end()), columns.end());
    columns_.push_back(std::move(columns));
  }
  if (!(settings_.damping > 0.0) || !(settings_.damping_min > 0.0))
    throw std::invalid_argument("IK settings: damping and damping_min must be > 0 (strictly convex QP)");
  if (!(settings_.max_step > 0.0)) throw std::invalid_argument("IK settings: max_step must be > 0");
  if (settings_.max_iterations < 1) throw std::invalid_argument("IK settings: max_iterations must be >= 1");
  if (!(settings_.dt > 0.0) || !std::isfinite(settings_.dt)) throw std::invalid_argument("IK settings: dt must be > 0");
  // The base is unbounded and moves every frame rigidly (its 6 x 6 Jacobian block is
  // [I, -S(p - p_base); 0, I], det 1), so a hard frame pose fixes the base velocity given the
  // joint velocities exactly: the QP loses 6 variables and 6 equality rows (cold QP 28 -> 18 us,
  // docs/benchmarks.md). Which pose does it is decided per build_qp from the runtime flags, so
  // the columns are prepared here for every frame pose task.
  const size_t T = tasks_.size();
  base_task_joints_.assign(T, {});
  joint_qp_columns_.assign(T, {});
  for (size_t b = 0; b < T; ++b) {
    if (tasks_[b].type != TaskType::FramePose) continue;
    for (int c : model_.jacobian_columns(frames_[b]))
      if (c >= 6) base_task_joints_[b].push_back(c - 6);
    joint_qp_columns_[b].resize(T);
    for (size_t t = 0; t < T; ++t) {
      std::vector<int>& columns = joint_qp_columns_[b][t];
      if (tasks_[t].type == TaskType::Posture) continue;
      for (int c : columns_[t])
        if (c >= 6) columns.push_back(c - 6);
      columns.insert(columns.end(), base_task_joints_[b].begin(), base_task_joints_[b].end());
      std::sort(columns.begin(), columns.end());
      columns.erase(std::unique(columns.begin(), columns.end()), columns.end());
    }
  }
  lower_ = settings_.lower_limits.size() ? settings_.lower_limits : model_.lower_limits;
  upper_ = settings_.upper_limits.size() ? settings_.upper_limits : model_.upper_limits;
  if (lower_.size() != model_.njoints || upper_.size() != model_.njoints)
    throw std::invalid_argument("IK settings: lower_limits/upper_limits must have njoints = " + std::to_string(model_.njoints) +
                                " entries");
  for (int j = 0; j < model_.njoints; ++j)
    if (!(lower_[j] <= upper_[j]))
      throw std::invalid_argument("IK settings: joint '" + model_.joint_names[j] + "' has lower limit above upper limit");
}

int WholeBodyIk::task_id(const std::string& name) const {
  for (size_t t = 0; t < tasks_.size(); ++t)
    if (tasks_[t].name == name) return static_cast<int>(t);
  std::string names;
  for (const auto& t : tasks_) names += (names.empty() ? "" : ", ") + t.name;
  throw std::invalid_argument("unknown IK task '" + name + "' (tasks: " + names + ")");
}

void WholeBodyIk::check_data(const IkData& data) const {
  if (data.ik_id != id_)
    throw std::invalid_argument("IkData was created by another WholeBodyIk (IK #" + std::to_string(data.ik_id) +
                                ", this is IK #" + std::to_string(id_) + "): use this ik's create_data()");
}

int WholeBodyIk::check_task(int task) const {
  if (task < 0 || task >= static_cast<int>(tasks_.size()))
    throw std::invalid_argument("IK task index " + std::to_string(task) + " out of range (0.." +
                                std::to_string(tasks_.size() - 1) + ")");
  return task;
}

int WholeBodyIk::base_elimination_task(const IkData& data) const {
  check_data(data);
  for (size_t t = 0; t < tasks_.size(); ++t) {
    if (tasks_[t].type != TaskType::FramePose || !data.active[t]) continue;
    const auto& h = data.hard[t];
    if (std::all_of(h.begin(), h.end(), [](bool x) { return x; })) return static_cast<int>(t);
  }
  return -1;
}

IkData::IkData(const WholeBodyIk& ik)
    : ik_id(ik.id()),
      target_position(ik.tasks().size(), Eigen::Vector3d::Zero()),
      target_orientation(ik.tasks().size(), Quat(1.0, 0.0, 0.0, 0.0)),
      target_velocity(ik.tasks().size(), Eigen::Vector3d::Zero()),
      target_posture(Eigen::VectorXd::Zero(ik.model().njoints)),
      robot(ik.model().create_data()),
      qp(ik.model().nv, std::max(1, ik.max_hard_rows()), ik.settings().collision_distance > 0.0 ? ik.settings().collision_rows : 0),
      qp_joints(ik.model().njoints, std::max(1, ik.max_hard_rows() - 6),
                ik.settings().collision_distance > 0.0 ? ik.settings().collision_rows : 0),
      H(ik.model().nv, ik.model().nv),
      A(std::max(1, ik.max_hard_rows()), ik.model().nv),
      g(ik.model().nv),
      b(std::max(1, ik.max_hard_rows())),
      lower(ik.model().nv),
      upper(ik.model().nv),
      x_qp(ik.model().nv),
      dq(ik.model().nv),
      q(ik.model().nq),
      q_start(ik.model().nq),
      q_trial(ik.model().nq),
      error(std::max(ik.model().njoints, 6)),
      base_from_joints(6, ik.model().njoints),
      task_row(ik.model().nv),
      J(6, ik.model().nv),
      J_reference(6, ik.model().nv),
      J_task(6, ik.model().nv),
      J_com(3, ik.model().nv),
      C(std::max(1, ik.settings().collision_rows), ik.model().nv),
      d(std::max(1, ik.settings().collision_rows)) {
  collision = IkCollisionScratch(ik.collision_model());
  for (const TaskSpec& t : ik.tasks()) {
    weight.push_back(t.weight);
    hard.push_back(t.hard);
    active.push_back(t.active ? 1 : 0);
  }
  targets_set.assign(ik.tasks().size(), 0);
  q_start = ik.model().neutral();
  previous_active.reserve(2 * ik.model().nv + ik.max_hard_rows());
  result.residuals = Eigen::VectorXd::Zero(ik.tasks().size());
  result.unmet_tasks.reserve(ik.tasks().size());
  result.active_limits.reserve(ik.model().njoints);
}

void WholeBodyIk::set_target(IkData& data, int task, const Eigen::Vector3d& position, const Quat& orientation) const {
  check_data(data);
  set_position_target(data, task, position);
  set_orientation_target(data, task, orientation);
}

void WholeBodyIk::set_position_target(IkData& data, int task, const Eigen::Vector3d& position) const {
  check_data(data);
  check_task(task);
  if (!(targets_needed(tasks_[task].type) & kPositionSet))
    throw std::invalid_argument("IK task '" + tasks_[task].name + "' (" + to_string(tasks_[task].type) +
                                ") takes no position target");
  if (!position.allFinite())
    throw std::invalid_argument("IK task '" + tasks_[task].name + "': position target is not finite");
  data.target_position[task] = position;
  data.targets_set[task] |= kPositionSet;
}

void WholeBodyIk::set_orientation_target(IkData& data, int task, const Quat& orientation) const {
  check_data(data);
  check_task(task);
  if (!(targets_needed(tasks_[task].type) & kOrientationSet))
    throw std::invalid_argument("IK task '" + tasks_[task].name + "' (" + to_string(tasks_[task].type) +
                                ") takes no orientation target");
  if (!orientation.allFinite() || std::abs(orientation.norm() - 1.0) > 1e-6)
    throw std::invalid_argument("IK task '" + tasks_[task].name +
                                "': orientation target must be a finite unit quaternion (w, x, y, z), norm " +
                                std::to_string(orientation.norm()));
  data.target_orientation[task] = orientation / orientation.norm();
  data.targets_set[task] |= kOrientationSet;
}

void WholeBodyIk::set_velocity_target(IkData& data, int task, const Eigen::Vector3d& velocity) const {
  check_data(data);
  check_task(task);
  if (tasks_[task].type != TaskType::CenterOfMassVelocity)
    throw std::invalid_argument("IK task '" + tasks_[task].name + "': a velocity target needs a com_velocity task, not " +
                                to_string(tasks_[task].type));
  if (!velocity.allFinite()) throw std::invalid_argument("IK task '" + tasks_[task].name + "': velocity target is not finite");
  data.target_velocity[task] = velocity;
  data.targets_set[task] |= kValueSet;
}

void WholeBodyIk::set_posture_target(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& posture) const {
  check_data(data);
  if (posture.size() != model_.njoints || !posture.allFinite())
    throw std::invalid_argument("IK posture target must be finite with njoints = " + std::to_string(model_.njoints) +
                                " entries, got " + std::to_string(posture.size()));
  data.target_posture = posture;
  for (size_t t = 0; t < tasks_.size(); ++t)
    if (tasks_[t].type == TaskType::Posture) data.targets_set[t] |= kValueSet;
}

void WholeBodyIk::set_weight(IkData& data, int task, const Eigen::Ref<const Eigen::VectorXd>& weight) const {
  check_data(data);
  check_task(task);
  const int rows = rows_[task];
  auto where = [&] { return "IK task '" + tasks_[task].name + "': weight"; };  // built only on error: no allocation
  if (weight.size() != 1 && weight.size() != rows)
    throw std::invalid_argument(where() + " has " + std::to_string(weight.size()) + " entries, expected 1 or " +
                                std::to_string(rows));
  for (Eigen::Index r = 0; r < weight.size(); ++r)
    if (!(weight[r] >= 0.0) || !std::isfinite(weight[r]))
      throw std::invalid_argument(where() + "[" + std::to_string(r) + "] = " + std::to_string(weight[r]) +
                                  " must be finite and >= 0");
  if (weight.size() == 1) data.weight[task].setConstant(weight[0]);
  else data.weight[task] = weight;
}

void WholeBodyIk::set_hard(IkData& data, int task, bool hard) const {
  check_data(data);
  check_task(task);
  for (int r = 0; r < rows_[task]; ++r) set_hard_row(data, task, r, hard);
}

void WholeBodyIk::set_hard_row(IkData& data, int task, int row, bool hard) const {
  check_data(data);
  check_task(task);
  if (row < 0 || row >= rows_[task])
    throw std::invalid_argument("IK task '" + tasks_[task].name + "': row " + std::to_string(row) + " out of range (0.." +
                                std::to_string(rows_[task] - 1) + ")");
  if (hard && tasks_[task].type == TaskType::Posture)
    throw std::invalid_argument("IK task '" + tasks_[task].name + "': a posture task cannot be hard");
  data.hard[task][row] = hard;
}

void WholeBodyIk::set_active(IkData& data, int task, bool active) const {
  check_data(data);
  check_task(task);
  data.active[task] = active ? 1 : 0;
}

void WholeBodyIk::set_targets_from_configuration(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const {
  check_data(data);
  data.kinematics_valid = false;
  kinematics_at(data, q);
  const Eigen::Vector3d com = data.robot.com;
  for (size_t t = 0; t < tasks_.size(); ++t) {
    const TaskType type = tasks_[t].type;
    if (is_frame_task(type)) {
      const Eigen::Isometry3d T = frame_placement(model_, data.robot, frames_[t]);
      data.target_position[t] = T.translation();
      data.target_orientation[t] = quat_from_matrix(T.linear());
    } else if (type == TaskType::RelativePose) {
      const Eigen::Isometry3d T = frame_placement(model_, data.robot, frames_[t]);
      const Eigen::Isometry3d T_ref = frame_placement(model_, data.robot, reference_frames_[t]);
      const Eigen::Isometry3d rel = T_ref.inverse() * T;
      data.target_position[t] = rel.translation();
      data.target_orientation[t] = quat_from_matrix(rel.linear());
    } else if (type == TaskType::CenterOfMass) {
      data.target_position[t] = com;
    } else if (type == TaskType::CenterOfMassVelocity) {
      data.target_velocity[t].setZero();
    }
  }
  data.target_posture = q.tail(model_.njoints);
  for (size_t t = 0; t < tasks_.size(); ++t) data.targets_set[t] = targets_needed(tasks_[t].type);
}

void WholeBodyIk::task_error(IkData& data, int t, Eigen::Ref<Eigen::VectorXd> e, bool J_rows) const {
  const TaskType type = tasks_[t].type;
  auto& Jt = data.J_task;
  if (is_frame_task(type)) {
    const Eigen::Isometry3d T = frame_placement(model_, data.robot, frames_[t]);
    const Eigen::Vector3d dp = data.target_position[t] - T.translation();
    const Eigen::Vector3d dr = rotation_log(quat_to_matrix(data.target_orientation[t]) * T.linear().transpose());
    if (type == TaskType::FramePose) e << dp, dr;
    else if (type == TaskType::FramePosition) e = dp;
    else e = dr;
    if (!J_rows) return;
    frame_jacobian(model_, data.robot, frames_[t], data.J);
    // log(R_t (exp(w) R)') = log(exp(e) exp(-w)) = e - Jr^-1(e) w: exact orientation rows.
    const Eigen::Matrix3d Jr_inv = so3_right_jacobian_inverse(dr);
    const int o = type == TaskType::FrameOrientation ? 0 : 3;  // first orientation row
    for (int c : columns_[t]) {
      if (type != TaskType::FrameOrientation) Jt.block<3, 1>(0, c) = data.J.block<3, 1>(0, c);
      if (type != TaskType::FramePosition) Jt.block<3, 1>(o, c) = Jr_inv * data.J.block<3, 1>(3, c);
    }
  } else if (type == TaskType::RelativePose) {
    const Eigen::Isometry3d T = frame_placement(model_, data.robot, frames_[t]);
    const Eigen::Isometry3d T_ref = frame_placement(model_, data.robot, reference_frames_[t]);
    const Eigen::Vector3d p_rel = T_ref.linear() * data.target_position[t];  // target offset, world axes
    const Eigen::Vector3d dp = p_rel - (T.translation() - T_ref.translation());
    const Eigen::Vector3d dr =
        rotation_log(T_ref.linear() * quat_to_matrix(data.target_orientation[t]) * T.linear().transpose());
    e << dp, dr;
    if (!J_rows) return;
    frame_jacobian(model_, data.robot, frames_[t], data.J);
    frame_jacobian(model_, data.robot, reference_frames_[t], data.J_reference);
    // log(exp(w_ref) exp(e) exp(-w)) = e + Jr^-1(-e) w_ref - Jr^-1(e) w; d(R_ref p) = w_ref x R_ref p.
    const Eigen::Matrix3d Jr_inv = so3_right_jacobian_inverse(dr), Jl_inv = so3_right_jacobian_inverse(-dr);
    const Eigen::Matrix3d S = skew(p_rel);
    for (int c : columns_[t]) {
      const auto& Ja = data.J.col(c);
      const auto& Jb = data.J_reference.col(c);
      Jt.block<3, 1>(0, c) = Ja.head<3>() - Jb.head<3>() + S * Jb.tail<3>();
      Jt.block<3, 1>(3, c) = Jr_inv * Ja.tail<3>() - Jl_inv * Jb.tail<3>();
    }
  } else if (is_com_task(type)) {
    if (type == TaskType::CenterOfMass) e = data.target_position[t] - data.robot.com;
    else e = data.com_start + settings_.dt * data.target_velocity[t] - data.robot.com;
    if (!J_rows) return;
    com_jacobian(model_, data.robot, data.J_com);
    Jt.topRows<3>() = data.J_com;
  } else {
    e = data.target_posture - data.robot.q.tail(model_.njoints);  // Jacobian [0 I], used directly
  }
}

void WholeBodyIk::task_error_jacobian(IkData& data, int task, const Eigen::Ref<const Eigen::VectorXd>& q,
                                      Eigen::Ref<Eigen::VectorXd> error, Eigen::Ref<Eigen::MatrixXd> jacobian) const {
  check_data(data);
  check_task(task);
  const int rows = rows_[task], nv = model_.nv;
  if (error.size() != rows || jacobian.rows() != rows || jacobian.cols() != nv)
    throw std::invalid_argument("task_error_jacobian: error must have " + std::to_string(rows) + " entries and jacobian " +
                                std::to_string(rows) + " x " + std::to_string(nv));
  data.kinematics_valid = false;
  kinematics_at(data, q);
  jacobian.setZero();
  if (tasks_[task].type == TaskType::Posture) {
    task_error(data, task, error, false);
    jacobian.rightCols(model_.njoints).setIdentity();
    return;
  }
  data.J_task.setZero();
  task_error(data, task, error, true);
  jacobian = data.J_task.topRows(rows);
}

void WholeBodyIk::start(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start) const {
  check_data(data);
  check_configuration(model_, q_start);
  data.q_start = q_start;
  for (int j = 0; j < model_.njoints; ++j) data.q_start[7 + j] = std::clamp(data.q_start[7 + j], lower_[j], upper_[j]);
  data.kinematics_valid = false;  // data.robot may have been used elsewhere since the last solve
  kinematics_at(data, data.q_start);
  data.com_start = data.robot.com;
}

void WholeBodyIk::kinematics_at(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const {
  if (data.kinematics_valid && data.robot.q.size() == q.size() && data.robot.q == q) return;
  forward_kinematics(model_, data.robot, q);
  center_of_mass(model_, data.robot);
  data.kinematics_valid = true;
}

void WholeBodyIk::build_qp(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, bool hard_as_soft) const {
  check_data(data);
  const int nv = model_.nv, nj = model_.njoints;
  kinematics_at(data, q);
  // Base elimination (exact: the base has no bounds): the hard pose rows J_b dq_b + J_j dq_j = e
  // of the base task give dq_b = base_offset + base_from_joints dq_j with base_offset = J_b^-1 e,
  // base_from_joints = -J_b^-1 J_j; every other row a_b dq_b + a_j dq_j - e becomes
  // (a_j + a_b base_from_joints) dq_j - (e - a_b base_offset), a row over the joints alone.
  const int base = hard_as_soft ? -1 : base_elimination_task(data);
  const bool eliminate = base >= 0;
  data.base_task = base;
  data.base_eliminated = eliminate;
  const int n = eliminate ? nj : nv;
  const int first_joint = eliminate ? 0 : 6;  // QP variable of joint 0
  data.qp_variables = n;
  const std::vector<int> no_joints;
  const std::vector<int>& base_joints = eliminate ? base_task_joints_[base] : no_joints;
  if (eliminate) {
    auto e = data.error.head<6>();
    task_error(data, base, e, true);
    const Eigen::Matrix<double, 6, 6> J_base = data.J_task.leftCols<6>();
    const Eigen::PartialPivLU<Eigen::Matrix<double, 6, 6>> base_lu(J_base);  // fixed size: no allocation
    data.base_offset = base_lu.solve(Eigen::Matrix<double, 6, 1>(e));
    data.base_from_joints.setZero();
    for (int j : base_joints) data.base_from_joints.col(j) = -base_lu.solve(data.J_task.col(6 + j));
  }
  auto H = data.H.topLeftCorner(n, n);
  auto g = data.g.head(n);
  H.setZero();
  g.setZero();
  int h = 0;
  for (size_t t = 0; t < tasks_.size(); ++t) {
    const TaskSpec& task = tasks_[t];
    if (!data.active[t]) continue;
    const int rows = rows_[t];
    if (static_cast<int>(t) == base) continue;  // met exactly by dq_b
    const Eigen::VectorXd& weight = data.weight[t];
    const std::vector<bool>& hard = data.hard[t];
    auto e = data.error.head(rows);
    if (task.type == TaskType::Posture) {
      task_error(data, static_cast<int>(t), e, false);
      for (int j = 0; j < rows; ++j) {
        H(first_joint + j, first_joint + j) += weight[j];
        g(first_joint + j) -= weight[j] * e[j];
      }
      continue;
    }
    task_error(data, static_cast<int>(t), e, true);
    // The QP variables the task's rows can touch.
    const std::vector<int>& columns = eliminate ? joint_qp_columns_[base][t] : columns_[t];
    const int ncols = static_cast<int>(columns.size());
    const auto& Jt = data.J_task;
    auto a = data.task_row.head(n);  // the row in QP variables (only its `columns` are used)
    for (int r = 0; r < rows; ++r) {
      double e_r = e[r];
      if (eliminate) {
        // a(j) = J(r, 6 + j) on the task's own joints (0 elsewhere), plus the base's share
        for (int k = 0; k < ncols; ++k) a(columns[k]) = 0.0;
        for (int c : columns_[t])
          if (c >= 6) a(c - 6) = Jt(r, c);
        Eigen::Matrix<double, 6, 1> a_base;
        for (int k = 0; k < 6; ++k) a_base(k) = Jt(r, k);
        for (int j : base_joints) a(j) += a_base.dot(data.base_from_joints.col(j));
        e_r -= a_base.dot(data.base_offset);
      } else {
        for (int k = 0; k < ncols; ++k) a(columns[k]) = Jt(r, columns[k]);
      }
      if (hard[r] && !hard_as_soft) {
        for (int c = 0; c < n; ++c) data.A(h, c) = 0.0;
        for (int k = 0; k < ncols; ++k) data.A(h, columns[k]) = a(columns[k]);
        data.b(h) = e_r;
        ++h;
        continue;
      }
      const double w = hard[r] ? settings_.hard_weight_fallback : weight[r];
      if (w == 0.0) continue;
      for (int k1 = 0; k1 < ncols; ++k1) {
        const int c1 = columns[k1];
        const double wa = w * a(c1);
        if (wa == 0.0) continue;
        g(c1) -= wa * e_r;
        for (int k = 0; k < ncols; ++k) H(columns[k], c1) += wa * a(columns[k]);
      }
    }
  }
  data.hard_rows = h;
  collision_rows(data, eliminate, n);
  H.diagonal().array() += data.damping;
  if (eliminate) {
    // The base's damping |dq_b|^2 = |base_offset + base_from_joints dq_j|^2, on the joints it
    // depends on (those of the base task).
    for (int j1 : base_joints) {
      const auto d1 = data.base_from_joints.col(j1);
      g(j1) += data.damping * d1.dot(data.base_offset);
      for (int j2 : base_joints) H(j2, j1) += data.damping * data.base_from_joints.col(j2).dot(d1);
    }
  } else {
    data.lower.head<6>().setConstant(-std::numeric_limits<double>::infinity());
    data.upper.head<6>().setConstant(std::numeric_limits<double>::infinity());
  }
  for (int j = 0; j < nj; ++j) {
    double lo = lower_[j], hi = upper_[j];
    if (settings_.velocity_limits) {
      const double reach = model_.velocity_limits[j] * settings_.dt;
      lo = std::max(lo, data.q_start[7 + j] - reach);
      hi = std::min(hi, data.q_start[7 + j] + reach);
    }
    data.lower[first_joint + j] = std::min(0.0, lo - q[7 + j]);
    data.upper[first_joint + j] = std::max(0.0, hi - q[7 + j]);
  }
}

void WholeBodyIk::collision_rows(IkData& data, bool eliminate, int n) const {
  data.collision_rows = 0;
  data.collision_inside_margin = false;
  if (!collision_ || !(settings_.collision_distance > 0.0)) return;
  min_distance(*collision_, *data.collision.data, model_, data.robot, settings_.collision_rows, settings_.collision_distance);
  const int nv = model_.nv, nj = model_.njoints;
  for (const PairDistance& pd : data.collision.data->closest) {
    if (!(pd.distance < settings_.collision_distance)) break;  // ascending: the rest are further
    // from a to b: apart, b's witness minus a's; in contact, a's deepest point lies in b's side
    const Eigen::Vector3d gap = pd.distance >= 0.0 ? Eigen::Vector3d(pd.world_p_b - pd.world_p_a)
                                                   : Eigen::Vector3d(pd.world_p_a - pd.world_p_b);
    const double length = gap.norm();
    if (!(length > 1e-9)) continue;  // touching: no direction to keep them apart along
    const Eigen::Vector3d dir = gap / length;
    // d' = n.(v_b(p_b) - v_a(p_a)), v(p) = v_o + w x (p - o) and n.(w x r) = (r x n).w
    auto a = data.task_row.head(nv);
    a.setZero();
    for (int side = 0; side < 2; ++side) {
      const int body = side == 0 ? pd.body_a : pd.body_b;
      const int f = body_frames_[body];
      frame_jacobian(model_, data.robot, f, data.J);
      const Eigen::Vector3d r = (side == 0 ? pd.world_p_a : pd.world_p_b) - frame_position(model_, data.robot, f);
      const Eigen::Vector3d rn = r.cross(dir);
      const double sign = side == 0 ? -1.0 : 1.0;
      for (int c : model_.jacobian_columns(f))
        a(c) += sign * (dir.dot(data.J.block<3, 1>(0, c)) + rn.dot(data.J.block<3, 1>(3, c)));
    }
    const int k = data.collision_rows;
    double rhs = settings_.collision_margin - pd.distance;
    if (eliminate) {  // dq_b = base_offset + base_from_joints dq_j, as for the task rows
      const Eigen::Matrix<double, 6, 1> a_base = a.head<6>();
      for (int j = 0; j < nj; ++j) data.C(k, j) = a(6 + j) + a_base.dot(data.base_from_joints.col(j));
      rhs -= a_base.dot(data.base_offset);
    } else {
      data.C.row(k).head(n) = a.head(n);
    }
    data.d(k) = rhs;
    ++data.collision_rows;
    data.collision_inside_margin = data.collision_inside_margin || pd.distance < settings_.collision_margin;
  }
}

void WholeBodyIk::expand_qp_solution(IkData& data) const {
  const int nj = model_.njoints;
  if (data.base_eliminated) {
    data.dq.tail(nj) = data.x_qp.head(nj);
    data.dq.head<6>() = data.base_offset;
    for (int j : base_task_joints_[data.base_task]) data.dq.head<6>() += data.x_qp(j) * data.base_from_joints.col(j);
  } else {
    data.dq = data.x_qp;
  }
}

double WholeBodyIk::merit(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, bool collision) const {
  kinematics_at(data, q);
  double m = 0.0;
  if (collision) {  // the pair distance rows' violation, weighted as the hard rows'
    min_distance(*collision_, *data.collision.data, model_, data.robot, settings_.collision_rows, settings_.collision_margin);
    for (const PairDistance& pd : data.collision.data->closest)
      m += kHardPenalty * std::max(0.0, settings_.collision_margin - pd.distance);
  }
  for (size_t t = 0; t < tasks_.size(); ++t) {
    if (!data.active[t]) continue;
    auto e = data.error.head(rows_[t]);
    task_error(data, static_cast<int>(t), e, false);
    for (int r = 0; r < rows_[t]; ++r)
      m += data.hard[t][r] ? kHardPenalty * std::abs(e[r]) : data.weight[t][r] * e[r] * e[r];
  }
  return m;
}

void WholeBodyIk::residuals(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, IkResult& result) const {
  kinematics_at(data, q);
  result.hard_met = true;
  result.hard_residual = 0.0;
  result.unmet_tasks.clear();
  for (size_t t = 0; t < tasks_.size(); ++t) {
    result.residuals[t] = 0.0;  // inactive tasks: 0, never unmet
    if (!data.active[t]) continue;
    auto e = data.error.head(rows_[t]);
    task_error(data, static_cast<int>(t), e, false);
    result.residuals[t] = e.norm();
    for (int r = 0; r < rows_[t]; ++r)
      if (data.hard[t][r]) result.hard_residual = std::max(result.hard_residual, std::abs(e[r]));
    if (result.hard_residual > kHardTolerance) result.hard_met = false;
    if (result.residuals[t] > tasks_[t].tolerance) result.unmet_tasks.push_back(static_cast<int>(t));
  }
  result.active_limits.clear();
  for (int j = 0; j < model_.njoints; ++j)
    if (q[7 + j] <= lower_[j] + 1e-9 || q[7 + j] >= upper_[j] - 1e-9) result.active_limits.push_back(j);
}

const IkResult& WholeBodyIk::solve(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start,
                                   Eigen::Ref<Eigen::VectorXd> q_out) const {
  check_data(data);
  if (q_out.size() != model_.nq) throw std::invalid_argument("IK solve: q_out must have size nq");
  check_data(data);
  for (size_t t = 0; t < tasks_.size(); ++t) {
    const unsigned char need = targets_needed(tasks_[t].type);
    if (data.active[t] && (data.targets_set[t] & need) != need) {
      const unsigned char missing = need & ~data.targets_set[t];
      throw std::invalid_argument(
          "IK solve: task '" + tasks_[t].name + "' has no " +
          std::string(missing & kPositionSet ? (missing & kOrientationSet ? "position and orientation" : "position")
                      : missing & kOrientationSet ? "orientation"
                      : tasks_[t].type == TaskType::Posture ? "posture" : "velocity") +
          " target: set it (set_target, set_velocity_target) or all of them (set_targets_from_configuration), "
          "or make the task inactive");
    }
  }
  start(data, q_start);
  IkResult& result = data.result;
  result.iterations = 0;
  result.qp_iterations = 0;
  result.collision_rows = 0;
  result.collision_rows_dropped = false;
  data.q = data.q_start;
  bool relaxed = false, converged = false;
  data.damping = settings_.damping;
  double current_merit = merit(data, data.q);
  int stalled = 0;  // consecutive iterations that lowered the merit by (relatively) nothing
  for (int it = 0; it < settings_.max_iterations; ++it) {
    double merit_before = current_merit;
    build_qp(data, data.q, relaxed);
    int qp_iterations = 0;
    auto solve_once = [&] {
      const int n = data.qp_variables, h = data.hard_rows;
      // A warm start indexes the constraints of the QP it came from (base task, hard rows).
      if (data.previous_base_task != data.base_task || data.previous_hard_rows != h) data.previous_active.clear();
      data.previous_base_task = data.base_task;
      data.previous_hard_rows = h;
      QpWorkspace& workspace = data.base_eliminated ? data.qp_joints : data.qp;
      // H = J'WJ + damping I is symmetric by construction: the symmetry check is skipped.
      const int p = data.collision_rows;
      const QpStatus s = solve_qp_symmetric(data.H.topLeftCorner(n, n), data.g.head(n), data.A.topLeftCorner(h, n), data.b.head(h),
                                            data.C.topLeftCorner(p, n), data.d.head(p), data.lower.head(n), data.upper.head(n),
                                            workspace, data.x_qp.head(n), &data.previous_active);
      qp_iterations = workspace.iterations;
      if (s == QpStatus::Optimal) data.previous_active = workspace.active;
      return s;
    };
    QpStatus status = solve_once();
    // Pair distance rows that cannot hold with the hard rows and limits are left out first (the
    // caller's collision check still sees the result), before the hard tasks are made soft.
    auto without_collision_rows = [&] {
      if (status != QpStatus::Infeasible || data.collision_rows == 0) return;
      data.collision_rows = 0;
      result.collision_rows_dropped = true;
      status = solve_once();
    };
    without_collision_rows();
    if (status == QpStatus::Infeasible && !relaxed) {
      relaxed = true;  // hard tasks conflict with the limits: best effort with them soft
      build_qp(data, data.q, relaxed);
      status = solve_once();
      without_collision_rows();
    }
    result.collision_rows = data.collision_rows;
    result.qp_iterations += qp_iterations;
    ++result.iterations;
    if (status == QpStatus::Optimal) expand_qp_solution(data);
    if (status != QpStatus::Optimal || !data.dq.allFinite()) {
      result.status = IkStatus::Failed;
      q_out = data.q_start;  // safe, known posture: where we started, within limits
      residuals(data, q_out, result);
      return result;
    }
    // Trust region by scaling (not by bounds, which would make most of them active and the QP
    // slow): the bounds contain 0, so a shortened step stays within the joint limits.
    double step = data.dq.cwiseAbs().maxCoeff();
    if (step > settings_.max_step) {
      data.dq *= settings_.max_step / step;
      step = settings_.max_step;
    }
    // Backtracking on the merit along the Gauss-Newton direction; short steps are always taken.
    // With a row's pair inside the margin at the start, the merit counts the rows' violation too
    // (else it would refuse a step out of a collision that the targets pull into). Rows that all
    // hold at the start hold along the whole (linearised) step: the plain merit serves.
    const bool collision_merit = data.collision_rows > 0 && data.collision_inside_margin;
    if (collision_merit) merit_before = current_merit = merit(data, data.q, true);
    bool accepted = false;
    for (double alpha = 1.0; alpha >= 0.125; alpha *= 0.5) {
      integrate(model_, data.q, data.dq, alpha, data.q_trial);
      for (int j = 0; j < model_.njoints; ++j) data.q_trial[7 + j] = std::clamp(data.q_trial[7 + j], lower_[j], upper_[j]);
      const double trial_merit = merit(data, data.q_trial, collision_merit);
      if (trial_merit <= current_merit || alpha * step < kAlwaysAcceptStep) {
        current_merit = trial_merit;
        accepted = true;
        break;
      }
    }
    data.q = data.q_trial;  // the shortest trial when none lowered the merit
    if (!accepted) current_merit = merit(data, data.q, collision_merit);
    data.damping = accepted ? std::max(settings_.damping_min, data.damping * 0.3) : std::min(1e6, data.damping * 10.0);
    if (step < settings_.step_tolerance) {
      converged = true;
      break;
    }
    // A merit that stopped falling is a stationary point too (an unreachable target keeps the
    // damped steps from vanishing): three such iterations end the solve.
    stalled = merit_before - current_merit <= kStallRelative * merit_before ? stalled + 1 : 0;
    if (stalled >= 3) {
      converged = true;
      break;
    }
  }
  q_out = data.q;
  residuals(data, q_out, result);
  result.status = relaxed     ? IkStatus::HardTasksRelaxed
                  : !converged ? IkStatus::MaxIterations
                  : result.unmet_tasks.empty() ? IkStatus::Converged
                                               : IkStatus::Stationary;
  return result;
}

std::vector<TaskSpec> default_humanoid_tasks(const std::string& pelvis, const std::string& torso, const std::string& head,
                                             const std::string& left_foot, const std::string& right_foot,
                                             const std::string& left_hand, const std::string& right_hand,
                                             double posture_weight) {
  // Weights of the reference code (reference-facts.md): hard CoM x/y and feet, 0.01 CoM z,
  // pelvis, torso and head orientation, 1.0 hands.
  auto task = [](std::string name, TaskType type, std::string frame, Eigen::VectorXd weight, std::vector<bool> hard) {
    TaskSpec t;
    t.name = std::move(name);
    t.type = type;
    t.frame = std::move(frame);
    t.weight = std::move(weight);
    t.hard = std::move(hard);
    return t;
  };
  auto w = [](double v) { return Eigen::VectorXd::Constant(1, v); };
  std::vector<TaskSpec> tasks;
  tasks.push_back(task("com", TaskType::CenterOfMass, "", Eigen::Vector3d(1.0, 1.0, 0.01), {true, true, false}));
  tasks.push_back(task("pelvis", TaskType::FrameOrientation, pelvis, w(0.01), {false}));
  tasks.push_back(task("left_foot", TaskType::FramePose, left_foot, w(1.0), {true}));
  tasks.push_back(task("right_foot", TaskType::FramePose, right_foot, w(1.0), {true}));
  tasks.push_back(task("left_hand", TaskType::FramePose, left_hand, w(1.0), {false}));
  tasks.push_back(task("right_hand", TaskType::FramePose, right_hand, w(1.0), {false}));
  tasks.push_back(task("torso", TaskType::FrameOrientation, torso, w(0.01), {false}));
  tasks.push_back(task("head", TaskType::FrameOrientation, head, w(0.01), {false}));
  if (posture_weight > 0.0) tasks.push_back(task("posture", TaskType::Posture, "", w(posture_weight), {false}));
  return tasks;
}

}  // namespace dshumanoid
