#include "dshumanoid/ik/feasibility.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "dshumanoid/model/kinematics.hpp"

namespace dshumanoid {
namespace {

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

std::atomic<uint64_t> g_next_checker_id{1};

double segment_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

}  // namespace

double convex_hull_margin(std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& p,
                          std::vector<Eigen::Vector2d>& hull) {
  const size_t n = points.size();
  if (n < 3) throw std::invalid_argument("support polygon needs at least 3 points");
  // Andrew's monotone chain (counter-clockwise result in `hull`).
  std::vector<Eigen::Vector2d>& h = hull;
  h.resize(2 * n);
  std::vector<Eigen::Vector2d>& sorted_points = points;
  std::sort(sorted_points.begin(), sorted_points.end(),
            [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  size_t k = 0;
  for (size_t i = 0; i < n; ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], sorted_points[i]) <= 0.0) --k;
    h[k++] = sorted_points[i];
  }
  for (size_t i = n - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], sorted_points[i]) <= 0.0) --k;
    h[k++] = sorted_points[i];
  }
  const size_t m = k - 1;  // last point equals the first
  if (m < 3) throw std::invalid_argument("support polygon is degenerate (collinear contact points)");
  bool inside = true;
  double nearest = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < m; ++i) {
    const Eigen::Vector2d& a = h[i];
    const Eigen::Vector2d& b = h[i + 1];
    if (cross(a, b, p) < 0.0) inside = false;
    nearest = std::min(nearest, segment_distance(a, b, p));
  }
  return inside ? nearest : -nearest;
}

FeasibilityData::FeasibilityData(const FeasibilityChecker& checker, const Eigen::Ref<const Eigen::VectorXd>& q_reference)
    : checker_id(checker.id()), ik(checker.ik().create_data()), q(q_reference) {
  checker.ik().set_targets_from_configuration(ik, q_reference);
  if (checker.collision()) collision = std::make_unique<CollisionData>(*checker.collision());
  hull.reserve(64);
  points.reserve(32);
}

FeasibilityChecker::FeasibilityChecker(const WholeBodyIk& ik, std::vector<FootPatch> feet, FeasibilitySettings settings,
                                       const CollisionModel* collision)
    : ik_(ik), id_(g_next_checker_id.fetch_add(1)), feet_(std::move(feet)), settings_(std::move(settings)), collision_(collision) {
  left_task_ = ik_.task_id(settings_.left_hand_task);
  right_task_ = ik_.task_id(settings_.right_hand_task);
  for (int t : {left_task_, right_task_})
    if (ik_.tasks()[t].type != TaskType::FramePose)
      throw std::invalid_argument("feasibility: hand task '" + ik_.tasks()[t].name + "' must be a frame_pose task");
  hand_frames_[0] = ik_.model().frame_id(ik_.tasks()[left_task_].frame);
  hand_frames_[1] = ik_.model().frame_id(ik_.tasks()[right_task_].frame);
  if (feet_.empty()) throw std::invalid_argument("feasibility: no foot patch given");
  size_t corners = 0;
  for (const auto& f : feet_) {
    foot_frames_.push_back(ik_.model().frame_id(f.frame));
    int task = -1;
    for (size_t t = 0; t < ik_.tasks().size() && task < 0; ++t)
      if (ik_.tasks()[t].type == TaskType::FramePose && ik_.tasks()[t].frame == f.frame) task = static_cast<int>(t);
    foot_tasks_.push_back(task);
    if (f.corners.empty()) throw std::invalid_argument("feasibility: foot patch '" + f.frame + "' has no corner");
    corners += f.corners.size();
  }
  if (corners < 3) throw std::invalid_argument("feasibility: the feet give fewer than 3 contact points");
  if (!(settings_.position_tolerance > 0.0) || !(settings_.orientation_tolerance > 0.0))
    throw std::invalid_argument("feasibility: tolerances must be positive");
}

void FeasibilityChecker::check_data(const FeasibilityData& data) const {
  if (data.checker_id != id_)
    throw std::invalid_argument("FeasibilityData was created by another FeasibilityChecker (checker #" +
                                std::to_string(data.checker_id) + ", this is checker #" + std::to_string(id_) +
                                "): use this checker's create_data()");
}

unsigned FeasibilityChecker::contact_mask(const IkData& ik_data) const {
  // Only the flags are read, so the data of another IK with the same tasks will do (the
  // controller passes its command IK's); a different layout would be read out of bounds.
  if (ik_data.active.size() != ik_.tasks().size() || ik_data.hard.size() != ik_.tasks().size())
    throw std::invalid_argument("contact_mask: IkData holds " + std::to_string(ik_data.active.size()) +
                                " tasks, this checker's ik has " + std::to_string(ik_.tasks().size()) +
                                " (it needs the IkData of an ik with the same tasks)");
  for (int t : foot_tasks_)
    if (t >= 0 && static_cast<int>(ik_data.hard[t].size()) != ik_.task_rows(t))
      throw std::invalid_argument("contact_mask: IkData's task " + std::to_string(t) + " has " +
                                  std::to_string(ik_data.hard[t].size()) + " rows, this checker's ik's has " +
                                  std::to_string(ik_.task_rows(t)) + " (it needs the IkData of an ik with the same tasks)");
  unsigned mask = 0;
  for (size_t f = 0; f < feet_.size(); ++f) {
    const int t = foot_tasks_[f];
    const bool in_contact = t < 0 || (ik_data.active[t] && std::all_of(ik_data.hard[t].begin(), ik_data.hard[t].end(),
                                                                       [](bool h) { return h; }));
    if (in_contact) mask |= 1u << f;
  }
  return mask;
}

double FeasibilityChecker::com_margin(FeasibilityData& data, RobotData& robot) const {
  check_data(data);
  const Eigen::Vector2d com = center_of_mass(ik_.model(), robot).head<2>();
  const unsigned mask = contact_mask(data.ik);
  if (!mask) return -std::numeric_limits<double>::infinity();  // no foot in contact: no support
  return support_margin(data, robot, com, mask);
}

double FeasibilityChecker::support_margin(FeasibilityData& data, const RobotData& robot, const Eigen::Vector2d& point,
                                          unsigned contact_mask) const {
  check_data(data);
  data.points.clear();
  for (size_t f = 0; f < feet_.size(); ++f) {
    if (!(contact_mask & (1u << f))) continue;
    const Eigen::Isometry3d T = frame_placement(ik_.model(), robot, foot_frames_[f]);
    for (const auto& c : feet_[f].corners) data.points.push_back((T * c).head<2>());
  }
  return convex_hull_margin(data.points, point, data.hull);
}

const FeasibilityResult& FeasibilityChecker::check(FeasibilityData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start,
                                                   const Eigen::Vector3d& left_position, const Quat& left_orientation,
                                                   const Eigen::Vector3d& right_position, const Quat& right_orientation) const {
  check_data(data);
  solve(data, q_start, left_position, left_orientation, right_position, right_orientation);
  return evaluate(data);
}

void FeasibilityChecker::solve(FeasibilityData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start,
                               const Eigen::Vector3d& left_position, const Quat& left_orientation,
                               const Eigen::Vector3d& right_position, const Quat& right_orientation) const {
  check_data(data);
  ik_.set_target(data.ik, left_task_, left_position, left_orientation);
  ik_.set_target(data.ik, right_task_, right_position, right_orientation);
  const IkResult& ik_result = ik_.solve(data.ik, q_start, data.q);
  data.result.ik_status = ik_result.status;
  data.hard_residual = ik_result.hard_residual;
}

const FeasibilityResult& FeasibilityChecker::evaluate(FeasibilityData& data) const {
  check_data(data);
  FeasibilityResult& r = data.result;
  const RobotModel& model = ik_.model();
  RobotData& robot = data.ik.robot;
  // the IK leaves its kinematics at the posture it returns; recompute only if they moved since
  if (!(data.ik.kinematics_valid && robot.q.size() == data.q.size() && robot.q == data.q)) {
    forward_kinematics(model, robot, data.q);
    center_of_mass(model, robot);
  }
  const int tasks[2] = {left_task_, right_task_};
  r.reachable = true;
  for (int h = 0; h < 2; ++h) {
    const Eigen::Isometry3d T = frame_placement(model, robot, hand_frames_[h]);
    r.hand_position_error[h] = (data.ik.target_position[tasks[h]] - T.translation()).norm();
    r.hand_orientation_error[h] = rotation_log(quat_to_matrix(data.ik.target_orientation[tasks[h]]) * T.linear().transpose()).norm();
    if (r.hand_position_error[h] > settings_.position_tolerance || r.hand_orientation_error[h] > settings_.orientation_tolerance)
      r.reachable = false;
  }
  r.com_margin = com_margin(data, robot);
  r.balanced = data.hard_residual <= settings_.hard_tolerance && r.com_margin >= settings_.support_margin;
  r.collision_free = true;
  if (collision_) r.collision_free = !in_collision(*collision_, *data.collision, model, robot);
  r.feasible = r.reachable && r.balanced && r.collision_free;
  return r;
}

}  // namespace dshumanoid
