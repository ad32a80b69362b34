// The runtime task set of the whole-body IK: exact task Jacobians (against central finite
// differences on the configuration manifold, every task type), contact switching (the floating
// base solved from whichever foot is hard), runtime weights and active flags.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "dshumanoid/ik/feasibility.hpp"
#include "dshumanoid/ik/whole_body_ik.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/urdf_loader.hpp"
#include "support/icub_posture.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

const RobotModel& icub() { return dsh_test::icub_model(); }

Eigen::VectorXd standing(const RobotModel& model) { return dsh_test::icub_standing_posture(model); }

// A random configuration near q: every joint and the base moved (the base by a twist).
Eigen::VectorXd perturbed(const RobotModel& model, const Eigen::VectorXd& q, std::mt19937& gen, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread);
  Eigen::VectorXd v = Eigen::VectorXd::NullaryExpr(model.nv, [&] { return u(gen); });
  Eigen::VectorXd out(model.nq);
  integrate(model, q, v, 1.0, out);
  for (int j = 0; j < model.njoints; ++j)
    out[7 + j] = std::clamp(out[7 + j], model.lower_limits[j] + 0.05, model.upper_limits[j] - 0.05);
  return out;
}

TaskSpec task(std::string name, TaskType type, std::string frame = "", std::string reference = "") {
  TaskSpec t;
  t.name = std::move(name);
  t.type = type;
  t.frame = std::move(frame);
  t.reference_frame = std::move(reference);
  return t;
}

std::vector<TaskSpec> every_task_type() {
  return {task("pose", TaskType::FramePose, "l_hand_dh_frame"),
          task("position", TaskType::FramePosition, "r_sole"),
          task("orientation", TaskType::FrameOrientation, "chest"),
          task("com", TaskType::CenterOfMass),
          task("com_velocity", TaskType::CenterOfMassVelocity),
          task("hands", TaskType::RelativePose, "l_hand_dh_frame", "r_hand_dh_frame"),
          task("posture", TaskType::Posture)};
}

}  // namespace

// e(q (+) h v) - e(q (+) -h v) = -2 h J v for every task type, with targets far from the
// current placement (orientation errors up to ~1.5 rad, where Jr^-1 differs from I).
TEST(TaskSet, EveryTaskJacobianMatchesFiniteDifferences) {
  const RobotModel& model = icub();
  WholeBodyIk ik(model, every_task_type());
  IkData data = ik.create_data();
  std::mt19937 gen(5);
  const Eigen::VectorXd q0 = standing(model);
  for (int trial = 0; trial < 8; ++trial) {
    ik.set_targets_from_configuration(data, perturbed(model, q0, gen, 0.6));
    ik.set_velocity_target(data, ik.task_id("com_velocity"), Eigen::Vector3d(0.3, -0.2, 0.1));
    ik.start(data, perturbed(model, q0, gen, 0.3));
    const Eigen::VectorXd q = perturbed(model, q0, gen, 0.3);
    for (int t = 0; t < static_cast<int>(ik.tasks().size()); ++t) {
      const int rows = ik.task_rows(t);
      Eigen::VectorXd e(rows), e_plus(rows), e_minus(rows);
      Eigen::MatrixXd J(rows, model.nv), J_unused(rows, model.nv);
      ik.task_error_jacobian(data, t, q, e, J);
      EXPECT_GT(e.norm(), 1e-3) << ik.tasks()[t].name << ": the test needs a nonzero error";
      const double h = 1e-6;
      Eigen::VectorXd q_plus(model.nq), q_minus(model.nq);
      for (int c = 0; c < model.nv; ++c) {
        Eigen::VectorXd v = Eigen::VectorXd::Zero(model.nv);
        v[c] = 1.0;
        integrate(model, q, v, h, q_plus);
        integrate(model, q, v, -h, q_minus);
        ik.task_error_jacobian(data, t, q_plus, e_plus, J_unused);
        ik.task_error_jacobian(data, t, q_minus, e_minus, J_unused);
        const Eigen::VectorXd fd = -(e_plus - e_minus) / (2.0 * h);
        ASSERT_LT((fd - J.col(c)).cwiseAbs().maxCoeff(), 1e-6)
            << "task '" << ik.tasks()[t].name << "' column " << c << " trial " << trial << "\nfd " << fd.transpose()
            << "\nJ  " << J.col(c).transpose();
      }
    }
  }
}

// A relative task holds one hand's pose in the other's frame: moving the reference hand's target
// moves the other hand with it.
TEST(TaskSet, RelativeHandTaskIsMetAfterASolve) {
  const RobotModel& model = icub();
  std::vector<TaskSpec> tasks = default_humanoid_tasks("root_link", "chest", "head", "l_sole", "r_sole", "l_hand_dh_frame",
                                                       "r_hand_dh_frame");
  TaskSpec rel = task("hands", TaskType::RelativePose, "l_hand_dh_frame", "r_hand_dh_frame");
  rel.weight = Eigen::VectorXd::Constant(1, 10.0);
  tasks.push_back(rel);
  WholeBodyIk ik(model, tasks);
  IkData data = ik.create_data();
  const Eigen::VectorXd q0 = standing(model);
  ik.set_targets_from_configuration(data, q0);
  ik.set_active(data, ik.task_id("left_hand"), false);  // only the relative task places the left hand
  const int right = ik.task_id("right_hand"), hands = ik.task_id("hands");
  const Eigen::Vector3d p_rel(0.0, 0.0, 0.25);  // 25 cm along the right hand's z axis
  ik.set_position_target(data, hands, p_rel);
  ik.set_position_target(data, right, data.target_position[right] + Eigen::Vector3d(0.05, 0.0, 0.03));
  Eigen::VectorXd q(model.nq);
  const IkResult& r = ik.solve(data, q0, q);
  ASSERT_NE(r.status, IkStatus::Failed);
  RobotData rd = model.create_data();
  forward_kinematics(model, rd, q);
  const Eigen::Isometry3d L = frame_placement(model, rd, model.frame_id("l_hand_dh_frame"));
  const Eigen::Isometry3d R = frame_placement(model, rd, model.frame_id("r_hand_dh_frame"));
  EXPECT_LT(((R.inverse() * L).translation() - p_rel).norm(), 2e-3);
  EXPECT_LT((R.translation() - data.target_position[right]).norm(), 1e-2);  // soft, weight 1 against the posture tasks
  EXPECT_EQ(r.residuals[ik.task_id("left_hand")], 0.0) << "inactive tasks report no residual";
}

// Contact switching: single support on either foot (the hard foot solved for the base, the other
// foot a soft task moved 10 cm), and double support.
TEST(TaskSet, TheHardFootStaysFixedWhileTheOtherMovesAsASoftTask) {
  const RobotModel& model = icub();
  WholeBodyIk ik(model, default_humanoid_tasks());
  IkData data = ik.create_data();
  const Eigen::VectorXd q0 = standing(model);
  const int left = ik.task_id("left_foot"), right = ik.task_id("right_foot"), com = ik.task_id("com");
  RobotData rd = model.create_data();
  for (int stance : {right, left}) {
    const int swing = stance == right ? left : right;
    ik.set_targets_from_configuration(data, q0);
    ik.set_hard(data, swing, false);
    ik.set_weight(data, swing, Eigen::VectorXd::Constant(1, 10.0));
    ik.set_hard(data, stance, true);
    // CoM over the stance foot, the swing foot 10 cm forward and 5 cm up
    forward_kinematics(model, rd, q0);
    const Eigen::Vector3d stance_p = frame_placement(model, rd, model.frame_id(ik.tasks()[stance].frame)).translation();
    ik.set_position_target(data, com, Eigen::Vector3d(stance_p.x(), stance_p.y(), data.target_position[com].z()));
    ik.set_position_target(data, swing, data.target_position[swing] + Eigen::Vector3d(0.10, 0.0, 0.05));
    EXPECT_EQ(ik.base_elimination_task(data), stance);
    Eigen::VectorXd q(model.nq);
    Eigen::VectorXd q_start = q0;
    IkResult r;
    for (int tick = 0; tick < 20; ++tick) {  // as the controller does: a few ticks from the last command
      r = ik.solve(data, q_start, q);
      q_start = q;
    }
    EXPECT_EQ(data.base_task, stance);
    EXPECT_TRUE(r.hard_met) << "hard residual " << r.hard_residual;
    forward_kinematics(model, rd, q);
    const Eigen::Isometry3d S = frame_placement(model, rd, model.frame_id(ik.tasks()[stance].frame));
    const Eigen::Isometry3d W = frame_placement(model, rd, model.frame_id(ik.tasks()[swing].frame));
    EXPECT_LT((S.translation() - data.target_position[stance]).norm(), 1e-9) << ik.tasks()[stance].name;
    EXPECT_LT(rotation_log(quat_to_matrix(data.target_orientation[stance]) * S.linear().transpose()).norm(), 1e-9);
    EXPECT_LT((W.translation() - data.target_position[swing]).norm(), 1e-3) << ik.tasks()[swing].name << " (soft)";
    EXPECT_LT((center_of_mass(model, rd).head<2>() - stance_p.head<2>()).norm(), 1e-9) << "CoM x/y hard";
  }
  // double support again: the base from the first hard foot (left), the right foot's rows hard
  ik.set_targets_from_configuration(data, q0);
  ik.set_hard(data, left, true);
  ik.set_hard(data, right, true);
  ik.set_weight(data, right, Eigen::VectorXd::Ones(1));
  EXPECT_EQ(ik.base_elimination_task(data), left);
  ik.set_active(data, left, false);
  EXPECT_EQ(ik.base_elimination_task(data), right) << "an inactive foot does not give the base";
  ik.set_active(data, left, true);
  Eigen::VectorXd q(model.nq);
  const IkResult& r = ik.solve(data, q0, q);
  EXPECT_TRUE(r.hard_met);
  EXPECT_EQ(data.hard_rows, 6 + 2) << "right foot (6) and CoM x/y (2) as equality rows";
}

TEST(TaskSet, SettersRejectBadInputNamingTheTask) {
  const RobotModel& model = icub();
  WholeBodyIk ik(model, every_task_type());
  IkData data = ik.create_data();
  expect_error<std::invalid_argument>([&] { ik.set_weight(data, 0, Eigen::Vector2d(1, 2)); }, {"'pose': weight has 2"});
  expect_error<std::invalid_argument>(
      [&] { ik.set_weight(data, 0, Eigen::VectorXd::Constant(1, -1.0)); }, {"must be finite and >= 0"});
  expect_error<std::invalid_argument>([&] { ik.set_hard(data, ik.task_id("posture"), true); }, {"cannot be hard"});
  expect_error<std::invalid_argument>([&] { ik.set_hard_row(data, 0, 6, true); }, {"row 6 out of range"});
  expect_error<std::invalid_argument>([&] { ik.set_active(data, 99, true); }, {"index 99 out of range"});
  expect_error<std::invalid_argument>(
      [&] { ik.set_velocity_target(data, ik.task_id("com"), Eigen::Vector3d::Zero()); }, {"needs a com_velocity task"});
  TaskSpec bad = task("rel", TaskType::RelativePose, "l_hand", "l_hand");
  expect_error<std::invalid_argument>([&] { WholeBodyIk(model, {bad}); }, {"frame and reference_frame are the same"});
  bad.reference_frame = "nope";
  expect_error<std::invalid_argument>([&] { WholeBodyIk(model, {bad}); }, {"reference_frame"});
}

// The support polygon follows the contacts of the task set: a soft (swing) foot does not support.
TEST(TaskSet, SupportPolygonComesFromTheHardFeet) {
  const RobotModel& model = icub();
  WholeBodyIk ik(model, default_humanoid_tasks());
  FeasibilityChecker checker(ik, dsh_test::icub_feet());
  const Eigen::VectorXd q0 = standing(model);
  FeasibilityData data = checker.create_data(q0);
  RobotData rd = model.create_data();
  forward_kinematics(model, rd, q0);
  EXPECT_EQ(checker.contact_mask(data.ik), 3u);
  EXPECT_GT(checker.com_margin(data, rd), 0.01) << "CoM between the feet, inside both";
  ik.set_hard(data.ik, ik.task_id("right_foot"), false);
  EXPECT_EQ(checker.contact_mask(data.ik), 1u);
  EXPECT_LT(checker.com_margin(data, rd), -0.01) << "the same CoM is outside the left foot alone";
  ik.set_active(data.ik, ik.task_id("left_foot"), false);
  EXPECT_EQ(checker.contact_mask(data.ik), 0u);
  EXPECT_TRUE(std::isinf(checker.com_margin(data, rd)) && checker.com_margin(data, rd) < 0) << "no contact, no support";
}

// Data belongs to the IK (or checker) that created it: another one refuses it before touching it
// (data of an IK with fewer tasks used to be written out of bounds), and a copy of the IK accepts it.
TEST(TaskSet, DataOfAnotherIkOrCheckerIsRefused) {
  const RobotModel& model = icub();
  WholeBodyIk ik_a(model, default_humanoid_tasks());
  std::vector<TaskSpec> fewer;
  for (const TaskSpec& t : default_humanoid_tasks())
    if (t.name == "com" || t.name.find("foot") != std::string::npos) fewer.push_back(t);
  WholeBodyIk ik_b(model, fewer);
  IkData data = ik_a.create_data();
  const Eigen::VectorXd q0 = standing(model);
  Eigen::VectorXd out(model.nq), e(3);
  Eigen::MatrixXd J(3, model.nv);
  const std::string a = "IK #" + std::to_string(ik_a.id()), b = "this is IK #" + std::to_string(ik_b.id());
  const std::initializer_list<std::string> message = {"IkData was created by another WholeBodyIk (" + a + ", " + b +
                                                      "): use this ik's create_data()"};
  const std::vector<std::function<void()>> calls = {
      [&] { ik_b.set_position_target(data, 0, Eigen::Vector3d::Zero()); },
      [&] { ik_b.set_orientation_target(data, 1, Quat(1, 0, 0, 0)); },
      [&] { ik_b.set_target(data, 1, Eigen::Vector3d::Zero(), Quat(1, 0, 0, 0)); },
      [&] { ik_b.set_velocity_target(data, 0, Eigen::Vector3d::Zero()); },
      [&] { ik_b.set_posture_target(data, q0.tail(model.njoints)); },
      [&] { ik_b.set_weight(data, 0, Eigen::VectorXd::Ones(1)); },
      [&] { ik_b.set_hard(data, 0, true); },
      [&] { ik_b.set_hard_row(data, 0, 0, true); },
      [&] { ik_b.set_active(data, 0, false); },
      [&] { ik_b.set_targets_from_configuration(data, q0); },
      [&] { ik_b.base_elimination_task(data); },
      [&] { ik_b.task_error_jacobian(data, 0, q0, e, J); },
      [&] { ik_b.start(data, q0); },
      [&] { ik_b.build_qp(data, q0); },
      [&] { ik_b.solve(data, q0, out); },
  };
  for (const auto& call : calls) expect_error(call, message);
  const WholeBodyIk copy = ik_a;  // the same tasks and sizes: interchangeable
  EXPECT_EQ(copy.id(), ik_a.id());
  copy.set_targets_from_configuration(data, q0);
  EXPECT_EQ(copy.solve(data, q0, out).status, IkStatus::Converged);
  IkData data_b = ik_b.create_data();
  ik_b.set_targets_from_configuration(data_b, q0);
  EXPECT_EQ(ik_b.solve(data_b, q0, out).status, IkStatus::Converged);

  std::vector<FootPatch> feet(1);
  feet[0].frame = "l_sole";
  feet[0].corners = {{0.1, 0.03, 0.0}, {0.1, -0.03, 0.0}, {-0.05, 0.0, 0.0}};
  FeasibilityChecker checker_a(ik_a, feet), checker_b(ik_a, feet);
  FeasibilityData fdata = checker_a.create_data(q0);
  RobotData rd = model.create_data();
  forward_kinematics(model, rd, q0);
  const std::initializer_list<std::string> fmessage = {
      "FeasibilityData was created by another FeasibilityChecker (checker #" + std::to_string(checker_a.id()) +
      ", this is checker #" + std::to_string(checker_b.id()) + "): use this checker's create_data()"};
  const Eigen::Vector3d p(0.2, 0.1, 0.5);
  const Quat o(1, 0, 0, 0);
  for (const auto& call : std::vector<std::function<void()>>{
           [&] { checker_b.check(fdata, q0, p, o, p, o); }, [&] { checker_b.solve(fdata, q0, p, o, p, o); },
           [&] { checker_b.evaluate(fdata); }, [&] { checker_b.com_margin(fdata, rd); },
           [&] { checker_b.support_margin(fdata, rd, Eigen::Vector2d::Zero()); }})
    expect_error(call, fmessage);
  // contact_mask reads only the flags: the IkData of an ik with the same tasks will do (the
  // controller's case), one of another task layout is refused
  FeasibilityChecker checker_on_b(ik_b, feet, [] {
    FeasibilitySettings s;
    s.left_hand_task = s.right_hand_task = "left_foot";  // ik_b has no hand task; any frame pose will do
    return s;
  }());
  expect_error([&] { checker_on_b.contact_mask(data); },
               {"contact_mask: IkData holds 9 tasks, this checker's ik has 3 (it needs the IkData of an ik with the same tasks)"});
  WholeBodyIk twin(model, default_humanoid_tasks());
  EXPECT_EQ(checker_a.contact_mask(twin.create_data()), 1u);
  EXPECT_TRUE(std::isfinite(checker_a.com_margin(fdata, rd)));  // its own checker still works
}
