// Bindings of cpp/include/dshumanoid/ds/{quaternion_ds,virtual_object_ds,grasp_ds,coordinated_grasp,walk_ds}.hpp.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <string>

#include "argument_checks.hpp"
#include "dshumanoid/ds/coordinated_grasp.hpp"
#include "dshumanoid/ds/grasp_ds.hpp"
#include "dshumanoid/ds/quaternion_ds.hpp"
#include "dshumanoid/ds/virtual_object_ds.hpp"
#include "dshumanoid/ds/walk_ds.hpp"
#include "ndarray_rows.hpp"
#include "pickle_state.hpp"

namespace py = pybind11;
using namespace dshumanoid;
using dshumanoid_bindings::Array;
using dshumanoid_bindings::as_rows;
using dshumanoid_bindings::like_rows;
using dshumanoid_bindings::RowMatrix;
using dshumanoid_bindings::checked_finite;
using dshumanoid_bindings::checked_unit;
using dshumanoid_bindings::def_pickle_by_attributes;
using dshumanoid_bindings::def_pickle_by_constructor;

namespace {

using Matrix23 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;
using Matrix24 = Eigen::Matrix<double, 2, 4, Eigen::RowMajor>;
using Matrix26 = Eigen::Matrix<double, 2, 6, Eigen::RowMajor>;

Pose make_pose(const Eigen::Vector3d& x, const Eigen::Vector4d& q) {
  Pose p;
  p.x = x;
  p.q = q;
  return p;
}
Twist make_twist(const Eigen::Vector3d& v, const Eigen::Vector3d& w) {
  Twist t;
  t.v = v;
  t.w = w;
  return t;
}
Matrix26 twists_matrix(const std::array<Twist, 2>& t) {
  Matrix26 out;
  for (int h = 0; h < 2; ++h) out.row(h) << t[h].v.transpose(), t[h].w.transpose();
  return out;
}
Eigen::Matrix3d or_default(const std::optional<Eigen::Matrix3d>& A, double gain) {
  return A ? *A : Eigen::Matrix3d(gain * Eigen::Matrix3d::Identity());
}

// The bound class `name` of m, to add pickling to after its chain of definitions.
template <class T>
py::class_<T> bound(py::module_& m, const char* name) {
  return py::reinterpret_borrow<py::class_<T>>(m.attr(name));
}

}  // namespace

void bind_ds(py::module_& m) {
  m.def("orientation_error",
        [](const Quat& q, const Quat& q_target) {
          return orientation_error(checked_unit(q, "q"), checked_unit(q_target, "q_target"));
        },
        py::arg("q"), py::arg("q_target"),
        "k_q log(q (x) conj(q_target)) = vec(q (x) conj(q_target)) of eqs. 6/8/13, (3,), with the target's sign\n"
        "nearest to q (q and -q are the same rotation).");
  m.def("orientation_lyapunov",
        [](const Quat& q, const Quat& q_target) {
          return orientation_lyapunov(checked_unit(q, "q"), checked_unit(q_target, "q_target"));
        },
        py::arg("q"), py::arg("q_target"),
        "Lyapunov function of eq. 27: |q_target - q|^2 with the target's sign nearest to q.");
  m.def("wrap_angle", &wrap_angle, py::arg("angle"), "Angle wrapped to [-pi, pi) [rad].");

  py::class_<VirtualObjectDs>(m, "VirtualObjectDs",
                              "Virtual-object DS (eq. 13): tracks the real object's pose and twist.\n"
                              "Gains default to the reference code's A_x = -2.5 I, A_q = -7.5 I [1/s];\n"
                              "conditions 15 (symmetric negative definite) are checked.")
      .def(py::init([](std::optional<Eigen::Matrix3d> A_x, std::optional<Eigen::Matrix3d> A_q) {
             VirtualObjectParameters p;
             p.A_x = or_default(A_x, -2.5);
             p.A_q = or_default(A_q, -7.5);
             return VirtualObjectDs(p);
           }),
           py::kw_only(), py::arg("A_x") = py::none(), py::arg("A_q") = py::none(),
           "A_x, A_q (3, 3): position and orientation gains [1/s] (None: -2.5 I, -7.5 I); ValueError "
           "naming the gain unless symmetric negative definite (conditions 15).")
      .def_property_readonly("A_x", [](const VirtualObjectDs& d) { return d.parameters().A_x; }, "position gain (3, 3) [1/s]")
      .def_property_readonly("A_q", [](const VirtualObjectDs& d) { return d.parameters().A_q; }, "orientation gain (3, 3) [1/s]")
      .def(
          "velocity",
          [](const VirtualObjectDs& d, const Eigen::Vector3d& x_v, const Eigen::Vector4d& q_v, const Eigen::Vector3d& x_o,
             const Eigen::Vector4d& q_o, const Eigen::Vector3d& v_o, const Eigen::Vector3d& w_o) {
            const Twist t = d.velocity(make_pose(x_v, q_v), make_pose(x_o, q_o), make_twist(v_o, w_o));
            return py::make_tuple(t.v, t.w);
          },
          py::arg("x_v"), py::arg("q_v"), py::arg("x_o"), py::arg("q_o"), py::arg("v_o"), py::arg("w_o"),
          "(v_v, w_v) [m/s, rad/s] of the virtual object at pose (x_v, q_v), for the object at (x_o, q_o)\n"
          "moving at (v_o, w_o). Positions (3,), quaternions (4,) (w,x,y,z).")
      .def(
          "step",
          [](const VirtualObjectDs& d, const Eigen::Vector3d& x_v, const Eigen::Vector4d& q_v, const Eigen::Vector3d& x_o,
             const Eigen::Vector4d& q_o, const Eigen::Vector3d& v_o, const Eigen::Vector3d& w_o, double dt) {
            Pose v = make_pose(x_v, q_v);
            d.step(v, make_pose(x_o, q_o), make_twist(v_o, w_o), dt);
            return py::make_tuple(v.x, v.q);
          },
          py::arg("x_v"), py::arg("q_v"), py::arg("x_o"), py::arg("q_o"), py::arg("v_o"), py::arg("w_o"), py::arg("dt"),
          "New (x_v, q_v) after dt [s].");

  py::class_<SyncVariable>(m, "SyncVariable",
                           "tau_x(t) in [0, 1]: critically damped second-order filter of the reachability, C1 in time.")
      .def(py::init([](double tau, double tau_dot) {
             SyncVariable s;
             s.tau = tau;
             s.tau_dot = tau_dot;
             return s;
           }),
           py::arg("tau") = 0.0, py::arg("tau_dot") = 0.0, "tau (tau_x, 0 to 1) and tau_dot [1/s]; the default: at rest at 0.")
      .def_readwrite("tau", &SyncVariable::tau, "tau_x (0 to 1): 0 tracks the standing posture, 1 the grasp points")
      .def_readwrite("tau_dot", &SyncVariable::tau_dot, "d tau_x / dt [1/s]")
      .def("step", &SyncVariable::step, py::arg("target"), py::arg("rate"), py::arg("dt"),
           "Advance by dt [s] toward target (0 or 1) at natural frequency rate [1/s].");

  py::class_<GraspDsState>(m, "GraspDsState", "Desired hand poses being integrated, tau_x and tau_q (hand 0 left, 1 right).")
      .def(py::init([](const Matrix23& positions, const Matrix24& quaternions) {
             GraspDsState s;
             for (int h = 0; h < 2; ++h) s.hand[h] = make_pose(positions.row(h).transpose(), quaternions.row(h).transpose());
             return s;
           }),
           py::arg("positions"), py::arg("quaternions"), "positions (2, 3) [m], quaternions (2, 4) (w,x,y,z).")
      .def_property_readonly("positions", [](const GraspDsState& s) {
        Matrix23 out;
        for (int h = 0; h < 2; ++h) out.row(h) = s.hand[h].x.transpose();
        return out;
      }, "desired hand positions (2, 3) [m], row 0 left, row 1 right")
      .def_property_readonly("quaternions", [](const GraspDsState& s) {
        Matrix24 out;
        for (int h = 0; h < 2; ++h) out.row(h) = s.hand[h].q.transpose();
        return out;
      }, "desired hand orientations (2, 4) (w,x,y,z)")
      .def_property_readonly("tau_x", [](const GraspDsState& s) { return s.tau_x.tau; },
                             "sync parameter tau_x of eq. 3 (0 to 1): 0 tracks the standing posture, 1 the grasp points")
      .def_property_readonly("tau_x_dot", [](const GraspDsState& s) { return s.tau_x.tau_dot; }, "d tau_x / dt [1/s]")
      .def_readonly("tau_q", &GraspDsState::tau_q,
                    "orientation switch of eq. 6: 1 the grasp points' orientations (reachable), 0 the standing ones");

  py::class_<GraspDs>(m, "GraspDs",
                      "Grasp-DS of both hands: position eq. 3 (tau_x), orientation eq. 6 (tau_q).\n"
                      "Gains default to the reference code's A_x = -0.5 I, A_q = -1.5 I [1/s]; conditions 5 and 8\n"
                      "are checked. sync_rate: natural frequency of tau_x [1/s].")
      .def(py::init([](std::optional<Eigen::Matrix3d> A_x, std::optional<Eigen::Matrix3d> A_q, double sync_rate) {
             GraspDsParameters p;
             p.A_x = {or_default(A_x, -0.5), or_default(A_x, -0.5)};
             p.A_q = {or_default(A_q, -1.5), or_default(A_q, -1.5)};
             p.sync_rate = sync_rate;
             return GraspDs(p);
           }),
           py::kw_only(), py::arg("A_x") = py::none(), py::arg("A_q") = py::none(), py::arg("sync_rate") = 4.0,
           "A_x, A_q (3, 3): position and orientation gains of both hands [1/s] (None: -0.5 I, -1.5 I);\n"
           "sync_rate: natural frequency of tau_x [1/s], positive. ValueError naming the gain unless symmetric\n"
           "negative definite (conditions 5 and 8).")
      .def_property_readonly("A_x", [](const GraspDs& d) { return d.parameters().A_x[0]; }, "position gain (3, 3) of eq. 3 [1/s]")
      .def_property_readonly("A_q", [](const GraspDs& d) { return d.parameters().A_q[0]; }, "orientation gain (3, 3) of eq. 6 [1/s]")
      .def_property_readonly("sync_rate", [](const GraspDs& d) { return d.parameters().sync_rate; },
                             "natural frequency of tau_x [1/s] (0 -> 0.99 in 6.64 / sync_rate [s])")
      .def(
          "step",
          [](const GraspDs& d, GraspDsState& state, const Matrix23& grasp_positions, const Matrix24& grasp_quaternions,
             const Matrix23& grasp_velocities, const Matrix23& grasp_angular_velocities, const Matrix23& standing_positions,
             const Matrix24& standing_quaternions, bool reachable, double dt) {
            GraspTargets t;
            for (int h = 0; h < 2; ++h) {
              t.grasp[h] = make_pose(grasp_positions.row(h).transpose(), grasp_quaternions.row(h).transpose());
              t.grasp_twist[h] = make_twist(grasp_velocities.row(h).transpose(), grasp_angular_velocities.row(h).transpose());
              t.standing[h] = make_pose(standing_positions.row(h).transpose(), standing_quaternions.row(h).transpose());
            }
            t.reachable = reachable;
            return twists_matrix(d.step(state, t, dt));
          },
          py::arg("state"), py::arg("grasp_positions"), py::arg("grasp_quaternions"), py::arg("grasp_velocities"),
          py::arg("grasp_angular_velocities"), py::arg("standing_positions"), py::arg("standing_quaternions"),
          py::arg("reachable"), py::arg("dt"),
          "One tick: updates state in place (poses by eq. 16, tau_x, tau_q); returns the hand twists (2, 6)\n"
          "[v (m/s); w (rad/s)]. All per-hand arrays are (2, 3) or (2, 4), row 0 left, row 1 right.")
      .def(
          "position_velocity",
          [](const GraspDs& d, const Array& x, const Eigen::Vector3d& x_v, const Eigen::Vector3d& xdot_v,
             const Eigen::Vector3d& x_star, double tau, double tau_dot, int hand) {
            if (hand != 0 && hand != 1) throw std::invalid_argument("hand must be 0 (left) or 1 (right)");
            if (!(tau >= 0.0 && tau <= 1.0))
              throw std::invalid_argument("tau = " + std::to_string(tau) + " must be in [0, 1] (the sync parameter tau_x)");
            checked_finite(tau_dot, "tau_dot");
            checked_finite(x_v, "x_v");
            checked_finite(xdot_v, "xdot_v");
            checked_finite(x_star, "x_star");
            const auto rows = as_rows(x, 3, "x");
            Array out = like_rows(rows, 3);
            Eigen::Map<RowMatrix> o(out.mutable_data(), rows.view.rows(), 3);
            for (Eigen::Index i = 0; i < rows.view.rows(); ++i) {
              if (!rows.view.row(i).allFinite()) throw std::invalid_argument("x row " + std::to_string(i) + " is not finite");
              o.row(i) = GraspDs::position_velocity(rows.view.row(i).transpose(), x_v, xdot_v, x_star, tau, tau_dot,
                                                    d.parameters().A_x[hand]).transpose();
            }
            return out;
          },
          py::arg("x"), py::arg("x_v"), py::arg("xdot_v"), py::arg("x_star"), py::arg("tau"), py::arg("tau_dot"),
          py::arg("hand") = 0, "Eq. 3 at x (3,) or (N, 3) [m] -> velocities of the same shape [m/s].")
      .def(
          "orientation_velocity",
          [](const GraspDs& d, const Array& q, const Eigen::Vector4d& q_v, const Eigen::Vector3d& w_v,
             const Eigen::Vector4d& q_star, int tau_q, int hand) {
            if (hand != 0 && hand != 1) throw std::invalid_argument("hand must be 0 (left) or 1 (right)");
            if (tau_q != 0 && tau_q != 1) throw std::invalid_argument("tau_q must be 0 or 1");
            checked_unit(q_v, "q_v");
            checked_unit(q_star, "q_star");
            checked_finite(w_v, "w_v");
            const auto rows = as_rows(q, 4, "q");
            Array out = like_rows(rows, 3);
            Eigen::Map<RowMatrix> o(out.mutable_data(), rows.view.rows(), 3);
            for (Eigen::Index i = 0; i < rows.view.rows(); ++i) {
              const Eigen::Vector4d qi = rows.view.row(i).transpose();
              if (!qi.allFinite() || std::abs(qi.norm() - 1.0) > 1e-6)
                throw std::invalid_argument("q row " + std::to_string(i) + " is not a finite unit quaternion");
              o.row(i) = GraspDs::orientation_velocity(qi, q_v, w_v, q_star, tau_q, d.parameters().A_q[hand]).transpose();
            }
            return out;
          },
          py::arg("q"), py::arg("q_v"), py::arg("w_v"), py::arg("q_star"), py::arg("tau_q"), py::arg("hand") = 0,
          "Eq. 6 at q (4,) or (N, 4) -> angular velocities (3,) or (N, 3) [rad/s].");

  py::class_<BoxGraspState>(m, "BoxGraspState",
                            "Memory of BoxGraspParameters between calls: the grasped axis and the approach expansion.")
      .def(py::init<>(), "No grasp axis chosen yet (axis -1), full approach offset (expansion 1).")
      .def_readwrite("axis", &BoxGraspState::axis, "object axis whose faces are grasped, -1 before the first call")
      .def_readwrite("expansion", &BoxGraspState::expansion, "1 = full approach offset, 0 = on the faces");

  py::class_<BoxGraspParameters>(m, "BoxGraspParameters",
                                 "Grasp points on the two faces of a box (virtual object) best aligned with the hands.")
      .def(py::init([](const Eigen::Vector3d& size, double approach_offset, double closing_rate, double axis_hysteresis,
                       std::optional<Eigen::Matrix3d> left_R, std::optional<Eigen::Matrix3d> right_R, double hand_drop,
                       double support_clearance) {
             BoxGraspParameters p;
             p.size = size;
             p.approach_offset = approach_offset;
             p.closing_rate = closing_rate;
             p.axis_hysteresis = axis_hysteresis;
             p.hand_drop = hand_drop;
             if (!std::isfinite(hand_drop)) throw std::invalid_argument("hand_drop must be finite");
             p.support_clearance = support_clearance;
             if (!(support_clearance >= 0.0) || !std::isfinite(support_clearance))
               throw std::invalid_argument("support_clearance must be finite and >= 0, got " + std::to_string(support_clearance));
             if (left_R) p.grasp_R_hand[0] = *left_R;
             if (right_R) p.grasp_R_hand[1] = *right_R;
             if (!(size.minCoeff() > 0.0) || !size.allFinite()) throw std::invalid_argument("box size must be positive and finite");
             if (!(approach_offset >= 0.0) || !(closing_rate > 0.0)) throw std::invalid_argument("approach_offset >= 0 and closing_rate > 0 required");
             return p;
           }),
           py::arg("size"), py::kw_only(), py::arg("approach_offset") = 0.05, py::arg("closing_rate") = 5.0,
           py::arg("axis_hysteresis") = 0.1, py::arg("grasp_R_left_hand") = py::none(), py::arg("grasp_R_right_hand") = py::none(),
           py::arg("hand_drop") = 0.0, py::arg("support_clearance") = 0.0,
           "size (3,) box edges [m]; approach_offset [m] shrinks at closing_rate [1/s] while closing;\n"
           "grasp_R_*_hand: hand frame orientation in the grasp frame (z into the object, x forward);\n"
           "hand_drop: the hand frames this far below the faces' centres (where the palm touches) [m];\n"
           "support_clearance: but at least this far above the box's lowest point (its support) [m].")
      .def_readonly("size", &BoxGraspParameters::size, "box edge lengths along the object axes (3,) [m]")
      .def_readonly("approach_offset", &BoxGraspParameters::approach_offset, "extra face distance while approaching [m]")
      .def_readonly("closing_rate", &BoxGraspParameters::closing_rate, "decay rate of approach_offset while closing [1/s]")
      .def_readonly("axis_hysteresis", &BoxGraspParameters::axis_hysteresis, "|cos| margin before the grasp axis changes [-]")
      .def_readonly("hand_drop", &BoxGraspParameters::hand_drop, "the hand frames this far below the faces' centres [m]")
      .def_readonly("support_clearance", &BoxGraspParameters::support_clearance,
                    "the hand frames at least this far above the box's lowest point [m]")
      .def_property_readonly("grasp_R_left_hand", [](const BoxGraspParameters& p) { return p.grasp_R_hand[0]; },
                             "left hand frame orientation in its grasp frame (3, 3) (z into the object, x forward)")
      .def_property_readonly("grasp_R_right_hand", [](const BoxGraspParameters& p) { return p.grasp_R_hand[1]; },
                             "right hand frame orientation in its grasp frame (3, 3) (z into the object, x forward)")
      .def(
          "points",
          [](const BoxGraspParameters& p, BoxGraspState& state, const Eigen::Vector3d& x_v, const Eigen::Vector4d& q_v,
             const Eigen::Vector3d& v_v, const Eigen::Vector3d& w_v, const Eigen::Vector3d& left_hand,
             const Eigen::Vector3d& right_hand, const Eigen::Vector3d& forward, bool closing, double dt) {
            const GraspPoints g = box_grasp_points(p, state, make_pose(x_v, q_v), make_twist(v_v, w_v), left_hand,
                                                   right_hand, forward, closing, dt);
            Matrix23 x, v, w;
            Matrix24 q;
            for (int h = 0; h < 2; ++h) {
              x.row(h) = g.pose[h].x.transpose();
              q.row(h) = g.pose[h].q.transpose();
              v.row(h) = g.twist[h].v.transpose();
              w.row(h) = g.twist[h].w.transpose();
            }
            py::dict out;
            out["positions"] = x;
            out["quaternions"] = q;
            out["velocities"] = v;
            out["angular_velocities"] = w;
            out["axis"] = g.axis;
            return out;
          },
          py::arg("state"), py::arg("x_v"), py::arg("q_v"), py::arg("v_v"), py::arg("w_v"), py::arg("left_hand"),
          py::arg("right_hand"), py::arg("forward"), py::arg("closing"), py::arg("dt"),
          "Grasp poses/velocities: dict of positions (2, 3), quaternions (2, 4), velocities (2, 3),\n"
          "angular_velocities (2, 3), axis; advances state (axis choice, approach offset) by dt.");

  py::class_<CoordinatedGraspState>(m, "CoordinatedGraspState",
                                    "State of CoordinatedGrasp: the virtual object, whether eq. 13 drives it, the grasp\n"
                                    "axis and approach offset (box), the desired hands, tau_x and tau_q (ds).")
      .def(py::init([](const Matrix23& positions, const Matrix24& quaternions, const Eigen::Vector4d& object_quaternion) {
             CoordinatedGraspState s;
             std::array<Pose, 2> hands;
             for (int h = 0; h < 2; ++h) hands[h] = make_pose(positions.row(h).transpose(), quaternions.row(h).transpose());
             CoordinatedGrasp::reset(s, hands, checked_unit(object_quaternion, "object_quaternion"));
             return s;
           }),
           py::arg("positions"), py::arg("quaternions"), py::arg("object_quaternion"),
           "Desired hands at positions (2, 3) [m], quaternions (2, 4) (w,x,y,z), tau_x = tau_q = 0; the virtual\n"
           "object at their midpoint with orientation object_quaternion (4,). ValueError naming a non-finite\n"
           "or non-unit input.")
      .def_property_readonly("virtual_object_position", [](const CoordinatedGraspState& s) { return s.virtual_object.x; },
                             "x_v (3,) [m]")
      .def_property_readonly("virtual_object_quaternion", [](const CoordinatedGraspState& s) { return s.virtual_object.q; },
                             "q_v (4,) (w,x,y,z)")
      .def_readonly("tracking", &CoordinatedGraspState::tracking,
                    "eq. 13 drives the virtual object (the object was reachable at the last step); else it stays\n"
                    "put")
      .def_property_readonly("ds", [](const CoordinatedGraspState& s) { return s.ds; },
                             "a copy of the grasp-DS state: desired hands, tau_x, tau_q (GraspDsState)")
      .def_property_readonly("box", [](const CoordinatedGraspState& s) { return s.box; },
                             "a copy of the grasp axis and approach expansion (BoxGraspState)");

  py::class_<CoordinatedGrasp>(m, "CoordinatedGrasp",
                               "The two-hand grasp of Sec. II-A in one step, as the controller runs it: the virtual\n"
                               "object (eq. 13; a grasp starts it at the hands' midpoint, then drives it toward the\n"
                               "object with its linear and angular velocity), box grasp points on it, the\n"
                               "grasp-DS (eqs. 3, 6, 16; tau_x up while reachable, down at once when not).")
      .def(py::init([](const BoxGraspParameters& box, const GraspDs* grasp_ds, const VirtualObjectDs* virtual_object_ds) {
             return CoordinatedGrasp(virtual_object_ds ? virtual_object_ds->parameters() : VirtualObjectParameters{},
                                     grasp_ds ? grasp_ds->parameters() : GraspDsParameters{}, box);
           }),
           py::arg("box"), py::kw_only(), py::arg("grasp_ds") = nullptr, py::arg("virtual_object_ds") = nullptr,
           "box: BoxGraspParameters; grasp_ds: GraspDs (None: its defaults); virtual_object_ds: VirtualObjectDs\n"
           "(None: its defaults).")
      .def_property_readonly("box", [](const CoordinatedGrasp& g) { return g.box(); }, "the BoxGraspParameters (a copy)")
      .def_property_readonly("grasp_ds", [](const CoordinatedGrasp& g) { return g.grasp_ds(); }, "the GraspDs (a copy)")
      .def_property_readonly("virtual_object_ds", [](const CoordinatedGrasp& g) { return g.virtual_object_ds(); },
                             "the VirtualObjectDs (a copy)")
      .def(
          "step",
          [](const CoordinatedGrasp& g, CoordinatedGraspState& state, const Eigen::Vector3d& x_o, const Eigen::Vector4d& q_o,
             const Eigen::Vector3d& v_o, const Eigen::Vector3d& w_o, const Matrix23& standing_positions,
             const Matrix24& standing_quaternions, bool reachable, bool closing, const Eigen::Vector3d& forward, double dt) {
            CoordinatedGraspInput in;
            in.object = make_pose(checked_finite(x_o, "x_o"), checked_unit(q_o, "q_o"));
            in.object_twist = make_twist(checked_finite(v_o, "v_o"), checked_finite(w_o, "w_o"));
            for (int h = 0; h < 2; ++h)
              in.standing[h] = make_pose(standing_positions.row(h).transpose(), standing_quaternions.row(h).transpose());
            in.forward = forward;
            in.reachable = reachable;
            in.closing = closing;
            const CoordinatedGraspOutput o = g.step(state, in, dt);
            Matrix23 x, v, w;
            Matrix24 q;
            for (int h = 0; h < 2; ++h) {
              x.row(h) = o.points.pose[h].x.transpose();
              q.row(h) = o.points.pose[h].q.transpose();
              v.row(h) = o.points.twist[h].v.transpose();
              w.row(h) = o.points.twist[h].w.transpose();
            }
            py::dict out;
            out["virtual_position"] = o.virtual_object.x;
            out["virtual_quaternion"] = o.virtual_object.q;
            out["virtual_velocity"] = o.virtual_twist.v;
            out["virtual_angular_velocity"] = o.virtual_twist.w;
            out["positions"] = x;
            out["quaternions"] = q;
            out["velocities"] = v;
            out["angular_velocities"] = w;
            out["axis"] = o.points.axis;
            out["hand_twists"] = twists_matrix(o.hand_twist);
            return out;
          },
          py::arg("state"), py::arg("x_o"), py::arg("q_o"), py::arg("v_o"), py::arg("w_o"), py::arg("standing_positions"),
          py::arg("standing_quaternions"), py::arg("reachable"), py::arg("closing"), py::arg("forward"), py::arg("dt"),
          "One tick of dt [s] toward the object at (x_o (3,), q_o (4,)) moving at (v_o, w_o) [m/s, rad/s] (world),\n"
          "the hands' standing poses (2, 3), (2, 4), reachable (tau_x up, eq. 13 on), closing (the approach\n"
          "offset closes), forward (3,): advances state. Returns what the step used: virtual_position (3,),\n"
          "virtual_quaternion (4,), virtual_velocity, virtual_angular_velocity (3,), the grasp points'\n"
          "positions (2, 3), quaternions (2, 4), velocities, angular_velocities (2, 3), axis, and the\n"
          "hands' hand_twists (2, 6) [v; w]. ValueError naming a bad input (state unchanged).");

  py::class_<WalkDs>(m, "WalkDs",
                     "Walk-DS on the plane: x_dot = A (x - target) saturated at max_speed [m/s]; heading rate\n"
                     "-heading_gain * wrap(theta - atan2(x_dot)) saturated at max_turn_rate [rad/s].")
      .def(py::init([](std::optional<Eigen::Matrix2d> A, const Eigen::Vector2d& target, double heading_gain, double max_speed,
                       double max_turn_rate) {
             WalkDsParameters p;
             if (A) p.A = *A;
             p.target = target;
             p.heading_gain = heading_gain;
             p.max_speed = max_speed;
             p.max_turn_rate = max_turn_rate;
             return WalkDs(p);
           }),
           py::kw_only(), py::arg("A") = py::none(), py::arg("target") = Eigen::Vector2d::Zero(), py::arg("heading_gain") = 2.0,
           py::arg("max_speed") = 0.3, py::arg("max_turn_rate") = 1.0,
           "A (2, 2) [1/s] symmetric negative definite (None: -I); target x* (2,) [m]; heading_gain "
           "[1/s], max_speed [m/s], max_turn_rate [rad/s] positive; ValueError naming the parameter "
           "otherwise.")
      .def_property_readonly("A", [](const WalkDs& d) { return d.parameters().A; }, "position gain (2, 2) [1/s]")
      .def_property_readonly("target", [](const WalkDs& d) { return d.parameters().target; }, "planar target x* (2,) [m]")
      .def_property_readonly("max_speed", [](const WalkDs& d) { return d.parameters().max_speed; }, "speed limit [m/s]")
      .def_property_readonly("max_turn_rate", [](const WalkDs& d) { return d.parameters().max_turn_rate; }, "heading rate limit [rad/s]")
      .def_property_readonly("heading_gain", [](const WalkDs& d) { return d.parameters().heading_gain; }, "heading gain k_b [1/s]")
      .def(
          "velocity",
          [](const WalkDs& d, const Array& x) {
            const auto rows = as_rows(x, 2, "x");
            Array out = like_rows(rows, 2);
            Eigen::Map<RowMatrix> o(out.mutable_data(), rows.view.rows(), 2);
            for (Eigen::Index i = 0; i < rows.view.rows(); ++i) o.row(i) = d.velocity(rows.view.row(i).transpose()).transpose();
            return out;
          },
          py::arg("x"), "Planar velocity [m/s] at x (2,) or (N, 2) [m].")
      .def("heading_rate", &WalkDs::heading_rate, py::arg("theta"), py::arg("velocity"),
           "Heading rate [rad/s] for heading theta [rad] and planar velocity (2,).")
      .def(
          "step",
          [](const WalkDs& d, const Eigen::Vector2d& x, double theta, double dt) {
            if (!(dt > 0.0)) throw std::invalid_argument("dt must be positive");
            const Eigen::Vector2d v = d.velocity(x);
            const double w = d.heading_rate(theta, v);
            return py::make_tuple(Eigen::Vector2d(x + v * dt), wrap_angle(theta + w * dt), v, w);
          },
          py::arg("x"), py::arg("theta"), py::arg("dt"), "(x_next, theta_next, x_dot, theta_dot) after dt [s].");

  // Picklable (multiprocessing): state {field: value}; parameter classes rebuilt through their
  // constructors, so a state failing their checks raises as a call would.
  auto sync = bound<SyncVariable>(m, "SyncVariable");
  def_pickle_by_attributes(sync, {"tau", "tau_dot"});
  auto box_state = bound<BoxGraspState>(m, "BoxGraspState");
  def_pickle_by_attributes(box_state, {"axis", "expansion"});
  auto box = bound<BoxGraspParameters>(m, "BoxGraspParameters");
  def_pickle_by_constructor(box, {"size", "approach_offset", "closing_rate", "axis_hysteresis", "grasp_R_left_hand",
                                  "grasp_R_right_hand", "hand_drop", "support_clearance"});
  auto virtual_object = bound<VirtualObjectDs>(m, "VirtualObjectDs");
  def_pickle_by_constructor(virtual_object, {"A_x", "A_q"});
  auto grasp = bound<GraspDs>(m, "GraspDs");
  def_pickle_by_constructor(grasp, {"A_x", "A_q", "sync_rate"});
  auto coordinated = bound<CoordinatedGrasp>(m, "CoordinatedGrasp");
  def_pickle_by_constructor(coordinated, {"box", "grasp_ds", "virtual_object_ds"});
  auto walk = bound<WalkDs>(m, "WalkDs");
  def_pickle_by_constructor(walk, {"A", "target", "heading_gain", "max_speed", "max_turn_rate"});
}
