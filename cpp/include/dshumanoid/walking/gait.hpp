#pragma once
// Periodic 3LP gait for a commanded planar velocity: two steps (the left leg swings first, then the
// right one) after which the state repeats, found by solving the linear periodicity conditions.
//
// Per axis the unknowns are the pelvis position and velocity at the start of the first step and
// both steps' swing-hip torques (constant and ramp); fixed are the footholds, the ankle torques (the
// CoP path) and the disturbances. With step time T and velocity v the swing foot of a step on side d
// starts at d b - v T and lands at d b + v T (b: the step width laterally, 0 in x), so the feet
// alternate b + v T and b - v T apart and the robot advances v T per step. The six conditions per
// axis: each step's landing velocity zero and landing position as planned, and the pelvis position
// and velocity back after the two steps. They are linear in the unknowns: R u = r, solved exactly.
// For vy = 0 the two steps mirror each other (the one-step condition with y mirrored).

#include <Eigen/Core>
#include <array>
#include <optional>

#include "dshumanoid/walking/three_lp.hpp"

namespace dshumanoid {

struct GaitCommand {
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // (vx, vy) [m/s]
  StepTiming timing;
  std::optional<double> step_width;  // lateral distance between the feet at vy = 0 [m]; default 2 pw
  // Stance-ankle torque of the first step (the left leg swinging), constant and ramp (axis
  // convention of three_lp.hpp) [N m]; the second step's is its mirror (y component negated).
  Eigen::Vector2d ankle_torque = Eigen::Vector2d::Zero();
  Eigen::Vector2d ankle_torque_ramp = Eigen::Vector2d::Zero();
  Eigen::Vector2d pelvis_force = Eigen::Vector2d::Zero();  // F1, constant [N]
  Eigen::Vector2d torso_torque = Eigen::Vector2d::Zero();  // T1, constant [N m]

  /// std::invalid_argument naming the field when a value is not finite or the step width negative.
  void check() const;
};

struct PeriodicGait {
  StepTiming timing;
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // [m/s]
  double step_width = 0.0;                              // [m]
  std::array<ThreeLpState, 2> start;      // step 0: the left leg swings (side +1), step 1: the right
  std::array<ThreeLpInputs, 2> inputs;    // each step's torques (leading_ankle_torque: the other's)
  std::array<ThreeLpState, 2> touchdown;  // end of each step's single support
  double residual = 0.0;                  // largest |periodicity condition| of the solution [m, m/s]
};

/// std::invalid_argument naming the field on a bad command; std::runtime_error when the conditions
/// are singular (the hip torques cannot place the foot: no swing dynamics left).
PeriodicGait periodic_gait(const ThreeLp& model, const GaitCommand& command);

}  // namespace dshumanoid
