// Bindings of cpp/include/dshumanoid/walking/{three_lp,gait,time_projection}.hpp.
#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "dshumanoid/walking/gait.hpp"
#include "dshumanoid/walking/three_lp.hpp"
#include "dshumanoid/walking/time_projection.hpp"
#include "pickle_state.hpp"

namespace py = pybind11;
using namespace dshumanoid;
using dshumanoid_bindings::def_pickle_by_attributes;

namespace {

using Matrix42 = Eigen::Matrix<double, 4, 2, Eigen::RowMajor>;
using Matrix25 = Eigen::Matrix<double, 2, 5, Eigen::RowMajor>;
using GainTable = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;

Matrix42 state_array(const ThreeLpState& s) {
  Matrix42 out;
  for (int a = 0; a < 2; ++a) out.col(a) = s.axis(a);
  return out;
}

ThreeLpState state_from_array(const Matrix42& x, int side) {
  ThreeLpState s;
  for (int a = 0; a < 2; ++a) s.set_axis(a, x.col(a));
  s.side = side;
  return s;
}

const char* kAxisNote =
    "Per-axis 2-vectors: index 0 x (forward), 1 y (left). Torques in the axis convention: component a drives the\n"
    "pelvis toward +a (about +y for x, about -x for y: a torque vector (tau_x, tau_y) is (tau_y, -tau_x)).\n"
    "The arrays read as read-only views: assign a whole array to change one (s.pelvis = [0.01, 0.0]).";

}  // namespace

void bind_walking(py::module_& m) {
  py::class_<ThreeLpParameters> params(m, "ThreeLpParameters",
                                       "3LP masses [kg], lengths [m], leg inertia [kg m^2] and gravity [m/s^2]. Defaults:\n"
                                       "the 3LP papers' iCub (27.6 kg, 1.05 m).");
  params
      .def(py::init([](double m1, double m2, double h1, double h2, double h3, double pw, double I2, double g) {
             ThreeLpParameters p;
             p.m1 = m1, p.m2 = m2, p.h1 = h1, p.h2 = h2, p.h3 = h3, p.pw = pw, p.I2 = I2, p.g = g;
             p.check();
             return p;
           }),
           py::kw_only(), py::arg("m1") = 14.98, py::arg("m2") = 6.34, py::arg("h1") = 0.49, py::arg("h2") = 0.232,
           py::arg("h3") = 0.196, py::arg("pw") = 0.068, py::arg("I2") = 0.159, py::arg("g") = 9.81,
           "ValueError naming the field when a value is not finite, m1, m2, h1, h2 or g is not positive, h3, pw or\n"
           "I2 is negative, or h2 >= h1.")
      .def_readwrite("m1", &ThreeLpParameters::m1, "upper body (pelvis, torso, arms, head) [kg]")
      .def_readwrite("m2", &ThreeLpParameters::m2, "each leg [kg]")
      .def_readwrite("h1", &ThreeLpParameters::h1, "pelvis (hip) height above the ground [m]")
      .def_readwrite("h2", &ThreeLpParameters::h2, "leg mass below the hip [m]")
      .def_readwrite("h3", &ThreeLpParameters::h3, "upper-body mass above the pelvis [m]")
      .def_readwrite("pw", &ThreeLpParameters::pw, "half the hip width: the hips at +-pw [m]")
      .def_readwrite("I2", &ThreeLpParameters::I2, "each leg's inertia about its mass [kg m^2]")
      .def_readwrite("g", &ThreeLpParameters::g, "gravity [m/s^2]")
      .def_property_readonly("total_mass", &ThreeLpParameters::total_mass, "M = m1 + 2 m2 [kg]")
      .def("check", &ThreeLpParameters::check, "ValueError naming the field when the parameters are not valid.")
      .def_static("paper_icub", &ThreeLpParameters::paper_icub, "The 3LP papers' iCub (27.6 kg): the defaults.")
      .def_static(
          "from_robot",
          [](const RobotModel& model, const Eigen::VectorXd& q, const std::string& left_sole, const std::string& right_sole,
             double g) { return three_lp_parameters_from_robot(model, q, left_sole, right_sole, g); },
          py::arg("model"), py::arg("q"), py::arg("left_sole") = "l_sole", py::arg("right_sole") = "r_sole",
          py::arg("g") = 9.81,
          "Refit to a RobotModel standing in configuration q (nq,) (upright, feet flat): legs are the subtrees\n"
          "below the floating base toward each sole (m2 their mean mass, m1 the rest); hips where each leg's\n"
          "first two joint axes meet (pw half their distance, h1 their mean height above the soles); h2 a leg's\n"
          "centre of mass below its hip, h3 the upper body's above the hips; I2 a leg's inertia about its centre\n"
          "of mass around the hip-to-hip axis. ValueError naming a missing or misplaced sole frame.")
      .def("__repr__", [](const ThreeLpParameters& p) {
        return "ThreeLpParameters(m1=" + std::to_string(p.m1) + ", m2=" + std::to_string(p.m2) + ", h1=" +
               std::to_string(p.h1) + ", h2=" + std::to_string(p.h2) + ", h3=" + std::to_string(p.h3) +
               ", pw=" + std::to_string(p.pw) + ", I2=" + std::to_string(p.I2) + ", g=" + std::to_string(p.g) + ")";
      });
  def_pickle_by_attributes(params, {"m1", "m2", "h1", "h2", "h3", "pw", "I2", "g"});

  py::class_<StepTiming> timing(m, "StepTiming",
                                "One step: single support for (1 - double_support_fraction) step_time [s], then double support.");
  timing
      .def(py::init([](double step_time, double fraction) {
             StepTiming t;
             t.step_time = step_time;
             t.double_support_fraction = fraction;
             t.check();
             return t;
           }),
           py::kw_only(), py::arg("step_time") = 0.4, py::arg("double_support_fraction") = 0.0,
           "step_time [s] positive (default 0.4, the reference's 2.5 Hz); double_support_fraction in [0, 1).")
      .def_readwrite("step_time", &StepTiming::step_time, "T [s]")
      .def_readwrite("double_support_fraction", &StepTiming::double_support_fraction, "T_ds / T in [0, 1)")
      .def_property_readonly("single_support", &StepTiming::single_support, "T_ss [s]")
      .def_property_readonly("double_support", &StepTiming::double_support, "T_ds [s]");
  def_pickle_by_attributes(timing, {"step_time", "double_support_fraction"});

  py::class_<ThreeLpState> state(m, "ThreeLpState",
                                 (std::string("3LP state in one phase, relative to the stance foot (the trailing foot in "
                                              "double support; there `swing` is the\nleading foot, fixed). ") +
                                  kAxisNote)
                                     .c_str());
  state
      .def(py::init([](const Eigen::Vector2d& swing, const Eigen::Vector2d& pelvis, const Eigen::Vector2d& swing_velocity,
                       const Eigen::Vector2d& pelvis_velocity, int side) {
             ThreeLpState s;
             s.swing = swing, s.pelvis = pelvis, s.swing_velocity = swing_velocity, s.pelvis_velocity = pelvis_velocity;
             s.side = side;
             s.check("ThreeLpState");
             return s;
           }),
           py::kw_only(), py::arg("swing") = Eigen::Vector2d::Zero(), py::arg("pelvis") = Eigen::Vector2d::Zero(),
           py::arg("swing_velocity") = Eigen::Vector2d::Zero(), py::arg("pelvis_velocity") = Eigen::Vector2d::Zero(),
           py::arg("side") = 1, "Positions (2,) [m], velocities (2,) [m/s]; side +1 when the left leg swings, -1 the right.")
      .def_readwrite("swing", &ThreeLpState::swing, "swing foot (2,) [m]")
      .def_readwrite("pelvis", &ThreeLpState::pelvis, "pelvis point (2,) [m]")
      .def_readwrite("swing_velocity", &ThreeLpState::swing_velocity, "(2,) [m/s]")
      .def_readwrite("pelvis_velocity", &ThreeLpState::pelvis_velocity, "(2,) [m/s]")
      .def_readwrite("side", &ThreeLpState::side, "+1: the left leg swings (its hip at +pw), -1: the right one")
      .def("as_array", &state_array,
           "(4, 2): rows [swing, pelvis, swing velocity, pelvis velocity], columns x, y [m, m/s].")
      .def_static(
          "from_array",
          [](const Matrix42& x, int side) {
            ThreeLpState s = state_from_array(x, side);
            s.check("ThreeLpState.from_array");
            return s;
          },
          py::arg("x"), py::arg("side") = 1, "From the (4, 2) layout of as_array().");
  def_pickle_by_attributes(state, {"swing", "pelvis", "swing_velocity", "pelvis_velocity", "side"});

  py::class_<ThreeLpInputs> inputs(m, "ThreeLpInputs",
                                   (std::string("Inputs and disturbances of one step [N m, N]. ") + kAxisNote).c_str());
  inputs
      .def(py::init([](const Eigen::Vector2d& hip_torque, const Eigen::Vector2d& hip_torque_ramp,
                       const Eigen::Vector2d& ankle_torque, const Eigen::Vector2d& ankle_torque_ramp,
                       const Eigen::Vector2d& leading_ankle_torque, const Eigen::Vector2d& pelvis_force,
                       const Eigen::Vector2d& torso_torque) {
             ThreeLpInputs in;
             in.hip_torque = hip_torque, in.hip_torque_ramp = hip_torque_ramp, in.ankle_torque = ankle_torque;
             in.ankle_torque_ramp = ankle_torque_ramp, in.leading_ankle_torque = leading_ankle_torque;
             in.pelvis_force = pelvis_force, in.torso_torque = torso_torque;
             in.check("ThreeLpInputs");
             return in;
           }),
           py::kw_only(), py::arg("hip_torque") = Eigen::Vector2d::Zero(), py::arg("hip_torque_ramp") = Eigen::Vector2d::Zero(),
           py::arg("ankle_torque") = Eigen::Vector2d::Zero(), py::arg("ankle_torque_ramp") = Eigen::Vector2d::Zero(),
           py::arg("leading_ankle_torque") = Eigen::Vector2d::Zero(), py::arg("pelvis_force") = Eigen::Vector2d::Zero(),
           py::arg("torso_torque") = Eigen::Vector2d::Zero(), "Each (2,); zero by default.")
      .def_readwrite("hip_torque", &ThreeLpInputs::hip_torque, "H2, the swing-hip torque on the swing leg, constant (2,) [N m]")
      .def_readwrite("hip_torque_ramp", &ThreeLpInputs::hip_torque_ramp, "rH2: H2 + rH2 t / T_ss (2,) [N m]")
      .def_readwrite("ankle_torque", &ThreeLpInputs::ankle_torque, "M3, the stance-ankle torque, constant (2,) [N m]")
      .def_readwrite("ankle_torque_ramp", &ThreeLpInputs::ankle_torque_ramp, "rM3: M3 + rM3 t / T_ss (2,) [N m]")
      .def_readwrite("leading_ankle_torque", &ThreeLpInputs::leading_ankle_torque,
                     "double support: the leading ankle's torque at its end, ramped from 0 (the next step's M3) (2,) [N m]")
      .def_readwrite("pelvis_force", &ThreeLpInputs::pelvis_force, "F1, constant (2,) [N]")
      .def_readwrite("torso_torque", &ThreeLpInputs::torso_torque, "T1, constant (2,) [N m]");
  def_pickle_by_attributes(inputs, {"hip_torque", "hip_torque_ramp", "ankle_torque", "ankle_torque_ramp",
                                    "leading_ankle_torque", "pelvis_force", "torso_torque"});

  py::class_<ThreeLpStep>(m, "ThreeLpStep", "One step of ThreeLp.step: touchdown, end of double support, next step's start.")
      .def_readonly("touchdown", &ThreeLpStep::touchdown, "end of single support (ThreeLpState)")
      .def_readonly("end", &ThreeLpStep::end, "end of double support, before the relabel")
      .def_readonly("next", &ThreeLpStep::next, "start of the next step (relabelled)");

  py::class_<ThreeLp>(m, "ThreeLp",
                      "The linear 3D walking model (Faraji & Ijspeert 2017), equations derived in docs/walking.md: single\n"
                      "and double support per axis, exact transitions (matrix exponential of the system augmented with the\n"
                      "ramps), the step with its relabel. Positions relative to the stance foot.")
      .def(py::init([](const ThreeLpParameters* p) { return ThreeLp(p ? *p : ThreeLpParameters::paper_icub()); }),
           py::arg("parameters") = nullptr, "parameters: ThreeLpParameters (None: the papers' iCub); ValueError naming a bad field.")
      .def_property_readonly("parameters", &ThreeLp::parameters, "the ThreeLpParameters")
      .def_property_readonly(
          "single_support_coefficients", [](const ThreeLp& m) { return Matrix25(m.single_support_coefficients()); },
          "(2, 5): rows (s'', p''), columns (s, p, H2, M3 + T1, F1): the single-support accelerations [m/s^2].")
      .def_property_readonly(
          "double_support_coefficients", [](const ThreeLp& m) { return Eigen::VectorXd(m.double_support_coefficients().transpose()); },
          "(5,): p'' = c . (p, s, tau s, M_trailing + M_leading + T1, F1) in double support [m/s^2].")
      .def("lateral_hip_offset", &ThreeLp::lateral_hip_offset, py::arg("side"),
           "The lateral hip-torque offset of single support, -side pw m2 g h2 / h1 [N m].")
      .def("single_support_eigenvalues", &ThreeLp::single_support_eigenvalues,
           "(4,) complex [1/s]: a real pair (falling) and an imaginary pair (swing), sorted by real then imaginary part.")
      .def("accelerations", &ThreeLp::accelerations, py::arg("double_support"), py::arg("axis"), py::arg("state"),
           py::arg("inputs"), py::arg("duration"), py::arg("t"),
           "(s'', p'') (2,) [m/s^2] of axis (0 x, 1 y) at time t [s] into a phase of `duration` [s]: the ODE the\n"
           "transitions solve. In double support s'' = 0 and the leading foot does not move.")
      .def("single_support_system", &ThreeLp::single_support_system, py::arg("duration"),
           "(12, 12) augmented single-support matrix of one axis, states [s, p, s', p', H2 (+ lateral offset), rH2, M3,\n"
           "rM3, F1, T1, w_H, w_M] (w: the ramps' integrals).")
      .def("double_support_system", &ThreeLp::double_support_system, py::arg("duration"),
           "(11, 11) augmented double-support matrix of one axis, states [s, p, s', p', M_trailing(0), M_leading, F1, T1,\n"
           "w_s = tau s, w_tr, w_ld].")
      .def("single_support_transition", &ThreeLp::single_support_transition, py::arg("duration"), py::arg("t"),
           "expm(single_support_system(duration) t) (12, 12).")
      .def("double_support_transition", &ThreeLp::double_support_transition, py::arg("duration"), py::arg("t"),
           "expm(double_support_system(duration) t) (11, 11).")
      .def("single_support_initial", &ThreeLp::single_support_initial, py::arg("axis"), py::arg("start"), py::arg("inputs"),
           "Augmented initial state (12,) of one axis.")
      .def("double_support_initial", &ThreeLp::double_support_initial, py::arg("axis"), py::arg("touchdown"),
           py::arg("inputs"), "Augmented initial state (11,) of one axis.")
      .def("single_support", &ThreeLp::single_support, py::arg("start"), py::arg("inputs"), py::arg("duration"), py::arg("t"),
           "ThreeLpState at t in [0, duration] [s] of a single support starting at `start`.")
      .def("double_support", &ThreeLp::double_support, py::arg("touchdown"), py::arg("inputs"), py::arg("duration"),
           py::arg("t"), "ThreeLpState at t in [0, duration] [s] of a double support starting at `touchdown`.")
      .def_static("relabel", &ThreeLp::relabel, py::arg("end"),
                  "The leading foot becomes the stance foot: per axis (s, p, s', p') -> (-s, p - s, 0, p'), side -> -side.")
      .def("step", &ThreeLp::step, py::arg("start"), py::arg("inputs"), py::arg("timing"),
           "One step (single support, double support, relabel): a ThreeLpStep.")
      .def("state_at", &ThreeLp::state_at, py::arg("start"), py::arg("inputs"), py::arg("timing"), py::arg("phase"),
           "ThreeLpState at phase in [0, 1] of the step (before the relabel).");

  py::class_<GaitCommand> command(m, "GaitCommand", "What periodic_gait solves for: a planar velocity and the fixed parts.");
  command
      .def(py::init([](const Eigen::Vector2d& velocity, const StepTiming* timing, std::optional<double> step_width,
                       const Eigen::Vector2d& ankle_torque, const Eigen::Vector2d& ankle_torque_ramp,
                       const Eigen::Vector2d& pelvis_force, const Eigen::Vector2d& torso_torque) {
             GaitCommand c;
             c.velocity = velocity;
             if (timing) c.timing = *timing;
             c.step_width = step_width;
             c.ankle_torque = ankle_torque, c.ankle_torque_ramp = ankle_torque_ramp;
             c.pelvis_force = pelvis_force, c.torso_torque = torso_torque;
             c.check();
             return c;
           }),
           py::kw_only(), py::arg("velocity") = Eigen::Vector2d::Zero(), py::arg("timing") = nullptr,
           py::arg("step_width") = py::none(), py::arg("ankle_torque") = Eigen::Vector2d::Zero(),
           py::arg("ankle_torque_ramp") = Eigen::Vector2d::Zero(), py::arg("pelvis_force") = Eigen::Vector2d::Zero(),
           py::arg("torso_torque") = Eigen::Vector2d::Zero(),
           "velocity (vx, vy) [m/s]; timing: StepTiming (None: 0.4 s, no double support); step_width: lateral distance\n"
           "between the feet at vy = 0 [m] (None: 2 pw); the first step's ankle torque and ramp (the second mirrors\n"
           "y) [N m]; constant pelvis_force [N] and torso_torque [N m]. ValueError naming a bad field.")
      .def_readwrite("velocity", &GaitCommand::velocity, "(vx, vy) [m/s]")
      .def_readwrite("timing", &GaitCommand::timing, "StepTiming")
      .def_readwrite("step_width", &GaitCommand::step_width, "[m] or None (2 pw)")
      .def_readwrite("ankle_torque", &GaitCommand::ankle_torque, "first step's M3 (2,) [N m]")
      .def_readwrite("ankle_torque_ramp", &GaitCommand::ankle_torque_ramp, "first step's rM3 (2,) [N m]")
      .def_readwrite("pelvis_force", &GaitCommand::pelvis_force, "F1 (2,) [N]")
      .def_readwrite("torso_torque", &GaitCommand::torso_torque, "T1 (2,) [N m]");

  py::class_<PeriodicGait>(m, "PeriodicGait",
                           "Two steps (the left leg swinging first) after which the 3LP state repeats.")
      .def_readonly("timing", &PeriodicGait::timing, "StepTiming")
      .def_readonly("velocity", &PeriodicGait::velocity, "(vx, vy) [m/s]")
      .def_readonly("step_width", &PeriodicGait::step_width, "[m]")
      .def_readonly("start", &PeriodicGait::start, "each step's start [ThreeLpState, ThreeLpState]")
      .def_readonly("inputs", &PeriodicGait::inputs, "each step's ThreeLpInputs (hip torques solved for)")
      .def_readonly("touchdown", &PeriodicGait::touchdown, "each step's end of single support")
      .def_readonly("residual", &PeriodicGait::residual, "largest |periodicity condition| of the solution [m, m/s]");

  m.def("periodic_gait", &periodic_gait, py::arg("model"), py::arg("command"),
        "The periodic gait of a ThreeLp for a GaitCommand: per axis the pelvis start and both steps' hip torques\n"
        "(constant and ramp) that land each swing foot at d b + v T with zero velocity (it starts at d b - v T) and\n"
        "bring the pelvis back after two steps. RuntimeError when the conditions are singular.");

  py::class_<TimeProjectionSettings> tp_settings(m, "TimeProjectionSettings", "Settings of TimeProjection.");
  tp_settings
      .def(py::init([](const StepTiming* timing, double lqr_exponent, double max_adjustment, int table_size,
                       int max_riccati_iterations, double riccati_tolerance) {
             TimeProjectionSettings s;
             if (timing) s.timing = *timing;
             s.lqr_exponent = lqr_exponent, s.max_adjustment = max_adjustment, s.table_size = table_size;
             s.max_riccati_iterations = max_riccati_iterations, s.riccati_tolerance = riccati_tolerance;
             s.check();
             return s;
           }),
           py::kw_only(), py::arg("timing") = nullptr, py::arg("lqr_exponent") = 1.1, py::arg("max_adjustment") = 0.1,
           py::arg("table_size") = 201, py::arg("max_riccati_iterations") = 10000, py::arg("riccati_tolerance") = 1e-12,
           "timing: StepTiming (None: 0.4 s, no double support); lqr_exponent c of R = 10^c / (M g)^2; max_adjustment:\n"
           "the footstep clip [m]; table_size: gain samples over the phase; Riccati iteration limit and tolerance.\n"
           "ValueError naming a bad field.")
      .def_readwrite("timing", &TimeProjectionSettings::timing, "StepTiming (0.4 s, no double support)")
      .def_readwrite("lqr_exponent", &TimeProjectionSettings::lqr_exponent, "c in R = 10^c / (M g)^2 (1.1)")
      .def_readwrite("max_adjustment", &TimeProjectionSettings::max_adjustment, "footstep clip per axis [m] (0.1)")
      .def_readwrite("table_size", &TimeProjectionSettings::table_size, "gain samples over the phase [0, 1] (201)")
      .def_readwrite("max_riccati_iterations", &TimeProjectionSettings::max_riccati_iterations, "(10000)")
      .def_readwrite("riccati_tolerance", &TimeProjectionSettings::riccati_tolerance,
                     "convergence: max |P_k+1 - P_k| <= tolerance max |P_k+1| (1e-12)");
  def_pickle_by_attributes(tp_settings, {"timing", "lqr_exponent", "max_adjustment", "table_size",
                                         "max_riccati_iterations", "riccati_tolerance"});

  py::class_<TimeProjectionData>(m, "TimeProjectionData", "The last footstep_adjustment call of one caller.")
      .def(py::init<>(), "Zeros.")
      .def_readonly("phase", &TimeProjectionData::phase, "phase of the call")
      .def_property_readonly("gain", [](const TimeProjectionData& d) { return Eigen::Vector4d(d.gain.transpose()); },
                             "K(phase) (4,)")
      .def_readonly("raw_adjustment", &TimeProjectionData::raw_adjustment, "K e per axis, unclipped (2,) [m]")
      .def_readonly("adjustment", &TimeProjectionData::adjustment, "clipped (2,) [m]")
      .def_readonly("clipped", &TimeProjectionData::clipped, "per axis [bool, bool]");

  py::class_<TimeProjection>(m, "TimeProjection",
                             "Time-projection footstep control on the 3LP: LQR on the step-to-step error map, the error at any\n"
                             "phase projected to the step start, giving a phase-varying gain K(phase) on the error [swing -\n"
                             "stance, pelvis - stance, swing velocity, pelvis velocity] (x and y alike). Output: the change of\n"
                             "the swing foot's landing position relative to the pelvis, clipped.")
      .def(py::init([](const ThreeLp& model, const TimeProjectionSettings* s) {
             return TimeProjection(model, s ? *s : TimeProjectionSettings{});
           }),
           py::arg("model"), py::arg("settings") = nullptr,
           "model: ThreeLp; settings: TimeProjectionSettings (None: defaults). RuntimeError when the Riccati iteration\n"
           "does not converge.")
      .def_property_readonly("settings", &TimeProjection::settings, "the TimeProjectionSettings")
      .def_property_readonly("step_matrix", &TimeProjection::step_matrix, "A (4, 4) of the error map x+ = A x + B h")
      .def_property_readonly("step_input", &TimeProjection::step_input, "B (4,) [m/(N m), m/(N m s)]")
      .def_property_readonly(
          "ramp_state_gain", [](const TimeProjection& t) { return Eigen::Vector4d(t.ramp_state_gain().transpose()); },
          "L_x (4,) of the zero-landing-velocity ramp r = L_x x + L_h h")
      .def_property_readonly("ramp_torque_gain", &TimeProjection::ramp_torque_gain, "L_h")
      .def_property_readonly(
          "lqr_gain", [](const TimeProjection& t) { return Eigen::Vector4d(t.lqr_gain().transpose()); },
          "K (4,): the hip torque h = -K x [N m per m, N m per m/s]")
      .def_property_readonly("riccati_solution", &TimeProjection::riccati_solution, "P (4, 4)")
      .def_property_readonly("riccati_iterations", &TimeProjection::riccati_iterations, "iterations to converge")
      .def_property_readonly("closed_loop", &TimeProjection::closed_loop, "A - B K (4, 4)")
      .def("closed_loop_eigenvalues", &TimeProjection::closed_loop_eigenvalues, "(4,) complex, largest magnitude first")
      .def_property_readonly(
          "gain_table", [](const TimeProjection& t) { return GainTable(t.gain_table()); },
          "(table_size, 4): row i is K at phase i / (table_size - 1)")
      .def("gain", [](const TimeProjection& t, double phase) { return Eigen::Vector4d(t.gain(phase).transpose()); },
           py::arg("phase"), "K(phase) (4,), phase in [0, 1] of the step (linear between the table's samples).")
      .def(
          "footstep_adjustment",
          [](const TimeProjection& t, double phase, const Matrix42& error, TimeProjectionData* data) {
            TimeProjectionData local;
            TimeProjectionData& d = data ? *data : local;
            t.footstep_adjustment(phase, error, d);
            return d.adjustment;
          },
          py::arg("phase"), py::arg("error"), py::arg("data") = nullptr,
          "Footstep change (2,) [m] relative to the pelvis, K(phase) e clipped per axis to +-max_adjustment, for the\n"
          "error e (4, 2): rows [swing - stance, pelvis - stance, swing velocity, pelvis velocity] minus the nominal\n"
          "gait's [m, m/s], columns x, y. data: a TimeProjectionData to fill (gain, raw and clipped values).");
}
