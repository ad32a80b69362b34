// Standalone timing harness for Pinocchio's C++ library (forward kinematics and
// frame / centre-of-mass Jacobians), used by dshumanoid.bench.pinocchio_cpp.
//
// Usage: pinocchio_kinematics URDF CONFIGS_FILE REPEATS FRAME1 [FRAME2 ...]
//
// CONFIGS_FILE: plain text, one configuration per line, whitespace separated, in
// Pinocchio's free-flyer layout (base x y z, quaternion x y z w, joint values).
// Blank lines and lines starting with '#' are ignored.
//
// For each configuration the program reports the mean wall time (steady_clock)
// over REPEATS back-to-back calls of
//   (a) forwardKinematics(model, data, q)
//   (b) computeJointJacobians(model, data, q)
//       + getFrameJacobian(..., LOCAL_WORLD_ALIGNED, J) for every requested frame
//         (J preallocated 6 x nv, zeroed before every call as the API requires)
//       + jacobianCenterOfMass(model, data, false)   (reuses the kinematics in data)
// and prints a single JSON object on stdout.  Errors go to stderr, exit code != 0.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#if __has_include(<pinocchio/multibody.hpp>)
  #include <pinocchio/multibody.hpp>  // Pinocchio >= 4 umbrella header
#else
  #include <pinocchio/multibody/data.hpp>
  #include <pinocchio/multibody/model.hpp>
#endif
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/parsers/urdf.hpp>

namespace
{
  using Clock = std::chrono::steady_clock;

  std::string json_escape(const std::string & s)
  {
    std::string out;
    out.reserve(s.size() + 2);
    for (char c : s)
    {
      switch (c)
      {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20)
        {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        }
        else
          out += c;
      }
    }
    return out;
  }

  void print_array(const char * key, const std::vector<double> & v)
  {
    std::printf("\"%s\": [", key);
    for (std::size_t i = 0; i < v.size(); ++i)
      std::printf(i ? ", %.6f" : "%.6f", v[i]);
    std::printf("]");
  }

  // Reads whitespace-separated rows of doubles; every row must have exactly nq values.
  bool read_configs(
    const std::string & path, const int nq, std::vector<Eigen::VectorXd> & out, std::string & err)
  {
    std::ifstream in(path);
    if (!in)
    {
      err = "cannot open configurations file " + path;
      return false;
    }
    std::string line;
    std::size_t lineno = 0;
    std::vector<double> row;
    while (std::getline(in, line))
    {
      ++lineno;
      const auto first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos || line[first] == '#')
        continue;
      std::istringstream ls(line);
      row.clear();
      double x;
      while (ls >> x)
        row.push_back(x);
      if (!ls.eof())
      {
        err = "line " + std::to_string(lineno) + ": not a number";
        return false;
      }
      if (static_cast<int>(row.size()) != nq)
      {
        err = "line " + std::to_string(lineno) + ": expected " + std::to_string(nq)
              + " values (model.nq), got " + std::to_string(row.size());
        return false;
      }
      out.emplace_back(Eigen::Map<const Eigen::VectorXd>(row.data(), nq));
    }
    if (out.empty())
    {
      err = "no configurations in " + path;
      return false;
    }
    return true;
  }
} // namespace

int main(int argc, char ** argv)
{
  if (argc < 5)
  {
    std::cerr << "usage: " << argv[0] << " URDF CONFIGS_FILE REPEATS FRAME1 [FRAME2 ...]\n";
    return 2;
  }
  const std::string urdf_path = argv[1];
  const std::string configs_path = argv[2];
  const long repeats = std::strtol(argv[3], nullptr, 10);
  if (repeats < 1)
  {
    std::cerr << "REPEATS must be a positive integer, got '" << argv[3] << "'\n";
    return 2;
  }
  std::vector<std::string> frame_names(argv + 4, argv + argc);

  try
  {
    pinocchio::Model model;
    pinocchio::urdf::buildModel(urdf_path, pinocchio::JointModelFreeFlyer(), model);
    pinocchio::Data data(model);

    std::vector<pinocchio::FrameIndex> frame_ids;
    for (const auto & name : frame_names)
    {
      if (!model.existFrame(name))
      {
        std::cerr << "frame '" << name << "' not found in " << urdf_path << "\n";
        return 3;
      }
      frame_ids.push_back(model.getFrameId(name));
    }

    std::vector<Eigen::VectorXd> configs;
    std::string err;
    if (!read_configs(configs_path, model.nq, configs, err))
    {
      std::cerr << err << "\n";
      return 4;
    }

    // One 6 x nv output per frame, allocated once.
    std::vector<pinocchio::Data::Matrix6x> jacobians(
      frame_ids.size(), pinocchio::Data::Matrix6x::Zero(6, model.nv));

    auto run_fk = [&](const Eigen::VectorXd & q) { pinocchio::forwardKinematics(model, data, q); };
    auto run_fk_jac = [&](const Eigen::VectorXd & q) {
      pinocchio::computeJointJacobians(model, data, q);
      for (std::size_t k = 0; k < frame_ids.size(); ++k)
      {
        jacobians[k].setZero();
        pinocchio::getFrameJacobian(
          model, data, frame_ids[k], pinocchio::LOCAL_WORLD_ALIGNED, jacobians[k]);
      }
      pinocchio::jacobianCenterOfMass(model, data, false);
    };

    // Warm-up (page faults, caches, branch predictors) on the first configurations.
    for (std::size_t i = 0; i < configs.size() && i < 10; ++i)
      for (int r = 0; r < 20; ++r)
      {
        run_fk(configs[i]);
        run_fk_jac(configs[i]);
      }

    std::vector<double> fk_us(configs.size()), fk_jac_us(configs.size());
    double checksum = 0.0;
    const pinocchio::JointIndex last_joint = static_cast<pinocchio::JointIndex>(model.njoints - 1);

    for (std::size_t i = 0; i < configs.size(); ++i)
    {
      const Eigen::VectorXd & q = configs[i];

      const auto t0 = Clock::now();
      for (long r = 0; r < repeats; ++r)
        run_fk(q);
      const auto t1 = Clock::now();
      checksum += data.oMi[last_joint].translation().sum();

      const auto t2 = Clock::now();
      for (long r = 0; r < repeats; ++r)
        run_fk_jac(q);
      const auto t3 = Clock::now();
      for (const auto & J : jacobians)
        checksum += J.sum();
      checksum += data.Jcom.sum();

      fk_us[i] = std::chrono::duration<double, std::micro>(t1 - t0).count() / double(repeats);
      fk_jac_us[i] = std::chrono::duration<double, std::micro>(t3 - t2).count() / double(repeats);
    }

    std::printf("{\"pinocchio_version\": \"%s\", ", json_escape(PINOCCHIO_VERSION).c_str());
    std::printf(
      "\"eigen_version\": \"%d.%d.%d\", ", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION,
      EIGEN_MINOR_VERSION);
    std::printf(
      "\"nq\": %d, \"nv\": %d, \"n_configs\": %zu, \"repeats\": %ld, ", model.nq, model.nv,
      configs.size(), repeats);
    std::printf("\"frames\": [");
    for (std::size_t k = 0; k < frame_names.size(); ++k)
      std::printf(k ? ", \"%s\"" : "\"%s\"", json_escape(frame_names[k]).c_str());
    std::printf("], ");
    print_array("fk_us", fk_us);
    std::printf(", ");
    print_array("fk_jac_us", fk_jac_us);
    std::printf(", \"checksum\": %.17g}\n", checksum);
    return std::isfinite(checksum) ? 0 : 5;
  }
  catch (const std::exception & e)
  {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
}
