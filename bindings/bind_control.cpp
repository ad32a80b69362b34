// Bindings of cpp/include/dshumanoid/control/ (dshumanoid._core.control).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>
#include <stdexcept>
#include <string>

#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/control/controller.hpp"
#include "dshumanoid/control/estimator.hpp"
#include "dshumanoid/control/sensor_layout.hpp"
#include "dshumanoid/model/robot_model.hpp"
#include "in_use.hpp"
#include "pickle_state.hpp"

namespace py = pybind11;
using namespace dshumanoid;
using dshumanoid_bindings::check_not_in_use;
using dshumanoid_bindings::InUse;

namespace {

// sensors[key] as a vector of at least n entries (n < 0: any size); `who` starts the messages.
Eigen::VectorXd vec(const py::dict& d, const char* key, int n, const char* who) {
  if (!d.contains(key)) throw std::invalid_argument(std::string(who) + ": sensors lack '" + key + "'");
  Eigen::VectorXd v;
  try {
    py::array_t<double, py::array::c_style | py::array::forcecast> a(d[key]);
    v = Eigen::Map<const Eigen::VectorXd>(a.data(), static_cast<Eigen::Index>(a.size()));
  } catch (const py::error_already_set&) {
    throw std::invalid_argument(std::string(who) + ": sensors['" + key + "'] is not numeric");
  }
  if (n >= 0 && v.size() < n)
    throw std::invalid_argument(std::string(who) + ": sensors['" + key + "'] must have " + std::to_string(n) +
                                " entries, got " + std::to_string(v.size()));
  return v;
}

// The sensor dict of a robot port (dshumanoid.sim) as typed RobotSensors; the F/T keys are
// <ft_sensor>_wrench of the robot description (sensor frame, force first, then torque).
RobotSensors parse(const py::dict& d, const RobotDescription& desc, int njoints, const char* who) {
  RobotSensors s;
  s.time = vec(d, "time", 1, who)(0);
  s.q = vec(d, "q", -1, who);
  s.dq = vec(d, "dq", -1, who);
  if (njoints >= 0)
    for (const auto& [key, v] : {std::pair<const char*, const Eigen::VectorXd*>{"q", &s.q}, {"dq", &s.dq}})
      if (v->size() != njoints)
        throw std::invalid_argument(std::string(who) + ": sensors['" + key + "'] must have " +
                                    std::to_string(njoints) + " entries, got " + std::to_string(v->size()));
  s.imu_quat = vec(d, "imu_quat", 4, who).head<4>();
  s.imu_gyro = vec(d, "imu_gyro", 3, who).head<3>();
  auto wrench = [&](const std::string& sensor, ForceTorque& ft) {
    const std::string key = sensor + "_wrench";
    const Eigen::VectorXd w = vec(d, key.c_str(), 3, who);
    ft.force = w.head<3>();
    ft.torque = w.size() >= 6 ? Eigen::Vector3d(w.segment<3>(3)) : Eigen::Vector3d::Zero();
  };
  for (int f = 0; f < 2; ++f) {
    wrench(desc.feet[f].ft_sensor, s.foot_ft[f]);
    wrench(desc.hands[f].ft_sensor, s.hand_ft[f]);
  }
  s.base_pos = vec(d, "base_pos", 3, who).head<3>();
  s.base_quat = vec(d, "base_quat", 4, who).head<4>();
  s.object_pos = vec(d, "object_pos", 3, who).head<3>();
  s.object_quat = vec(d, "object_quat", 4, who).head<4>();
  s.object_lin_vel = d.contains("object_lin_vel") ? Eigen::Vector3d(vec(d, "object_lin_vel", 3, who).head<3>())
                                                   : Eigen::Vector3d::Zero();
  s.object_ang_vel = d.contains("object_ang_vel") ? Eigen::Vector3d(vec(d, "object_ang_vel", 3, who).head<3>())
                                                   : Eigen::Vector3d::Zero();
  return s;
}

// The rows (left, right) of a pair of F/T readings' forces or torques, (2, 3).
Eigen::Matrix<double, 2, 3, Eigen::RowMajor> ft_rows(const std::array<ForceTorque, 2>& ft, bool torque) {
  Eigen::Matrix<double, 2, 3, Eigen::RowMajor> out;
  for (int i = 0; i < 2; ++i) out.row(i) = (torque ? ft[i].torque : ft[i].force).transpose();
  return out;
}

void set_ft_rows(std::array<ForceTorque, 2>& ft, bool torque, const Eigen::Ref<const Eigen::MatrixXd>& rows,
                 const char* name) {
  if (rows.rows() != 2 || rows.cols() != 3)
    throw std::invalid_argument(std::string("RobotSensors.") + name + " must have shape (2, 3) (rows left, right), got (" +
                                std::to_string(rows.rows()) + ", " + std::to_string(rows.cols()) + ")");
  for (int i = 0; i < 2; ++i) (torque ? ft[i].torque : ft[i].force) = rows.row(i).transpose();
}

// RobotSensors.<name>: one of the F/T pairs' forces or torques as (2, 3) rows, read and assigned whole.
void def_ft_rows(py::class_<RobotSensors>& c, const char* name, std::array<ForceTorque, 2> RobotSensors::*ft,
                 bool torque, const char* doc) {
  c.def_property(
      name, [ft, torque](const RobotSensors& s) { return ft_rows(s.*ft, torque); },
      [ft, torque, name](RobotSensors& s, const Eigen::Ref<const Eigen::MatrixXd>& v) { set_ft_rows(s.*ft, torque, v, name); },
      doc);
}

// A flat Python attribute `name` for settings.*part.*field (a setting kept in a part's parameters).
template <class Part, class T>
void def_nested(py::class_<GraspControllerSettings>& c, const char* name, Part GraspControllerSettings::*part,
                T Part::*field, const char* doc) {
  c.def_property(
      name, [part, field](const GraspControllerSettings& s) { return s.*part.*field; },
      [part, field](GraspControllerSettings& s, T v) { s.*part.*field = v; }, doc);
}

py::array_t<double> arr(const Eigen::VectorXd& v) {
  py::array_t<double> a(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) a.mutable_at(i) = v(i);
  return a;
}

// A command's joint targets as a fresh array, converted to `dtype` when given (numpy's __array__).
py::object command_array(const JointCommand& c, const py::object& dtype, const py::object& /*copy: always a fresh array*/) {
  py::object a = arr(c.position);
  return dtype.is_none() ? a : a.attr("astype")(dtype);
}

py::array_t<double> pair(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  py::array_t<double> out({2, 3});
  for (int i = 0; i < 3; ++i) out.mutable_at(0, i) = a(i), out.mutable_at(1, i) = b(i);
  return out;
}

py::dict pose_dict(const Pose& p) {
  py::dict d;
  d["pos"] = arr(p.x);
  d["quat"] = arr(p.q);
  return d;
}

const std::vector<std::string> kLimbState = {"frame", "ft_sensor", "ft_frame"};
const std::vector<std::string> kDescriptionState = {"name", "base_frame", "base_forward", "imu_frame", "pelvis_frame",
                                                    "torso_frame", "head_frame", "feet", "hands"};

py::dict limb_state(const LimbDescription& l) {
  py::dict d;
  d["frame"] = l.frame;
  d["ft_sensor"] = l.ft_sensor;
  d["ft_frame"] = l.ft_frame;
  return d;
}

LimbDescription limb_from_state(const py::handle& state, const std::string& what) {
  using dshumanoid_bindings::state_field;
  const py::dict d = dshumanoid_bindings::checked_state(state, what, kLimbState);
  return {state_field<std::string>(d, what, "frame"), state_field<std::string>(d, what, "ft_sensor"),
          state_field<std::string>(d, what, "ft_frame")};
}

py::dict description_state(const RobotDescription& r) {
  py::dict d;
  d["name"] = r.name;
  d["base_frame"] = r.base_frame;
  d["base_forward"] = r.base_forward;
  d["imu_frame"] = r.imu_frame;
  d["pelvis_frame"] = r.pelvis_frame;
  d["torso_frame"] = r.torso_frame;
  d["head_frame"] = r.head_frame;
  d["feet"] = py::make_tuple(limb_state(r.feet[0]), limb_state(r.feet[1]));
  d["hands"] = py::make_tuple(limb_state(r.hands[0]), limb_state(r.hands[1]));
  return d;
}

RobotDescription description_from_state(const py::object& state) {
  using dshumanoid_bindings::state_field;
  const char* what = "RobotDescription";
  const py::dict d = dshumanoid_bindings::checked_state(state, what, kDescriptionState);
  RobotDescription r;
  r.name = state_field<std::string>(d, what, "name");
  r.base_frame = state_field<std::string>(d, what, "base_frame");
  r.base_forward = state_field<Eigen::Vector3d>(d, what, "base_forward");
  r.imu_frame = state_field<std::string>(d, what, "imu_frame");
  r.pelvis_frame = state_field<std::string>(d, what, "pelvis_frame");
  r.torso_frame = state_field<std::string>(d, what, "torso_frame");
  r.head_frame = state_field<std::string>(d, what, "head_frame");
  for (const char* key : {"feet", "hands"}) {
    const auto limbs = state_field<std::vector<py::object>>(d, what, key);
    if (limbs.size() != 2)
      throw std::invalid_argument(std::string(what) + " pickle state: field '" + key + "' must hold 2 limbs (left, right), got " +
                                  std::to_string(limbs.size()));
    auto& out = std::string(key) == "feet" ? r.feet : r.hands;
    for (int i = 0; i < 2; ++i) out[i] = limb_from_state(limbs[i], std::string(what) + " " + key + "[" + std::to_string(i) + "]");
  }
  return r;
}

}  // namespace

// Bound before the ik and control classes whose signatures name it (so help() shows the Python type).
void bind_robot_description(py::module_& m) {
  py::class_<LimbDescription>(m, "LimbDescription", "A foot or hand: task frame, F/T sensor name, F/T frame.")
      .def_readonly("frame", &LimbDescription::frame, "task frame (sole, palm)")
      .def_readonly("ft_sensor", &LimbDescription::ft_sensor,
                    "name of its F/T sensor: the key prefix of <ft_sensor>_wrench in the sensors (iCub: l_ankle)")
      .def_readonly("ft_frame", &LimbDescription::ft_frame, "frame the F/T sensor reads in")
      .def(py::pickle([](const LimbDescription& l) { return limb_state(l); },
                      [](const py::object& state) { return limb_from_state(state, "LimbDescription"); }));
  py::class_<RobotDescription>(m, "RobotDescription",
                               "Frames and sensors the controller uses (YAML: dshumanoid/data/robots/icub.yaml).\n"
                               "Picklable: the state is {field: value}, feet and hands as LimbDescription states.")
      .def(py::init<>(), "the iCub's")
      .def(py::pickle([](const RobotDescription& d) { return description_state(d); },
                      [](const py::object& state) { return description_from_state(state); }))
      .def_static("from_yaml", &robot_description_from_yaml_file, py::arg("path"),
                  "From a YAML file; ValueError naming the key (and the file) on a bad entry.")
      .def_static("from_yaml_string", &robot_description_from_yaml, py::arg("text"),
                  "From YAML text (keys as in icub.yaml; keys left out keep the iCub defaults); ValueError naming "
                  "the key on a bad entry.")
      .def("check", &RobotDescription::check, py::arg("model"), "ValueError naming the field of a frame the model lacks.")
      .def_readonly("name", &RobotDescription::name, "robot name (iCub)")
      .def_readonly("base_frame", &RobotDescription::base_frame,
                    "the floating-base frame: the URDF root link (root_link)")
      .def_readonly("base_forward", &RobotDescription::base_forward,
                    "facing direction of the robot in base_frame axes, a horizontal unit vector (3,) (iCub: (-1, 0, 0))")
      .def_readonly("imu_frame", &RobotDescription::imu_frame,
                    "frame the IMU reads world_R_imu and the gyro in (root_link)")
      .def_readonly("pelvis_frame", &RobotDescription::pelvis_frame, "frame of the pelvis orientation task (root_link)")
      .def_readonly("torso_frame", &RobotDescription::torso_frame, "frame of the torso orientation task (chest)")
      .def_readonly("head_frame", &RobotDescription::head_frame, "frame of the head orientation task (head)")
      .def_readonly("feet", &RobotDescription::feet,
                    "(left, right) feet as LimbDescription: sole frame, ankle F/T sensor and its frame")
      .def_readonly("hands", &RobotDescription::hands,
                    "(left, right) hands as LimbDescription: palm frame, wrist F/T sensor and its frame");
}

void bind_control(py::module_& m) {
  m.doc() = "The grasp controller of issue 5 (one call per tick: sensors -> joint position targets).";

  py::class_<GraspControllerSettings> grasp_settings(m, "GraspControllerSettings",
                                                     "Parameters of GraspController (defaults: see controller.hpp).\n"
                                                     "Picklable: the state is {attribute: value} of every attribute.");
  grasp_settings.def(py::init<>(), "The defaults of controller.hpp (GraspControllerSettings().to_yaml() lists them).")
      .def_readwrite("dt", &GraspControllerSettings::dt, "control period [s]")
      .def_readwrite("ik_iterations", &GraspControllerSettings::ik_iterations,
                     "Gauss-Newton iterations of the control IK per tick, from the last command (1)")
      .def_readwrite("feasibility_iterations", &GraspControllerSettings::feasibility_iterations,
                     "reachability IK iterations per check, warm-started from the last check's posture (1)")
      .def_readwrite("check_period", &GraspControllerSettings::check_period, "[s]")
      .def_readwrite("reach_tolerance", &GraspControllerSettings::reach_tolerance, "[m]")
      .def_readwrite("reach_orientation_tolerance", &GraspControllerSettings::reach_orientation_tolerance, "[rad]")
      .def_readwrite("approach_tolerance", &GraspControllerSettings::approach_tolerance, "[m]")
      .def_readwrite("grasp_time", &GraspControllerSettings::grasp_time, "[s]")
      .def_readwrite("lift_height", &GraspControllerSettings::lift_height, "[m]")
      .def_readwrite("lift_duration", &GraspControllerSettings::lift_duration, "[s]")
      .def_readwrite("release_time", &GraspControllerSettings::release_time, "[s]")
      .def_readwrite("auto_grasp", &GraspControllerSettings::auto_grasp,
                     "grasp whenever the object is reachable; False: wait for request_grasp() (True)")
      .def_readwrite("auto_lift", &GraspControllerSettings::auto_lift,
                     "lift after grasp_time of squeezing; False: wait for request_lift() (True)")
      .def_readwrite("servo_stiffness", &GraspControllerSettings::servo_stiffness,
                     "the joints' position-servo stiffness [N.m/rad]: the command adds the static torques at the\n"
                     "measured posture over it, so the servos do not sag (0: off) (0)")
      .def_readwrite("servo_damping", &GraspControllerSettings::servo_damping,
                     "the servos' damping on the joint velocity [N.m.s/rad] (a position actuator's kv): the command\n"
                     "leads by servo_damping / servo_stiffness times its own velocity, so the servos do not lag (0: off) (0)")
      .def_readwrite("collision_check", &GraspControllerSettings::collision_check,
                     "self-collision check of every command; needs the CollisionModel (True)")
      .def_readwrite("collision_hold_chains", &GraspControllerSettings::collision_hold_chains,
                     "walking, a result in collision: the joints between each colliding pair's bodies go back to the\n"
                     "last command's and the rest (the legs) is taken; False: the whole command is held (True)")
      .def_readwrite("ik_collision_distance", &GraspControllerSettings::ik_collision_distance,
                     "control IK, with a collision model: pairs nearer than this are kept apart by QP rows [m] (0: off) (0.02)")
      .def_readwrite("ik_collision_margin", &GraspControllerSettings::ik_collision_margin,
                     "control IK: ... at least this far apart [m], below ik_collision_distance (0.005)")
      .def_property(
          "box_size", [](const GraspControllerSettings& s) { return Eigen::Vector3d(s.box.size); },
          [](GraspControllerSettings& s, const Eigen::Vector3d& v) { s.box.size = v; }, "[m]")
      .def_static(
          "from_yaml", [](const std::string& path) { return grasp_settings_from_yaml_file(path); }, py::arg("path"),
          "Settings from a YAML file (flat mapping, keys = these attribute names; missing keys keep their "
          "defaults). ValueError naming the key on an unknown key or a wrong type.")
      .def_static(
          "from_yaml_string", [](const std::string& text) { return grasp_settings_from_yaml(text); },
          py::arg("text"), "As from_yaml, from a YAML string.")
      .def("to_yaml", &grasp_settings_to_yaml, "All the settings as YAML (loadable by from_yaml_string).");
  // settings kept in the parts' parameter structs: flat attributes in Python, as in YAML
  def_nested(grasp_settings, "approach_offset", &GraspControllerSettings::box, &BoxGraspParameters::approach_offset, "[m]");
  def_nested(grasp_settings, "hand_drop", &GraspControllerSettings::box, &BoxGraspParameters::hand_drop,
             "the hand frames this far below the grasped faces' centres (where the palm touches) [m]");
  def_nested(grasp_settings, "support_clearance", &GraspControllerSettings::box, &BoxGraspParameters::support_clearance,
             "the hand frames at least this far above the object's lowest point (caps hand_drop) [m]");
  def_nested(grasp_settings, "closing_rate", &GraspControllerSettings::box, &BoxGraspParameters::closing_rate, "[1/s]");
  def_nested(grasp_settings, "sync_rate", &GraspControllerSettings::grasp_ds, &GraspDsParameters::sync_rate, "[1/s]");
  def_nested(grasp_settings, "F_max", &GraspControllerSettings::force, &ForceTrackingParameters::F_max, "[N]");
  def_nested(grasp_settings, "k_F", &GraspControllerSettings::force, &ForceTrackingParameters::k_F, "[m/(N s)]");
  def_nested(grasp_settings, "k_G", &GraspControllerSettings::force, &ForceTrackingParameters::k_G, "[1/s]");
  def_nested(grasp_settings, "max_offset", &GraspControllerSettings::force, &ForceTrackingParameters::max_offset, "[m]");
  def_nested(grasp_settings, "hold_admittance", &GraspControllerSettings::hold, &HoldParameters::admittance,
             "Hold: the hold pose moves at this rate per newton of external pull [m/(N s)]");
  def_nested(grasp_settings, "hold_deadband", &GraspControllerSettings::hold, &HoldParameters::deadband,
             "external pull below this is not a pull [N]");
  def_nested(grasp_settings, "max_pull", &GraspControllerSettings::hold, &HoldParameters::max_pull,
             "Hold: a pull (or push) beyond this for pull_time takes the object: release rather than be pulled over [N]");
  def_nested(grasp_settings, "pull_time", &GraspControllerSettings::hold, &HoldParameters::pull_time,
             "Hold: the pull beyond max_pull must last this long to take the object (a knock is not a take) [s]");
  def_nested(grasp_settings, "follow_lag", &GraspControllerSettings::hold, &HoldParameters::follow_lag,
             "Hold: the commanded hands this far behind the hold's targets: the hold pose yields no further that way [m]");
  def_nested(grasp_settings, "max_speed", &GraspControllerSettings::hold, &HoldParameters::max_speed,
             "Hold: the hold pose's speed limit; a faster pull grows until max_pull [m/s]");
  def_nested(grasp_settings, "max_bow", &GraspControllerSettings::hold, &HoldParameters::max_bow,
             "Hold: led so far that the command bows the pelvis forward this much: the object is taken, release [rad]");
  def_nested(grasp_settings, "place_speed", &GraspControllerSettings::hold, &HoldParameters::place_speed,
             "Place: the hold pose goes down this fast [m/s]");
  def_nested(grasp_settings, "place_depth", &GraspControllerSettings::hold, &HoldParameters::place_depth,
             "Place: at most this far below where it began, then it lets go [m]");
  def_nested(grasp_settings, "place_share", &GraspControllerSettings::hold, &HoldParameters::place_share,
             "Place: set down once a support carries this share of the held (vertical) load [-]");
  def_nested(grasp_settings, "place_reach", &GraspControllerSettings::hold, &HoldParameters::place_reach,
             "Place at a point (request_place(at)): the object moved level toward it at most this far [m]");
  def_nested(grasp_settings, "place_level_rate", &GraspControllerSettings::hold, &HoldParameters::place_level_rate,
             "Place turns the object's tilt (its axis nearest the vertical) back first, at this rate (0: not) [rad/s]");
  def_nested(grasp_settings, "slip_distance", &GraspControllerSettings::hold, &HoldParameters::slip_distance,
             "object motion relative to the measured hands that raises the squeeze [m]");
  def_nested(grasp_settings, "slip_gain", &GraspControllerSettings::hold, &HoldParameters::slip_gain,
             "F_d multiplier per slip_distance slipped [-]");
  def_nested(grasp_settings, "max_squeeze", &GraspControllerSettings::hold, &HoldParameters::max_squeeze,
             "the squeeze a slip may raise F_d to [N]");
  def_nested(grasp_settings, "slip_angle", &GraspControllerSettings::hold, &HoldParameters::slip_angle,
             "object rotation relative to the measured hands that raises the squeeze [rad]");
  def_nested(grasp_settings, "lost_distance", &GraspControllerSettings::hold, &HoldParameters::lost_distance,
             "slip that loses the object at max_squeeze (twice that below it): release, stand [m]");
  def_nested(grasp_settings, "lost_angle", &GraspControllerSettings::hold, &HoldParameters::lost_angle,
             "rotation in the grip that loses the object at max_squeeze (twice that below it): release, stand [rad]");
  def_nested(grasp_settings, "step_time", &GraspControllerSettings::walk, &WalkParameters::step_time,
             "Walk: step period [s] (0.4)");
  def_nested(grasp_settings, "swing_height", &GraspControllerSettings::walk, &WalkParameters::swing_height,
             "Walk: foot lift [m] (0.03)");
  def_nested(grasp_settings, "sideways_lift", &GraspControllerSettings::walk, &WalkParameters::sideways_lift,
             "Walk: the feet lift at least this share of a step's sideways travel 2 |vy| T (walking sideways the "
             "body rolls with the step) [m/m] (0.4)");
  def_nested(grasp_settings, "com_lead", &GraspControllerSettings::walk, &WalkParameters::com_lead,
             "Walk: the CoM target leads the 3LP's by this times the step's forward velocity [m per m/s = s] (0.05)");
  def_nested(grasp_settings, "trunk_tilt_gain", &GraspControllerSettings::walk, &WalkParameters::trunk_tilt_gain,
             "Walk: the pelvis and torso targets turn against the measured base tilt (roll, pitch) by this share [-] (1.0)");
  def_nested(grasp_settings, "swing_level_gain", &GraspControllerSettings::walk, &WalkParameters::swing_level_gain,
             "Walk: the swing foot's orientation target turns against the measured base tilt by this share, faded by "
             "the lift, so its sole stays level [-] (1.0)");
  def_nested(grasp_settings, "walk_speed_limits", &GraspControllerSettings::walk, &WalkParameters::speed_limits,
             "Walk: |vx|, |vy| [m/s] and |yaw rate| [rad/s] a request saturates at (3,) ((0.3, 0.3, 1.0))");
  def_nested(grasp_settings, "walk_velocity_rate", &GraspControllerSettings::walk, &WalkParameters::velocity_rate,
             "Walk: first-order approach of the requested (vx, vy, yaw rate), once per step (3,) [1/s] ((0.5, 1, 2))");
  def_nested(grasp_settings, "footstep_feedback", &GraspControllerSettings::walk, &WalkParameters::footstep_feedback,
             "Walk: time-projection footstep feedback from the state estimate (True)");
  def_nested(grasp_settings, "max_footstep_adjustment", &GraspControllerSettings::walk,
             &WalkParameters::max_footstep_adjustment, "Walk: the feedback K e clipped per axis [m] (0.1)");
  def_nested(grasp_settings, "feedback_after_steps", &GraspControllerSettings::walk, &WalkParameters::feedback_after_steps,
             "Walk: steps walked before the feedback is on (2)");
  def_nested(grasp_settings, "walk_start_steps", &GraspControllerSettings::walk, &WalkParameters::start_steps,
             "Walk: steps over which the sway and the lift ramp up from standing (2)");
  def_nested(grasp_settings, "walk_stop_steps", &GraspControllerSettings::walk, &WalkParameters::stop_steps,
             "Walk: steps over which they ramp down to standing (2)");
  def_nested(grasp_settings, "step_width", &GraspControllerSettings::walk, &WalkParameters::step_width,
             "Walk: lateral distance of the feet [m] (0: as they stand)");
  def_nested(grasp_settings, "swing_weight", &GraspControllerSettings::walk, &WalkParameters::swing_weight,
             "Walk: IK weight of the soft swing-foot task (10)");
  def_nested(grasp_settings, "error_bias_rate", &GraspControllerSettings::walk, &WalkParameters::error_bias_rate,
             "Walk: the CoM error's recurring part per phase and stance side is learnt as a running mean with this\n"
             "weight per update and taken off the feedback's error (0: off, the error against the 3LP alone) (0.05)");
  def_nested(grasp_settings, "feedback_deadband", &GraspControllerSettings::walk, &WalkParameters::feedback_deadband,
             "Walk: the landing moves by the footstep feedback's change beyond this per axis (the stance ankle holds\n"
             "smaller errors) [m] (0.03)");
  def_nested(grasp_settings, "walk_compliance", &GraspControllerSettings::walk, &WalkParameters::compliance,
             "Walk, the damper: this fraction of the CoM velocity error's mean over a lifted step (beyond\n"
             "walk_compliance_deadband) joins the next step's velocity: a push or a pull is walked along (0: off) (0.5)");
  def_nested(grasp_settings, "walk_compliance_deadband", &GraspControllerSettings::walk,
             &WalkParameters::compliance_deadband, "Walk: the damper's deadband on the step's mean CoM velocity error [m/s] (0.03)");
  def_nested(grasp_settings, "walk_landing_correction_rate", &GraspControllerSettings::walk,
             &WalkParameters::landing_correction_rate,
             "Walk: where a foot lands against its commanded place (measured at touch-down) is learnt per foot with\n"
             "this gain per landing and taken off its next landings (0: off) (0.3)");
  dshumanoid_bindings::def_pickle_by_attributes(
      grasp_settings, {"dt", "ik_iterations", "feasibility_iterations", "check_period", "reach_tolerance",
                       "reach_orientation_tolerance", "approach_tolerance", "grasp_time", "lift_height", "lift_duration",
                       "release_time", "auto_grasp", "auto_lift", "collision_check", "collision_hold_chains", "ik_collision_distance",
                       "ik_collision_margin", "box_size", "approach_offset", "hand_drop",
                       "support_clearance",
                       "closing_rate", "sync_rate", "F_max", "k_F", "k_G", "max_offset", "hold_admittance",
                       "hold_deadband", "max_pull", "pull_time", "follow_lag", "max_speed", "max_bow", "slip_distance", "slip_gain", "max_squeeze", "slip_angle",
                       "lost_distance", "lost_angle", "place_speed", "place_depth", "place_share", "place_reach", "place_level_rate", "servo_stiffness", "servo_damping", "step_time", "swing_height", "sideways_lift", "com_lead", "trunk_tilt_gain", "swing_level_gain",
                       "walk_speed_limits", "walk_velocity_rate", "footstep_feedback", "max_footstep_adjustment",
                       "feedback_after_steps", "walk_start_steps", "walk_stop_steps", "step_width", "swing_weight", "error_bias_rate", "feedback_deadband",
                       "walk_compliance", "walk_compliance_deadband",
                       "walk_landing_correction_rate"});

  py::class_<ForceTorque>(m, "ForceTorque", "A six-axis F/T reading in its sensor frame: the distal side's wrench on "
                                           "the proximal side.")
      .def(py::init<>(), "Zero force and torque.")
      .def_readwrite("force", &ForceTorque::force, "(3,) [N]")
      .def_readwrite("torque", &ForceTorque::torque, "(3,) [N.m], about the sensor origin");

  py::class_<RobotSensors> robot_sensors(m, "RobotSensors",
                           "One tick's sensor readings, typed (control/controller.hpp), in the sensor world. Its arrays\n"
                           "read as read-only views; assign a whole array to change one (s.q = q).");
  robot_sensors.def(py::init<>(), "Zeros, identity quaternions, empty q and dq.")
      .def_static(
          "from_dict",
          [](const py::dict& d, const RobotDescription* description) {
            return parse(d, description ? *description : RobotDescription{}, -1, "RobotSensors.from_dict");
          },
          py::arg("sensors"), py::arg("description") = nullptr,
          "The readings of a sensor dict (a sim RobotPort's read_sensors(); keys as GraspController.step), the\n"
          "F/T sensors picked by the description's names (default: the iCub's l_ankle, r_ankle, l_wrist,\n"
          "r_wrist). ValueError naming a missing or malformed key.")
      .def_readwrite("time", &RobotSensors::time, "instant of the readings [s]")
      .def_readwrite("q", &RobotSensors::q, "joint positions (njoints, model order) [rad]")
      .def_readwrite("dq", &RobotSensors::dq, "joint velocities (njoints) [rad/s]")
      .def_readwrite("imu_quat", &RobotSensors::imu_quat, "world_R_imu (w, x, y, z)")
      .def_readwrite("imu_gyro", &RobotSensors::imu_gyro, "angular velocity, IMU axes (3,) [rad/s]")
      .def_readwrite("base_pos", &RobotSensors::base_pos, "base position (3,) [m]: the localisation fix, first tick only")
      .def_readwrite("base_quat", &RobotSensors::base_quat, "base orientation (w, x, y, z), first tick only")
      .def_readwrite("object_pos", &RobotSensors::object_pos, "the object's centre (3,) [m]")
      .def_readwrite("object_quat", &RobotSensors::object_quat, "the object's orientation (w, x, y, z)")
      .def_readwrite("object_lin_vel", &RobotSensors::object_lin_vel, "the object's velocity (3,) [m/s]")
      .def_readwrite("object_ang_vel", &RobotSensors::object_ang_vel, "the object's angular velocity (3,), world [rad/s]");
  def_ft_rows(robot_sensors, "foot_force", &RobotSensors::foot_ft, false,
              "ankle F/T forces (2, 3) rows left, right, each in its sensor frame [N] (a copy; assign to change)");
  def_ft_rows(robot_sensors, "foot_torque", &RobotSensors::foot_ft, true,
              "ankle F/T torques (2, 3) [N.m] (a copy; assign to change)");
  def_ft_rows(robot_sensors, "hand_force", &RobotSensors::hand_ft, false,
              "wrist F/T forces (2, 3) rows left, right, each in its sensor frame [N] (a copy; assign to change)");
  def_ft_rows(robot_sensors, "hand_torque", &RobotSensors::hand_ft, true,
              "wrist F/T torques (2, 3) [N.m] (a copy; assign to change)");

  py::class_<JointCommand>(m, "JointCommand",
                           "One tick's output (control/controller.hpp): joint position targets and why they are what\n"
                           "they are. NumPy takes it as its position array: np.asarray(command), and a sim\n"
                           "RobotPort's write_joint_targets(command).")
      .def_readonly("time", &JointCommand::time, "of the sensors it answers [s]")
      .def_property_readonly("position", [](const JointCommand& c) { return arr(c.position); },
                             "joint targets (njoints, model order) [rad], never NaN (a copy)")
      .def_property_readonly("status", [](const JointCommand& c) { return std::string(to_string(c.status)); },
                             "tracking (the IK's new posture), ik_failed, collision or error (the last safe command kept), chains_held\n"
                             "(walking, in self-collision: the colliding chains kept, the rest the IK's; collision_hold_chains)")
      .def_property_readonly("held", &JointCommand::held, "True when the last safe command was kept")
      .def("__array__", &command_array, py::arg("dtype") = py::none(), py::arg("copy") = py::none(),
           "The joint targets as a NumPy array (always a fresh one).")
      .def("__len__", [](const JointCommand& c) { return c.position.size(); }, "njoints")
      .def("__repr__", [](const JointCommand& c) {
        return "JointCommand(time=" + std::string(py::str(py::float_(c.time))) + ", status='" + to_string(c.status) +
               "', njoints=" + std::to_string(c.position.size()) + ")";
      }, "time, status and size");

  py::class_<SensorLayout>(m, "SensorLayout",
                           "Where each RobotSensors field sits in one flat reading array (MuJoCo's sensordata) and\n"
                           "where each joint target goes in a flat command array (MuJoCo's ctrl): 0-based indices,\n"
                           "for GraspController.step_flat (control/sensor_layout.hpp). A sim RobotPort builds one:\n"
                           "port.sensor_layout(model). Object fields -1: no object (pose NaN, velocities zero).")
      .def(py::init<>(), "Every index -1 (no object) or 0, empty joint lists: fill it, or use port.sensor_layout(model).")
      .def_readwrite("q", &SensorLayout::q, "(njoints) indices of the joint positions, model joint order")
      .def_readwrite("dq", &SensorLayout::dq, "(njoints) indices of the joint velocities")
      .def_readwrite("imu_quat", &SensorLayout::imu_quat, "4 indices (w, x, y, z)")
      .def_readwrite("imu_gyro", &SensorLayout::imu_gyro, "3 indices")
      .def_readwrite("foot_ft", &SensorLayout::foot_ft, "(left, right) x 6 indices: force x y z, torque x y z")
      .def_readwrite("hand_ft", &SensorLayout::hand_ft, "(left, right) x 6 indices: force x y z, torque x y z")
      .def_readwrite("wrench_sign", &SensorLayout::wrench_sign,
                     "1 or -1 (MuJoCo's force/torque sensors give the parent's wrench on the child: -1)")
      .def_readwrite("base_pos", &SensorLayout::base_pos, "3 indices")
      .def_readwrite("base_quat", &SensorLayout::base_quat, "4 indices")
      .def_readwrite("object_pos", &SensorLayout::object_pos, "3 indices, or all -1")
      .def_readwrite("object_quat", &SensorLayout::object_quat, "4 indices, or all -1")
      .def_readwrite("object_lin_vel", &SensorLayout::object_lin_vel, "3 indices, or all -1")
      .def_readwrite("object_ang_vel", &SensorLayout::object_ang_vel, "3 indices, or all -1")
      .def_readwrite("command_index", &SensorLayout::command_index, "(njoints) command-array index of each joint's target")
      .def_readwrite("command_lo", &SensorLayout::command_lo, "(njoints) lower clip of the targets [rad]")
      .def_readwrite("command_hi", &SensorLayout::command_hi, "(njoints) upper clip of the targets [rad]")
      .def("validate", &SensorLayout::validate, py::arg("njoints"), py::arg("reading_size"), py::arg("command_size"),
           "ValueError naming the field, entry and value of an index outside the arrays' sizes, or a size mismatch.")
      .def("read", [](const SensorLayout& l, const Eigen::Ref<const Eigen::VectorXd>& readings, double time) {
             l.validate(static_cast<int>(l.q.size()), readings.size(), std::numeric_limits<int>::max());
             RobotSensors s;
             read_sensors(l, readings, time, s);
             return s;
           }, py::arg("readings"), py::arg("time"),
           "The RobotSensors these readings give (time [s]); what step_flat passes to the tick.");

  py::class_<GraspController>(m, "GraspController",
                              "Grasp controller: step(sensors) -> JointCommand (joint targets (njoints,), model joint order).")
      .def(py::init([](const RobotModel& model, const Eigen::VectorXd& q_standing,
                       const std::vector<std::pair<std::string, Eigen::MatrixXd>>& feet, const CollisionModel* collision,
                       const GraspControllerSettings* settings, const RobotDescription* description) {
             std::vector<FootPatch> patches;
             for (const auto& [frame, corners] : feet) {
               if (corners.cols() != 3) throw std::invalid_argument("GraspController: foot corners must be (k, 3)");
               FootPatch p;
               p.frame = frame;
               for (Eigen::Index i = 0; i < corners.rows(); ++i) p.corners.emplace_back(corners.row(i).transpose());
               patches.push_back(std::move(p));
             }
             return std::make_unique<GraspController>(model, collision, std::move(patches), q_standing,
                                                      settings ? *settings : GraspControllerSettings{},
                                                      description ? *description : RobotDescription{});
           }),
           py::arg("model"), py::arg("q_standing"), py::arg("feet"), py::arg("collision") = nullptr,
           py::arg("settings") = nullptr, py::arg("description") = nullptr, py::keep_alive<1, 2>(), py::keep_alive<1, 5>(),
           "feet: [(sole frame, corners (k, 3))] as dshumanoid.models.foot_patches(model); collision: a "
           "CollisionModel or None; description: a RobotDescription (default: the iCub's).")
      .def_property_readonly("description", &GraspController::description, "The RobotDescription it was built with (frames and sensors).")
      .def_property_readonly("model", &GraspController::model, py::return_value_policy::reference_internal,
                             "The RobotModel it runs on (its joint order is the command's).")
      .def_property_readonly("settings", &GraspController::settings, "The GraspControllerSettings it was built with.")
      .def(
          "step",
          [](GraspController& c, const py::object& sensors) {
            check_not_in_use(&c, "GraspController");
            // every Python object read here, with the GIL
            if (!py::isinstance<RobotSensors>(sensors) && !py::isinstance<py::dict>(sensors))
              throw std::invalid_argument("GraspController.step: sensors must be a dict (as a sim RobotPort's "
                                          "read_sensors()) or a RobotSensors, got " +
                                          std::string(py::str(py::type::of(sensors).attr("__name__"))));
            const RobotSensors s = py::isinstance<RobotSensors>(sensors)
                                       ? sensors.cast<RobotSensors>()
                                       : parse(sensors.cast<py::dict>(), c.description(), c.model().njoints,
                                               "GraspController.step");
            JointCommand out;
            {
              InUse in_use(&c, "GraspController");
              py::gil_scoped_release release;
              out = c.step(s);
            }
            return out;
          },
          py::arg("sensors"),
          "sensors: a RobotSensors, or a dict with time, q, dq (njoints), imu_quat (w,x,y,z), imu_gyro, "
          "<ft_sensor>_wrench of the description's feet and hands (sensor frame; iCub: l_ankle, r_ankle, l_wrist, "
          "r_wrist), base_pos, base_quat (the localisation fix, first tick only), object_pos, object_quat, "
          "object_lin_vel, object_ang_vel (world [m/s], [rad/s]; optional, zero if left out) (as a sim RobotPort's "
          "read_sensors()). "
          "Returns the JointCommand (its position: the joint targets (njoints,) [rad], never NaN; numpy takes it\n"
          "as that array). ValueError on bad input. Releases the GIL during the tick (a second thread's call on\n"
          "the same controller meanwhile raises ValueError).")
      .def(
          "step_flat",
          [](GraspController& c, const py::array_t<double, py::array::c_style>& readings, double time,
             const SensorLayout& layout, py::array commands) {
            check_not_in_use(&c, "GraspController");
            if (readings.ndim() != 1 || commands.ndim() != 1)
              throw std::invalid_argument("GraspController.step_flat: readings and commands must be 1-D float64 arrays, got " +
                                          std::to_string(readings.ndim()) + "-D and " + std::to_string(commands.ndim()) + "-D");
            // the commands are written in place: a converted copy would take the targets silently
            if (!commands.dtype().is(py::dtype::of<double>()) || !(commands.flags() & py::array::c_style) ||
                !commands.writeable())
              throw std::invalid_argument("GraspController.step_flat: commands must be a writable, contiguous float64 array "
                                          "(e.g. MuJoCo's data.ctrl), got dtype " +
                                          std::string(py::str(commands.dtype())) +
                                          (commands.writeable() ? "" : ", read-only"));
            layout.validate(c.model().njoints, readings.shape(0), commands.shape(0));
            thread_local RobotSensors s;  // sized once per thread: the fast path allocates nothing per tick
            read_sensors(layout, Eigen::Map<const Eigen::VectorXd>(readings.data(), readings.shape(0)), time, s);
            {
              InUse in_use(&c, "GraspController");
              py::gil_scoped_release release;
              c.step(s);
            }
            write_command(layout, c.joint_command(),
                          Eigen::Map<Eigen::VectorXd>(static_cast<double*>(commands.mutable_data()), commands.shape(0)));
            return std::string(to_string(c.joint_command().status));
          },
          py::arg("readings"), py::arg("time"), py::arg("layout"), py::arg("commands"),
          "One tick from a flat reading array straight into a flat command array, with no sensor dict:\n"
          "readings (k,) float64 (MuJoCo's data.sensordata), time [s] of the readings, layout a SensorLayout\n"
          "(port.sensor_layout(model)), commands (m,) float64 written in place at layout.command_index, clipped\n"
          "(MuJoCo's data.ctrl; other entries untouched). Returns the command status (str); the command is\n"
          "also in joint_command. The same tick as step(port.read_sensors()). ValueError on a bad layout\n"
          "(the field, entry and value), a wrong dtype (no silent copy: the commands must be the array itself).")
      .def("reset", [](GraspController& c) {
        check_not_in_use(&c, "GraspController");
        c.reset();
      }, "Back to stand x idle at the standing posture; the sensor-to-controller world transform is taken "
          "again at the next tick.")
      .def("request_grasp", [](GraspController& c) {
        check_not_in_use(&c, "GraspController");
        c.request_grasp();
      }, "Ask for a grasp (settings.auto_grasp False, or after a failed grasp): taken once the object is "
          "reachable; cleared on entering approach.")
      .def("request_lift", [](GraspController& c) {
        check_not_in_use(&c, "GraspController");
        c.request_lift();
      }, "Ask for the lift (settings.auto_lift False): taken after grasp_time of squeezing; cleared on "
          "entering lift.")
      .def("request_release", [](GraspController& c) {
        check_not_in_use(&c, "GraspController");
        c.request_release();
      }, "Ask to let go: approach returns to idle, grasp, lift and hold go to release (the hands open); "
          "cleared on entering idle or release.")
      .def("request_place", [](GraspController& c, std::optional<Eigen::Vector2d> at) {
        check_not_in_use(&c, "GraspController");
        if (at) c.request_place(Eigen::Vector3d(at->x(), at->y(), 0.0));
        else c.request_place();
      }, py::arg("at") = py::none(),
          "Set the held object down: from hold (standing) the hands go down at settings.place_speed until a\n"
          "support carries settings.place_share of the load they held (or settings.place_depth), then release.\n"
          "at: (2,) x, y [m] in the sensors' world (as RobotSensors.object_pos): first the object moves level\n"
          "toward it, at most settings.place_reach. ValueError when not finite. Cleared on entering release or idle.")
      .def("request_walk", [](GraspController& c, double vx, double vy, double yaw_rate) {
        check_not_in_use(&c, "GraspController");
        c.request_walk(vx, vy, yaw_rate);
      }, py::arg("vx"), py::arg("vy") = 0.0, py::arg("yaw_rate") = 0.0,
          "Walk at (vx, vy) [m/s] in the robot's axes (x forward, y left), turning at yaw_rate [rad/s], each\n"
          "saturated at settings.walk_speed_limits. From stand (manipulation idle or hold) the walk starts stepping in\n"
          "place, then approaches the velocity; while walking it sets a new velocity. ValueError when not finite.")
      .def("request_stop", [](GraspController& c) {
        check_not_in_use(&c, "GraspController");
        c.request_stop();
      }, "Stop walking: the velocity decays, the steps ramp down, the feet come together, then stand.")
      .def("request_walk_to", [](GraspController& c, double x, double y, double heading, double gain, double max_speed,
                                 double heading_gain, double max_turn_rate, double arrive_radius, double heading_tolerance,
                                 bool face_motion) {
        check_not_in_use(&c, "GraspController");
        WalkToSettings s;
        s.target = Eigen::Vector2d(x, y);
        s.heading = heading, s.gain = gain, s.max_speed = max_speed, s.heading_gain = heading_gain;
        s.max_turn_rate = max_turn_rate;
        s.arrive_radius = arrive_radius, s.heading_tolerance = heading_tolerance;
        s.face_motion = face_motion;
        c.request_walk_to(s);
      }, py::arg("x"), py::arg("y"), py::arg("heading") = 0.0, py::kw_only(), py::arg("gain") = 1.0,
          py::arg("max_speed") = 0.1, py::arg("heading_gain") = 2.0, py::arg("max_turn_rate") = 0.5,
          py::arg("arrive_radius") = 0.05,
          py::arg("heading_tolerance") = 0.1, py::arg("face_motion") = true,
          "Walk the CoM to (x, y) [m] (controller world) and turn to `heading` [rad] through the walk-DS: each tick\n"
          "x_dot = -gain (x - x*) saturated at max_speed and the walking limits, the heading turned toward the\n"
          "motion at up to max_turn_rate [rad/s] (face_motion False: it faces `heading` all the way, stepping in any\n"
          "direction); within arrive_radius [m] it turns in place; within it and heading_tolerance [rad] it stops.\n"
          "request_walk / request_stop end it. ValueError naming a bad argument.")
      .def("request_guided_walk", [](GraspController& c, double gain, double deadband, double turn_gain,
                                     double average_time, double arm_compliance, double arm_force_deadband,
                                     double arm_time_constant, double max_arm_offset) {
        check_not_in_use(&c, "GraspController");
        GuidedWalkSettings s;
        s.gain = gain, s.deadband = deadband, s.turn_gain = turn_gain, s.average_time = average_time;
        s.arm_compliance = arm_compliance, s.arm_force_deadband = arm_force_deadband;
        s.arm_time_constant = arm_time_constant, s.max_arm_offset = max_arm_offset;
        c.request_guided_walk(s);
      }, py::kw_only(), py::arg("gain") = 3.0, py::arg("deadband") = 0.01, py::arg("turn_gain") = 1.0,
          py::arg("average_time") = 0.8, py::arg("arm_compliance") = GuidedWalkSettings{}.arm_compliance,
          py::arg("arm_force_deadband") = GuidedWalkSettings{}.arm_force_deadband,
          py::arg("arm_time_constant") = GuidedWalkSettings{}.arm_time_constant,
          py::arg("max_arm_offset") = GuidedWalkSettings{}.max_arm_offset,
          "Guided walking: the hands' mean displacement from their hold pose (encoders' FK against the command, less\n"
          "its offset at the start, plus the arm admittance's offset, averaged over average_time [s]) beyond `deadband`\n"
          "[m] times `gain` [1/s] is the walk velocity, and the robot turns toward the pull at turn_gain [1/s] per rad\n"
          "(at most +-pi/2 rad; scaled by the requested speed's share of the forward limit; a pull from more than 135\n"
          "deg behind is walked backwards without a turn). The idle arms yield to the pull: each hand's target moves arm_compliance [m/N] per newton of the\n"
          "horizontal wrist F/T force beyond arm_force_deadband [N], in arm_time_constant [s], at most max_arm_offset\n"
          "[m] (arm_compliance 0: stiff arms). ValueError naming a bad argument.")
      .def_property_readonly("walk_command_mode", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        return std::string(to_string(c.data().walk_command.mode));
      }, "what drives the walk: manual (request_walk), walk_to, guided")
      .def_property_readonly("walk_state", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        return std::string(to_string(c.walk_state()));
      }, "walk behaviour state: idle, start, walk, stiff, stop")
      .def_property_readonly("phase", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        return std::string(to_string(c.manipulation()));
      }, "manipulation state: idle, approach, grasp, lift, hold, place, release")
      .def_property_readonly("locomotion", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        return std::string(to_string(c.locomotion()));
      }, "locomotion state: stand or walk")
      .def_property_readonly(
          "transitions",
          [](const GraspController& c) {
            py::list out;
            for (int r = 0; r < 2; ++r)
              for (const auto& row : c.supervisor().table(r))
                out.append(py::make_tuple(r == kLocomotion ? "locomotion" : "manipulation",
                                          r == kLocomotion ? to_string(static_cast<Locomotion>(row.from))
                                                           : to_string(static_cast<Manipulation>(row.from)),
                                          row.name,
                                          r == kLocomotion ? to_string(static_cast<Locomotion>(row.to))
                                                           : to_string(static_cast<Manipulation>(row.to))));
            return out;
          },
          "the supervisor's transition tables: (region, from, guard, to) rows")
      .def_property_readonly("joint_command", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        return c.joint_command();
      }, "the last tick's JointCommand (a copy)")
      .def_property_readonly("command", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        return arr(c.command());
      }, "commanded configuration (nq), controller world")
      .def_property_readonly("standing", [](const GraspController& c) { return arr(c.standing()); },
                             "the standing configuration q_standing (nq) it was built with")
      .def_property_readonly("world_transform", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        return c.world_transform();
      }, "sensor world -> controller world (4, 4)")
      .def_property_readonly("tick_seconds", [](const GraspController& c) {
        check_not_in_use(&c, "GraspController");
        const ControllerData& i = c.data();
        py::array_t<double> out(1 + kStageCount);
        out.mutable_at(0) = i.seconds;
        for (int k = 0; k < kStageCount; ++k) out.mutable_at(1 + k) = i.stage_seconds[k];
        return out;
      }, "the last tick's duration and its stages' (1 + 8,) [s]: total, then validate, estimate, feasibility,\n"
         "supervise, behaviours, ik, gate, command (info()'s seconds and stage_seconds without building the dict)")
      .def(
          "info",
          [](const GraspController& c) {
            check_not_in_use(&c, "GraspController");
            const ControllerData& i = c.data();
            py::dict d;
            d["phase"] = std::string(to_string(i.manipulation));
            d["locomotion"] = std::string(to_string(i.locomotion));
            d["reachable"] = i.reachable;
            d["reach_position_error"] = Eigen::Vector2d(i.feasibility.hand_position_error[0], i.feasibility.hand_position_error[1]);
            d["reach_balanced"] = i.feasibility.balanced;
            d["reach_collision_free"] = i.feasibility.collision_free;
            d["collision"] = i.collision;
            d["ik_failed"] = i.ik_failed;
            d["chains_held"] = i.chains_held;
            d["tau_x"] = i.grasp.tau_x;
            d["tau_x_dot"] = i.grasp.tau_x_dot;
            d["tau_q"] = i.grasp.tau_q;
            d["desired_hand_pos"] = pair(i.grasp.desired_hand[0].x, i.grasp.desired_hand[1].x);
            d["grasp_points"] = pair(i.grasp.grasp_points[0].x, i.grasp.grasp_points[1].x);
            d["hand_target"] = pair(i.grasp.hand_target[0], i.grasp.hand_target[1]);
            d["commanded_hand_pos"] = pair(i.commanded_hand[0].x, i.commanded_hand[1].x);
            py::array_t<double> oerr(2);
            for (int h = 0; h < 2; ++h)
              oerr.mutable_at(h) = rotation_log(quat_to_matrix(i.grasp.desired_hand[h].q) *
                                                quat_to_matrix(i.commanded_hand[h].q).transpose())
                                       .norm();
            d["hand_orientation_error"] = oerr;
            d["desired_force"] = pair(i.grasp.desired_force[0], i.grasp.desired_force[1]);
            d["measured_force"] = pair(i.grasp.measured_force[0], i.grasp.measured_force[1]);
            d["measured_hand_pos"] = pair(i.measured_hand[0].x, i.measured_hand[1].x);
            d["external_force"] = arr(i.grasp.external_force);
            d["slip"] = i.grasp.slip;
            d["slip_angle"] = i.grasp.slip_angle;
            d["squeeze_limit"] = i.grasp.squeeze_limit;
            d["lift_progress"] = i.grasp.lift_progress;
            d["object_lost"] = i.grasp.object_lost;
            d["object_taken"] = i.grasp.object_taken;
            d["place_descent"] = i.grasp.place_descent;
            d["placed"] = i.grasp.placed;
            d["place_shift"] = arr(i.grasp.place_shift);
            d["place_level"] = arr(i.grasp.place_level);
            d["place_requested"] = i.place_requested;
            d["grasp_failed"] = i.grasp_failed;
            d["handed_over"] = i.handed_over;
            d["set_down"] = i.set_down;
            d["release_reason"] = to_string(i.release_reason);
            d["relocalised"] = arr(i.relocalised);
            d["settled_for"] = i.settled_for;
            d["commanded_bow"] = i.commanded_bow;
            d["static_torque"] = arr(c.static_torque());
            d["sag_feedforward"] = arr(c.sag_feedforward());
            d["forward"] = arr(i.forward);
            d["com"] = arr(i.com);
            d["com_margin"] = i.com_margin;
            d["measured_com"] = arr(i.measured_com);
            d["measured_com_margin"] = i.measured_com_margin;
            d["estimated_base_pos"] = arr(i.estimate.q.head<3>());
            d["estimated_base_quat"] = arr(i.estimate.q.segment<4>(3));
            d["estimated_com_velocity"] = arr(i.estimate.com_velocity);
            d["contact"] = py::make_tuple(i.estimate.contact[0], i.estimate.contact[1]);
            d["virtual_object"] = pose_dict(i.grasp.virtual_object);
            d["object"] = pose_dict(i.object);
            d["walk_state"] = std::string(to_string(i.walk.state));
            d["walk_phase"] = i.walk.phase;
            d["stance"] = std::string(i.walk.stance == 0 ? "left" : "right");
            d["walk_steps"] = i.walk.steps;
            d["walk_amplitude"] = i.walk.amplitude;
            d["walk_velocity"] = arr(i.walk.velocity);
            d["walk_requested_velocity"] = arr(i.walk.requested);
            d["walk_compliance_velocity"] = arr(i.walk.compliance_velocity);
            d["walk_landing_correction"] = arr(i.walk.landing_correction);
            d["footstep_feedback_on"] = i.walk.feedback_on;
            d["footstep_adjustment"] = arr(i.walk.footstep_adjustment);
            d["landing_offset"] = arr(i.walk.landing_offset);
            d["walk_error"] = Eigen::Matrix<double, 4, 2>(i.walk.error);
            d["walk_error_bias"] = Eigen::Matrix<double, 4, 2>(i.walk.error_bias);
            d["foot_target_pos"] = pair(i.walk.foot[0], i.walk.foot[1]);
            d["com_target"] = arr(i.walk.com);
            d["walk_command_mode"] = std::string(to_string(i.walk_command.mode));
            d["walk_command_velocity"] = arr(i.walk_command.velocity);
            d["walk_arrived"] = i.walk_command.arrived;
            d["walk_target_distance"] = i.walk_command.distance;
            d["hand_displacement"] = arr(i.walk_command.hand_displacement);
            d["arm_offset"] = pair(i.arm_offset[0], i.arm_offset[1]);
            d["seconds"] = i.seconds;
            py::dict stages;
            for (int k = 0; k < kStageCount; ++k) stages[to_string(static_cast<Stage>(k))] = i.stage_seconds[k];
            d["stage_seconds"] = stages;
            d["error"] = i.error;
            return d;
          },
          "What the last tick did (ControllerData; controller world; forces [N], positions (2, 3) rows left,\n"
          "right; stage_seconds: {validate, estimate, feasibility, supervise, behaviours, ik, gate, command} [s]).");

  py::class_<EstimatorSettings> estimator_settings(m, "EstimatorSettings",
                                                   "Settings of StateEstimator (defaults: the iCub; see control/estimator.hpp).\n"
                                                   "Picklable: the state is {attribute: value} of every attribute.");
  estimator_settings.def(py::init<>(),
                         "Defaults: the iCub (imu_frame root_link, foot_frames l_sole/r_sole, foot_ft_frames "
                         "l_foot/r_foot, contact_on 40 N, contact_off 20 N).")
      .def_readwrite("imu_frame", &EstimatorSettings::imu_frame, "the IMU's frame in the model")
      .def_readwrite("foot_frames", &EstimatorSettings::foot_frames, "(left, right) sole frames: contact anchors")
      .def_readwrite("foot_ft_frames", &EstimatorSettings::foot_ft_frames, "(left, right) ankle F/T sensor frames")
      .def_readwrite("contact_on", &EstimatorSettings::contact_on, "normal force entering contact [N]")
      .def_readwrite("contact_off", &EstimatorSettings::contact_off, "normal force leaving contact [N]");
  dshumanoid_bindings::def_pickle_by_attributes(estimator_settings,
                                                {"imu_frame", "foot_frames", "foot_ft_frames", "contact_on", "contact_off"});

  py::class_<StateEstimator>(m, "StateEstimator",
                             "Floating-base estimate from stance-leg kinematics (contacts from the ankle F/T sensors)\n"
                             "fused with the IMU orientation: base pose and velocity, CoM and its velocity, world frame.")
      .def(py::init([](const RobotModel& model, const EstimatorSettings* settings) {
             return std::make_unique<StateEstimator>(model, settings ? *settings : EstimatorSettings{});
           }),
           py::arg("model"), py::arg("settings") = nullptr, py::keep_alive<1, 2>(),
           "model must outlive the estimator (kept alive); settings: EstimatorSettings (None: the iCub "
           "defaults). ValueError naming the setting for a frame the model lacks or contact_on <= "
           "contact_off.")
      .def("reset", &StateEstimator::reset, py::arg("q"),
           "Start over from configuration q (nq,) (the localisation fix: where the robot stands).")
      .def(
          "update",
          [](StateEstimator& e, const py::dict& sensors, const std::array<std::string, 2>& foot_ft_sensors) {
            EstimatorInput in;
            const int nj = e.estimate().q.size() - 7;
            in.time = vec(sensors, "time", 1, "StateEstimator.update")(0);
            in.q = vec(sensors, "q", -1, "StateEstimator.update");
            in.dq = vec(sensors, "dq", -1, "StateEstimator.update");
            if (in.q.size() != nj || in.dq.size() != nj)
              throw std::invalid_argument("StateEstimator.update: sensors['q'] and sensors['dq'] must have " +
                                          std::to_string(nj) + " entries");
            in.imu_quat = vec(sensors, "imu_quat", 4, "StateEstimator.update").head<4>();
            in.imu_gyro = vec(sensors, "imu_gyro", 3, "StateEstimator.update").head<3>();
            for (int f = 0; f < 2; ++f)
              in.foot_force[f] = vec(sensors, (foot_ft_sensors[f] + "_wrench").c_str(), 3, "StateEstimator.update").head<3>();
            const StateEstimate& s = e.update(in);
            py::dict d;
            d["time"] = s.time;
            d["q"] = arr(s.q);
            d["v"] = arr(s.v);
            d["base_pos"] = arr(s.q.head<3>());
            d["base_quat"] = arr(s.q.segment<4>(3));
            d["base_lin_vel"] = arr(s.v.head<3>());
            d["base_ang_vel"] = arr(s.v.segment<3>(3));
            d["com"] = arr(s.com);
            d["com_velocity"] = arr(s.com_velocity);
            d["contact"] = py::make_tuple(s.contact[0], s.contact[1]);
            d["normal_force"] = py::make_tuple(s.normal_force[0], s.normal_force[1]);
            d["anchors"] = pair(s.anchor[0], s.anchor[1]);
            d["contact_switches"] = s.contact_switches;
            return d;
          },
          py::arg("sensors"), py::arg("foot_ft_sensors") = std::array<std::string, 2>{"l_ankle", "r_ankle"},
          "sensors: dict with time, q, dq (njoints), imu_quat (w,x,y,z), imu_gyro (IMU axes) and the feet's\n"
          "<sensor>_wrench (sensor frame, force first; foot_ft_sensors: the (left, right) sensor names, default\n"
          "the iCub's l_ankle, r_ankle), as the sim's robot ports give. Returns a dict: q (nq,),\n"
          "v (nv,), base_pos, base_quat, base_lin_vel, base_ang_vel, com, com_velocity [m, m/s], contact (l, r),\n"
          "normal_force (l, r) [N], anchors (2, 3) [m], contact_switches. ValueError on bad input.");
}
