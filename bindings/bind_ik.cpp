// Bindings of cpp/include/dshumanoid/ik/.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>
#include <optional>

#include "dshumanoid/model/kinematics.hpp"

#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/ik/feasibility.hpp"
#include "dshumanoid/ik/force_tracking.hpp"
#include "dshumanoid/ik/qp_solver.hpp"
#include "dshumanoid/ik/whole_body_ik.hpp"
#include "dshumanoid/model/robot_model.hpp"
#include "in_use.hpp"
#include "pickle_state.hpp"

namespace py = pybind11;
using namespace dshumanoid;
using dshumanoid_bindings::check_not_in_use;
using dshumanoid_bindings::InUse;

namespace {

// A task's weight from Python: a number (one for every row) or one number per row; a bool or
// anything else is a ValueError naming `who`.
Eigen::VectorXd row_weights(const py::object& weight, const std::string& who) {
  const bool listed = py::isinstance<py::array>(weight) || py::isinstance<py::sequence>(weight);
  if (!listed && !PyBool_Check(weight.ptr()) && PyNumber_Check(weight.ptr()))
    return Eigen::VectorXd::Constant(1, py::float_(weight).cast<double>());
  if (listed) try {
      return weight.cast<Eigen::VectorXd>();
    } catch (const py::cast_error&) {
    }
  throw std::invalid_argument(who + ": weight must be a number or one number per row, got " +
                              py::repr(weight).cast<std::string>().substr(0, 80));
}

// Every binding taking an IkData: it must be this ik's and not in a solve of another thread.
void check_ik_data(const WholeBodyIk& ik, const IkData& data) {
  ik.check_data(data);
  check_not_in_use(&data, "IkData");
}

void check_feasibility_data(const FeasibilityChecker& checker, const FeasibilityData& data) {
  checker.check_data(data);
  check_not_in_use(&data, "FeasibilityData");
}

TaskType task_type(const std::string& name) {
  for (TaskType t : {TaskType::FramePose, TaskType::FramePosition, TaskType::FrameOrientation, TaskType::CenterOfMass,
                     TaskType::CenterOfMassVelocity, TaskType::RelativePose, TaskType::Posture})
    if (name == to_string(t)) return t;
  throw std::invalid_argument("unknown IK task type '" + name +
                              "' (frame_pose, frame_position, frame_orientation, com, com_velocity, relative_pose, posture)");
}

int task_of(const WholeBodyIk& ik, const py::object& task) {
  if (py::isinstance<py::str>(task)) return ik.task_id(task.cast<std::string>());
  const int t = task.cast<int>();
  if (t < 0 || t >= static_cast<int>(ik.tasks().size())) throw std::invalid_argument("IK task index out of range");
  return t;
}

py::dict result_dict(const WholeBodyIk& ik, const IkResult& r, const Eigen::VectorXd& q) {
  py::dict out, residuals;
  for (size_t t = 0; t < ik.tasks().size(); ++t) residuals[py::str(ik.tasks()[t].name)] = r.residuals[t];
  py::list unmet, limits;
  for (int t : r.unmet_tasks) unmet.append(ik.tasks()[t].name);
  for (int j : r.active_limits) limits.append(ik.model().joint_names[j]);
  out["q"] = q;
  out["status"] = to_string(r.status);
  out["iterations"] = r.iterations;
  out["qp_iterations"] = r.qp_iterations;
  out["hard_met"] = r.hard_met;
  out["hard_residual"] = r.hard_residual;
  out["residuals"] = residuals;
  out["unmet"] = unmet;
  out["active_limits"] = limits;
  out["collision_rows"] = r.collision_rows;
  out["collision_rows_dropped"] = r.collision_rows_dropped;
  return out;
}

}  // namespace

void bind_ik(py::module_& m) {
  py::class_<TaskSpec> task_spec(m, "TaskSpec",
                       "An IK task. type: 'frame_pose' (6 rows: position [m]; orientation [rad]), 'frame_position',\n"
                       "'frame_orientation' (3), 'com' (3), 'com_velocity' (3: the CoM moves target velocity [m/s] x dt\n"
                       "from the solve's start), 'relative_pose' (6: frame placed at the target in reference_frame's axes,\n"
                       "e.g. one hand relative to the other), 'posture' (njoints). weight: scalar or one per row;\n"
                       "hard: bool or one per row (hard rows are equality constraints); active: initial runtime flag.\n"
                       "tolerance [m or rad]: residual above which the task is reported unmet.\n"
                       "Picklable: the state is its constructor's keywords.");
  task_spec.def(py::init([](const std::string& name, const std::string& type, const std::string& frame, const py::object& weight,
                       const py::object& hard, double tolerance, const std::string& reference_frame, bool active) {
             TaskSpec t;
             t.name = name;
             t.type = task_type(type);
             t.frame = frame;
             t.reference_frame = reference_frame;
             // as documented: a scalar weight or hard flag is one for every row
             t.weight = row_weights(weight, "TaskSpec '" + name + "'");
             if (PyBool_Check(hard.ptr()))
               t.hard = {hard.cast<bool>()};
             else
               try {
                 t.hard = hard.cast<std::vector<bool>>();
               } catch (const py::cast_error&) {
                 throw std::invalid_argument("TaskSpec '" + name + "': hard must be True/False or one per row, got " +
                                             py::repr(hard).cast<std::string>().substr(0, 80));
               }
             t.tolerance = tolerance;
             t.active = active;
             return t;
           }),
           py::arg("name"), py::arg("type"), py::arg("frame") = "", py::arg("weight") = 1.0,
           py::arg("hard") = false, py::arg("tolerance") = 1e-3, py::kw_only(),
           py::arg("reference_frame") = "", py::arg("active") = true,
           "name: task name (unique in a WholeBodyIk); type, frame, weight, hard, tolerance, reference_frame, active:\n"
           "as the class describes. ValueError on an unknown type or a weight/hard of the wrong kind (naming the task).")
      .def_readonly("name", &TaskSpec::name, "task name (set_target and friends take it or the task index)")
      .def_readonly("reference_frame", &TaskSpec::reference_frame, "frame the target is expressed in (relative_pose only; '' otherwise)")
      .def_readonly("active", &TaskSpec::active, "initial runtime flag: inactive tasks are left out of the QP and of the residuals")
      .def_property_readonly("type", [](const TaskSpec& t) { return to_string(t.type); },
                             "frame_pose, frame_position, frame_orientation, com, com_velocity, relative_pose or posture")
      .def_readonly("frame", &TaskSpec::frame, "frame the task moves (frame and relative tasks; '' otherwise)")
      .def_readonly("weight", &TaskSpec::weight, "weight per row, or one for all rows (ignored on hard rows)")
      .def_readonly("hard", &TaskSpec::hard, "hard (equality constraint) flag per row, or one for all rows; empty: all soft")
      .def_readonly("tolerance", &TaskSpec::tolerance, "residual above which the task is reported unmet [m or rad]")
      .def("__repr__", [](const TaskSpec& t) { return "<TaskSpec '" + t.name + "' " + to_string(t.type) + " " + t.frame + ">"; });
  dshumanoid_bindings::def_pickle_by_constructor(
      task_spec, {"name", "type", "frame", "weight", "hard", "tolerance", "reference_frame", "active"});

  m.def("default_humanoid_tasks", &default_humanoid_tasks, py::arg("pelvis") = "root_link", py::arg("torso") = "chest",
        py::arg("head") = "head", py::arg("left_foot") = "l_sole", py::arg("right_foot") = "r_sole",
        py::arg("left_hand") = "l_hand", py::arg("right_hand") = "r_hand", py::arg("posture_weight") = 1e-4,
        "The reference task set: com (x, y hard; z 0.01), pelvis/torso/head orientation (0.01), feet pose (hard),\n"
        "hands pose (1.0), posture (posture_weight).");

  py::class_<IkData>(m, "IkData",
                     "The runtime task set (targets, weights, hard and active flags) and work memory of a WholeBodyIk\n"
                     "(create with ik.create_data(); change it with the ik's setters).")
      .def_property_readonly("target_positions", [](const IkData& d) { return d.target_position; },
                             "position target per task (3,) [m] (frame, com and relative tasks)")
      .def_property_readonly("target_orientations", [](const IkData& d) { return d.target_orientation; },
                             "orientation target per task (4,) (w,x,y,z) (frame and relative tasks)")
      .def_property_readonly("target_velocities", [](const IkData& d) { return d.target_velocity; },
                             "velocity target per task (3,) [m/s] (com_velocity tasks)")
      .def_property_readonly("weights", [](const IkData& d) { return d.weight; }, "per task, one per row")
      .def_property_readonly("hard", [](const IkData& d) { return d.hard; }, "per task, one flag per row")
      .def_property_readonly("active", [](const IkData& d) {
        std::vector<bool> a;
        for (char c : d.active) a.push_back(c != 0);
        return a;
      }, "per task")
      .def_property_readonly("base_task", [](const IkData& d) {
        check_not_in_use(&d, "IkData");  // written by a solve
        return d.base_task;
      }, "task whose hard pose gave the base velocity in the last QP (-1: none)")
      .def_property_readonly("com_start", [](const IkData& d) {
        check_not_in_use(&d, "IkData");
        return Eigen::Vector3d(d.com_start);
      }, "CoM at the last solve's start [m]")
      .def("__copy__", [](const IkData& d) {
        check_not_in_use(&d, "IkData");
        return IkData(d);
      })
      .def("__deepcopy__", [](const IkData& d, const py::dict&) {
        check_not_in_use(&d, "IkData");
        return IkData(d);
      }, py::arg("memo"), "An independent IkData of the same ik, holding the same task set and targets (e.g. one per thread).");

  py::class_<WholeBodyIk>(m, "WholeBodyIk",
                          "Whole-body IK of eq. 17 (slack eliminated, Gauss-Newton, Goldfarb-Idnani QP).")
      .def(py::init([](const RobotModel& model, std::optional<std::vector<TaskSpec>> tasks, double damping, double damping_min,
                       int max_iterations, double max_step,
                       double step_tolerance, bool velocity_limits, double dt, std::optional<Eigen::VectorXd> lower_limits,
                       std::optional<Eigen::VectorXd> upper_limits, const CollisionModel* collision, double collision_distance,
                       double collision_margin, int collision_rows) {
             IkSettings s;
             s.damping = damping;
             s.damping_min = damping_min;
             s.max_iterations = max_iterations;
             s.max_step = max_step;
             s.step_tolerance = step_tolerance;
             s.velocity_limits = velocity_limits;
             s.dt = dt;
             if (lower_limits) s.lower_limits = *lower_limits;
             if (upper_limits) s.upper_limits = *upper_limits;
             s.collision_distance = collision_distance;
             s.collision_margin = collision_margin;
             s.collision_rows = collision_rows;
             return WholeBodyIk(model, tasks ? *tasks : default_humanoid_tasks(), s, collision);
           }),
           py::arg("model"), py::arg("tasks") = py::none(), py::kw_only(), py::arg("damping") = 0.01, py::arg("damping_min") = 1e-6,
           py::arg("max_iterations") = 50, py::arg("max_step") = 0.2, py::arg("step_tolerance") = 1e-10, py::arg("velocity_limits") = false,
           py::arg("dt") = 0.01, py::arg("lower_limits") = py::none(), py::arg("upper_limits") = py::none(),
           py::arg("collision") = py::none(), py::arg("collision_distance") = 0.0, py::arg("collision_margin") = 0.005,
           py::arg("collision_rows") = 8, py::keep_alive<1, 2>(), py::keep_alive<1, 13>(),
           "tasks default to default_humanoid_tasks(); limits (njoints,) default to the model's. collision: a\n"
           "CollisionModel of the same robot; with collision_distance > 0 [m] each Gauss-Newton step keeps the\n"
           "collision_rows closest pairs nearer than it at least collision_margin [m] apart (linearised rows of the\n"
           "QP; left out when they cannot hold with the hard tasks and limits). ValueError on a collision_distance\n"
           "> 0 without a CollisionModel, a margin outside [0, collision_distance) or collision_rows < 1.")
      .def_property_readonly("tasks", [](const WholeBodyIk& ik) { return ik.tasks(); }, "the TaskSpecs it was built with, in task-index order")
      .def_property_readonly("task_names", [](const WholeBodyIk& ik) {
        std::vector<std::string> names;
        for (const auto& t : ik.tasks()) names.push_back(t.name);
        return names;
      }, "task names, in task-index order")
      .def("create_data", &WholeBodyIk::create_data, py::keep_alive<0, 1>(),
           "The IkData of this ik (one per thread: solve releases the GIL). Other iks refuse it with ValueError.")
      .def(
          "set_target",
          [](const WholeBodyIk& ik, IkData& data, const py::object& task, std::optional<Eigen::Vector3d> position,
             std::optional<Eigen::Vector4d> quaternion, std::optional<Eigen::VectorXd> posture) {
            check_ik_data(ik, data);
            const int t = task_of(ik, task);
            const TaskSpec& spec = ik.tasks()[t];
            if (!position && !quaternion && !posture)
              throw std::invalid_argument("set_target: give position, quaternion or posture for task '" + spec.name + "'");
            if (posture && spec.type != TaskType::Posture)
              throw std::invalid_argument("set_target: posture applies to a posture task; task '" + spec.name + "' is " +
                                          to_string(spec.type));
            if (spec.type == TaskType::Posture && (position || quaternion))
              throw std::invalid_argument("set_target: task '" + spec.name + "' is a posture task: give posture=");
            if (position) ik.set_position_target(data, t, *position);
            if (quaternion) ik.set_orientation_target(data, t, *quaternion);
            if (posture) ik.set_posture_target(data, *posture);
          },
          py::arg("data"), py::arg("task"), py::kw_only(), py::arg("position") = py::none(), py::arg("quaternion") = py::none(),
          py::arg("posture") = py::none(), "Target of a task (name or index): position (3,) [m], quaternion (4,) (w,x,y,z).")
      .def(
          "set_targets_from_configuration",
          [](const WholeBodyIk& ik, IkData& data, const Eigen::VectorXd& q) {
            check_ik_data(ik, data);
            ik.set_targets_from_configuration(data, q);
          },
          py::arg("data"), py::arg("q"),
           "Every task's target from the placements at configuration q (nq,).")
      .def(
          "set_weight",
          [](const WholeBodyIk& ik, IkData& data, const py::object& task, const py::object& weight) {
            check_ik_data(ik, data);
            const int t = task_of(ik, task);
            ik.set_weight(data, t, row_weights(weight, "set_weight"));
          },
          py::arg("data"), py::arg("task"), py::arg("weight"), "Weight of a task's rows: one per row or one for all (>= 0).")
      .def(
          "set_hard",
          [](const WholeBodyIk& ik, IkData& data, const py::object& task, const py::object& hard) {
            check_ik_data(ik, data);
            const int t = task_of(ik, task);
            if (py::isinstance<py::bool_>(hard)) return ik.set_hard(data, t, hard.cast<bool>());
            const auto rows = hard.cast<std::vector<bool>>();
            if (static_cast<int>(rows.size()) != ik.task_rows(t))
              throw std::invalid_argument("IK task '" + ik.tasks()[t].name + "': hard has " + std::to_string(rows.size()) +
                                          " entries, expected " + std::to_string(ik.task_rows(t)) + " (or one bool)");
            for (size_t r = 0; r < rows.size(); ++r) ik.set_hard_row(data, t, static_cast<int>(r), rows[r]);
          },
          py::arg("data"), py::arg("task"), py::arg("hard"),
          "Hard (equality) or soft rows of a task: one bool for all or one per row.")
      .def(
          "set_active",
          [](const WholeBodyIk& ik, IkData& data, const py::object& task, bool active) {
            check_ik_data(ik, data);
            ik.set_active(data, task_of(ik, task), active);
          },
          py::arg("data"), py::arg("task"), py::arg("active"),
          "Switch a task (name or index) in or out of data; inactive tasks are left out of the QP and of the\n"
          "residuals.")
      .def(
          "set_velocity_target",
          [](const WholeBodyIk& ik, IkData& data, const py::object& task, const Eigen::Vector3d& v) {
            check_ik_data(ik, data);
            ik.set_velocity_target(data, task_of(ik, task), v);
          },
          py::arg("data"), py::arg("task"), py::arg("velocity"), "Target of a com_velocity task (3,) [m/s].")
      .def(
          "base_elimination_task",
          [](const WholeBodyIk& ik, const IkData& data) {
            check_ik_data(ik, data);
            return ik.base_elimination_task(data);
          },
          py::arg("data"),
           "Task whose hard pose rows give the base velocity with data's flags (the first active, all-hard frame pose), or -1.")
      .def(
          "task_error_jacobian",
          [](const WholeBodyIk& ik, IkData& data, const py::object& task, const Eigen::VectorXd& q) {
            check_ik_data(ik, data);
            const int t = task_of(ik, task);
            check_configuration(ik.model(), q);
            Eigen::VectorXd e(ik.task_rows(t));
            Eigen::MatrixXd J(ik.task_rows(t), ik.model().nv);
            ik.task_error_jacobian(data, t, q, e, J);
            return py::make_tuple(e, J);
          },
          py::arg("data"), py::arg("task"), py::arg("q"),
          "(error (rows,), Jacobian (rows, nv)) of a task at q (nq,): e(q (+) dq) = e(q) - J dq + O(dq^2).")
      .def(
          "start",
          [](const WholeBodyIk& ik, IkData& data, const Eigen::VectorXd& q) {
            check_ik_data(ik, data);
            ik.start(data, q);
          },
          py::arg("data"),
          py::arg("q"), "Record q (nq,) as the solve's start (its CoM is the com_velocity tasks' origin), as solve() does.")
      .def(
          "solve",
          [](const WholeBodyIk& ik, IkData& data, const Eigen::VectorXd& q) {
            check_ik_data(ik, data);
            Eigen::VectorXd q_out(ik.model().nq);
            const IkResult* r = nullptr;
            {
              InUse in_use(&data, "IkData");
              py::gil_scoped_release release;  // ik is immutable; data is this call's alone
              r = &ik.solve(data, q, q_out);
            }
            return result_dict(ik, *r, q_out);
          },
          py::arg("data"), py::arg("q"),
          "Solve from q (nq,). Returns a dict: q (nq,), status, iterations, qp_iterations, hard_met,\n"
          "residuals {task: norm [m or rad]}, unmet [tasks], active_limits [joints], collision_rows (pair distance\n"
          "rows in the last step), collision_rows_dropped (they could not hold: left out). Releases the GIL: threads\n"
          "may solve with the same ik at once, each with its own IkData (a shared one raises ValueError).")
      .def(
          "build_qp",
          [](const WholeBodyIk& ik, IkData& data, const Eigen::VectorXd& q, bool hard_as_soft) {
            check_ik_data(ik, data);
            ik.start(data, q);
            ik.build_qp(data, q, hard_as_soft);
            py::dict out;
            const int n = data.qp_variables;
            out["H"] = Eigen::MatrixXd(data.H.topLeftCorner(n, n));
            out["g"] = Eigen::VectorXd(data.g.head(n));
            out["A"] = Eigen::MatrixXd(data.A.topLeftCorner(data.hard_rows, n));
            out["b"] = Eigen::VectorXd(data.b.head(data.hard_rows));
            out["lower"] = Eigen::VectorXd(data.lower.head(n));
            out["upper"] = Eigen::VectorXd(data.upper.head(n));
            out["C"] = Eigen::MatrixXd(data.C.topLeftCorner(data.collision_rows, n));
            out["d"] = Eigen::VectorXd(data.d.head(data.collision_rows));
            out["base_eliminated"] = data.base_eliminated;
            out["base_task"] = data.base_task;
            return out;
          },
          py::arg("data"), py::arg("q"), py::arg("hard_as_soft") = false,
          "The QP of one Gauss-Newton step at q: min 1/2 x'H x + g'x s.t. A x = b, C x >= d (the pair distance rows\n"
          "of collision_distance), lower <= x <= upper, where x is\n"
          "dq (nv,) or, when base_eliminated (a hard frame pose, e.g. a foot, solved exactly for the base velocity),\n"
          "dq's joint part (njoints,). Returns a dict H, g, A, b, C, d, lower, upper, base_eliminated.");

  m.def(
      "solve_qp",
      [](const Eigen::MatrixXd& H, const Eigen::VectorXd& g, std::optional<Eigen::MatrixXd> A, std::optional<Eigen::VectorXd> b,
         std::optional<Eigen::VectorXd> lower, std::optional<Eigen::VectorXd> upper, std::optional<std::vector<int>> warm_start,
         std::optional<Eigen::MatrixXd> C, std::optional<Eigen::VectorXd> d) {
        const Eigen::Index n = g.size();
        const Eigen::MatrixXd A_ = A ? *A : Eigen::MatrixXd(0, n);
        const Eigen::VectorXd b_ = b ? *b : Eigen::VectorXd(0);
        const Eigen::MatrixXd C_ = C ? *C : Eigen::MatrixXd(0, n);
        const Eigen::VectorXd d_ = d ? *d : Eigen::VectorXd(0);
        const double inf = std::numeric_limits<double>::infinity();
        const Eigen::VectorXd lo = lower ? *lower : Eigen::VectorXd::Constant(n, -inf);
        const Eigen::VectorXd hi = upper ? *upper : Eigen::VectorXd::Constant(n, inf);
        if (n < 1) throw std::invalid_argument("solve_qp: g must have at least one entry");
        QpWorkspace w(static_cast<int>(n), static_cast<int>(A_.rows()), static_cast<int>(C_.rows()));
        Eigen::VectorXd x(n);
        QpStatus status;
        {
          py::gil_scoped_release release;  // every argument is a C++ copy by now
          status = solve_qp(H, g, A_, b_, C_, d_, lo, hi, w, x, warm_start ? &*warm_start : nullptr);
        }
        py::dict out;
        out["x"] = x;
        out["status"] = to_string(status);
        out["active"] = w.active;
        out["iterations"] = w.iterations;
        out["objective"] = w.objective;
        out["solved_by_guess"] = w.solved_by_guess;
        return out;
      },
      py::arg("H"), py::arg("g"), py::arg("A") = py::none(), py::arg("b") = py::none(), py::arg("lower") = py::none(),
      py::arg("upper") = py::none(), py::arg("warm_start") = py::none(), py::arg("C") = py::none(), py::arg("d") = py::none(),
      "min 1/2 x'Hx + g'x s.t. A x = b, C x >= d, lower <= x <= upper (Goldfarb-Idnani dual active set, after a\n"
      "KKT-verified primal-dual active-set pass when warm_start, a previous 'active' list, is given). Returns a dict:\n"
      "x (n,), status ('optimal', 'infeasible', 'max_iterations', 'not_convex': H not positive definite on the null\n"
      "space of A, 'numerical_error': the result overflowed), active (constraint ids: equality rows 0..m-1, lower\n"
      "bound of x_i m+2i, upper m+2i+1, inequality row j m+2n+j), iterations, objective. On any status but 'optimal' x is NaN, active empty\n"
      "and objective inf (infeasible) or NaN. ValueError on sizes, non-finite H/g/A/b/C/d, an H not symmetric\n"
      "(relative tolerance 1e-10) and bounds with lower > upper, lower = +inf or upper = -inf. Releases the GIL.");

  py::class_<ForceTrackingState>(m, "ForceTrackingState", "g(t), accumulated offsets and desired forces of both hands.")
      .def(py::init<>(), "The state at a grasp start: g = 1, zero offsets and desired forces.")
      .def_readonly("g", &ForceTrackingState::g, "g(t): 1 at a grasp start, decaying at k_G; the desired squeeze is (1 - g) F_max")
      .def_property_readonly("offsets", [](const ForceTrackingState& s) {
        Eigen::Matrix<double, 2, 3, Eigen::RowMajor> out;
        for (int h = 0; h < 2; ++h) out.row(h) = s.offset[h].transpose();
        return out;
      }, "accumulated shift of each hand's target (2, 3) [m], row 0 left, row 1 right")
      .def_property_readonly("desired_forces", [](const ForceTrackingState& s) {
        Eigen::Matrix<double, 2, 3, Eigen::RowMajor> out;
        for (int h = 0; h < 2; ++h) out.row(h) = s.desired_force[h].transpose();
        return out;
      }, "desired forces of the hands on the object F_d (2, 3) [N], row 0 left, row 1 right");
  py::class_<ForceTracking> force_tracking(m, "ForceTracking",
                            "Force-tracking compliant grasp (eq. 18). k_F [m/(N s)], F_max [N], k_G [1/s], max_offset [m].\n"
                            "Picklable: the state is its constructor's keywords.");
  force_tracking.def(py::init([](double k_F, double F_max, double k_G, double max_offset) {
             ForceTrackingParameters p;
             p.k_F = k_F;
             p.F_max = F_max;
             p.k_G = k_G;
             p.max_offset = max_offset;
             return ForceTracking(p);
           }),
           py::kw_only(), py::arg("k_F") = 0.005, py::arg("F_max") = 15.0, py::arg("k_G") = 2.0, py::arg("max_offset") = 0.2,
           "k_F [m/(N s)], F_max [N], k_G [1/s], max_offset [m], each positive; ValueError naming the one that is not.")
      .def_property_readonly("F_max", [](const ForceTracking& f) { return f.parameters().F_max; }, "maximum desired grasp force [N]")
      .def_property_readonly("k_F", [](const ForceTracking& f) { return f.parameters().k_F; }, "force-tracking gain [m/(N s)]")
      .def_property_readonly("k_G", [](const ForceTracking& f) { return f.parameters().k_G; }, "decay rate of g(t) [1/s]")
      .def_property_readonly("max_offset", [](const ForceTracking& f) { return f.parameters().max_offset; }, "bound on the accumulated shift of each hand [m]")
      .def("reset", &ForceTracking::reset, py::arg("state"), "Restart state for a new grasp: g = 1, offsets and desired forces zero.")
      .def(
          "step",
          [](const ForceTracking& f, ForceTrackingState& state, const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>& desired,
             const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>& measured, double dt) {
            const auto out = f.step(state, {desired.row(0).transpose(), desired.row(1).transpose()},
                                    {measured.row(0).transpose(), measured.row(1).transpose()}, dt);
            Eigen::Matrix<double, 2, 3, Eigen::RowMajor> targets;
            for (int h = 0; h < 2; ++h) targets.row(h) = out[h].transpose();
            return targets;
          },
          py::arg("state"), py::arg("desired"), py::arg("measured_forces"), py::arg("dt"),
          "desired (2, 3) hand positions [m], measured_forces (2, 3) forces the hands apply to the object [N];\n"
          "returns the shifted targets (2, 3) [m] and updates state.");
  dshumanoid_bindings::def_pickle_by_constructor(force_tracking, {"k_F", "F_max", "k_G", "max_offset"});

  py::class_<FeasibilityData>(m, "FeasibilityData", "Work memory of a FeasibilityChecker (create with checker.create_data(q)).")
      .def_property_readonly("q", [](const FeasibilityData& d) {
        check_not_in_use(&d, "FeasibilityData");
        return d.q;
      }, "Posture found by the last check (nq,).");
  py::class_<FeasibilityChecker>(m, "FeasibilityChecker",
                                 "Grasp feasibility (Section II-C): IK reachability, balance (hard tasks and CoM inside the\n"
                                 "support polygon) and self-collision (when a collision model is given).")
      .def(py::init([](const WholeBodyIk& ik, const std::vector<std::pair<std::string, Eigen::MatrixXd>>& feet,
                       double position_tolerance, double orientation_tolerance, double support_margin,
                       double hard_tolerance, const CollisionModel* collision, const std::string& left_hand_task, const std::string& right_hand_task) {
             std::vector<FootPatch> patches;
             for (const auto& [frame, corners] : feet) {
               if (corners.cols() != 3) throw std::invalid_argument("foot '" + frame + "': corners must be (n, 3) [m]");
               FootPatch p;
               p.frame = frame;
               for (Eigen::Index i = 0; i < corners.rows(); ++i) p.corners.push_back(corners.row(i).transpose());
               patches.push_back(p);
             }
             FeasibilitySettings s;
             s.position_tolerance = position_tolerance;
             s.orientation_tolerance = orientation_tolerance;
             s.support_margin = support_margin;
             s.hard_tolerance = hard_tolerance;
             s.left_hand_task = left_hand_task;
             s.right_hand_task = right_hand_task;
             return std::make_unique<FeasibilityChecker>(ik, patches, s, collision);
           }),
           py::arg("ik"), py::arg("feet"), py::kw_only(), py::arg("position_tolerance") = 0.02,
           py::arg("orientation_tolerance") = 0.2, py::arg("support_margin") = 0.0, py::arg("hard_tolerance") = 1e-4, py::arg("collision") = nullptr,
           py::arg("left_hand_task") = "left_hand", py::arg("right_hand_task") = "right_hand", py::keep_alive<1, 2>(),
           py::keep_alive<1, 8>(),
           "feet: [(frame, corners (n, 3) [m] in that frame)]; tolerances [m], [rad]; support_margin [m];\n"
           "hard_tolerance: residual of the hard tasks still held [m, rad].")
      .def("create_data", &FeasibilityChecker::create_data, py::arg("q_reference"), py::keep_alive<0, 1>(),
           "Data whose non-hand task targets come from q_reference (nq,), e.g. the standing posture.")
      .def(
          "com_margin",
          [](const FeasibilityChecker& c, FeasibilityData& data, const Eigen::VectorXd& q) {
            check_feasibility_data(c, data);
            forward_kinematics(c.ik().model(), data.ik.robot, q);
            return c.com_margin(data, data.ik.robot);
          },
          py::arg("data"), py::arg("q"), "Signed distance [m] of the CoM projection to the support polygon edge, > 0 inside.")
      .def(
          "check",
          [](const FeasibilityChecker& c, FeasibilityData& data, const Eigen::VectorXd& q, const Eigen::Vector3d& left_position,
             const Eigen::Vector4d& left_quaternion, const Eigen::Vector3d& right_position, const Eigen::Vector4d& right_quaternion) {
            check_feasibility_data(c, data);
            const FeasibilityResult* result = nullptr;
            {
              InUse in_use(&data, "FeasibilityData");
              py::gil_scoped_release release;  // checker, ik and collision model are immutable
              result = &c.check(data, q, left_position, left_quaternion, right_position, right_quaternion);
            }
            const FeasibilityResult& r = *result;
            py::dict out;
            out["feasible"] = r.feasible;
            out["reachable"] = r.reachable;
            out["balanced"] = r.balanced;
            out["collision_free"] = r.collision_free;
            out["hand_position_errors"] = Eigen::Vector2d(r.hand_position_error[0], r.hand_position_error[1]);
            out["hand_orientation_errors"] = Eigen::Vector2d(r.hand_orientation_error[0], r.hand_orientation_error[1]);
            out["com_margin"] = r.com_margin;
            out["ik_status"] = to_string(r.ik_status);
            out["q"] = data.q;
            return out;
          },
          py::arg("data"), py::arg("q"), py::arg("left_position"), py::arg("left_quaternion"), py::arg("right_position"),
          py::arg("right_quaternion"),
          "Solve the IK from q toward the grasp poses; dict of feasible, reachable, balanced, collision_free,\n"
          "hand_position_errors (2,) [m], hand_orientation_errors (2,) [rad], com_margin [m], ik_status, q.\n"
          "Releases the GIL (one FeasibilityData per thread).");
}
