#include "dshumanoid/bench/ds_bench.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "dshumanoid/ds/grasp_ds.hpp"
#include "dshumanoid/ds/virtual_object_ds.hpp"

namespace dshumanoid {

std::vector<double> time_grasp_step(int samples, int repeats) {
  if (samples < 1 || repeats < 1) throw std::invalid_argument("time_grasp_step: samples and repeats must be >= 1");
  const VirtualObjectDs virtual_ds;
  const GraspDs grasp_ds;
  BoxGraspParameters box;
  box.size = Eigen::Vector3d(0.1, 0.2, 0.1);
  std::vector<double> out;
  const double dt = 0.005;
  for (int s = 0; s < samples; ++s) {
    GraspDsState state;
    BoxGraspState box_state;
    GraspTargets targets;
    for (int h = 0; h < 2; ++h) {
      state.hand[h].x = Eigen::Vector3d(0.1, h == kLeft ? 0.15 : -0.15, 0.5);
      targets.standing[h] = state.hand[h];
    }
    Pose object, virtual_object;
    object.x = Eigen::Vector3d(0.3, 0.0, 0.6);
    virtual_object.x = Eigen::Vector3d(0.1, 0.0, 0.5);
    Twist object_twist;
    object_twist.v = Eigen::Vector3d(0.0, 0.05, 0.0);
    object_twist.w = Eigen::Vector3d(0.0, 0.0, 0.2);
    targets.reachable = true;
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < repeats; ++r) {
      const Twist vt = virtual_ds.step(virtual_object, object, object_twist, dt);
      const GraspPoints g = box_grasp_points(box, box_state, virtual_object, vt, state.hand[kLeft].x, state.hand[kRight].x,
                                             Eigen::Vector3d::UnitX(), state.tau_x.tau > 0.9, dt);
      targets.grasp = g.pose;
      targets.grasp_twist = g.twist;
      grasp_ds.step(state, targets, dt);
      object.x += object_twist.v * dt;
      object.q = quat_normalize(quat_integrate(object.q, object_twist.w, dt));
    }
    const auto t1 = std::chrono::steady_clock::now();
    if (!state.hand[kLeft].x.allFinite()) throw std::runtime_error("time_grasp_step: non-finite state");
    out.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / repeats);
  }
  return out;
}

}  // namespace dshumanoid
