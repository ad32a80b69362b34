#include "dshumanoid/walking/gait.hpp"
#include "dshumanoid/io/format.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace dshumanoid {
namespace {

void require_finite2(const Eigen::Vector2d& v, const char* field) {
  for (int i = 0; i < 2; ++i)
    if (!std::isfinite(v[i]))
      throw std::invalid_argument(std::string("gait command ") + field + "[" + std::to_string(i) +
                                  "] must be finite, got " + format_number(v[i]));
}

using Vec6 = Eigen::Matrix<double, 6, 1>;

// The two steps of one axis for the unknowns u = (p0, p0', H_A, rH_A, H_B, rH_B).
struct AxisCycle {
  const ThreeLp& model;
  int axis;
  StepTiming timing;
  double width;  // b on this axis (0 for x)
  double advance;  // v T [m]
  std::array<ThreeLpInputs, 2> inputs;  // hip torques of `axis` overwritten from u

  // Per-axis states: start of each step, touchdowns, start after the cycle.
  void run(const Vec6& u, std::array<ThreeLpState, 2>& start, std::array<ThreeLpState, 2>& touchdown,
           ThreeLpState& back, std::array<ThreeLpInputs, 2>& used) const {
    ThreeLpState s;
    s.side = 1;
    s.swing[axis] = width - advance;
    s.pelvis[axis] = u[0];
    s.pelvis_velocity[axis] = u[1];
    used = inputs;
    for (int k = 0; k < 2; ++k) {
      used[k].hip_torque[axis] = u[2 + 2 * k];
      used[k].hip_torque_ramp[axis] = u[3 + 2 * k];
      start[k] = s;
      const ThreeLpStep step = model.step(s, used[k], timing);
      touchdown[k] = step.touchdown;
      s = step.next;
    }
    back = s;
  }

  Vec6 residual(const Vec6& u) const {
    std::array<ThreeLpState, 2> start, touchdown;
    std::array<ThreeLpInputs, 2> used;
    ThreeLpState back;
    run(u, start, touchdown, back, used);
    Vec6 r;
    for (int k = 0; k < 2; ++k) {
      const double side = k == 0 ? 1.0 : -1.0;
      r[2 * k] = touchdown[k].swing_velocity[axis];
      r[2 * k + 1] = touchdown[k].swing[axis] - (side * width + advance);
    }
    r[4] = back.pelvis[axis] - u[0];
    r[5] = back.pelvis_velocity[axis] - u[1];
    return r;
  }
};

}  // namespace

void GaitCommand::check() const {
  require_finite2(velocity, "velocity");
  timing.check();
  if (step_width && (!std::isfinite(*step_width) || *step_width < 0.0))
    throw std::invalid_argument("gait command step_width must be finite and not negative, got " + format_number(*step_width));
  require_finite2(ankle_torque, "ankle_torque");
  require_finite2(ankle_torque_ramp, "ankle_torque_ramp");
  require_finite2(pelvis_force, "pelvis_force");
  require_finite2(torso_torque, "torso_torque");
}

PeriodicGait periodic_gait(const ThreeLp& model, const GaitCommand& command) {
  command.check();
  PeriodicGait gait;
  gait.timing = command.timing;
  gait.velocity = command.velocity;
  gait.step_width = command.step_width ? *command.step_width : 2.0 * model.parameters().pw;
  std::array<ThreeLpInputs, 2> inputs;
  const Eigen::Vector2d mirror(1.0, -1.0);
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2d m = k == 0 ? Eigen::Vector2d::Ones() : mirror;
    inputs[k].ankle_torque = m.cwiseProduct(command.ankle_torque);
    inputs[k].ankle_torque_ramp = m.cwiseProduct(command.ankle_torque_ramp);
    inputs[k].pelvis_force = command.pelvis_force;
    inputs[k].torso_torque = command.torso_torque;
  }
  inputs[0].leading_ankle_torque = inputs[1].ankle_torque;
  inputs[1].leading_ankle_torque = inputs[0].ankle_torque;
  gait.inputs = inputs;
  for (int k = 0; k < 2; ++k) {
    gait.start[k].side = gait.touchdown[k].side = k == 0 ? 1 : -1;
  }
  for (int a = 0; a < 2; ++a) {
    const AxisCycle cycle{model, a, command.timing, a == 1 ? gait.step_width : 0.0,
                          command.velocity[a] * command.timing.step_time, inputs};
    // The conditions are affine in u: columns of R from unit vectors.
    const Vec6 r0 = cycle.residual(Vec6::Zero());
    Eigen::Matrix<double, 6, 6> R;
    for (int j = 0; j < 6; ++j) R.col(j) = cycle.residual(Vec6::Unit(j)) - r0;
    const Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(R);
    if (lu.rank() < 6)
      throw std::runtime_error(std::string("3LP periodic gait: the periodicity conditions of axis ") + (a == 0 ? "x" : "y") +
                               " are singular (rank " + std::to_string(lu.rank()) + " of 6)");
    const Vec6 u = lu.solve(-r0);
    std::array<ThreeLpState, 2> start, touchdown;
    std::array<ThreeLpInputs, 2> used;
    ThreeLpState back;
    cycle.run(u, start, touchdown, back, used);
    gait.residual = std::max(gait.residual, cycle.residual(u).cwiseAbs().maxCoeff());
    for (int k = 0; k < 2; ++k) {
      gait.start[k].set_axis(a, start[k].axis(a));
      gait.touchdown[k].set_axis(a, touchdown[k].axis(a));
      gait.inputs[k].hip_torque[a] = used[k].hip_torque[a];
      gait.inputs[k].hip_torque_ramp[a] = used[k].hip_torque_ramp[a];
    }
  }
  return gait;
}

}  // namespace dshumanoid
