#pragma once
// 3LP: the linear 3D walking model of Faraji & Ijspeert (IJRR 2017, arXiv 1605.03036), with the
// equations derived here (docs/walking.md has the derivation):
//
//   pelvis point at the fixed height h1, massless; hips at +-pw beside it (lateral); upper body a
//   point mass m1 at h3 above the pelvis, kept upright (it does not rotate); two legs, each a
//   straight telescopic hip-foot line with a mass m2 at h2 below the hip and an inertia I2 about
//   that mass; every mass keeps its height (linearised about the upright posture).
//   Inputs: the swing-hip torque H2 and the stance-ankle torque M3, each a constant plus a ramp
//   t / T_ss over single support; disturbances: a horizontal force F1 on the pelvis and a torque
//   T1 on the torso, constant over a step.
//
// Positions are relative to the stance foot (the trailing foot in double support), in world-aligned
// horizontal axes: x forward (sagittal), y left (lateral). The two axes decouple and obey the same
// equations, so everything per axis is written once: with a torque component a taken as the torque
// that drives the pelvis toward +a when applied by the ground on the stance leg, i.e. about +y for
// x and about -x for y (a right-handed torque vector (tau_x, tau_y) has axis components
// (tau_y, -tau_x)). Torques act on the leg: H2 is the pelvis' torque on the swing leg, M3 the
// ground's on the stance leg.
//
// Single support (swing foot s in the air, stance foot at 0, pelvis p), per axis:
//   [I2/h1 + m1 (h1 + h3) + m2 (h1 - h2)^2/h1 + m2 (h1 - h2)] p'' + m2 h2 s''
//       = g (M - m2 h2/h1) p - H2 + M3 + T1 + h1 F1
//   [I2/h1 - m2 h2 (1 - h2/h1)] p'' - [I2/h1 + m2 h2^2/h1] s''
//       = m2 g (h2/h1) (s - p) + H2
// with M = m1 + 2 m2 and, laterally, H2 replaced by H2 - d pw m2 g h2/h1 (the swing leg hangs from
// a hip offset by d pw; d = +1 when the left leg swings). Double support (both feet down: the
// trailing one at 0, the leading one at s; the weight moves linearly from trailing to leading,
// F_trailing_z = (1 - tau) M g, F_leading_z = tau M g, tau = t / T_ds; the trailing ankle torque
// ramps from its end-of-single-support value to 0, the leading one from 0 to its target):
//   [2 I2/h1 + 2 m2 (h1 - h2)^2/h1 + m1 (h1 + h3)] p''
//       = g (M - 2 m2 h2/h1) p + m2 g (h2/h1) s - M g tau s + M_trailing + M_leading + T1 + h1 F1
// (no lateral constant: the two hip offsets cancel). Only the sum of the two hip torques enters
// double support, and the upright torso fixes it.
//
// Each phase's transition is exact: the constants and ramps are extra states of an augmented linear
// system (a ramp r t/T is the state w with w' = r / T, and so is tau s in double support), whose
// transition is a matrix exponential. One step: single support, double support, then the relabel
// (the leading foot becomes the stance foot, positions re-referenced to it, the new swing foot at rest,
// d flipped). These calls allocate and are for planning and start-up, not for a control tick.

#include <Eigen/Core>
#include <complex>
#include <string>

#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

/// Masses [kg], lengths [m], inertia [kg m^2] and gravity [m/s^2] of the 3LP model. The defaults are
/// the iCub of the 3LP papers (27.6 kg, 1.05 m tall).
struct ThreeLpParameters {
  double m1 = 14.98;  // upper body (pelvis, torso, arms, head) [kg]
  double m2 = 6.34;   // each leg [kg]
  double h1 = 0.49;   // pelvis (hip) height above the ground [m]
  double h2 = 0.232;  // leg mass below the hip [m]
  double h3 = 0.196;  // upper-body mass above the pelvis [m]
  double pw = 0.068;  // half the hip width: the hips at +-pw beside the pelvis [m]
  double I2 = 0.159;  // each leg's inertia about its mass [kg m^2]
  double g = 9.81;    // gravity [m/s^2]

  /// The 3LP papers' iCub (27.6 kg): the defaults above.
  static ThreeLpParameters paper_icub() { return {}; }
  /// M = m1 + 2 m2 [kg].
  double total_mass() const { return m1 + 2.0 * m2; }
  /// std::invalid_argument naming the field when a value is not finite, m1, m2, h1, h2 or g is not
  /// positive, h3, pw or I2 is negative, or h2 >= h1 (the leg mass must be between hip and foot).
  void check() const;
};

/// 3LP parameters of a robot model in a standing configuration q (nq, upright, feet flat). The refit:
///   legs: for each sole frame, the subtree of the body just below the floating base on the sole's
///     chain (iCub: from the hip pitch joint down); m2 = the mean of the two legs' masses;
///   m1 = the total mass minus both legs;
///   hips: where each leg's first two joint axes meet (hip pitch and roll on the iCub: the midpoint of
///     their closest points; the first joint's origin when they are parallel); pw = half the hips'
///     horizontal distance; h1 = the mean height of the hips above their soles;
///   h2 = the mean height of a leg's centre of mass below its hip;
///   h3 = the height of the upper body's centre of mass above the mean hip height;
///   I2 = the mean over the legs of the inertia about the leg's centre of mass around the hip-to-hip
///     axis (the sagittal swing's);
/// g as given. std::invalid_argument naming the frame when a sole frame is missing, both soles hang
/// from the same leg, or a sole is on the floating base; the result is checked (ThreeLpParameters::
/// check), so a posture that puts a leg mass above its hip is refused with the field named.
ThreeLpParameters three_lp_parameters_from_robot(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                                                 const std::string& left_sole = "l_sole",
                                                 const std::string& right_sole = "r_sole", double g = 9.81);

/// Timing of one step: single support for (1 - double_support_fraction) step_time, then double
/// support for the rest.
struct StepTiming {
  double step_time = 0.4;               // T [s], the reference's 2.5 Hz
  double double_support_fraction = 0.0; // T_ds / T in [0, 1)
  double single_support() const { return (1.0 - double_support_fraction) * step_time; }
  double double_support() const { return double_support_fraction * step_time; }
  /// std::invalid_argument naming the field: step_time positive and finite, fraction in [0, 1).
  void check() const;
};

/// State of the model in one phase, per axis (index 0: x forward, 1: y left), relative to the stance
/// foot (the trailing foot in double support). In double support `swing` is the leading foot, on the
/// ground: its position stays fixed and its velocity entry is carried unchanged (zero when the foot
/// landed softly); the relabel sets the new swing foot's velocity to zero.
struct ThreeLpState {
  Eigen::Vector2d swing = Eigen::Vector2d::Zero();            // swing foot [m]
  Eigen::Vector2d pelvis = Eigen::Vector2d::Zero();           // pelvis point [m]
  Eigen::Vector2d swing_velocity = Eigen::Vector2d::Zero();   // [m/s]
  Eigen::Vector2d pelvis_velocity = Eigen::Vector2d::Zero();  // [m/s]
  int side = 1;  // d: +1 the left leg swings (its hip at +pw), -1 the right one

  /// One axis as [swing, pelvis, swing velocity, pelvis velocity].
  Eigen::Vector4d axis(int a) const;
  void set_axis(int a, const Eigen::Vector4d& x);
  /// std::invalid_argument naming the field when an entry is not finite or side is not +-1.
  void check(const char* what) const;
};

/// Inputs and disturbances of one step, per axis (index 0: x, 1: y; torques in the axis convention
/// above: (tau_y, -tau_x) of the torque vector).
struct ThreeLpInputs {
  Eigen::Vector2d hip_torque = Eigen::Vector2d::Zero();         // H2, constant part [N m]
  Eigen::Vector2d hip_torque_ramp = Eigen::Vector2d::Zero();    // rH2: H2 = H2 + rH2 t / T_ss [N m]
  Eigen::Vector2d ankle_torque = Eigen::Vector2d::Zero();       // M3, constant part [N m]
  Eigen::Vector2d ankle_torque_ramp = Eigen::Vector2d::Zero();  // rM3: M3 = M3 + rM3 t / T_ss [N m]
  // Double support: the leading ankle's torque at its end (ramped from 0); the next step's
  // ankle_torque in this step's axes [N m].
  Eigen::Vector2d leading_ankle_torque = Eigen::Vector2d::Zero();
  Eigen::Vector2d pelvis_force = Eigen::Vector2d::Zero();       // F1 [N]
  Eigen::Vector2d torso_torque = Eigen::Vector2d::Zero();       // T1 [N m]

  /// std::invalid_argument naming the field when an entry is not finite.
  void check(const char* what) const;
};

/// Augmented single-support state of one axis: [s, p, s', p', H2 (constant, with the lateral offset),
/// rH2, M3, rM3, F1, T1, w_H = rH2 t/T_ss, w_M = rM3 t/T_ss].
inline constexpr int kSingleSupportStates = 12;
/// Augmented double-support state of one axis: [s, p, s', p', M_trailing at touch-down, M_leading
/// target, F1, T1, w_s = s tau, w_tr = M_trailing(0) tau, w_ld = M_leading tau].
inline constexpr int kDoubleSupportStates = 11;
using SingleSupportMatrix = Eigen::Matrix<double, kSingleSupportStates, kSingleSupportStates>;
using DoubleSupportMatrix = Eigen::Matrix<double, kDoubleSupportStates, kDoubleSupportStates>;

/// End of single support and end of the step of ThreeLp::step.
struct ThreeLpStep {
  ThreeLpState touchdown;  // end of single support (swing foot landing)
  ThreeLpState end;        // end of double support, before the relabel
  ThreeLpState next;       // start of the next step (relabelled)
};

/// The 3LP model (immutable): coefficients from validated parameters, the phases' transitions.
class ThreeLp {
 public:
  explicit ThreeLp(const ThreeLpParameters& parameters = ThreeLpParameters::paper_icub());
  const ThreeLpParameters& parameters() const { return p_; }

  /// Single support per axis: rows (s'', p''), columns (s, p, H2, M3 + T1, F1); the accelerations
  /// [m/s^2] are this matrix times that column (positions [m], torques [N m], force [N]).
  const Eigen::Matrix<double, 2, 5>& single_support_coefficients() const { return ss_; }
  /// Double support per axis: p'' = c . (p, s, tau s, M_trailing + M_leading + T1, F1).
  const Eigen::Matrix<double, 1, 5>& double_support_coefficients() const { return ds_; }
  /// The hip-torque offset of the lateral axis in single support, -d pw m2 g h2 / h1 [N m].
  double lateral_hip_offset(int side) const;
  /// Eigenvalues of the single-support dynamics [1/s] (4): a real pair (falling) and an imaginary
  /// pair (swing), sorted by real part then imaginary part.
  Eigen::Vector4cd single_support_eigenvalues() const;

  /// Accelerations (s'', p'') [m/s^2] of one axis at time t into a phase of the given duration: the
  /// ODE the transitions solve, with the ramps and the load shift evaluated at t (in double support
  /// s'' = 0 and the foot does not move). double_support false: single support.
  Eigen::Vector2d accelerations(bool double_support, int axis, const ThreeLpState& state, const ThreeLpInputs& inputs,
                                double duration, double t) const;

  /// Augmented system matrices of one phase of the given duration [s] (> 0).
  SingleSupportMatrix single_support_system(double duration) const;
  DoubleSupportMatrix double_support_system(double duration) const;
  /// Their transitions over t in [0, duration]: expm(system * t); std::runtime_error naming t when
  /// it overflows (the falling mode grows as exp(4 t) on the iCub: phases of minutes).
  SingleSupportMatrix single_support_transition(double duration, double t) const;
  DoubleSupportMatrix double_support_transition(double duration, double t) const;
  /// Initial augmented state of a phase for one axis.
  Eigen::Matrix<double, kSingleSupportStates, 1> single_support_initial(int axis, const ThreeLpState& start,
                                                                      const ThreeLpInputs& inputs) const;
  Eigen::Matrix<double, kDoubleSupportStates, 1> double_support_initial(int axis, const ThreeLpState& touchdown,
                                                                      const ThreeLpInputs& inputs) const;

  /// State at t in [0, duration] of a single support of the given duration starting at `start`.
  ThreeLpState single_support(const ThreeLpState& start, const ThreeLpInputs& inputs, double duration, double t) const;
  /// State at t in [0, duration] of a double support of the given duration starting at `touchdown`
  /// (the end of single support, whose ankle torque at that instant the trailing ankle starts from).
  ThreeLpState double_support(const ThreeLpState& touchdown, const ThreeLpInputs& inputs, double duration,
                              double t) const;
  /// The leading foot becomes the stance foot: per axis (s, p, s', p') -> (-s, p - s, 0, p'), d -> -d.
  static ThreeLpState relabel(const ThreeLpState& end);
  /// One step: single support, double support (none when the fraction is 0), relabel.
  ThreeLpStep step(const ThreeLpState& start, const ThreeLpInputs& inputs, const StepTiming& timing) const;
  /// State at a phase in [0, 1] of the step (before the relabel; 1 is the end of double support).
  ThreeLpState state_at(const ThreeLpState& start, const ThreeLpInputs& inputs, const StepTiming& timing,
                        double phase) const;

 private:
  ThreeLpParameters p_;
  Eigen::Matrix<double, 2, 5> ss_;
  Eigen::Matrix<double, 1, 5> ds_;
};

}  // namespace dshumanoid
