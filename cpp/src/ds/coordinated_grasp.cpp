#include "dshumanoid/ds/coordinated_grasp.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "dshumanoid/ds/stability.hpp"

namespace dshumanoid {

CoordinatedGrasp::CoordinatedGrasp(const VirtualObjectParameters& virtual_object, const GraspDsParameters& grasp_ds,
                                   const BoxGraspParameters& box)
    : vo_(virtual_object), ds_(grasp_ds), box_(box) {
  if (!box_.size.allFinite() || !(box_.size.minCoeff() > 0.0))
    throw std::invalid_argument("coordinated grasp: box size must be positive and finite");
  if (!std::isfinite(box_.approach_offset) || box_.approach_offset < 0.0)
    throw std::invalid_argument("coordinated grasp: box approach_offset must be >= 0, got " +
                                std::to_string(box_.approach_offset));
  if (!std::isfinite(box_.closing_rate) || !(box_.closing_rate > 0.0))
    throw std::invalid_argument("coordinated grasp: box closing_rate must be positive, got " +
                                std::to_string(box_.closing_rate));
}

void CoordinatedGrasp::reset(CoordinatedGraspState& state, const std::array<Pose, 2>& hands, const Quat& object_q) {
  for (int h = 0; h < 2; ++h) {
    require_finite(hands[h].x, h == kLeft ? "left hand position" : "right hand position");
    require_finite(hands[h].q, h == kLeft ? "left hand quaternion" : "right hand quaternion");
    if (std::abs(hands[h].q.norm() - 1.0) > 1e-6)
      throw std::invalid_argument(std::string("coordinated grasp: ") + (h == kLeft ? "left" : "right") +
                                  " hand quaternion must be unit (w, x, y, z), norm " + std::to_string(hands[h].q.norm()));
  }
  require_finite(object_q, "object quaternion");
  if (std::abs(object_q.norm() - 1.0) > 1e-6)
    throw std::invalid_argument("coordinated grasp: object quaternion must be unit (w, x, y, z), norm " +
                                std::to_string(object_q.norm()));
  state = CoordinatedGraspState{};
  state.ds.hand = hands;
  state.virtual_object.x = 0.5 * (hands[kLeft].x + hands[kRight].x);
  state.virtual_object.q = object_q;
}

CoordinatedGraspOutput CoordinatedGrasp::step(CoordinatedGraspState& state, const CoordinatedGraspInput& in,
                                              double dt) const {
  CoordinatedGraspState next = state;  // committed at the end: a throw leaves `state` as it was
  if (in.reachable && !next.tracking) {  // a grasp starts: the replica centred between the hands
    next.virtual_object.x = 0.5 * (next.ds.hand[kLeft].x + next.ds.hand[kRight].x);
    next.virtual_object.q = in.object.q;
  }
  // unreachable it stays put: chasing the object would pull the hands after it, riding with the
  // hands would hold them back (the attractor of eq. 3 would follow them)
  next.tracking = in.reachable;
  CoordinatedGraspOutput out;
  const Twist eq13 = vo_.velocity(next.virtual_object, in.object, in.object_twist);  // checks the object's pose and twist
  out.virtual_object = next.virtual_object;
  out.virtual_twist = next.tracking ? eq13 : Twist{};
  out.points = box_grasp_points(box_, next.box, next.virtual_object, out.virtual_twist, next.ds.hand[kLeft].x,
                                next.ds.hand[kRight].x, in.forward, in.closing, dt);
  GraspTargets targets;
  targets.grasp = out.points.pose;
  targets.grasp_twist = out.points.twist;
  targets.standing = in.standing;
  targets.reachable = in.reachable;
  out.hand_twist = ds_.step(next.ds, targets, dt);
  if (next.tracking) VirtualObjectDs::integrate(next.virtual_object, out.virtual_twist, dt);
  state = next;
  return out;
}

}  // namespace dshumanoid
