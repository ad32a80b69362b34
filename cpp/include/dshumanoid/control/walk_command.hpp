#pragma once
// Walk command sources (issue 14 part 4): per tick, from what the robot measures, the planar velocity
// and yaw rate the walk behaviour is asked for (robot axes: x forward, y left), saturated at the walking
// limits.
//   - walk to (x*, y*, heading*): the walk-DS (ds/walk_ds.hpp) on the measured CoM, x_dot = A (x - x*)
//     saturated, its heading law turning the robot toward its direction of motion; within
//     `arrive_radius` the robot turns to heading* in place; within both tolerances it has arrived;
//   - guided: the hands pulled from their hold pose (a person leading the robot by them), measured from
//     the joint encoders' forward kinematics against the commanded hands (both relative to their base:
//     the controller carries the measured hands to the commanded base), less their offset when the
//     guidance began (the servos' residual sag), averaged over a window (two steps: the walk's own sway
//     of the hands cancels); their mean displacement beyond a deadband times a gain is the velocity, and
//     the robot turns toward the pull (as strongly as it asks to walk; from behind: walked backwards).
//     The arms yield to the pull (the controller's arm admittance, arm_compliance below: the idle
//     hands' targets move along the wrist F/T force), so the hands move
//     by centimetres, not by the position servos' millimetres, and the robot walks instead of leaning.
// Allocates nothing per update.
#include <Eigen/Core>
#include <array>

#include "dshumanoid/ds/walk_ds.hpp"

namespace dshumanoid {

enum class WalkCommandMode : int { Manual = 0, WalkTo, Guided };
const char* to_string(WalkCommandMode mode);

struct WalkToSettings {
  Eigen::Vector2d target = Eigen::Vector2d::Zero();  // x* of the CoM, controller world [m]
  double heading = 0.0;          // final heading [rad]
  double gain = 1.0;             // A = -gain I [1/s]
  double max_speed = 0.1;        // the walk-DS's saturation [m/s]; in the robot's axes shortened into the walking limits
  double heading_gain = 2.0;     // k_b [1/s]
  double max_turn_rate = 0.5;    // [rad/s] (also at the walking limit)
  double arrive_radius = 0.05;   // [m]: within it, turn in place to the final heading
  double heading_tolerance = 0.1;  // [rad]: within it (and the radius) arrived
  // true: the heading turns toward the motion on the way (the walk-DS's heading law); false: the robot faces
  // the final heading all the way and steps in any direction (carrying an object with another robot)
  bool face_motion = true;
  void check() const;            // std::invalid_argument naming the field
};

struct GuidedWalkSettings {
  double gain = 3.0;             // desired velocity per metre of hand displacement [1/s]; 0: no guidance
  double deadband = 0.01;        // [m] of displacement the velocity ignores
  double turn_gain = 1.0;        // yaw rate per radian of the pull's direction off the heading [1/s]
  // the displacement is averaged over this window [s]: two steps (0.8 s) take out the hands' own sway
  // with the steps (+-3-5 cm laterally, measured, stepping in place unpulled)
  double average_time = 0.8;
  // the idle hands' admittance to the pull (the wrist F/T force on each hand, horizontal), first order:
  // offset -> arm_compliance (|F| - arm_force_deadband) along F, in arm_time_constant, at most max_arm_offset
  double arm_compliance = 0.008;      // [m/N]; 0: stiff arms (the displacement is the servos' deflection)
  double arm_force_deadband = 1.0;    // [N]: the sensors' noise and the walk's own arm inertia below it
  double arm_time_constant = 0.3;     // [s]
  double max_arm_offset = 0.08;       // [m] per hand
  void check() const;            // std::invalid_argument naming the field
};

/// What the source reads each tick (controller world).
struct WalkCommandInput {
  Eigen::Vector2d com = Eigen::Vector2d::Zero();  // measured CoM x/y [m]
  double heading = 0.0;                           // measured facing [rad]
  std::array<Eigen::Vector3d, 2> measured_hand{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};   // encoders' FK [m]
  std::array<Eigen::Vector3d, 2> commanded_hand{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // the command's [m]
  // guided: how far the arm admittance moved each commanded hand from its hold target (in the command) [m]
  std::array<Eigen::Vector3d, 2> arm_offset{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
};

struct WalkCommandOutput {
  WalkCommandMode mode = WalkCommandMode::Manual;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // (vx, vy, yaw rate), robot axes, saturated
  bool arrived = false;          // walk to: at the target within both tolerances
  double distance = 0.0;         // walk to: to the target [m]
  Eigen::Vector2d hand_displacement = Eigen::Vector2d::Zero();  // guided: mean, robot axes [m]
};

class WalkCommandSource {
 public:
  /// limits: |vx|, |vy| [m/s], |yaw rate| [rad/s] (the walk's speed_limits); dt: the update period [s].
  WalkCommandSource(const Eigen::Vector3d& limits, double dt);
  static constexpr int kMaxWindow = 1024;  // samples of the guided average
  void walk_to(const WalkToSettings& settings);   // checks them first: nothing changes on error
  /// Guided walking; the hold offsets are taken at the next update.
  void guide(const GuidedWalkSettings& settings);
  void clear() { out_ = WalkCommandOutput{}; }
  WalkCommandMode mode() const { return out_.mode; }
  const WalkCommandOutput& update(const WalkCommandInput& in);
  const WalkCommandOutput& output() const { return out_; }
  const GuidedWalkSettings& guided_settings() const { return guided_; }

 private:
  Eigen::Vector3d saturate(const Eigen::Vector3d& v) const;
  Eigen::Vector3d limits_;
  double dt_;
  WalkToSettings to_;
  GuidedWalkSettings guided_;
  WalkDs ds_;
  bool hold_taken_ = false;
  std::array<Eigen::Vector3d, 2> hold_offset_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Eigen::Vector2d, kMaxWindow> window_{};  // the displacement's last samples (world axes) [m]
  int window_size_ = 1, window_count_ = 0, window_next_ = 0;
  Eigen::Vector2d window_sum_ = Eigen::Vector2d::Zero();
  WalkCommandOutput out_;
};

}  // namespace dshumanoid
