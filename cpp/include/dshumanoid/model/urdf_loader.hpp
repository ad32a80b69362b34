#pragma once
// urdfdom -> RobotModel. Every failure throws std::invalid_argument naming the file and the
// element (link, joint, attribute) or value at fault; messages are valid UTF-8 (bad bytes as \xNN).
//
// Checked before urdfdom parses (TinyXML recurses once per nesting level, a tree walk loops on a
// cycle): the text is UTF-8 without NUL bytes or DTD declarations (<!DOCTYPE>, <!ENTITY>: entity
// bombs), elements nest at most kUrdfMaxXmlNesting deep; the links form one tree (no self-loop,
// cycle, link with two parents or link outside the tree) at most kUrdfMaxTreeDepth joints deep.
// Every error urdfdom logs while parsing (mass="nan", "1.0kg", "1e999", ..., after which it would go
// on with a massless link) throws, with urdfdom's message. The trees are walked without recursion.
// After parsing, as MuJoCo's compiler: numbers finite; a link without <inertial>, or with mass 0
// and a zero inertia, is a massless frame; otherwise mass > 0 and the inertia positive-definite
// with principal moments A + B >= C (relative slack 1e-6); joint velocity and effort limits >= 0,
// lower <= upper, damping and friction >= 0; box, cylinder and sphere sizes >= 0, mesh scale
// nonzero, colours in [0, 1].

#include <map>
#include <string>
#include <vector>

#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

/// Deepest XML element nesting accepted (a URDF nests about 6 levels).
inline constexpr int kUrdfMaxXmlNesting = 100;
/// Longest chain of joints from the root accepted (humanoids have about 10).
inline constexpr int kUrdfMaxTreeDepth = 1000;

struct UrdfOptions {
  /// Joints treated as fixed at the given position [rad or m]; must be revolute/prismatic.
  std::map<std::string, double> locked_joints;
  /// Directories searched for package://PKG/path as DIR/PKG/path, before ROS_PACKAGE_PATH and
  /// the ancestors of the URDF's folder.
  std::vector<std::string> package_dirs;
};

/// Loads a URDF file. The root link becomes the floating base.
RobotModel load_urdf_file(const std::string& path, const UrdfOptions& options = {});
/// Loads URDF XML from a string (kept in model.urdf_xml); source_name is used in error messages.
RobotModel load_urdf_string(const std::string& xml, const UrdfOptions& options = {},
                            const std::string& source_name = "<string>");

/// The URDF as urdfdom reads it, link by link (fixed joints kept, nothing merged): for builders
/// that need every link, such as the MuJoCo model of dshumanoid.sim (its F/T sensors sit between
/// links on fixed joints). Same parser, same errors as load_urdf_*.
struct UrdfGeometryElement {
  std::string type;                 // "mesh", "box", "cylinder" or "sphere"
  Eigen::Isometry3d link_T_geometry = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box: full sizes; cylinder: radius, length, 0; sphere: radius, 0, 0
  std::string filename;             // mesh URI as written (package://...)
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  bool has_color = false;
  Eigen::Vector4d rgba = Eigen::Vector4d::Ones();
};
struct UrdfLinkElement {
  std::string name;
  double mass = 0.0;                // [kg]; 0 without <inertial>
  Eigen::Isometry3d link_T_inertial = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the CoM, inertial axes [kg.m^2]
  std::vector<UrdfGeometryElement> visuals, collisions;
};
struct UrdfJointElement {
  std::string name, type;           // type: fixed, revolute, continuous, prismatic
  std::string parent, child;
  Eigen::Isometry3d parent_T_joint = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // unit, joint frame
  double lower = 0.0, upper = 0.0, effort = 0.0, velocity = 0.0, damping = 0.0;
  bool has_limits = false;
};
struct UrdfTree {
  std::string name, root, path;
  std::vector<UrdfLinkElement> links;    // urdfdom's order (sorted by name)
  std::vector<UrdfJointElement> joints;  // depth first from the root, siblings by joint name
};
UrdfTree read_urdf_tree_file(const std::string& path);

/// Absolute path of a mesh URI (package://, file://, absolute, or relative to the URDF folder);
/// throws std::invalid_argument listing the places searched when no file exists.
std::string resolve_mesh_uri(const RobotModel& model, const std::string& uri);

/// The collision (or visual) geometry with mesh_uri replaced by resolved absolute paths.
std::vector<GeometrySpec> resolve_geometry(const RobotModel& model, bool collision = true);

}  // namespace dshumanoid
