#pragma once
// Orientation dynamics on S3 shared by the grasp-DS (eq. 6) and the virtual-object DS (eq. 13).

#include <Eigen/Core>

#include "dshumanoid/math/quaternion.hpp"

namespace dshumanoid {

/// k_q(q, q_t) log(q (x) conj(q_t)) of eqs. 6, 8 and 13, which equals vec(q (x) conj(q_t)) exactly
/// (k_q = |vec| / arccos(scalar) cancels the log's scaling); evaluated in that closed form, so it
/// is exact at q = q_t. q and -q are the same rotation: the target's sign is chosen so that
/// scalar(q (x) conj(q_t)) >= 0, which removes the spurious equilibrium at the antipode -q_t
/// (a 2 pi turn) that the paper's formula has. World-frame vector [-].
Eigen::Vector3d orientation_error(const Quat& q, const Quat& q_target);

/// q_target or -q_target, whichever is nearer to q on S3 (same rotation).
Quat nearest_sign(const Quat& q, const Quat& q_target);

/// Lyapunov function of eq. 27 for the attractor tau_q q_v + (1 - tau_q) q_*, with the target's
/// sign chosen as in orientation_error: (s_t - s)^2 + |u_t - u|^2.
double orientation_lyapunov(const Quat& q, const Quat& q_target);

}  // namespace dshumanoid
