#include "dshumanoid/control/sensor_layout.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dshumanoid {
namespace {

// Throws when index `v` of `field`[entry] is outside [0, size) (or -1 where allowed); the message
// is built only then (validate runs every fast tick and must not allocate).
void check_index(const char* field, const char* suffix, std::size_t entry, int v, Eigen::Index size,
                 bool may_be_absent) {
  if ((may_be_absent && v == -1) || (v >= 0 && v < size)) return;
  throw std::invalid_argument(std::string("SensorLayout.") + field + suffix + "[" + std::to_string(entry) + "] = " +
                              std::to_string(v) + " is outside the " + std::to_string(size) + " readings" +
                              (may_be_absent ? " (use -1 for no object)" : ""));
}

template <std::size_t N>
void check_all(const char* field, const std::array<int, N>& a, Eigen::Index size, bool may_be_absent,
               const char* suffix = "") {
  for (std::size_t i = 0; i < N; ++i) check_index(field, suffix, i, a[i], size, may_be_absent);
  if (may_be_absent) {
    const auto absent = std::count(a.begin(), a.end(), -1);
    if (absent != 0 && absent != static_cast<long>(N))
      throw std::invalid_argument(std::string("SensorLayout.") + field +
                                  ": either every index is -1 (no object) or none");
  }
}

template <std::size_t N>
Eigen::Matrix<double, N, 1> gather(const std::array<int, N>& idx, const Eigen::Ref<const Eigen::VectorXd>& r,
                                   double absent) {
  Eigen::Matrix<double, N, 1> v;
  for (std::size_t i = 0; i < N; ++i) v(i) = idx[i] < 0 ? absent : r(idx[i]);
  return v;
}

}  // namespace

void SensorLayout::validate(int njoints, Eigen::Index reading_size, Eigen::Index command_size) const {
  const std::pair<const char*, const std::vector<int>*> sized[3] = {{"q", &q}, {"dq", &dq},
                                                                     {"command_index", &command_index}};
  for (const auto& [name, v] : sized)
    if (static_cast<int>(v->size()) != njoints)
      throw std::invalid_argument(std::string("SensorLayout.") + name + " has " + std::to_string(v->size()) +
                                  " entries, the model has " + std::to_string(njoints) + " joints");
  for (std::size_t i = 0; i < q.size(); ++i) check_index("q", "", i, q[i], reading_size, false);
  for (std::size_t i = 0; i < dq.size(); ++i) check_index("dq", "", i, dq[i], reading_size, false);
  check_all("imu_quat", imu_quat, reading_size, false);
  check_all("imu_gyro", imu_gyro, reading_size, false);
  const char* side[2] = {"[0] (left)", "[1] (right)"};
  for (int f = 0; f < 2; ++f) {
    check_all("foot_ft", foot_ft[f], reading_size, false, side[f]);
    check_all("hand_ft", hand_ft[f], reading_size, false, side[f]);
  }
  if (wrench_sign != 1.0 && wrench_sign != -1.0)
    throw std::invalid_argument("SensorLayout.wrench_sign must be 1 or -1, got " + std::to_string(wrench_sign));
  check_all("base_pos", base_pos, reading_size, false);
  check_all("base_quat", base_quat, reading_size, false);
  check_all("object_pos", object_pos, reading_size, true);
  check_all("object_quat", object_quat, reading_size, true);
  check_all("object_lin_vel", object_lin_vel, reading_size, true);
  check_all("object_ang_vel", object_ang_vel, reading_size, true);
  for (std::size_t i = 0; i < command_index.size(); ++i) {
    const int v = command_index[i];
    if (v < 0 || v >= command_size)
      throw std::invalid_argument("SensorLayout.command_index[" + std::to_string(i) + "] = " + std::to_string(v) +
                                  " is outside the " + std::to_string(command_size) + " commands");
  }
  if (command_lo.size() != njoints || command_hi.size() != njoints)
    throw std::invalid_argument("SensorLayout.command_lo / command_hi have " + std::to_string(command_lo.size()) +
                                " / " + std::to_string(command_hi.size()) + " entries, the model has " +
                                std::to_string(njoints) + " joints");
  for (int i = 0; i < njoints; ++i)
    if (!(command_lo(i) <= command_hi(i)))
      throw std::invalid_argument("SensorLayout: command range of joint " + std::to_string(i) + " is [" +
                                  std::to_string(command_lo(i)) + ", " + std::to_string(command_hi(i)) + "]");
}

void read_sensors(const SensorLayout& l, const Eigen::Ref<const Eigen::VectorXd>& r, double time, RobotSensors& out) {
  const auto n = static_cast<Eigen::Index>(l.q.size());
  if (out.q.size() != n) out.q.resize(n);
  if (out.dq.size() != n) out.dq.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) out.q(i) = r(l.q[i]), out.dq(i) = r(l.dq[i]);
  out.time = time;
  out.imu_quat = gather(l.imu_quat, r, 0.0);
  out.imu_gyro = gather(l.imu_gyro, r, 0.0);
  for (int f = 0; f < 2; ++f) {
    for (auto [idx, ft] : {std::pair<const std::array<int, 6>*, ForceTorque*>{&l.foot_ft[f], &out.foot_ft[f]},
                           {&l.hand_ft[f], &out.hand_ft[f]}})
      for (int k = 0; k < 3; ++k) {
        ft->force(k) = l.wrench_sign * r((*idx)[k]);
        ft->torque(k) = l.wrench_sign * r((*idx)[3 + k]);
      }
  }
  out.base_pos = gather(l.base_pos, r, 0.0);
  out.base_quat = gather(l.base_quat, r, 0.0);
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  out.object_pos = gather(l.object_pos, r, nan);
  out.object_quat = gather(l.object_quat, r, nan);
  out.object_lin_vel = gather(l.object_lin_vel, r, 0.0);
  out.object_ang_vel = gather(l.object_ang_vel, r, 0.0);
}

void write_command(const SensorLayout& l, const JointCommand& c, Eigen::Ref<Eigen::VectorXd> commands) {
  for (std::size_t i = 0; i < l.command_index.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    commands(l.command_index[i]) = std::clamp(c.position(k), l.command_lo(k), l.command_hi(k));
  }
}

}  // namespace dshumanoid
