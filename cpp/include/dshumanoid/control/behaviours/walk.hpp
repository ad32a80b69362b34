#pragma once
// The walk behaviour (stage 5 of a tick, locomotion region Walk): a clock-driven step cycle on the
// 3LP model (walking/three_lp.hpp) for a commanded planar velocity, with time-projection footstep
// feedback (walking/time_projection.hpp), written as task targets for the IK's runtime task set:
//   - clock phase t / step_time of the current step; at phase 1 the swing foot becomes the stance
//     foot (the contact switch: stance hard, swing soft in the IK);
//   - nominal motion: the periodic 3LP gait, which is linear in the velocity, tabulated at
//     construction for v = 0, (v0, 0), (0, v0) and combined at run time (no allocation in a tick);
//     the CoM target x/y is the 3LP's whole-body centre of mass relative to the stance foot, plus
//     where the last step left it off that (a moved landing), faded out over the step (no jump);
//   - swing foot: the 3LP's swing path plus a min-jerk blend from where it lifted off to where it
//     lands, lifted by swing_height (1 - cos 2 pi phase) / 2: zero velocity at lift-off and landing,
//     sole flat, yaw turned by the step's share of the turn;
//   - footstep feedback: the measured CoM (as the 3LP pelvis) and its velocity against the nominal,
//     relative to the measured stance sole, and the swing foot's offset, through K(phase); the landing
//     moves by the pelvis error plus K e (clipped), faded in over each step by 1 - exp(-(t/(T/3))^2)
//     and enabled after feedback_after_steps steps;
//   - landing correction: each foot's measured landing against the intended one, integrated per foot
//     and taken off its next landings; the damper: a step's mean CoM velocity error joins the next
//     step's velocity (a push or a pull is walked along, then the velocity returns to the request);
//   - states Idle -> Start (the sway ramps up over start_steps steps with both feet down: a 3LP
//     sway scaled by a < 1 needs its CoP between the stance foot and the feet's midpoint, which only
//     double support has) -> Walk (the swing foot lifts; the velocity approaches the request, first
//     order, once per step) -> Stiff (a stop: the velocity decays to zero, still stepping) -> Stop
//     (the sway ramps down over stop_steps steps, feet down) -> Idle.
// Axes: x forward, y left of the stance foot's heading; the controller world's z up.
#include <Eigen/Core>
#include <array>

#include "dshumanoid/math/quaternion.hpp"
#include "dshumanoid/walking/gait.hpp"
#include "dshumanoid/walking/three_lp.hpp"
#include "dshumanoid/walking/time_projection.hpp"

namespace dshumanoid {

struct WalkParameters {
  double step_time = 0.4;        // T [s] (the reference's 2.5 Hz)
  double swing_height = 0.03;    // foot lift [m] (at 0.02 the feet scuffed and landed late above ~0.25 m/s)
  // Walking sideways the body rolls with the step and a 3 cm lift brought the sole down on the floor
  // mid-swing (from ~0.1 m/s; it fell at 0.15 m/s): the feet lift at least this share of the step's
  // sideways travel 2 |vy| T [m/m] (0.4: 4.8 cm at 0.15 m/s; below 0.094 m/s swing_height is the larger).
  double sideways_lift = 0.4;
  // The CoM target leads the 3LP's by this times the step's forward velocity [m per m/s = s] (the original's
  // CoM shift: 0.03 m per m/s). Without it, at 0.4 m/s the body fell 5 cm behind the plan and leaned back;
  // sideways a lead hurt (0.15 m/s fell at 8 s with 0.04), so forward only.
  double com_lead = 0.05;
  // The body rocks on its compliant servos (base pitch +-0.1-0.2 rad at 0.4 m/s, MuJoCo) while the IK holds
  // its own kinematics level. Walking, the controller turns the pelvis and torso targets against the
  // measured base tilt (roll, pitch) by this share (the original's "damper" on the torso pitch error) ...
  double trunk_tilt_gain = 1.0;
  // ... and the swing foot's orientation target by this share, faded by the lift profile, so the swing sole
  // stays level as the body tilts (the original counter-rotates the measured foot tilt).
  double swing_level_gain = 1.0;
  Eigen::Vector3d speed_limits{0.3, 0.3, 1.0};  // |vx|, |vy| [m/s], |yaw rate| [rad/s] (the reference's sim)
  Eigen::Vector3d velocity_rate{0.5, 1.0, 2.0};  // first-order approach of the request (vx, vy, yaw rate) [1/s]
  bool footstep_feedback = true;       // time-projection footstep feedback on
  double max_footstep_adjustment = 0.1;  // clip of K e per axis [m]
  int feedback_after_steps = 2;        // lifted steps before the feedback is on
  int start_steps = 2;                 // steps over which the sway ramps up, feet down
  int stop_steps = 2;                  // and down
  double step_width = 0.0;             // lateral distance of the feet [m]; 0: as they stand
  double swing_weight = 10.0;          // weight of the (soft) swing-foot task
  // The robot's own undisturbed sway is not the 3LP's (its CoP cannot jump between the feet, its
  // servos are compliant): the CoM error's recurring part, per phase and stance side, is learnt as a
  // running mean (this weight per update, ~1.6 updates per phase bin and step; the first lifted step
  // sets it) and taken off the error the feedback sees, so the feedback answers disturbances, not the
  // model mismatch. 0: off (the error against the 3LP alone).
  double error_bias_rate = 0.05;
  // A position-controlled stance ankle holds small CoM errors itself (its CoP moves within the sole);
  // stepping answers what it cannot: the landing moves by the feedback's change beyond this per axis [m].
  double feedback_deadband = 0.03;
  // The damper: this fraction of the measured CoM velocity error (its mean over a lifted step, beyond
  // compliance_deadband) joins the next step's velocity, so a push or a pull is walked along, and the
  // velocity then returns to the request at velocity_rate. 0: off (the plan's velocity is the request's).
  double compliance = 0.5;
  double compliance_deadband = 0.03;  // [m/s]
  // Where a foot lands against its commanded place relative to the stance foot (both measured at
  // touch-down: the compliant servos and the body's lean carry it ~1 cm further per step at 0.3 m/s)
  // is learnt per foot, an integrator with this gain per landing (clipped +-0.05 m), and taken off its
  // next landings, so the steps are as long as planned. 0: off.
  double landing_correction_rate = 0.3;
};

enum class WalkState : int { Idle = 0, Start, Walk, Stiff, Stop };
const char* to_string(WalkState state);

/// What the robot measures, controller world.
struct WalkMeasurement {
  Eigen::Vector3d com = Eigen::Vector3d::Zero();           // [m]
  Eigen::Vector3d com_velocity = Eigen::Vector3d::Zero();  // [m/s]
  std::array<Eigen::Vector3d, 2> sole{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // left, right [m]
  std::array<Eigen::Matrix3d, 2> sole_rotation{Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()};
};

/// One update's targets and state (controller world).
struct WalkOutput {
  WalkState state = WalkState::Idle;
  double phase = 0.0;          // of the current step [0, 1)
  int stance = 1;              // 0 left, 1 right
  int steps = 0;               // completed since the walk started
  int lifted_steps = 0;        // steps with the swing foot in the air (Walk, Stiff), this one included
  bool swing_lifted = false;   // this step lifts the swing foot (else both feet stay down: Start, Stop)
  double amplitude = 0.0;      // sway and lift scale (0 standing, 1 walking)
  std::array<Eigen::Vector3d, 2> foot{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // sole targets [m]
  std::array<Quat, 2> foot_q{Quat(1, 0, 0, 0), Quat(1, 0, 0, 0)};
  Eigen::Vector2d com = Eigen::Vector2d::Zero();          // CoM target x/y [m]
  double yaw = 0.0;                                       // pelvis heading target [rad]
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();     // this step's (vx, vy, yaw rate), robot axes
  Eigen::Vector3d requested = Eigen::Vector3d::Zero();    // the saturated request
  Eigen::Vector2d compliance_velocity = Eigen::Vector2d::Zero();  // the damper's share of this step's (vx, vy)
  Eigen::Vector2d landing_correction = Eigen::Vector2d::Zero();   // taken off the swing foot's landing (stance axes) [m]
  Eigen::Vector2d footstep_adjustment = Eigen::Vector2d::Zero();  // K e, clipped, as applied (faded) [m]
  Eigen::Vector2d landing_offset = Eigen::Vector2d::Zero();  // landing moved from the nominal (stance axes) [m]
  bool feedback_on = false;
  StepError error = StepError::Zero();                    // [swing, pelvis, their velocities] x (x, y), less the bias
  StepError error_bias = StepError::Zero();               // the learnt recurring part at this phase
};

class WalkBehaviour {
 public:
  /// model: the robot's 3LP parameters; dt: the control period [s]; standing_width: the feet's
  /// lateral distance standing [m] (the step width unless step_width is set). std::invalid_argument
  /// naming the field on bad parameters.
  WalkBehaviour(const WalkParameters& parameters, const ThreeLpParameters& model, double dt, double standing_width);
  const WalkParameters& parameters() const { return p_; }

  /// Idle -> Start at time t from the soles' poses and the CoM where the command has them and the
  /// robot's heading (yaw of its forward direction) [rad]; the left foot swings first. The CoM's
  /// standing offset from the soles' midpoint is kept while walking (the 3LP's feet are the soles'
  /// frames, the robot's support is the whole sole).
  void start(double t, const std::array<Eigen::Vector3d, 2>& foot, const std::array<Quat, 2>& foot_q, double heading,
             const Eigen::Vector3d& com);
  /// (vx, vy, yaw rate) in the robot's axes, saturated at speed_limits; std::invalid_argument
  /// when not finite. A request while stopping (Stiff) walks on.
  void request(const Eigen::Vector3d& velocity);
  /// Walk -> Stiff (the velocity decays, then Stop and Idle); Start ramps down from where it is.
  void request_stop();
  /// Back to Idle, no request.
  void reset() {
    out_ = WalkOutput{};
    requested_.setZero();
    stop_requested_ = false;
  }
  /// One tick at time t [s]; allocates nothing.
  const WalkOutput& update(double t, const WalkMeasurement& measured);
  const WalkOutput& output() const { return out_; }
  WalkState state() const { return out_.state; }
  const TimeProjection& time_projection() const { return projection_; }
  double step_width() const { return width_; }

  /// The nominal 3LP quantities relative to the stance foot at `phase` of a step whose swing side is
  /// `side` (+1 left) for velocity v (x, y): CoM, swing foot, and their velocities [m, m/s]. Sideways
  /// the steps widen by |vy| T: the leading foot steps out by 2 |vy| T and the trailing one closes to
  /// the step width (the 3LP's symmetric d b +- vy T would bring the feet within b - 2 |vy| T).
  void nominal(double phase, int side, const Eigen::Vector2d& v, Eigen::Vector2d& com, Eigen::Vector2d& swing,
               Eigen::Vector2d& com_velocity, Eigen::Vector2d& swing_velocity) const;
  /// The swing profile's blend and lift factor at a phase: min-jerk 10 s^3 - 15 s^4 + 6 s^5 and
  /// (1 - cos 2 pi s) / 2.
  static double blend(double phase);
  static double lift(double phase);

 private:
  void begin_step(double t, const WalkMeasurement& measured);
  // The CoM target relative to the stance foot for the nominal 3LP CoM c at sway amplitude a: from standing
  // (between the feet) toward c, with the standing offset and the forward lead (com_lead x this step's vx).
  Eigen::Vector2d com_target(const Eigen::Vector2d& c, double a) const;
  WalkParameters p_;
  ThreeLp model_;
  TimeProjection projection_;
  double dt_, width_, table_speed_ = 0.1;
  // per base gait (v = 0, (v0, 0), (0, v0), v = 0 kWidthStep wider) and step (left swings, right swings): rows over the
  // phase of (com x, y, swing x, y, com velocity x, y, swing velocity x, y) relative to the stance foot
  std::array<std::array<Eigen::Matrix<double, Eigen::Dynamic, 8>, 2>, 4> table_;
  static constexpr double kWidthStep = 0.05;  // [m]
  WalkOutput out_;
  Eigen::Vector3d requested_ = Eigen::Vector3d::Zero();
  bool stop_requested_ = false;
  double step_start_ = 0.0, state_start_ = 0.0, ground_z_ = 0.0;
  double lift_height_ = 0.0;  // this step's foot lift [m]
  double yaw_ = 0.0, landing_yaw_ = 0.0;  // the stance foot's and the swing foot's landing heading [rad]
  double heading0_ = 0.0;                  // the robot's heading at start() [rad]
  std::array<double, 2> foot_yaw_{0.0, 0.0};  // each foot's turn since start() [rad]
  std::array<Quat, 2> foot_q0_{Quat(1, 0, 0, 0), Quat(1, 0, 0, 0)};  // the soles' orientations at start()
  int side_ = 1;                           // swing side: +1 left, -1 right
  int ramp_steps_done_ = 0;
  double amplitude_start_ = 0.0;           // amplitude when the ramp (Start or Stop) began
  Eigen::Vector3d stance_ = Eigen::Vector3d::Zero();
  Eigen::Vector2d liftoff_ = Eigen::Vector2d::Zero();  // swing foot at lift-off, stance axes [m]
  Eigen::Vector2d velocity_error_sum_ = Eigen::Vector2d::Zero();  // this step's CoM velocity errors (the damper's)
  int velocity_error_count_ = 0;
  std::array<Eigen::Vector2d, 2> landing_correction_{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};  // per foot
  Eigen::Vector2d swing_offset_ = Eigen::Vector2d::Zero();  // last tick's swing minus nominal [m]
  Eigen::Vector2d swing_offset_velocity_ = Eigen::Vector2d::Zero();  // [m/s]
  // the CoM target's offset from the nominal at the step start (stance axes), faded out over the step:
  // a landing moved by the feedback does not make the target jump
  Eigen::Vector2d com_offset_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d com_bias_ = Eigen::Vector2d::Zero();  // standing CoM from the soles' midpoint, heading axes [m]
  double liftoff_yaw_ = 0.0;  // the swing foot's turn at lift-off [rad]
  TimeProjectionData projection_data_;
  static constexpr int kBiasBins = 51;
  std::array<std::array<StepError, kBiasBins>, 2> bias_{};  // per stance side (left, right) and phase bin
  std::array<std::array<bool, kBiasBins>, 2> bias_seen_{};
};

}  // namespace dshumanoid
