// The controller architecture: the supervisor's transition tables (orthogonal regions, first
// matching row fires, one transition per region and tick), the grasp behaviour alone, the robot
// description, and whole ticks of the controller (stages, a grasp started from a reachable object,
// bad input, no allocation).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "dshumanoid/control/behaviours/grasp.hpp"
#include "dshumanoid/control/controller.hpp"
#include "dshumanoid/model/statics.hpp"
#include "dshumanoid/control/robot_description.hpp"
#include "dshumanoid/control/supervisor.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/urdf_loader.hpp"
#include "support/allocation_counter.hpp"
#include "support/icub_posture.hpp"
#include "support/expect_error.hpp"

using namespace dshumanoid;

namespace {

struct Toy {
  bool go = false, back = false, walk = false;
};
bool go(const Toy& c) { return c.go; }
bool back(const Toy& c) { return c.back; }
bool walk(const Toy& c) { return c.walk; }
bool always(const Toy&) { return true; }

const RobotModel& icub() { return dsh_test::icub_model(); }

double angle_between(const Quat& a, const Quat& b) {  // [rad]
  return rotation_log(quat_to_matrix(a) * quat_to_matrix(b).transpose()).norm();
}

// The test posture facing +x with the soles on z = 0.
Eigen::VectorXd standing(const RobotModel& model) { return dsh_test::icub_standing_on_floor(model); }
std::vector<FootPatch> feet() { return dsh_test::icub_feet(); }

// Standing still sensors: the ankle sensors carry the weight (sensor frame = foot frame, z up).
RobotSensors standing_sensors(const RobotModel& model, const Eigen::VectorXd& q, double t, const Eigen::Vector3d& object) {
  RobotSensors s;
  s.time = t;
  s.q = q.tail(model.njoints);
  s.dq = Eigen::VectorXd::Zero(model.njoints);
  s.imu_quat = q.segment<4>(3);
  s.base_pos = q.head<3>();
  s.base_quat = q.segment<4>(3);
  RobotData d = model.create_data();
  forward_kinematics(model, d, q);
  for (int f = 0; f < 2; ++f) {
    const Eigen::Matrix3d R = frame_placement(model, d, model.frame_id(f == 0 ? "l_foot" : "r_foot")).linear();
    s.foot_ft[f].force = R.transpose() * Eigen::Vector3d(0, 0, 160.0);
  }
  s.object_pos = object;
  return s;
}

// The controller's settings for the 12 x 20 x 12 cm test box.
GraspControllerSettings box_settings() {
  GraspControllerSettings s;
  s.box.size = Eigen::Vector3d(0.12, 0.20, 0.12);
  s.reach_tolerance = 0.03;
  return s;
}

}  // namespace

TEST(Supervisor, RegionsAreOrthogonalAndTheFirstMatchingRowFires) {
  Supervisor<Toy>::Table loco = {{0, walk, 1, "walk"}, {1, always, 0, "stop"}};
  Supervisor<Toy>::Table manip = {{0, go, 1, "go"}, {0, always, 2, "never reached while go"}, {1, back, 0, "back"}};
  Supervisor<Toy> sup({loco, manip}, {0, 0});
  Toy c;
  std::vector<std::tuple<int, int, int>> changes;
  auto record = [&](int r, int from, int to) { changes.emplace_back(r, from, to); };
  c.go = true;
  EXPECT_EQ(sup.step(c, 1.0, record), 1 << kManipulation);
  EXPECT_EQ(sup.state(kManipulation), 1);
  EXPECT_EQ(sup.state(kLocomotion), 0) << "the other region is untouched";
  EXPECT_STREQ(sup.last_transition(kManipulation), "go");
  EXPECT_EQ(sup.entered(kManipulation), 1.0);
  c.walk = true;
  c.back = true;
  EXPECT_EQ(sup.step(c, 2.0, record), (1 << kLocomotion) | (1 << kManipulation));
  EXPECT_EQ(sup.state(kManipulation), 0) << "one transition per region and tick: back to 0, not on to 1";
  EXPECT_EQ(sup.state(kLocomotion), 1);
  ASSERT_EQ(changes.size(), 3u);
  EXPECT_EQ(changes[1], std::make_tuple(int(kLocomotion), 0, 1));
  c = Toy{};
  sup.step(c, 3.0, record);
  EXPECT_EQ(sup.state(kManipulation), 2) << "row order: with go false the second row fires";
  EXPECT_EQ(sup.state(kLocomotion), 0);
}

// A grasp behaviour with a 12 x 20 x 12 cm box 35 cm in front of hands standing 40 cm apart.
class GraspBehaviourTest : public ::testing::Test {
 protected:
  GraspBehaviourTest() : settings_(box_settings()), g(settings_, standing_hands()) {
    object.x = Eigen::Vector3d(0.35, 0.0, 0.6);
    g.reset(object);
  }
  static GraspBehaviourSettings box_settings() {
    GraspBehaviourSettings s;
    s.box.size = Eigen::Vector3d(0.12, 0.20, 0.12);
    return s;
  }
  static std::array<Pose, 2> standing_hands() {
    std::array<Pose, 2> h;
    h[0].x = Eigen::Vector3d(0.15, 0.2, 0.7);
    h[1].x = Eigen::Vector3d(0.15, -0.2, 0.7);
    return h;
  }
  GraspBehaviourSettings settings_;
  const GraspBehaviourSettings& s = settings_;
  const std::array<Pose, 2> standing = standing_hands();
  GraspBehaviour g;
  Pose object;
  const Eigen::Vector3d forward = Eigen::Vector3d::UnitX();
  const std::array<Eigen::Vector3d, 2> no_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  const double dt = 0.005;
  double t = 0.0;
};

TEST_F(GraspBehaviourTest, HandsReachTheGraspPointsAndSqueeze) {
  for (int k = 0; k < 400; ++k, t += dt) g.update(Manipulation::Idle, t, dt, object, Twist{}, true, no_force, forward);
  EXPECT_LT((g.output().desired_hand[0].x - standing[0].x).norm(), 1e-6) << "Idle: the hands stay at standing";
  g.enter(Manipulation::Approach, t);
  for (int k = 0; k < 2000; ++k, t += dt) g.update(Manipulation::Approach, t, dt, object, Twist{}, true, no_force, forward);
  const GraspBehaviourOutput& o = g.output();
  EXPECT_GT(o.tau_x, 0.99);
  for (int h = 0; h < 2; ++h) EXPECT_LT((o.desired_hand[h].x - o.grasp_points[h].x).norm(), 2e-3) << h;
  // the grasp points are on the y faces (the line between the hands), offset outward while approaching
  EXPECT_NEAR(o.grasp_points[0].x.y() - o.grasp_points[1].x.y(), 0.20 + 2 * s.box.approach_offset, 1e-3);
  g.enter(Manipulation::Grasp, t);
  for (int k = 0; k < 200; ++k, t += dt) g.update(Manipulation::Grasp, t, dt, object, Twist{}, true, no_force, forward);
  // no force measured: the squeeze target pushes the hands inward, past the faces
  EXPECT_LT(g.output().hand_target[0].y(), object.x.y() + 0.10 - 1e-3);
  // the desired squeeze ramps up toward F_max (eq. 18's g(t), k_G = 2 /s: 86 % after 1 s)
  const double F = g.output().desired_force[0].norm();
  EXPECT_GT(F, 0.8 * s.force.F_max);
  EXPECT_LE(F, s.force.F_max);
}

TEST_F(GraspBehaviourTest, NoLungeAfterAnObjectTakenAwayInIdle) {
  g.enter(Manipulation::Approach, t);
  for (int k = 0; k < 2000; ++k, t += dt) g.update(Manipulation::Approach, t, dt, object, Twist{}, true, no_force, forward);
  ASSERT_GT(g.output().tau_x, 0.99);
  // the object is taken 0.5 m further away; back to Idle: the hands only return toward standing
  const double reach0 = g.output().desired_hand[0].x.x();
  object.x.x() += 0.5;
  g.enter(Manipulation::Idle, t);
  double furthest = reach0;
  for (int k = 0; k < 1000; ++k, t += dt) {
    g.update(Manipulation::Idle, t, dt, object, Twist{}, false, no_force, forward);
    furthest = std::max(furthest, g.output().desired_hand[0].x.x());
  }
  EXPECT_LT(furthest - reach0, 0.01) << "the hands reached after the object taken away";
  EXPECT_LT((g.output().desired_hand[0].x - standing[0].x).norm(), 0.01);
  EXPECT_LT(g.output().virtual_object.x.x(), object.x.x() - 0.45) << "the virtual object did not chase the object";
  // reachable again: the next grasp starts from the hands' midpoint (Sec. II-A's replica)
  g.enter(Manipulation::Approach, t);
  const Eigen::Vector3d mid = 0.5 * (g.output().desired_hand[0].x + g.output().desired_hand[1].x);
  g.update(Manipulation::Approach, t, dt, object, Twist{}, true, no_force, forward);
  EXPECT_LT((g.output().virtual_object.x - mid).norm(), 1e-12);
}

// Sec. II-A: tau_x falls as soon as the object is not reachable, whatever the state; the virtual
// object starts at the hands' midpoint when a grasp starts.
TEST_F(GraspBehaviourTest, TauFallsTheTickTheObjectIsUnreachableEvenWhileReleasing) {
  const Eigen::Vector3d standing_mid = 0.5 * (standing[0].x + standing[1].x);
  EXPECT_LT((g.output().virtual_object.x - standing_mid).norm(), 1e-12) << "reset: at the hands' midpoint";
  g.enter(Manipulation::Approach, t);
  const GraspBehaviourOutput& first = g.update(Manipulation::Approach, t, dt, object, Twist{}, true, no_force, forward);
  EXPECT_LT((first.virtual_object.x - standing_mid).norm(), 1e-12) << "the first approach tick starts there";
  for (int k = 0; k < 2000; ++k, t += dt) g.update(Manipulation::Approach, t, dt, object, Twist{}, true, no_force, forward);
  g.enter(Manipulation::Grasp, t);
  for (int k = 0; k < 200; ++k, t += dt) g.update(Manipulation::Grasp, t, dt, object, Twist{}, true, no_force, forward);
  GraspBehaviour requested = g;  // the same grasp, released on request with the object still reachable
  const double tau0 = g.output().tau_x;
  ASSERT_GT(tau0, 0.99);
  g.enter(Manipulation::Release, t);
  g.update(Manipulation::Release, t, dt, object, Twist{}, false, no_force, forward);
  EXPECT_LT(g.output().tau_x, tau0) << "unreachable: tau_x falls in the first tick";
  EXPECT_EQ(g.output().tau_q, 0);
  requested.enter(Manipulation::Release, t);
  for (int k = 0; k < 200; ++k, t += dt)
    requested.update(Manipulation::Release, t, dt, object, Twist{}, true, no_force, forward);
  EXPECT_GT(requested.output().tau_x, 0.99) << "reachable: the hands open in place";
}

// The IK refuses the command for 0.5 s (the command stays put): re-synced, the hand targets stay
// by the commanded hands; left open loop they run away, and the IK would jump after them.
TEST_F(GraspBehaviourTest, ResyncedTargetsStayAtTheCommandWhileItIsRefused) {
  g.enter(Manipulation::Approach, t);
  for (int k = 0; k < 100; ++k, t += dt) g.update(Manipulation::Approach, t, dt, object, Twist{}, true, no_force, forward);
  std::array<Pose, 2> commanded = g.output().desired_hand;  // the last accepted command
  for (int h = 0; h < 2; ++h) commanded[h].x = g.output().hand_target[h];
  auto worst_gap = [&](GraspBehaviour& b, bool resync) {
    double worst = 0.0, tt = t;
    for (int k = 0; k < 100; ++k, tt += dt) {
      const GraspBehaviourOutput& o = b.update(Manipulation::Approach, tt, dt, object, Twist{}, true, no_force, forward);
      for (int h = 0; h < 2; ++h) worst = std::max(worst, (o.hand_target[h] - commanded[h].x).norm());
      if (resync) b.resync(commanded);
    }
    return worst;
  };
  GraspBehaviour open_loop = g;
  const double gap = worst_gap(g, true), gap_open = worst_gap(open_loop, false);
  EXPECT_LT(gap, 0.01) << "[m] a target the IK can reach in one tick";
  EXPECT_GT(gap_open, 0.05) << "[m] open loop the targets run away (the test can tell)";
  for (int h = 0; h < 2; ++h)
    EXPECT_LT(angle_between(g.output().desired_hand[h].q, commanded[h].q), 0.01) << "orientation re-synced too";
}

// Lift then Hold with hands that carry the object: the helpers run the grasp up to Hold with the
// measured hands where the targets put them and the object between them.
class GraspHoldTest : public GraspBehaviourTest {
 protected:
  // the hands measured at the last targets; the object `drop` [m] below their midpoint
  void tick(Manipulation mode, const std::array<Eigen::Vector3d, 2>& force, double drop = 0.0) {
    std::array<Pose, 2> hands;
    for (int i = 0; i < 2; ++i) hands[i].x = g.output().hand_target[i];
    object.x = 0.5 * (hands[0].x + hands[1].x) - Eigen::Vector3d(0, 0, drop);
    g.update(mode, t, dt, object, Twist{}, true, force, forward, &hands);
    t += dt;
  }
  void to_lift() {
    g.enter(Manipulation::Approach, t);
    for (int k = 0; k < 2000; ++k, t += dt) g.update(Manipulation::Approach, t, dt, object, Twist{}, true, no_force, forward);
    g.enter(Manipulation::Grasp, t);
    for (int k = 0; k < 400; ++k, t += dt) g.update(Manipulation::Grasp, t, dt, object, Twist{}, true, squeeze(), forward);
    g.enter(Manipulation::Lift, t);
  }
  void to_hold() {
    to_lift();
    while (g.output().lift_progress < 1.0) tick(Manipulation::Lift, load());
    g.enter(Manipulation::Hold, t);
  }
  // the squeeze (default F_max) on each hand, toward the other
  std::array<Eigen::Vector3d, 2> squeeze(double force = -1.0) const {
    const double f = force < 0.0 ? s.force.F_max : force;
    const Eigen::Vector3d u = (g.output().hand_target[1] - g.output().hand_target[0]).normalized();
    return {f * u, -f * u};
  }
  // the squeeze plus half of a 1 kg object's weight on each hand, less `pull` shared by the hands
  std::array<Eigen::Vector3d, 2> load(const Eigen::Vector3d& pull = Eigen::Vector3d::Zero(), double force = -1.0) const {
    std::array<Eigen::Vector3d, 2> f = squeeze(force);
    for (auto& fh : f) fh += Eigen::Vector3d(0, 0, 0.5 * 9.81) - 0.5 * pull;
    return f;
  }
  Eigen::Vector3d hands_midpoint() const { return 0.5 * (g.output().hand_target[0] + g.output().hand_target[1]); }
};

TEST_F(GraspHoldTest, HoldYieldsToAPullAndSettlesWithout) {
  to_hold();
  for (int k = 0; k < 600; ++k) tick(Manipulation::Hold, load());  // the virtual object settles on the hold pose
  const Eigen::Vector3d held = g.output().virtual_object.x;
  EXPECT_LT(g.output().external_force.norm(), 1e-6) << "the load at Hold's start is not a pull";
  // a 2 N pull (inside the deadband) does not move the hands
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load(Eigen::Vector3d(0, 2.0, 0)));
  EXPECT_LT((g.output().virtual_object.x - held).norm(), 1e-3);
  // a 13 N pull to the left for 1 s: the hold pose follows at admittance x (13 - 3) N = 0.2 m/s
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load(Eigen::Vector3d(0, 13.0, 0)));
  const Eigen::Vector3d moved = g.output().virtual_object.x;
  EXPECT_GT(moved.y() - held.y(), 0.15) << "the hold pose yields to the pull (0.2 m in 1 s, its velocity fed forward)";
  EXPECT_LT(std::abs(moved.x() - held.x()) + std::abs(moved.z() - held.z()), 0.01) << "along the pull only";
  EXPECT_NEAR(g.output().external_force.y(), 13.0, 1e-9);
  // the person lets go: the hands stop within a few millimetres (no lag to catch up) and stay
  const Eigen::Vector3d at_let_go = hands_midpoint();
  for (int k = 0; k < 400; ++k) tick(Manipulation::Hold, load());
  EXPECT_LT((hands_midpoint() - at_let_go).norm(), 0.01) << "[m] the hands' travel after the let-go";
  const Eigen::Vector3d settled = hands_midpoint();
  for (int k = 0; k < 400; ++k) tick(Manipulation::Hold, load());
  EXPECT_LT((hands_midpoint() - settled).norm(), 1e-3) << "no drift after the pull";
  EXPECT_FALSE(g.output().object_lost);
  EXPECT_FALSE(g.output().object_taken);
  // a knock beyond max_pull, one tick: no one takes it; a pull for pull_time: someone does
  tick(Manipulation::Hold, load(Eigen::Vector3d(s.hold.max_pull + 1.0, 0, 0)));
  EXPECT_FALSE(g.output().object_taken);
  tick(Manipulation::Hold, load());
  const int ticks = static_cast<int>(std::lround(s.hold.pull_time / dt));
  for (int k = 0; k < ticks - 1; ++k) tick(Manipulation::Hold, load(Eigen::Vector3d(s.hold.max_pull + 1.0, 0, 0)));
  EXPECT_FALSE(g.output().object_taken) << "one tick short of pull_time";
  tick(Manipulation::Hold, load(Eigen::Vector3d(s.hold.max_pull + 1.0, 0, 0)));
  EXPECT_TRUE(g.output().object_taken);
}

// Led by a person (guided walking), the hold pose stays put under a pull and reports it (the arms' admittance
// yields instead, springing back as the robot walks along); unled, the same pull moves it.
TEST_F(GraspHoldTest, LedTheHoldPoseReportsAPullWithoutYieldingToIt) {
  to_hold();
  for (int k = 0; k < 600; ++k) tick(Manipulation::Hold, load());
  const Eigen::Vector3d held = g.output().virtual_object.x;
  GraspBehaviour unled = g;
  g.set_led(true);
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load(Eigen::Vector3d(13.0, 0, 0)));
  EXPECT_LT((g.output().virtual_object.x - held).norm(), 1e-3) << "[m] led: no yield";
  EXPECT_NEAR(g.output().external_force.x(), 13.0, 1e-9) << "the pull is reported for the arms' admittance";
  EXPECT_FALSE(g.output().object_lost);
  std::swap(g, unled);
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load(Eigen::Vector3d(13.0, 0, 0)));
  EXPECT_GT(g.output().virtual_object.x.x() - held.x(), 0.15) << "unled: the same pull moves the hold pose";
}

// The IK leaves the hands behind (a box pulled against the body, an arm at its joint limits): the
// hold pose yields no further that way, so the lag stays bounded instead of reading as a lost hold.
TEST_F(GraspHoldTest, TheHoldPoseYieldsNoFurtherThanTheCommandedHandsGo) {
  to_hold();
  for (int k = 0; k < 600; ++k) tick(Manipulation::Hold, load());
  const Eigen::Vector3d held = g.output().virtual_object.x;
  std::array<Pose, 2> stuck;  // the commanded hands stay where the hold started
  for (int i = 0; i < 2; ++i) stuck[i].x = g.output().hand_target[i];
  for (int k = 0; k < 200; ++k) {  // a 13 N pull to the left for 1 s: 0.2 m of yield if the hands went along
    std::array<Pose, 2> hands = stuck;
    object.x = 0.5 * (hands[0].x + hands[1].x);
    g.update(Manipulation::Hold, t, dt, object, Twist{}, true, load(Eigen::Vector3d(0, 13.0, 0)), forward, &hands, &stuck);
    t += dt;
  }
  const double lag = (0.5 * (g.output().hand_target[0] + g.output().hand_target[1]) -
                      0.5 * (stuck[0].x + stuck[1].x)).norm();
  EXPECT_LT(lag, s.hold.follow_lag + 0.01) << "[m] the targets ahead of the stuck hands";
  EXPECT_LT((g.output().virtual_object.x - held).norm(), s.hold.follow_lag + 0.02) << "[m] the hold pose's yield";
  EXPECT_GT((g.output().virtual_object.x - held).y(), 0.5 * s.hold.follow_lag) << "it still yields up to the lag";
}

// Walking while holding: the walked frame's motion carries the whole grasp, so the held object's targets
// move and turn with the robot, the squeeze axis turns with them, and nothing lags.
TEST_F(GraspHoldTest, CarryMovesAndTurnsTheHeldGraspWithTheRobot) {
  to_hold();
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load());
  const std::array<Eigen::Vector3d, 2> before = g.output().hand_target;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d shift(0.3, -0.1, 0.0);
  g.carry(R, shift);
  std::array<Pose, 2> hands;
  for (int i = 0; i < 2; ++i) hands[i].x = R * before[i] + shift;
  object.x = 0.5 * (hands[0].x + hands[1].x) - Eigen::Vector3d(0, 0, 0.0);
  const Eigen::Vector3d axis = (before[1] - before[0]).normalized();
  const std::array<Eigen::Vector3d, 2> f = {s.force.F_max * (R * axis) + Eigen::Vector3d(0, 0, 0.5 * 9.81),
                                            -s.force.F_max * (R * axis) + Eigen::Vector3d(0, 0, 0.5 * 9.81)};
  g.update(Manipulation::Hold, t, dt, object, Twist{}, true, f, R * forward, &hands);
  for (int i = 0; i < 2; ++i)
    EXPECT_LT((g.output().hand_target[i] - (R * before[i] + shift)).norm(), 2e-3) << "hand " << i << " [m]";
  EXPECT_LT(g.output().slip, 0.01) << "[m] turning with the object in the hands is no slip";
  EXPECT_FALSE(g.output().object_lost);
}

// Place: the hold pose goes down until a support carries place_share of the load, and no further.
TEST_F(GraspHoldTest, PlaceLowersUntilTheSupportCarriesTheLoad) {
  to_hold();
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load());
  const double z0 = hands_midpoint().z();
  g.enter(Manipulation::Place, t);
  // 1 s in the air, the wrists reading 3 N less than at Hold's start (a walk's drift): no support
  for (int k = 0; k < 200; ++k) tick(Manipulation::Place, load(Eigen::Vector3d(0, 0, 3.0)));
  EXPECT_FALSE(g.output().placed);
  EXPECT_NEAR(g.output().place_descent, s.hold.place_speed * 1.0, 0.01) << "[m] down at place_speed";
  EXPECT_LT(hands_midpoint().z(), z0 - 0.5 * s.hold.place_speed);
  // the table takes 80 % of the weight (the hands carry 2 N of the 6.8 N they carried as Place began):
  // placed, the descent stops
  std::array<Eigen::Vector3d, 2> on_table = squeeze();
  for (auto& fh : on_table) fh += Eigen::Vector3d(0, 0, 0.2 * 0.5 * 9.81);
  int ticks = 0;
  for (; ticks < 100 && !g.output().placed; ++ticks) tick(Manipulation::Place, on_table);
  EXPECT_TRUE(g.output().placed);
  EXPECT_LE(ticks * dt, 0.2) << "[s] to read the support (the reading low-passed)";
  const double d = g.output().place_descent;
  for (int k = 0; k < 100; ++k) tick(Manipulation::Place, on_table);
  EXPECT_NEAR(g.output().place_descent, d, 1e-9) << "no further down once placed";
  // with no support at all it stops at place_depth
  to_hold();
  g.enter(Manipulation::Place, t);
  for (int k = 0; k < 2000 && !g.output().placed; ++k) tick(Manipulation::Place, load());
  EXPECT_TRUE(g.output().placed);
  EXPECT_NEAR(g.output().place_descent, s.hold.place_depth, 1e-6);
}

// Place turns a tilted object level first (at place_level_rate, about the hold pose), then goes down.
TEST_F(GraspHoldTest, PlaceTurnsATiltedObjectLevelBeforeItGoesDown) {
  to_hold();
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load());
  const Quat held = g.output().virtual_object.q;
  const Quat level = object.q;
  object.q = quat_multiply(quat_exp(Eigen::Vector3d(0, 0.15, 0)), level);  // tilted 0.3 rad about y in the grip
  g.set_place_point(nullptr);
  g.enter(Manipulation::Place, t);
  tick(Manipulation::Place, load());
  EXPECT_LT((g.output().place_level - Eigen::Vector3d(0, -0.3, 0)).norm(), 1e-9) << "[rad] the tilt turned back";
  const double turn_s = 0.3 / s.hold.place_level_rate;
  for (int k = 0; k < static_cast<int>(0.9 * turn_s / dt); ++k) tick(Manipulation::Place, load());
  EXPECT_NEAR(g.output().place_descent, 0.0, 1e-12) << "[m] not down while it turns";
  for (int k = 0; k < static_cast<int>((0.1 * turn_s + 2.0) / dt); ++k) tick(Manipulation::Place, load());
  EXPECT_GT(g.output().place_descent, 0.5 * s.hold.place_speed) << "[m] then down";
  const Quat want = quat_multiply(quat_exp(Eigen::Vector3d(0, -0.15, 0)), held);
  const Quat got = g.output().virtual_object.q;
  EXPECT_GT(std::abs(want.dot(got)), std::cos(0.5 * 0.02)) << "the virtual object (the hands) turned 0.3 rad back";
}

// Carrying, one failed reachability check does not let go; failures lasting miss_time do; free hands at once.
TEST(CarryReachLatch, CarryingOnlyAMissThatLastsLetsGo) {
  CarryReachLatch latch;
  const double dt = 0.02;
  EXPECT_TRUE(latch.update(true, true, false, 0.0));
  EXPECT_TRUE(latch.update(false, true, true, dt)) << "one check's miss while carrying";
  EXPECT_TRUE(latch.update(true, true, true, 2 * dt));
  bool reachable = true;
  double t = 3 * dt, lost_at = -1.0;
  for (int k = 0; k < 20 && lost_at < 0.0; ++k, t += dt) {
    reachable = latch.update(false, true, reachable, t);
    if (!reachable) lost_at = t;
  }
  EXPECT_NEAR(lost_at - 3 * dt, latch.miss_time, 1e-9) << "[s] of failed checks before letting go";
  EXPECT_FALSE(latch.update(false, true, false, t)) << "stays unreachable";
  EXPECT_TRUE(latch.update(true, true, false, t + dt));
  CarryReachLatch free_hands;
  EXPECT_FALSE(free_hands.update(false, false, true, 0.0)) << "free hands: unreachable at once";
}

// Place at a point: the object moves level toward it first (at most place_reach, at place_speed), then goes
// down there; without a point it goes straight down.
TEST_F(GraspHoldTest, PlaceAtAPointMovesTheObjectLevelThenDown) {
  to_hold();
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load());
  const Eigen::Vector3d start = hands_midpoint();
  const Eigen::Vector3d near = start + Eigen::Vector3d(0.05, -0.02, -0.3);  // z unused
  g.set_place_point(&near);
  g.enter(Manipulation::Place, t);
  const double level_s = std::hypot(0.05, 0.02) / s.hold.place_speed;
  for (int k = 0; k < static_cast<int>(0.5 * level_s / dt); ++k) tick(Manipulation::Place, load());
  EXPECT_NEAR(g.output().place_descent, 0.0, 1e-12) << "[m] level first: not down while it moves";
  EXPECT_NEAR((g.output().place_shift - Eigen::Vector3d(0.05, -0.02, 0)).norm(), 0.0, 1e-9);
  for (int k = 0; k < static_cast<int>((0.5 * level_s + 1.5) / dt); ++k) tick(Manipulation::Place, load());
  const Eigen::Vector3d now = hands_midpoint();
  EXPECT_LT((now.head<2>() - near.head<2>()).norm(), 3e-3) << "[m] over the point";
  EXPECT_GT(g.output().place_descent, 0.5 * s.hold.place_speed) << "[m] then down";
  // a point beyond place_reach: moved place_reach toward it
  to_hold();
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load());
  const Eigen::Vector3d far = hands_midpoint() + Eigen::Vector3d(0.0, 0.5, 0.0);
  g.set_place_point(&far);
  g.enter(Manipulation::Place, t);
  tick(Manipulation::Place, load());
  EXPECT_NEAR(g.output().place_shift.norm(), s.hold.place_reach, 1e-9);
  EXPECT_GT(g.output().place_shift.y(), 0.0);
  // no point: straight down
  to_hold();
  g.set_place_point(nullptr);
  g.enter(Manipulation::Place, t);
  tick(Manipulation::Place, load());
  EXPECT_EQ(g.output().place_shift.norm(), 0.0);
  EXPECT_GT(g.output().place_descent, 0.0);
}

// Eq. 18 per hand integrates a difference of the two readings into both hands moving one way:
// from Lift on only the squeeze is tracked, so a biased reading (inside the pull's deadband) does
// not walk the hands, and the object, sideways.
TEST_F(GraspHoldTest, ABiasedWristReadingDoesNotWalkTheHandsSideways) {
  to_hold();
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load());
  const Eigen::Vector3d before = hands_midpoint();
  const Eigen::Vector3d axis = (g.output().hand_target[1] - g.output().hand_target[0]).normalized();
  for (int k = 0; k < 1000; ++k) {  // 5 s with the left reading 2 N high along the squeeze
    std::array<Eigen::Vector3d, 2> f = load();
    f[0] += 2.0 * axis;
    tick(Manipulation::Hold, f);
  }
  EXPECT_LT(g.output().external_force.norm(), s.hold.deadband) << "a bias, not a pull";
  EXPECT_LT((hands_midpoint() - before).norm(), 2e-3) << "[m] common shift (eq. 18 per hand: 5 s x k_F x 1 N = 2.5 cm)";
}

TEST_F(GraspHoldTest, ASqueezeReadingAlternatingTickByTickBarelyMovesTheHands) {
  // the chatter a foot's touch-down started in MuJoCo (12 / 62 N on alternate ticks): read raw, the force
  // tracking moved each hand back and forth every tick by half of k_F x 25 N x dt (0.31 mm; this test with the
  // filter off), which the servos' velocity lead amplifies about 40 times; low-passed (0.02 s) under a fifth of it
  to_hold();
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load());
  const Eigen::Vector3d axis = (g.output().hand_target[1] - g.output().hand_target[0]).normalized();
  double previous_step = 0.0, alternation = 0.0;
  Eigen::Vector3d previous = g.output().hand_target[0];
  for (int k = 0; k < 200; ++k) {
    tick(Manipulation::Hold, load(Eigen::Vector3d::Zero(), s.force.F_max + (k % 2 ? 25.0 : -25.0)));
    const double step = (g.output().hand_target[0] - previous).dot(axis);
    if (k >= 100) alternation = std::max(alternation, 0.5 * std::abs(step - previous_step));
    previous_step = step;
    previous = g.output().hand_target[0];
  }
  const double raw = s.force.k_F * 25.0 * dt;
  EXPECT_LT(alternation, 0.2 * raw) << "[m] per tick";
  // a sustained squeeze error still moves the hands at k_F per newton
  const Eigen::Vector3d before = g.output().hand_target[0];
  for (int k = 0; k < 200; ++k) tick(Manipulation::Hold, load(Eigen::Vector3d::Zero(), s.force.F_max + 5.0));
  EXPECT_NEAR(std::abs((g.output().hand_target[0] - before).dot(axis)), s.force.k_F * 5.0 * 1.0, 0.25 * s.force.k_F * 5.0)
      << "[m] after 1 s 5 N too high";
}

TEST_F(GraspHoldTest, SlipRaisesTheSqueezeAndALostObjectIsReported) {
  to_hold();
  for (int k = 0; k < 100; ++k) tick(Manipulation::Hold, load());
  EXPECT_NEAR(g.output().squeeze_limit, s.force.F_max, 1e-9) << "no slip: F_max";
  // the object slides down 1 cm/s in the hands
  double drop = 0.0, lost_at = -1.0;
  for (int k = 0; k < 2000 && lost_at < 0; ++k) {
    drop += 0.01 * dt;
    tick(Manipulation::Hold, load(), drop);
    if (g.output().object_lost) lost_at = drop;
  }
  EXPECT_NEAR(g.output().squeeze_limit, s.hold.max_squeeze, 1e-9) << "5 slips of 1 cm: F_d raised to its limit";
  EXPECT_NEAR(lost_at, s.hold.lost_distance, 1e-3) << "[m] lost at lost_distance";
  tick(Manipulation::Hold, load(), drop);  // the raised F_d reaches the force tracking on the next tick
  EXPECT_NEAR(g.output().desired_force[0].norm(), s.hold.max_squeeze, 0.5) << "the force tracking squeezes harder";
  g.enter(Manipulation::Release, t);
  EXPECT_TRUE(g.output().object_lost) << "still reported while releasing";
  g.enter(Manipulation::Approach, t);
  EXPECT_FALSE(g.output().object_lost) << "cleared by the next approach";
}

// Raising the hands before a raised squeeze has built up only slides them up the object: the lift
// waits (its progress frozen) while a hand's squeeze is short of 0.9 F_d, at most lift_duration.
// Lifting, the grip's load only grows until lift-off: a slip raises F_d to max_squeeze at once (x1.25
// per cm from F_max reached it only at the 5th cm, lost_distance: a 2.2 kg box at friction 0.29 slid out).
TEST_F(GraspHoldTest, LiftWaitsForASqueezeASlipRaisedThenGoesOn) {
  to_lift();
  const int half = static_cast<int>(0.5 * s.lift_duration / dt);
  for (int k = 0; k < half; ++k) tick(Manipulation::Lift, load());
  EXPECT_NEAR(g.output().lift_progress, 0.5, 0.01) << "on time while the squeeze holds";
  // 1.5 cm of slip raises F_d to its limit; the hands still squeeze F_max: the lift waits
  tick(Manipulation::Lift, load(), 0.015);
  ASSERT_NEAR(g.output().squeeze_limit, s.hold.max_squeeze, 1e-9) << "one slip while lifting: F_d at max_squeeze";
  tick(Manipulation::Lift, load(), 0.015);
  const double waiting_at = g.output().lift_progress;
  for (int k = 0; k < 100; ++k) tick(Manipulation::Lift, load(), 0.015);
  EXPECT_NEAR(g.output().lift_progress, waiting_at, 1e-12) << "no progress while the squeeze is short";
  // the squeeze reaches the raised F_d: the lift goes on
  for (int k = 0; k < 100; ++k) tick(Manipulation::Lift, load(Eigen::Vector3d::Zero(), s.hold.max_squeeze), 0.015);
  // (the first of these ticks still reads the last tick's short squeeze: 99 ticks of progress)
  EXPECT_NEAR(g.output().lift_progress - waiting_at, 99 * dt / s.lift_duration, 1e-9);
  // a squeeze that never catches up: the lift waits one lift_duration in all (the 101 ticks above
  // included), then finishes
  int waited = 101, ticks = 0;
  while (g.output().lift_progress < 1.0 && ticks < 10000) {
    const double before = g.output().lift_progress;
    tick(Manipulation::Lift, load(), 0.015);
    waited += g.output().lift_progress == before;
    ++ticks;
  }
  EXPECT_NEAR(waited * dt, s.lift_duration, 2 * dt) << "[s] the wait in all";
  EXPECT_DOUBLE_EQ(g.output().lift_progress, 1.0);
}

// A slide that the raised squeeze can still stop is not a loss: below max_squeeze the object is
// lost only at twice lost_distance.
TEST_F(GraspHoldTest, BelowMaxSqueezeTheObjectIsLostOnlyAtTwiceLostDistance) {
  settings_.hold.slip_gain = 1.001;  // F_d creeps up: far below max_squeeze after 10 slips
  GraspBehaviour slow(settings_, standing);
  std::swap(g, slow);
  to_hold();
  double drop = 0.0, lost_at = -1.0;
  for (int k = 0; k < 4000 && lost_at < 0; ++k) {
    drop += 0.01 * dt;
    tick(Manipulation::Hold, load(), drop);
    if (g.output().object_lost) lost_at = drop;
  }
  EXPECT_LT(g.output().squeeze_limit, s.hold.max_squeeze);
  EXPECT_NEAR(lost_at, 2.0 * s.hold.lost_distance, 1e-3) << "[m] lost at twice lost_distance";
}

TEST(RobotDescription, YamlOverridesAndErrorsNameTheKey) {
  const RobotDescription d = robot_description_from_yaml("hands:\n  left: {frame: l_hand}\ntorso_frame: torso_2\n");
  EXPECT_EQ(d.hands[0].frame, "l_hand");
  EXPECT_EQ(d.hands[0].ft_sensor, "l_wrist") << "keys left out keep the iCub's";
  EXPECT_EQ(d.torso_frame, "torso_2");
  d.check(icub());
  expect_error<std::invalid_argument>([] { robot_description_from_yaml("feet:\n  middle: {}\n"); }, {"feet.middle", "unknown key"});
  expect_error<std::invalid_argument>([] { robot_description_from_yaml("base_forward: [1, 0]\n"); }, {"base_forward"});
  RobotDescription bad;
  bad.feet[1].ft_frame = "r_nothing";
  expect_error<std::invalid_argument>([&] { bad.check(icub()); }, {"feet.right.ft_frame", "r_nothing"});
  expect_error<std::invalid_argument>([] { robot_description_from_yaml_file("/nonexistent.yaml"); }, {"/nonexistent.yaml"});
}

// Whole ticks without a collision model: a reachable box in front starts Approach the tick the
// reachability check says so and the hands move toward it; every stage is timed; a whole tick
// allocates nothing.
TEST(Controller, TicksRunTheStagesAndAllocateNothing) {
  const RobotModel& model = icub();
  const Eigen::VectorXd q0 = standing(model);
  const GraspControllerSettings s = box_settings();
  GraspController c(model, nullptr, feet(), q0, s);
  const Eigen::Vector3d box(0.31, 0.0, 0.56);
  RobotSensors in = standing_sensors(model, q0, 0.0, box);
  c.step(in);
  EXPECT_EQ(c.manipulation(), Manipulation::Idle);
  for (int k = 0; k < kStageCount; ++k)
    if (k != kSupervise && k != kValidate) EXPECT_GT(c.data().stage_seconds[k], 0.0) << to_string(static_cast<Stage>(k));
  double t = 0.0;
  for (int k = 1; k < 200 && c.manipulation() == Manipulation::Idle; ++k) {
    t = k * s.dt;
    in.time = t;
    c.step(in);
    if (c.manipulation() == Manipulation::Idle) EXPECT_FALSE(c.data().reachable) << "reachable but waiting, t " << t;
  }
  EXPECT_EQ(c.manipulation(), Manipulation::Approach) << "a reachable box in front starts the approach";
  EXPECT_TRUE(c.data().reachable);
  EXPECT_TRUE(c.data().estimate.contact[0] && c.data().estimate.contact[1]) << "the ankle forces give both contacts";
  const double start_distance = (c.data().grasp.desired_hand[0].x - c.data().object.x).norm();
  long allocations = 0;
  {
    dsh_test::AllocationWindow window;
    for (int k = 0; k < 50; ++k) {
      in.time += s.dt;
      c.step(in);
    }
    window.stop();
    allocations = window.total();
  }
  EXPECT_EQ(allocations, 0) << "allocations in 50 ticks";
  EXPECT_TRUE(c.data().error.empty()) << c.data().error;
  // the typed command answers these sensors: the IK's posture, tracked
  const JointCommand& cmd = c.joint_command();
  EXPECT_EQ(cmd.time, in.time);
  EXPECT_EQ(cmd.status, CommandStatus::kTracking) << to_string(cmd.status);
  EXPECT_FALSE(cmd.held());
  EXPECT_EQ((cmd.position - c.command().tail(model.njoints)).norm(), 0.0);
  EXPECT_LT((c.data().grasp.desired_hand[0].x - c.data().object.x).norm(), start_distance - 0.01)
      << "the left hand's target moves toward the box";
  EXPECT_LT((c.data().commanded_hand[0].x - c.data().grasp.hand_target[0]).norm(), 0.02) << "the IK follows it";
  // bad input: named, and nothing changes
  RobotSensors bad = in;
  bad.dq = Eigen::VectorXd::Zero(3);
  const Eigen::VectorXd before = c.command();
  expect_error<std::invalid_argument>([&] { c.step(bad); }, {"dq"});
  bad = in;
  bad.hand_ft[1].force.x() = std::nan("");
  expect_error<std::invalid_argument>([&] { c.step(bad); }, {"r_wrist force"});
  EXPECT_EQ((c.command() - before).norm(), 0.0);
}

// A wrist F/T offset that appears while the hands are free (sensor drift, a posture change) is taken
// into the bias in Idle; the same offset during an approach is not (it reads as a force on the hand).
TEST(Controller, WristForceBiasIsRetakenWhileTheHandsAreFree) {
  const RobotModel& model = icub();
  const Eigen::VectorXd q0 = standing(model);
  const GraspControllerSettings s = box_settings();
  const Eigen::Vector3d phantom(0.0, 22.0, 0.0);  // [N] in the sensor frame
  auto run = [&](const Eigen::Vector3d& box, double offset_from, double until) {
    GraspController c(model, nullptr, feet(), q0, s);
    RobotSensors in = standing_sensors(model, q0, 0.0, box);
    for (double t = 0.0; t < until; t += s.dt) {
      in.time = t;
      in.hand_ft[0].force = t >= offset_from ? phantom : Eigen::Vector3d::Zero();
      c.step(in);
    }
    return std::make_pair(c.manipulation(), c.data().hand_force[0].norm());
  };
  // out of reach: Idle throughout; 1.5 s (7.5 time constants) after the offset it is the new zero
  const auto [idle_state, idle_force] = run(Eigen::Vector3d(1.5, 0.0, 0.56), 0.5, 2.0);
  EXPECT_EQ(idle_state, Manipulation::Idle);
  EXPECT_LT(idle_force, 0.1) << "[N] the idle hands' offset stays a phantom force";
  // reachable: the approach starts at 0.5 s; an offset from 0.7 s is a force on the hand
  const auto [approach_state, approach_force] = run(Eigen::Vector3d(0.31, 0.0, 0.56), 0.7, 1.0);
  EXPECT_EQ(approach_state, Manipulation::Approach);
  EXPECT_NEAR(approach_force, phantom.norm(), 1e-6) << "[N] the bias is frozen once the hands move";
}

// The sag feed-forward: off, the command is the IK's; with the servo stiffness the targets lead by
// the commanded posture's static torques over it: the torso and arms by their gravity torques, the
// legs standing symmetric by what each holds of half the weight, pushed up at the CoM's projection.
TEST(Controller, SagFeedforwardAddsTheCommandsStaticTorquesOverTheServoStiffness) {
  const RobotModel& model = icub();
  const Eigen::VectorXd q0 = standing(model);
  GraspControllerSettings s = box_settings();
  const Eigen::Vector3d far_box(1.5, 0.0, 0.56);  // out of reach: the robot stands
  RobotSensors in = standing_sensors(model, q0, 0.0, far_box);
  GraspController off(model, nullptr, feet(), q0, s);
  s.servo_stiffness = 300.0;
  GraspController on(model, nullptr, feet(), q0, s);
  for (int k = 0; k < 400; ++k) {  // 2 s: 40 filter time constants
    in.time = k * s.dt;
    off.step(in);
    on.step(in);
  }
  EXPECT_LT((off.joint_command().position - off.command().tail(model.njoints)).norm(), 1e-12) << "off: the IK's command";
  RobotData d = model.create_data();
  forward_kinematics(model, d, on.command());
  center_of_mass(model, d);
  const int nj = model.njoints;
  Eigen::VectorXd gravity(nj), legs(nj);
  static_joint_torques(model, d, nullptr, 0, 9.81, gravity);
  std::array<ExternalWrench, 2> half;
  for (int f = 0; f < 2; ++f) {
    const int sole = model.frame_id(f == 0 ? "l_sole" : "r_sole");
    half[f].body = model.frames[sole].body;
    half[f].point = frame_position(model, d, sole);
    half[f].point.x() = d.com.x();  // feet side by side: the CoM's projection along them
    half[f].force = Eigen::Vector3d(0, 0, 0.5 * model.total_mass * 9.81);
  }
  static_joint_torques(model, d, half.data(), 2, 9.81, legs);
  const Eigen::VectorXd lead = on.joint_command().position - on.command().tail(nj);
  const int shoulder = model.joint_id("l_shoulder_pitch"), torso = model.joint_id("torso_pitch"),
            knee = model.joint_id("l_knee"), ankle = model.joint_id("r_ankle_pitch");
  EXPECT_GT(std::abs(gravity(shoulder)), 0.5) << "[N.m] the arm's weight";
  for (int j : {shoulder, torso}) EXPECT_NEAR(lead(j), gravity(j) / 300.0, 1e-6) << model.joint_names[j];
  EXPECT_GT(std::abs(legs(knee)), 1.0) << "[N.m] the knee carries the robot";
  for (int j : {knee, ankle}) EXPECT_NEAR(lead(j), legs(j) / 300.0, 2e-4) << model.joint_names[j];
}

// A grasp under way (Grasp: squeezing) when the object is taken out of reach: tau_x falls in the
// tick the feasibility check says unreachable (Release), not after release_time; the object's
// angular velocity reaches eq. 13 in the controller world.
TEST(Controller, TauXFallsTheTickTheObjectIsFoundUnreachable) {
  const RobotModel& model = icub();
  const Eigen::VectorXd q0 = standing(model);
  GraspControllerSettings s = box_settings();
  s.auto_lift = false;  // squeeze on
  GraspController c(model, nullptr, feet(), q0, s);
  const Eigen::Vector3d box(0.31, 0.0, 0.56);
  RobotSensors in = standing_sensors(model, q0, 0.0, box);
  in.object_ang_vel = Eigen::Vector3d(0.0, 0.0, 0.0);
  int k = 0;
  for (; k < 1200 && c.manipulation() != Manipulation::Grasp; ++k) {
    in.time = k * s.dt;
    c.step(in);
  }
  ASSERT_EQ(c.manipulation(), Manipulation::Grasp);
  for (int j = 0; j < 100; ++j, ++k) {
    in.time = k * s.dt;
    c.step(in);
  }
  ASSERT_EQ(c.manipulation(), Manipulation::Grasp);
  in.object_ang_vel = Eigen::Vector3d(0.1, -0.2, 0.5);
  in.time = k++ * s.dt;
  c.step(in);
  EXPECT_LT((c.data().object_twist.w - c.world_transform().topLeftCorner<3, 3>() * in.object_ang_vel).norm(), 1e-12);
  // out of reach: found so within a check period (and the tick after it); tau_x falls that tick
  in.object_pos = box + Eigen::Vector3d(1.2, 0.0, 0.0);
  in.object_ang_vel.setZero();
  double tau_before = c.data().grasp.tau_x;
  int ticks = 0;
  for (; ticks < 20 && c.data().reachable; ++ticks, ++k) {
    tau_before = c.data().grasp.tau_x;
    in.time = k * s.dt;
    c.step(in);
  }
  ASSERT_FALSE(c.data().reachable) << "found unreachable within 20 ticks";
  EXPECT_EQ(c.manipulation(), Manipulation::Release);
  EXPECT_LT(c.data().grasp.tau_x, tau_before) << "tau_x falls in the tick the object is unreachable";
  EXPECT_EQ(c.data().grasp.tau_q, 0);
  std::printf("unreachable found %d ticks after the object left; tau_x %.5f -> %.5f that tick\n", ticks, tau_before,
              c.data().grasp.tau_x);
  RobotSensors bad = in;
  bad.object_ang_vel.z() = std::nan("");
  expect_error<std::invalid_argument>([&] { c.step(bad); }, {"object_ang_vel"});
}
