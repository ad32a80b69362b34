// kinematics.hpp promises that forward_kinematics, the Jacobians, the CoM and the frame
// placements do not allocate. This binary links tests/cpp/support/allocation_counter.cpp, which
// replaces the global operator new/delete (every usual overload, incl. aligned and nothrow) and,
// on glibc, malloc/calloc/realloc with versions that count the allocations made while a flag is on.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "dshumanoid/ds/grasp_ds.hpp"
#include "dshumanoid/ik/whole_body_ik.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/robot_model.hpp"
#include "dshumanoid/model/urdf_loader.hpp"
#include "support/allocation_counter.hpp"

namespace {

namespace dsh = dshumanoid;
using dsh_test::AllocationWindow;
using dsh_test::do_not_optimize;

}  // namespace

// ---------------------------------------------------------------- the counter works

TEST(AllocationCounter, CountsOperatorNew) {
  long counted = 0;
  {
    AllocationWindow window;
    std::vector<double> v(1000, 1.0);
    do_not_optimize(v);
    v.push_back(2.0);  // reallocation
    do_not_optimize(v);
    window.stop();
    counted = window.news();
  }
  EXPECT_GE(counted, 2);
  // Outside the window nothing is counted.
  AllocationWindow outside;
  outside.stop();
  std::vector<int> w(10);
  do_not_optimize(w);
  EXPECT_EQ(outside.news(), 0);
  EXPECT_EQ(outside.mallocs(), 0);
}

TEST(AllocationCounter, CountsAlignedAndNothrowNew) {
  struct alignas(64) Wide {
    double x[8];
  };
  AllocationWindow window;
  Wide* a = new Wide;
  do_not_optimize(a);
  int* b = new (std::nothrow) int[16];
  do_not_optimize(b);
  window.stop();
  EXPECT_EQ(window.news(), 2);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(a) % 64, 0u);
  delete a;
  delete[] b;
}

TEST(AllocationCounter, CountsEigenHeapAllocations) {
  if (!dsh_test::malloc_counting_supported())
    GTEST_FAIL() << "malloc counting needs glibc; only operator new is counted on this platform";
  long counted = 0;
  {
    AllocationWindow window;
    Eigen::VectorXd v = Eigen::VectorXd::Ones(100);
    do_not_optimize(v);
    Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, 40);
    do_not_optimize(J);
    window.stop();
    counted = window.mallocs();
  }
  EXPECT_GE(counted, 2);
}

// ---------------------------------------------------------------- kinematics does not allocate

class NoAllocation : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string path = DSH_ICUB_URDF;
    ASSERT_FALSE(path.empty()) << "DSH_ICUB_URDF is empty: configure with -DDSH_ICUB_URDF=<path of "
                                  "icub-models' iCubGazeboV2_5/model.urdf>";
    ASSERT_TRUE(std::filesystem::is_regular_file(path))
        << "DSH_ICUB_URDF = '" << path << "' does not exist";
    model = dsh::load_urdf_file(path);
    std::mt19937_64 gen(5u);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < 4; ++k) {
      Eigen::VectorXd q = model.neutral();
      q.head<3>() = Eigen::Vector3d(u(gen), u(gen), u(gen));
      Eigen::Vector4d quat(u(gen), u(gen), u(gen), u(gen));
      q.segment<4>(3) = quat.normalized();
      for (int j = 0; j < model.njoints; ++j)
        q[7 + j] = model.lower_limits[j] +
                   (model.upper_limits[j] - model.lower_limits[j]) * 0.5 * (u(gen) + 1.0);
      configurations.push_back(q);
    }
    for (const char* name : {"l_hand", "r_hand", "l_sole", "r_sole", "chest", "head", "root_link"})
      frames.push_back(model.frame_id(name));
  }

  dsh::RobotModel model;
  std::vector<Eigen::VectorXd> configurations;
  std::vector<int> frames;
};

TEST_F(NoAllocation, KinematicsLoopAllocatesNothing) {
  dsh::RobotData data = model.create_data();
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  Eigen::Matrix<double, 3, Eigen::Dynamic> Jc(3, model.nv);
  J.setZero();
  Jc.setZero();
  // Warm-up call of every function.
  dsh::forward_kinematics(model, data, configurations[0]);
  dsh::frame_jacobian(model, data, frames[0], J);
  dsh::frame_jacobian(model, data, frames[0], J, dsh::ReferenceFrame::World);
  dsh::frame_jacobian(model, data, frames[0], J, dsh::ReferenceFrame::Local);
  dsh::center_of_mass(model, data);
  dsh::com_jacobian(model, data, Jc);
  dsh::update_frame_placements(model, data);

  double checksum = 0.0;
  long news = 0, mallocs = 0;
  {
    AllocationWindow window;
    for (int it = 0; it < 100; ++it) {
      const Eigen::VectorXd& q = configurations[it % configurations.size()];
      dsh::forward_kinematics(model, data, q);
      for (int f : frames) {
        for (dsh::ReferenceFrame reference :
             {dsh::ReferenceFrame::LocalWorldAligned, dsh::ReferenceFrame::World, dsh::ReferenceFrame::Local}) {
          dsh::frame_jacobian(model, data, f, J, reference);
          checksum += J(0, 3);
        }
      }
      checksum += dsh::center_of_mass(model, data).x();
      dsh::com_jacobian(model, data, Jc);
      checksum += Jc(0, 3);
      dsh::update_frame_placements(model, data);
      checksum += data.world_p_frame.back().z();
    }
    window.stop();
    news = window.news();
    mallocs = window.mallocs();
  }
  EXPECT_EQ(news, 0) << "operator new calls during 100 kinematics iterations";
  EXPECT_EQ(mallocs, 0) << "malloc/calloc/realloc calls during 100 kinematics iterations";
  EXPECT_TRUE(std::isfinite(checksum));
  EXPECT_TRUE(data.frames_valid);
}

TEST_F(NoAllocation, FrameQueriesAndIntegrateAllocateNothing) {
  dsh::RobotData data = model.create_data();
  Eigen::VectorXd v = Eigen::VectorXd::Constant(model.nv, 0.1);
  Eigen::VectorXd q_out(model.nq);
  dsh::forward_kinematics(model, data, configurations[1]);
  dsh::frame_placement(model, data, frames[0]);
  dsh::frame_position(model, data, frames[0]);
  dsh::integrate(model, configurations[1], v, 0.01, q_out);

  double checksum = 0.0;
  long news = 0, mallocs = 0;
  {
    AllocationWindow window;
    for (int it = 0; it < 100; ++it) {
      for (int f : frames) {
        checksum += dsh::frame_placement(model, data, f).translation().x();
        checksum += dsh::frame_position(model, data, f).y();
      }
      dsh::integrate(model, configurations[it % configurations.size()], v, 0.01, q_out);
      checksum += q_out[3];
    }
    window.stop();
    news = window.news();
    mallocs = window.mallocs();
  }
  EXPECT_EQ(news, 0);
  EXPECT_EQ(mallocs, 0);
  EXPECT_TRUE(std::isfinite(checksum));
}

// ---------------------------------------------------------------- IK and DS hot paths

TEST_F(NoAllocation, WholeBodyIkSolveAllocatesNothing) {
  dsh::WholeBodyIk ik(model, dsh::default_humanoid_tasks());
  dsh::IkData data = ik.create_data();
  Eigen::VectorXd q = model.neutral();
  for (auto [name, value] : {std::pair<const char*, double>{"l_knee", -0.7}, {"r_knee", -0.7}, {"l_elbow", 0.8}})
    q[7 + model.joint_id(name)] = value;
  Eigen::VectorXd target = q, out(model.nq);
  target[7 + model.joint_id("l_elbow")] = 1.2;
  target[7 + model.joint_id("torso_pitch")] = 0.2;
  ik.set_targets_from_configuration(data, target);
  ik.solve(data, q, out);  // warm-up
  long news = 0, mallocs = 0;
  {
    AllocationWindow window;
    for (int it = 0; it < 20; ++it) ik.solve(data, it % 2 ? out : q, out);
    window.stop();
    news = window.news();
    mallocs = window.mallocs();
  }
  EXPECT_EQ(news, 0) << "operator new calls during 20 IK solves";
  EXPECT_EQ(mallocs, 0) << "malloc calls during 20 IK solves";
  EXPECT_TRUE(out.allFinite());
}

TEST_F(NoAllocation, GraspTickAllocatesNothing) {
  const dsh::VirtualObjectDs virtual_ds;
  const dsh::GraspDs grasp_ds;
  dsh::BoxGraspParameters box;
  dsh::BoxGraspState box_state;
  dsh::GraspDsState state;
  dsh::GraspTargets targets;
  dsh::Pose object, virtual_object;
  object.x = Eigen::Vector3d(0.3, 0.0, 0.6);
  dsh::Twist twist;
  twist.v = Eigen::Vector3d(0.0, 0.05, 0.0);
  targets.reachable = true;
  long news = 0, mallocs = 0;
  {
    AllocationWindow window;
    for (int it = 0; it < 100; ++it) {
      const dsh::Twist vt = virtual_ds.step(virtual_object, object, twist, 0.005);
      const dsh::GraspPoints g = dsh::box_grasp_points(box, box_state, virtual_object, vt, state.hand[0].x, state.hand[1].x,
                                                       Eigen::Vector3d::UnitX(), true, 0.005);
      targets.grasp = g.pose;
      targets.grasp_twist = g.twist;
      grasp_ds.step(state, targets, 0.005);
    }
    window.stop();
    news = window.news();
    mallocs = window.mallocs();
  }
  EXPECT_EQ(news, 0);
  EXPECT_EQ(mallocs, 0);
  EXPECT_TRUE(state.hand[0].x.allFinite());
}
