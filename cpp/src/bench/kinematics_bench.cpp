#include "dshumanoid/bench/kinematics_bench.hpp"

#include <chrono>
#include <stdexcept>

#include "dshumanoid/model/kinematics.hpp"

namespace dshumanoid {

KinematicsTimings time_kinematics(const RobotModel& model,
                                  const Eigen::Ref<const Eigen::MatrixXd>& configurations,
                                  const std::vector<int>& frames, int repeats) {
  if (configurations.cols() != model.nq)
    throw std::invalid_argument("time_kinematics: configurations must be N x nq");
  if (repeats < 1) throw std::invalid_argument("time_kinematics: repeats must be >= 1");
  using clock = std::chrono::steady_clock;
  RobotData data = model.create_data();
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_com(3, model.nv);
  Eigen::VectorXd q(model.nq);
  KinematicsTimings out;
  for (Eigen::Index i = 0; i < configurations.rows(); ++i) {
    q = configurations.row(i).transpose();
    auto t0 = clock::now();
    for (int r = 0; r < repeats; ++r) forward_kinematics(model, data, q);
    auto t1 = clock::now();
    out.fk_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / repeats);
    out.checksum += data.world_p_body.back().sum();
    t0 = clock::now();
    for (int r = 0; r < repeats; ++r) {
      forward_kinematics(model, data, q);
      for (int f : frames) {
        frame_jacobian(model, data, f, J);
        out.checksum += J(0, 0);
      }
      com_jacobian(model, data, J_com);
      out.checksum += J_com(0, 6);
    }
    t1 = clock::now();
    out.fk_jac_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / repeats);
  }
  return out;
}

}  // namespace dshumanoid
