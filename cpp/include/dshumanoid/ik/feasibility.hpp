#pragma once
// Feasibility of a grasp (Section II-C): solve eq. 17 with the object's grasp poses as hand
// targets from the current posture; feasible when (1) the hands reach them within tolerances,
// (2) the hard tasks hold and the CoM projection lies inside the support polygon of the feet,
// (3) the posture has no self-collision (when a CollisionModel is given).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/ik/whole_body_ik.hpp"

namespace dshumanoid {

/// Contact patch of one foot: corner points [m] in the frame of a foot frame (e.g. the sole).
struct FootPatch {
  std::string frame;
  std::vector<Eigen::Vector3d> corners;
};

struct FeasibilitySettings {
  std::string left_hand_task = "left_hand", right_hand_task = "right_hand";
  double position_tolerance = 0.02;    // hand position error still "reached" [m]
  double orientation_tolerance = 0.2;  // hand orientation error still "reached" [rad]
  double support_margin = 0.0;         // CoM projection at least this far inside the polygon [m]
  double hard_tolerance = 1e-4;        // residual of the hard tasks (feet, CoM x/y) still "held" [m, rad]
};

struct FeasibilityResult {
  bool feasible = false;
  bool reachable = false;       // hand errors within tolerance
  bool balanced = false;        // hard tasks within hard_tolerance and CoM inside the support polygon
  bool collision_free = true;   // no self-collision (true when no collision model is used)
  double hand_position_error[2] = {0.0, 0.0};     // [m], left/right
  double hand_orientation_error[2] = {0.0, 0.0};  // [rad]
  double com_margin = 0.0;      // signed distance of the CoM projection to the polygon edge [m], > 0 inside
  IkStatus ik_status = IkStatus::Failed;
};

/// Signed distance [m] of a point to the boundary of the convex hull of points (xy), positive
/// inside. points is sorted in place; hull is scratch (no allocation when its capacity is
/// >= 2 points.size()).
double convex_hull_margin(std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& p,
                          std::vector<Eigen::Vector2d>& hull);

class FeasibilityChecker;

class FeasibilityData {
 public:
  FeasibilityData(const FeasibilityChecker& checker, const Eigen::Ref<const Eigen::VectorXd>& q_reference);
  uint64_t checker_id = 0;  // FeasibilityChecker::id() of its creator, checked by every method taking it
  IkData ik;
  std::unique_ptr<CollisionData> collision;
  Eigen::VectorXd q;  // the posture found by the last check (nq)
  double hard_residual = 0.0;  // of the hard tasks at q, from the last solve() [m, rad]
  std::vector<Eigen::Vector2d> points, hull;
  FeasibilityResult result;
};

class FeasibilityChecker {
 public:
  /// ik: its tasks must include the two hand tasks of settings (frame pose tasks); collision may
  /// be null (no self-collision test). Both must outlive the checker.
  FeasibilityChecker(const WholeBodyIk& ik, std::vector<FootPatch> feet, FeasibilitySettings settings = {},
                     const CollisionModel* collision = nullptr);
  const WholeBodyIk& ik() const { return ik_; }
  const CollisionModel* collision() const { return collision_; }
  /// Unique per constructed checker (copies share it).
  uint64_t id() const { return id_; }
  /// std::invalid_argument unless data was created by this checker (or a copy of it).
  void check_data(const FeasibilityData& data) const;
  /// Data whose non-hand task targets come from the reference posture (e.g. standing).
  FeasibilityData create_data(const Eigen::Ref<const Eigen::VectorXd>& q_reference) const {
    return FeasibilityData(*this, q_reference);
  }
  /// CoM margin to the support polygon at robot data (after forward kinematics): the polygon of
  /// the feet in contact, i.e. those whose frame pose task in data.ik is active and all hard (a
  /// foot without such a task always counts).
  double com_margin(FeasibilityData& data, RobotData& robot) const;
  /// The feet in contact by that rule, bit f for foot patch f. ik_data: of this checker's ik or
  /// of another with the same tasks (only the flags are read); std::invalid_argument otherwise.
  unsigned contact_mask(const IkData& ik_data) const;
  /// Signed distance [m] of a point's xy to the support polygon of the feet in contact_mask (bit f:
  /// foot patch f), placed at robot data (after forward kinematics); positive inside. Needs at
  /// least 3 corners in contact; allocates nothing.
  double support_margin(FeasibilityData& data, const RobotData& robot, const Eigen::Vector2d& point,
                        unsigned contact_mask = ~0u) const;
  /// Solves the IK from q_start with the grasp poses as hand targets, then evaluate(); the
  /// posture is in data.q.
  const FeasibilityResult& check(FeasibilityData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start,
                                 const Eigen::Vector3d& left_position, const Quat& left_orientation,
                                 const Eigen::Vector3d& right_position, const Quat& right_orientation) const;
  /// The first half of check(): the IK toward the grasp poses, posture into data.q (a caller may
  /// run evaluate() on a later tick to spread the work).
  void solve(FeasibilityData& data, const Eigen::Ref<const Eigen::VectorXd>& q_start,
             const Eigen::Vector3d& left_position, const Quat& left_orientation,
             const Eigen::Vector3d& right_position, const Quat& right_orientation) const;
  /// The second half: hand errors, balance and self-collision of the posture data.q found by
  /// the last solve() toward its targets, into data.result.
  const FeasibilityResult& evaluate(FeasibilityData& data) const;

 private:
  const WholeBodyIk& ik_;
  uint64_t id_;
  std::vector<FootPatch> feet_;
  std::vector<int> foot_frames_;
  std::vector<int> foot_tasks_;  // per foot patch: the IK's frame pose task on its frame, or -1
  FeasibilitySettings settings_;
  const CollisionModel* collision_;
  int left_task_, right_task_;
  int hand_frames_[2];
};

}  // namespace dshumanoid
