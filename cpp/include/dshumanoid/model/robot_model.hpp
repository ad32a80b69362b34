#pragma once
// Kinematic tree of a floating-base robot (immutable RobotModel) and its per-robot mutable state
// (RobotData), in the Model/Data split of MuJoCo (mjModel/mjData) and Pinocchio (Model/Data).
//
// Configuration q (nq = 7 + njoints): [base position (3) [m], base unit quaternion (w,x,y,z) (4),
//   joint positions (njoints) [rad or m]].
// Velocity v (nv = 6 + njoints): [base linear velocity (3) [m/s], base angular velocity (3)
//   [rad/s], joint velocities (njoints)]. BASE TWIST CONVENTION: the base linear velocity is the
//   velocity of the base origin and both base parts are expressed in the WORLD frame (not the body
//   frame as in Pinocchio's free-flyer), so q_base(t+dt) = (p + v_lin dt, exp(w dt/2) (x) quat).
// Bodies are the rigid groups left after collapsing fixed (and locked) joints; every URDF link
// stays a named frame attached to its body.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

namespace dshumanoid {

enum class JointType { Revolute, Prismatic };

enum class GeometryType { Mesh, Box, Cylinder, Sphere };

/// One <collision> or <visual> element of a link, kept as written in the URDF.
struct GeometrySpec {
  std::string link;                    // URDF link that holds it
  int frame = -1;                      // frame index of that link
  int index = 0;                       // position among the link's collision/visual elements
  Eigen::Isometry3d frame_T_geometry = Eigen::Isometry3d::Identity();
  GeometryType type = GeometryType::Mesh;
  std::string mesh_uri;                // Mesh: filename attribute (package://, file:// or path)
  Eigen::Vector3d mesh_scale = Eigen::Vector3d::Ones();  // Mesh: scale (icub-models: 1e-3, mm)
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // Box: x,y,z; Cylinder: radius,length,0;
                                                   // Sphere: radius,0,0 [m]
};

/// A named frame rigidly attached to a body (every URDF link is one).
struct Frame {
  std::string name;
  int body = 0;
  Eigen::Matrix3d body_R_frame = Eigen::Matrix3d::Identity();
  Eigen::Vector3d body_p_frame = Eigen::Vector3d::Zero();  // [m]
};

class RobotData;

class RobotModel {
 public:
  // ---- sizes
  int nq = 7;        // configuration size
  int nv = 6;        // velocity size
  int njoints = 0;   // actuated (not locked) revolute/prismatic joints
  int nbodies = 1;   // body 0 is the floating base

  std::string name;       // <robot name=...>
  std::string urdf_path;  // file it was loaded from ("" when built from a string)
  std::string root_link;  // URDF root link (the floating base)
  std::vector<std::string> package_dirs;  // search path for package:// URIs
  std::string urdf_xml;   // URDF text it was built from, so a copy can be rebuilt (pickling)

  // ---- actuated joints, index i <-> q[7 + i], v[6 + i]
  std::vector<std::string> joint_names;
  std::vector<JointType> joint_types;
  Eigen::VectorXd lower_limits;     // position lower limits (njoints) [rad or m]
  Eigen::VectorXd upper_limits;     // position upper limits (njoints) [rad or m]
  Eigen::VectorXd velocity_limits;  // (njoints) [rad/s or m/s]
  Eigen::VectorXd effort_limits;    // (njoints) [N.m or N]
  std::map<std::string, double> locked_joints;  // joints made fixed at these values

  // ---- bodies, topologically ordered (parent index < child index)
  std::vector<std::string> body_names;     // root link of each body
  std::vector<int> body_parent;            // parent body, -1 for the base
  std::vector<int> body_joint;             // joint moving the body (index into joint_names), -1 base
  std::vector<Eigen::Vector3d> parent_p_joint;  // joint origin in the parent body frame [m]
  std::vector<Eigen::Matrix3d> parent_R_joint;  // joint frame at q = 0 in the parent body frame
  std::vector<Eigen::Vector3d> joint_axis;      // unit axis in the joint (= child body) frame
  std::vector<Eigen::Vector3d> parent_axis;     // same axis in the parent body frame
  // Rodrigues factors: parent_R_joint * Rot(axis, q) = R0 + sin(q) R1 + (1 - cos(q)) R2.
  std::vector<Eigen::Matrix3d> rodrigues_R1, rodrigues_R2;
  std::vector<double> body_mass;                // [kg]
  std::vector<Eigen::Vector3d> body_com;        // centre of mass in the body frame [m]
  std::vector<Eigen::Matrix3d> body_inertia;    // about the CoM, body axes [kg.m^2]
  std::vector<std::vector<int>> body_support;   // sorted v indices able to move the body
  double total_mass = 0.0;                      // [kg]

  // ---- frames
  std::vector<Frame> frames;
  std::unordered_map<std::string, int> frame_index;
  std::vector<std::string> frame_names;

  // ---- geometry, unresolved (see resolve_geometry in urdf_loader.hpp)
  std::vector<GeometrySpec> collision_geometry;
  std::vector<GeometrySpec> visual_geometry;

  /// Frame index by name; std::invalid_argument naming the frame (and the closest match).
  int frame_id(const std::string& frame_name) const;
  /// Joint index (into joint_names) by name; std::invalid_argument when absent.
  int joint_id(const std::string& joint_name) const;
  /// Base at the origin with identity orientation, joints at 0 clamped into their limits.
  Eigen::VectorXd neutral() const;
  /// Columns of frame_jacobian(frame) that can be non-zero: the base (0..5) and the ancestor
  /// joints of the frame's body (6 + joint index), sorted.
  const std::vector<int>& jacobian_columns(int frame) const {
    return body_support[frames[frame].body];
  }
  RobotData create_data() const;
};

/// Everything that changes with the configuration; allocated once by RobotModel::create_data().
class RobotData {
 public:
  explicit RobotData(const RobotModel& model);

  Eigen::VectorXd q;                           // last configuration passed to forward_kinematics
  std::vector<Eigen::Matrix3d> world_R_body;   // (nbodies)
  std::vector<Eigen::Vector3d> world_p_body;   // (nbodies) [m]
  std::vector<Eigen::Vector3d> world_axis;     // joint axis of each body in world (nbodies)
  std::vector<Eigen::Matrix3d> world_R_frame;  // (nframes), filled by update_frame_placements
  std::vector<Eigen::Vector3d> world_p_frame;  // (nframes) [m]
  std::vector<Eigen::Vector3d> subtree_mass_com;  // sum m_i c_i over each subtree [kg.m]
  std::vector<double> subtree_mass;               // [kg]
  Eigen::Vector3d com = Eigen::Vector3d::Zero();  // whole-body centre of mass [m]
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;     // scratch frame Jacobian (6 x nv)
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_com; // scratch CoM Jacobian (3 x nv)
  bool kinematics_valid = false;  // forward_kinematics has run
  bool frames_valid = false;      // update_frame_placements has run since
  bool com_valid = false;         // center_of_mass has run since
};

}  // namespace dshumanoid
