#pragma once
// Forward kinematics, frame Jacobians and centre of mass on a RobotModel / RobotData pair.
// None of these functions allocates: outputs go to data or to caller-owned matrices.
// Frame Jacobians have rows [linear (3); angular (3)] and map the velocity v of robot_model.hpp
// (base twist in the world frame) to the frame's twist, in one of Pinocchio's three conventions
// (ReferenceFrame); the default, LocalWorldAligned, is the velocity of the frame origin and the
// angular velocity, both in world axes.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

/// Where a frame Jacobian's twist is taken and in which axes (Pinocchio's ReferenceFrame):
/// LocalWorldAligned: velocity of the frame origin, world axes; World: velocity of the point of
/// the frame's body at the world origin (spatial velocity), world axes; Local: velocity of the
/// frame origin and angular velocity, both in frame axes. The angular rows are the same vector in
/// World and LocalWorldAligned, rotated into the frame in Local.
enum class ReferenceFrame { LocalWorldAligned, World, Local };

/// "local_world_aligned", "world" or "local"; std::invalid_argument naming the accepted values.
ReferenceFrame reference_frame_from_string(const std::string& name);
/// The name reference_frame_from_string accepts.
const char* to_string(ReferenceFrame reference);

/// Throws std::invalid_argument when q has the wrong size, a NaN/Inf entry (naming the index and
/// joint), or a base quaternion whose norm differs from 1 by more than 1e-6.
void check_configuration(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q);
/// Throws std::invalid_argument when v has the wrong size or a NaN/Inf entry.
void check_velocity(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& v);

/// Placements of all bodies for configuration q (nq); validates q. Marks frames/CoM stale.
void forward_kinematics(const RobotModel& model, RobotData& data,
                        const Eigen::Ref<const Eigen::VectorXd>& q);
/// world_T_frame of one frame from the last forward_kinematics.
Eigen::Isometry3d frame_placement(const RobotModel& model, const RobotData& data, int frame);
/// World position [m] of one frame origin.
Eigen::Vector3d frame_position(const RobotModel& model, const RobotData& data, int frame);
/// Fills data.world_R_frame / world_p_frame for every frame.
void update_frame_placements(const RobotModel& model, RobotData& data);
/// 6 x nv Jacobian of a frame in `reference`; columns outside jacobian_columns(frame) are zero.
void frame_jacobian(const RobotModel& model, const RobotData& data, int frame,
                    Eigen::Ref<Eigen::Matrix<double, 6, Eigen::Dynamic>> J,
                    ReferenceFrame reference = ReferenceFrame::LocalWorldAligned);
/// Whole-body centre of mass [m] (also stored in data.com).
const Eigen::Vector3d& center_of_mass(const RobotModel& model, RobotData& data);
/// 3 x nv Jacobian of the centre of mass (also updates data.com).
void com_jacobian(const RobotModel& model, RobotData& data,
                  Eigen::Ref<Eigen::Matrix<double, 3, Eigen::Dynamic>> J);

/// q_out = q (+) v dt: base position += v_lin dt, base quaternion = exp(w dt/2) (x) quat,
/// joints += v dt. q_out may alias q.
void integrate(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& v, double dt,
               Eigen::Ref<Eigen::VectorXd> q_out);

}  // namespace dshumanoid
