#pragma once
// urdfdom -> RobotModel. Every failure throws std::invalid_argument naming the file and the
// element (link, joint, attribute) or value at fault.

#include <map>
#include <string>
#include <vector>

#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

struct UrdfOptions {
  /// Joints treated as fixed at the given position [rad or m]; must be revolute/prismatic.
  std::map<std::string, double> locked_joints;
  /// Directories searched for package://PKG/path as DIR/PKG/path, before ROS_PACKAGE_PATH and
  /// the ancestors of the URDF's folder.
  std::vector<std::string> package_dirs;
};

/// Loads a URDF file. The root link becomes the floating base.
RobotModel load_urdf_file(const std::string& path, const UrdfOptions& options = {});
/// Loads URDF XML from a string; source_name is used in error messages.
RobotModel load_urdf_string(const std::string& xml, const UrdfOptions& options = {},
                            const std::string& source_name = "<string>");

/// Absolute path of a mesh URI (package://, file://, absolute, or relative to the URDF folder);
/// throws std::invalid_argument listing the places searched when no file exists.
std::string resolve_mesh_uri(const RobotModel& model, const std::string& uri);

/// The collision (or visual) geometry with mesh_uri replaced by resolved absolute paths.
std::vector<GeometrySpec> resolve_geometry(const RobotModel& model, bool collision = true);

}  // namespace dshumanoid
