#include "dshumanoid/ik/whole_body_ik.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

#include "dshumanoid/model/kinematics.hpp"

namespace dshumanoid {
namespace {

constexpr double kHardTolerance = 1e-8;
// L1 penalty on hard-row errors in the step-acceptance merit (exact for multipliers below it).
constexpr double kHardPenalty = 10.0;
// Steps shorter than this are always taken: near the solution Gauss-Newton converges
// quadratically and the merit test would only stall it (Maratos effect).
constexpr double kAlwaysAcceptStep = 1e-3;

bool is_frame_task(TaskType t) {
  return t == TaskType::FramePose || t == TaskType::FramePosition || t == TaskType::FrameOrientation;
}

}  // namespace

const char* to_string(IkStatus status) {
  switch (status) {
    case IkStatus::Converged: return "converged";
    case IkStatus::MaxIterations: return "max_iterations";
    case IkStatus::HardTasksRelaxed: return "hard_tasks_relaxed";
    case IkStatus::Failed: return "failed";
  }
  return "unknown";
}

WholeBodyIk::WholeBodyIk(const RobotModel& model, std::vector<TaskSpec> tasks, IkSettings settings)
    : model_(model), tasks_(std::move(tasks)), settings_(std::move(settings)) {
  if (tasks_.empty()) throw std::invalid_argument("WholeBodyIk: no task given");
  for (size_t t = 0; t < tasks_.size(); ++t) {
    TaskSpec& task = tasks_[t];
    const std::string where = "IK task " + std::to_string(t) + " '" + task.name + "'";
    for (size_t u = 0; u < t; ++u)
      if (tasks_[u].name == task.name) throw std::invalid_argument(where + ": duplicate task name");
    int rows = 0;
    switch (task.type) {
      case TaskType::FramePose: rows = 6; break;
      case TaskType::FramePosition:
      case TaskType::FrameOrientation:
      case TaskType::CenterOfMass: rows = 3; break;
      case TaskType::Posture: rows = model_.njoints; break;
    }
    int frame = -1;
    if (is_frame_task(task.type)) {
      try {
        frame = model_.frame_id(task.frame);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(where + ": " + e.what());
      }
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
    total_hard_rows_ += static_cast<int>(std::count(task.hard.begin(), task.hard.end(), true));
  }
  if (!(settings_.damping > 0.0) || !(settings_.damping_min > 0.0))
    throw std::invalid_argument("IK settings: damping and damping_min must be > 0 (strictly convex QP)");
  if (!(settings_.max_step > 0.0)) throw std::invalid_argument("IK settings: max_step must be > 0");
  if (settings_.max_iterations < 1) throw std::invalid_argument("IK settings: max_iterations must be >= 1");
  if (settings_.velocity_limits && !(settings_.dt > 0.0)) throw std::invalid_argument("IK settings: dt must be > 0");
  // The base is unbounded and moves every frame rigidly (its 6 x 6 Jacobian block is
  // [I, -S(p - p_base); 0, I], det 1), so a hard frame pose fixes the base velocity given the
  // joint velocities exactly: the QP loses 6 variables and 6 equality rows (cold QP 28 -> 18 us,
  // docs/benchmarks.md).
  for (size_t t = 0; t < tasks_.size() && base_task_ < 0; ++t)
    if (tasks_[t].type == TaskType::FramePose && std::count(tasks_[t].hard.begin(), tasks_[t].hard.end(), true) == 6)
      base_task_ = static_cast<int>(t);
  if (base_task_ >= 0)
    for (int c : model_.jacobian_columns(frames_[base_task_]))
      if (c >= 6) base_task_joints_.push_back(c - 6);
  joint_qp_columns_.resize(tasks_.size());
  for (size_t t = 0; t < tasks_.size(); ++t) {
    std::vector<int>& columns = joint_qp_columns_[t];
    if (!is_frame_task(tasks_[t].type)) {
      for (int j = 0; j < model_.njoints; ++j) columns.push_back(j);
      continue;
    }
    for (int c : model_.jacobian_columns(frames_[t]))
      if (c >= 6) columns.push_back(c - 6);
    columns.insert(columns.end(), base_task_joints_.begin(), base_task_joints_.end());
    std::sort(columns.begin(), columns.end());
    columns.erase(std::unique(columns.begin(), columns.end()), columns.end());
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

IkData::IkData(const WholeBodyIk& ik)
    : target_position(ik.tasks().size(), Eigen::Vector3d::Zero()),
      target_orientation(ik.tasks().size(), Quat(1.0, 0.0, 0.0, 0.0)),
      target_posture(Eigen::VectorXd::Zero(ik.model().njoints)),
      robot(ik.model().create_data()),
      qp(ik.model().nv, std::max(1, ik.total_hard_rows())),
      qp_joints(ik.base_elimination_task() >= 0 ? ik.model().njoints : 1, std::max(1, ik.total_hard_rows() - 6)),
      H(ik.model().nv, ik.model().nv),
      A(qp.m_max(), ik.model().nv),
      g(ik.model().nv),
      b(qp.m_max()),
      lower(ik.model().nv),
      upper(ik.model().nv),
      x_qp(ik.model().nv),
      dq(ik.model().nv),
      q(ik.model().nq),
      q_start(ik.model().nq),
      q_trial(ik.model().nq),
      error(ik.model().njoints + 6),
      base_from_joints(6, ik.model().njoints),
      task_row(ik.model().nv),
      J(6, ik.model().nv),
      J_com(3, ik.model().nv) {
  previous_active.reserve(2 * ik.model().nv);
  result.residuals = Eigen::VectorXd::Zero(ik.tasks().size());
  result.unmet_tasks.reserve(ik.tasks().size());
  result.active_limits.reserve(ik.model().njoints);
}

void WholeBodyIk::set_target(IkData& data, int task, const Eigen::Vector3d& position, const Quat& orientation) const {
  set_position_target(data, task, position);
  set_orientation_target(data, task, orientation);
}

void WholeBodyIk::set_position_target(IkData& data, int task, const Eigen::Vector3d& position) const {
  if (task < 0 || task >= static_cast<int>(tasks_.size())) throw std::invalid_argument("IK task index out of range");
  if (!position.allFinite())
    throw std::invalid_argument("IK task '" + tasks_[task].name + "': position target is not finite");
  data.target_position[task] = position;
}

void WholeBodyIk::set_orientation_target(IkData& data, int task, const Quat& orientation) const {
  if (task < 0 || task >= static_cast<int>(tasks_.size())) throw std::invalid_argument("IK task index out of range");
  if (!orientation.allFinite() || std::abs(orientation.norm() - 1.0) > 1e-6)
    throw std::invalid_argument("IK task '" + tasks_[task].name +
                                "': orientation target must be a finite unit quaternion (w, x, y, z), norm " +
                                std::to_string(orientation.norm()));
  data.target_orientation[task] = orientation / orientation.norm();
}

void WholeBodyIk::set_targets_from_configuration(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const {
  forward_kinematics(model_, data.robot, q);
  for (size_t t = 0; t < tasks_.size(); ++t) {
    if (is_frame_task(tasks_[t].type)) {
      const Eigen::Isometry3d T = frame_placement(model_, data.robot, frames_[t]);
      data.target_position[t] = T.translation();
      data.target_orientation[t] = quat_from_matrix(T.linear());
    } else if (tasks_[t].type == TaskType::CenterOfMass) {
      data.target_position[t] = center_of_mass(model_, data.robot);
    }
  }
  data.target_posture = q.tail(model_.njoints);
}

void WholeBodyIk::task_error(const IkData& data, int t, Eigen::Ref<Eigen::VectorXd> e) const {
  const TaskType type = tasks_[t].type;
  if (is_frame_task(type)) {
    const Eigen::Isometry3d T = frame_placement(model_, data.robot, frames_[t]);
    const Eigen::Vector3d dp = data.target_position[t] - T.translation();
    const Eigen::Vector3d dr = rotation_log(quat_to_matrix(data.target_orientation[t]) * T.linear().transpose());
    if (type == TaskType::FramePose) e << dp, dr;
    else if (type == TaskType::FramePosition) e = dp;
    else e = dr;
  } else if (type == TaskType::CenterOfMass) {
    e = data.target_position[t] - data.robot.com;
  } else {
    e = data.target_posture - data.robot.q.tail(model_.njoints);
  }
}

void WholeBodyIk::build_qp(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, bool hard_as_soft) const {
  const int nv = model_.nv, nj = model_.njoints;
  forward_kinematics(model_, data.robot, q);
  center_of_mass(model_, data.robot);
  // Base elimination (exact: the base has no bounds): the hard pose rows J_b dq_b + J_j dq_j = e
  // of base_task_ give dq_b = base_offset + base_from_joints dq_j with base_offset = J_b^-1 e,
  // base_from_joints = -J_b^-1 J_j; every other row a_b dq_b + a_j dq_j - e becomes
  // (a_j + a_b base_from_joints) dq_j - (e - a_b base_offset), a row over the joints alone.
  const bool eliminate = base_task_ >= 0 && !hard_as_soft;
  data.base_eliminated = eliminate;
  const int n = eliminate ? nj : nv;
  const int first_joint = eliminate ? 0 : 6;  // QP variable of joint 0
  data.qp_variables = n;
  if (eliminate) {
    auto e = data.error.head<6>();
    task_error(data, base_task_, e);
    frame_jacobian(model_, data.robot, frames_[base_task_], data.J);
    const Eigen::Matrix<double, 6, 6> J_base = data.J.leftCols<6>();
    const Eigen::PartialPivLU<Eigen::Matrix<double, 6, 6>> base_lu(J_base);  // fixed size: no allocation
    data.base_offset = base_lu.solve(Eigen::Matrix<double, 6, 1>(e));
    data.base_from_joints.setZero();
    for (int j : base_task_joints_) data.base_from_joints.col(j) = -base_lu.solve(data.J.col(6 + j));
  }
  auto H = data.H.topLeftCorner(n, n);
  auto g = data.g.head(n);
  H.setZero();
  g.setZero();
  int h = 0;
  for (size_t t = 0; t < tasks_.size(); ++t) {
    const TaskSpec& task = tasks_[t];
    const int rows = rows_[t];
    if (eliminate && static_cast<int>(t) == base_task_) continue;  // met exactly by dq_b
    auto e = data.error.head(rows);
    task_error(data, static_cast<int>(t), e);
    if (task.type == TaskType::Posture) {
      for (int j = 0; j < rows; ++j) {
        H(first_joint + j, first_joint + j) += task.weight[j];
        g(first_joint + j) -= task.weight[j] * e[j];
      }
      continue;
    }
    // Jacobian rows of this task and the QP variables they can touch.
    const double* J_rows;
    int row_offset = 0, stride = 0;
    const std::vector<int>* columns = nullptr;
    if (task.type == TaskType::CenterOfMass) {
      com_jacobian(model_, data.robot, data.J_com);
      J_rows = data.J_com.data();
      stride = 3;
    } else {
      frame_jacobian(model_, data.robot, frames_[t], data.J);
      J_rows = data.J.data();
      stride = 6;
      row_offset = task.type == TaskType::FrameOrientation ? 3 : 0;
      columns = eliminate ? &joint_qp_columns_[t] : &model_.jacobian_columns(frames_[t]);
    }
    auto Jrc = [&](int r, int c) { return J_rows[static_cast<size_t>(c) * stride + row_offset + r]; };
    const int ncols = columns ? static_cast<int>(columns->size()) : n;
    auto col = [&](int k) { return columns ? (*columns)[k] : k; };
    auto a = data.task_row.head(n);  // the row in QP variables (only its `columns` are used)
    for (int r = 0; r < rows; ++r) {
      double e_r = e[r];
      if (eliminate) {
        Eigen::Matrix<double, 6, 1> a_base;
        for (int k = 0; k < 6; ++k) a_base(k) = Jrc(r, k);
        for (int k = 0; k < ncols; ++k) a(col(k)) = Jrc(r, 6 + col(k));
        for (int j : base_task_joints_) a(j) += a_base.dot(data.base_from_joints.col(j));
        e_r -= a_base.dot(data.base_offset);
      } else {
        for (int k = 0; k < ncols; ++k) a(col(k)) = Jrc(r, col(k));
      }
      if (task.hard[r] && !hard_as_soft) {
        for (int c = 0; c < n; ++c) data.A(h, c) = 0.0;
        for (int k = 0; k < ncols; ++k) data.A(h, col(k)) = a(col(k));
        data.b(h) = e_r;
        ++h;
        continue;
      }
      const double w = task.hard[r] ? settings_.hard_weight_fallback : task.weight[r];
      if (w == 0.0) continue;
      for (int k1 = 0; k1 < ncols; ++k1) {
        const int c1 = col(k1);
        const double wa = w * a(c1);
        if (wa == 0.0) continue;
        g(c1) -= wa * e_r;
        for (int k = 0; k < ncols; ++k) H(col(k), c1) += wa * a(col(k));
      }
    }
  }
  data.hard_rows = h;
  H.diagonal().array() += data.damping;
  if (eliminate) {
    // The base's damping |dq_b|^2 = |base_offset + base_from_joints dq_j|^2, on the joints it
    // depends on (those of base_task_).
    for (int j1 : base_task_joints_) {
      const auto d1 = data.base_from_joints.col(j1);
      g(j1) += data.damping * d1.dot(data.base_offset);
      for (int j2 : base_task_joints_) H(j2, j1) += data.damping * data.base_from_joints.col(j2).dot(d1);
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

void WholeBodyIk::expand_qp_solution(IkData& data) const {
  const int nj = model_.njoints;
  if (data.base_eliminated) {
    data.dq.tail(nj) = data.x_qp.head(nj);
    data.dq.head<6>() = data.base_offset;
    for (int j : base_task_joints_) data.dq.head<6>() += data.x_qp(j) * data.base_from_joints.col(j);
  } else {
    data.dq = data.x_qp;
  }
}

double WholeBodyIk::merit(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const {
  forward_kinematics(model_, data.robot, q);
  center_of_mass(model_, data.robot);
  double m = 0.0;
  for (size_t t = 0; t < tasks_.size(); ++t) {
    auto e = data.error.head(rows_[t]);
    task_error(data, static_cast<int>(t), e);
    for (int r = 0; r < rows_[t]; ++r)
      m += tasks_[t].hard[r] ? kHardPenalty * std::abs(e[r]) : tasks_[t].weight[r] * e[r] * e[r];
  }
  return m;
}

void WholeBodyIk::residuals(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q, IkResult& result) const {
  forward_kinematics(model_, data.robot, q);
  center_of_mass(model_, data.robot);
  result.hard_met = true;
  result.hard_residual = 0.0;
  result.unmet_tasks.clear();
  for (size_t t = 0; t < tasks_.size(); ++t) {
    auto e = data.error.head(rows_[t]);
    task_error(data, static_cast<int>(t), e);
    result.residuals[t] = e.norm();
    for (int r = 0; r < rows_[t]; ++r)
      if (tasks_[t].hard[r]) result.hard_residual = std::max(result.hard_residual, std::abs(e[r]));
    if (result.hard_residual > kHardTolerance) result.hard_met = false;
    if (result.residuals[t] > tasks_[t].tolerance) result.unmet_tasks.push_back(static_cast<int>(t));
  }
  result.active_limits.clear();
  for (int j = 0; j < model_.njoints; ++j)
    if (q[7 + j] <= lower_[j] + 1e-9 || q[7 + j] >= upper_[j] - 1e-9) result.active_limits.push_back(j);
}

const IkResult& WholeBodyIk::solve(IkData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start,
                                   Eigen::Ref<Eigen::VectorXd> q_out) const {
  check_configuration(model_, q_start);
  if (q_out.size() != model_.nq) throw std::invalid_argument("IK solve: q_out must have size nq");
  IkResult& result = data.result;
  result.iterations = 0;
  result.qp_iterations = 0;
  data.q_start = q_start;
  data.q = q_start;
  for (int j = 0; j < model_.njoints; ++j) data.q[7 + j] = std::clamp(data.q[7 + j], lower_[j], upper_[j]);
  data.q_start = data.q;
  bool relaxed = false, converged = false;
  data.damping = settings_.damping;
  double current_merit = merit(data, data.q);
  for (int it = 0; it < settings_.max_iterations; ++it) {
    build_qp(data, data.q, relaxed);
    int qp_iterations = 0;
    auto solve_once = [&] {
      const int n = data.qp_variables, h = data.hard_rows;
      // A warm start indexes the variables of the QP it came from.
      if (data.previous_base_eliminated != data.base_eliminated) data.previous_active.clear();
      data.previous_base_eliminated = data.base_eliminated;
      QpWorkspace& workspace = data.base_eliminated ? data.qp_joints : data.qp;
      const QpStatus s = solve_qp(data.H.topLeftCorner(n, n), data.g.head(n), data.A.topLeftCorner(h, n), data.b.head(h),
                                  data.lower.head(n), data.upper.head(n), workspace, data.x_qp.head(n), &data.previous_active);
      qp_iterations = workspace.iterations;
      if (s == QpStatus::Optimal) data.previous_active = workspace.active;
      return s;
    };
    QpStatus status = solve_once();
    if (status == QpStatus::Infeasible && !relaxed) {
      relaxed = true;  // hard tasks conflict with the limits: best effort with them soft
      build_qp(data, data.q, relaxed);
      status = solve_once();
    }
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
    bool accepted = false;
    for (double alpha = 1.0; alpha >= 0.125; alpha *= 0.5) {
      integrate(model_, data.q, data.dq, alpha, data.q_trial);
      for (int j = 0; j < model_.njoints; ++j) data.q_trial[7 + j] = std::clamp(data.q_trial[7 + j], lower_[j], upper_[j]);
      const double trial_merit = merit(data, data.q_trial);
      if (trial_merit <= current_merit || alpha * step < kAlwaysAcceptStep) {
        current_merit = trial_merit;
        accepted = true;
        break;
      }
    }
    data.q = data.q_trial;  // the shortest trial when none lowered the merit
    if (!accepted) current_merit = merit(data, data.q);
    data.damping = accepted ? std::max(settings_.damping_min, data.damping * 0.3) : std::min(1e6, data.damping * 10.0);
    if (step < settings_.step_tolerance) {
      converged = true;
      break;
    }
  }
  q_out = data.q;
  residuals(data, q_out, result);
  result.status = relaxed ? IkStatus::HardTasksRelaxed : converged ? IkStatus::Converged : IkStatus::MaxIterations;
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
