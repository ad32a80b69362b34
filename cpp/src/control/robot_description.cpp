#include "dshumanoid/control/robot_description.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "dshumanoid/io/yaml_checks.hpp"

namespace dshumanoid {
namespace {

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw std::invalid_argument("robot description: " + where + ": " + what);
}

std::string text(const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar() || n.Scalar().empty()) fail(key, "expected a non-empty string");
  return n.Scalar();
}

void check_keys(const YAML::Node& map, const std::string& where, std::initializer_list<const char*> keys) {
  if (!map.IsMap()) fail(where, "expected a mapping");
  for (const auto& kv : map) {
    const std::string k = kv.first.as<std::string>();
    bool known = false;
    std::string list;
    for (const char* key : keys) {
      known |= k == key;
      list += (list.empty() ? "" : ", ") + std::string(key);
    }
    if (!known) fail(where.empty() ? k : where + "." + k, "unknown key (known: " + list + ")");
  }
}

void limb(const YAML::Node& n, const std::string& where, LimbDescription& out) {
  check_keys(n, where, {"frame", "ft_sensor", "ft_frame"});
  if (n["frame"]) out.frame = text(n["frame"], where + ".frame");
  if (n["ft_sensor"]) out.ft_sensor = text(n["ft_sensor"], where + ".ft_sensor");
  if (n["ft_frame"]) out.ft_frame = text(n["ft_frame"], where + ".ft_frame");
}

void pair(const YAML::Node& n, const std::string& where, std::array<LimbDescription, 2>& out) {
  check_keys(n, where, {"left", "right"});
  if (n["left"]) limb(n["left"], where + ".left", out[0]);
  if (n["right"]) limb(n["right"], where + ".right", out[1]);
}

}  // namespace

void RobotDescription::check(const RobotModel& model) const {
  auto frame = [&](const std::string& name, const std::string& field) {
    try {
      model.frame_id(name);
    } catch (const std::invalid_argument& e) {
      fail(field, e.what());
    }
  };
  frame(base_frame, "base_frame");
  frame(imu_frame, "imu_frame");
  frame(pelvis_frame, "pelvis_frame");
  frame(torso_frame, "torso_frame");
  frame(head_frame, "head_frame");
  const char* side[2] = {"left", "right"};
  for (int i = 0; i < 2; ++i) {
    frame(feet[i].frame, std::string("feet.") + side[i] + ".frame");
    frame(feet[i].ft_frame, std::string("feet.") + side[i] + ".ft_frame");
    frame(hands[i].frame, std::string("hands.") + side[i] + ".frame");
    frame(hands[i].ft_frame, std::string("hands.") + side[i] + ".ft_frame");
  }
  if (!base_forward.allFinite() || std::abs(base_forward.norm() - 1.0) > 1e-6)
    fail("base_forward", "must be a unit vector in the base frame");
}

RobotDescription robot_description_from_yaml(const std::string& yaml_text) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    fail("YAML", std::string("does not parse: ") + e.what());
  }
  RobotDescription d;
  if (!root || root.IsNull()) return d;
  reject_duplicate_keys(root, "robot description");
  check_keys(root, "", {"name", "base_frame", "base_forward", "imu_frame", "pelvis_frame", "torso_frame", "head_frame",
                        "feet", "hands"});
  if (root["name"]) d.name = text(root["name"], "name");
  if (root["base_frame"]) d.base_frame = text(root["base_frame"], "base_frame");
  if (root["imu_frame"]) d.imu_frame = text(root["imu_frame"], "imu_frame");
  if (root["pelvis_frame"]) d.pelvis_frame = text(root["pelvis_frame"], "pelvis_frame");
  if (root["torso_frame"]) d.torso_frame = text(root["torso_frame"], "torso_frame");
  if (root["head_frame"]) d.head_frame = text(root["head_frame"], "head_frame");
  if (const YAML::Node f = root["base_forward"]) {
    if (!f.IsSequence() || f.size() != 3) fail("base_forward", "expected a list of 3 numbers");
    for (std::size_t i = 0; i < 3; ++i) {
      double v = 0.0;
      if (!f[i].IsScalar() || !YAML::convert<double>::decode(f[i], v) || !std::isfinite(v))
        fail("base_forward[" + std::to_string(i) + "]", "expected a finite number");
      d.base_forward(static_cast<Eigen::Index>(i)) = v;
    }
  }
  if (root["feet"]) pair(root["feet"], "feet", d.feet);
  if (root["hands"]) pair(root["hands"], "hands", d.hands);
  return d;
}

RobotDescription robot_description_from_yaml_file(const std::string& path) {
  const std::string text = read_yaml_file(path, "robot description");
  try {
    return robot_description_from_yaml(text);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(e.what()) + " (file '" + path + "')");
  }
}

}  // namespace dshumanoid
