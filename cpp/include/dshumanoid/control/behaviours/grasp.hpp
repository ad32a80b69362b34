#pragma once
// The grasp behaviour (stage 4 of a tick, manipulation region): the coordinated grasp
// (ds/coordinated_grasp.hpp: the virtual object of eq. 13, box grasp points, grasp-DS of eqs.
// 3, 6, 16) toward its target (the object, with its measured twist while approaching; in Lift the
// lifted pose; in Hold the hold pose, which yields to an external pull on the object: an
// admittance on the hands' net force beyond the load they carried at Hold's start), then force
// tracking (eq. 18) of the squeeze -> the two hands' targets for the IK's hand tasks. From Lift on
// the squeeze is tracked symmetrically (the hands' common shift along the axis is frozen: bias or a
// pull would walk both hands, and the object, sideways). tau_x, tau_q follow the reachability while
// a grasp is under way (any state but Idle). While lifting and holding, slip detection (the
// object's motion relative to the measured hands) raises the squeeze up to a limit and reports the
// object lost. It owns no IK and no sensor reading: the controller hands it the object, its
// reachability, the forces and the measured hands in its world.
#include <Eigen/Core>
#include <array>

#include "dshumanoid/control/supervisor.hpp"
#include "dshumanoid/ds/coordinated_grasp.hpp"
#include "dshumanoid/ik/force_tracking.hpp"

namespace dshumanoid {

/// Lift and Hold: compliance to a pull, slip detection.
struct HoldParameters {
  double admittance = 0.02;     // Hold: the hold pose moves at this rate per newton of external pull [m/(N s)]
  double deadband = 3.0;        // external pull below this is not a pull (dynamics, sensor noise) [N]
  double max_pull = 25.0;       // a pull beyond this takes the object: let go rather than be pulled over [N]
  double pull_time = 0.1;       // ... for this long (the box knocked on the body for a tick is no one taking it) [s]
  double follow_lag = 0.04;     // the commanded hands this far behind the hold's targets: it yields no further that way (2 cm: the IK's normal lag on a 20 cm move, which then drifted 1.5 cm) [m]
  double max_speed = 0.25;      // the hold pose's speed limit: a faster pull grows until max_pull [m/s]
  double max_bow = 0.2;         // led so far that the command bows the pelvis forward this much: taken away [rad]
  double slip_distance = 0.01;  // object motion relative to the hands that raises the squeeze [m]
  double slip_gain = 1.25;      // F_d multiplier per slip_distance slipped (Hold; a slip in Lift raises F_d to max_squeeze)
  double max_squeeze = 40.0;    // the squeeze a slip may raise F_d to [N]
  double slip_angle = 0.05;     // object rotation relative to the hands that raises the squeeze [rad]
  double lost_distance = 0.05;  // object this far from where it was gripped at max_squeeze (twice: at any): lost [m]
  double lost_angle = 0.35;     // object turned this far in the grip at max_squeeze (twice: at any): lost [rad]
  // Place: the hold pose goes down until a support carries this share of the load it held
  double place_speed = 0.05;    // [m/s]
  double place_depth = 0.25;    // at most this far below where Place began (then it lets go there) [m]
  double place_share = 0.5;     // of the held load (vertical) [-]
  // Place at a point (set_place_point): the object first moved level toward it, at place_speed, by at most this
  // (a walk stops within its 5 cm arrive radius; a box 7 cm short of the drop point hung off the table's edge) [m]
  double place_reach = 0.08;
  // Place turns the object level first, at this rate (0: not): a box tilted 0.5-0.75 rad in the grip by a carry's
  // jolts landed on its edge, righted itself toward the robot and fell off the table's edge [rad/s]
  double place_level_rate = 0.5;
};

struct GraspBehaviourSettings {
  VirtualObjectParameters virtual_object;  // A_V = -2.5 I, orientation -7.5 I
  GraspDsParameters grasp_ds;              // A = -0.5 I, orientation -1.5 I, sync rate 4 /s
  ForceTrackingParameters force;           // k_F 0.005 m/(N s), F_max 15 N, k_G 2 /s
  BoxGraspParameters box;                  // box size [m], approach offset [m], closing rate
  double lift_height = 0.10;               // [m]
  double lift_duration = 2.0;              // [s]
  double open_rate = 5.0;                  // decay of the force offsets while not squeezing [1/s]
  HoldParameters hold;                     // admittance, slip detection
};

/// What one update wrote (controller world).
struct GraspBehaviourOutput {
  std::array<Pose, 2> desired_hand;   // grasp-DS output (eq. 16)
  std::array<Pose, 2> grasp_points;   // on the virtual object (with the approach offset)
  std::array<Eigen::Vector3d, 2> hand_target{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // + force offset
  std::array<Eigen::Vector3d, 2> desired_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Eigen::Vector3d, 2> measured_force{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // on the squeeze axis
  Pose virtual_object;                // the grasp points' (a grasp starts it at the hands' midpoint)
  double tau_x = 0.0, tau_x_dot = 0.0;
  int tau_q = 0;
  // Lift and Hold
  Eigen::Vector3d external_force = Eigen::Vector3d::Zero();  // pull on the object beyond its load (Hold) [N]
  double slip = 0.0;           // object's motion relative to the measured hands since the grip [m]
  double slip_angle = 0.0;     // its rotation relative to the measured hands since the grip [rad]
  double squeeze_limit = 0.0;  // F_d's magnitude now (F_max, raised on slip) [N]
  // Lift: how far the lift has come (0-1); it waits while the squeeze catches up with an F_d a slip raised
  double lift_progress = 0.0;
  bool object_lost = false;    // slipped lost_distance or turned lost_angle (at max_squeeze): the grasp failed
  bool object_taken = false;   // pulled or pushed beyond max_pull for pull_time: someone takes it
  // Place: how far it went down [m]; set down (a support carries place_share of the load, or place_depth reached)
  double place_descent = 0.0;
  bool placed = false;
  Eigen::Vector3d place_shift = Eigen::Vector3d::Zero();  // the level move toward the place point (clipped) [m]
  Eigen::Vector3d place_level = Eigen::Vector3d::Zero();  // the object's tilt turned back: rotation vector, world [rad]
};

class GraspBehaviour {
 public:
  /// standing_hand: the hands' standing poses (the grasp-DS's x*, q*). Gains are checked
  /// (std::invalid_argument).
  GraspBehaviour(const GraspBehaviourSettings& settings, const std::array<Pose, 2>& standing_hand);
  const GraspBehaviourSettings& settings() const { return s_; }

  /// Back to the standing hands; the virtual object at their midpoint with the orientation of `object`.
  void reset(const Pose& object);
  /// A manipulation state was entered at time t [s] (the supervisor's hook).
  void enter(Manipulation mode, double t);
  /// One tick of length dt [s] in `mode`: object pose and twist (linear and angular), whether it is
  /// reachable (the feasibility check), the hands' measured forces on the object [N], the robot's
  /// forward direction (horizontal unit vector), the hands' measured poses (from the encoders;
  /// null: no slip detection) and the last tick's commanded hands (the IK's result; null: the hold
  /// pose yields without looking at them), all in the controller world. Allocates nothing.
  const GraspBehaviourOutput& update(Manipulation mode, double t, double dt, const Pose& object, const Twist& object_twist,
                                     bool reachable, const std::array<Eigen::Vector3d, 2>& measured_force,
                                     const Eigen::Vector3d& forward, const std::array<Pose, 2>* measured_hand = nullptr,
                                     const std::array<Pose, 2>* commanded_hand = nullptr);
  /// The IK refused this tick's command (failure or collision): the desired hands restart from the
  /// commanded ones (less the force offsets), so the hand targets go on from where the command
  /// is and nothing jumps when motion resumes.
  void resync(const std::array<Pose, 2>& commanded_hand);
  /// The robot walked: its frame moved by x -> R x + t (controller world, R a rotation). The whole
  /// grasp moves with it (standing hands, desired hands, virtual object, hold pose, force offsets),
  /// so hands at rest or holding an object are carried along without a lag. Allocates nothing.
  void carry(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);
  /// The robot walks (slip beyond twice lost_distance only is a loss then: odometry error in the hands).
  void set_walking(bool walking) { walking_ = walking; }
  /// Led by a person (guided walking): Hold's pose does not yield to a pull, the arms' admittance does
  /// (its offset springs back as the robot walks along; the hold pose's drift would not).
  void set_led(bool led) { led_ = led; }
  /// The grip is taken again at the next tick (where the object now sits in the measured hands), the
  /// squeeze kept: after a walk, whose odometry error the measured hands carry (6.5 cm read, 0.8 cm in MuJoCo).
  void regrip() { gripped_ = false; }
  /// Where the next Place puts the object (xy [m], controller world; null: straight down where it is).
  /// Taken at Place's first tick: the hold pose moves level by the object's offset from it (at most
  /// place_reach) and turns the object's tilt back (place_level_rate), then goes down.
  void set_place_point(const Eigen::Vector3d* at) {
    has_place_point_ = at != nullptr;
    if (at) place_point_ = *at;
  }
  /// The grasp poses on the faces of `object` (no approach offset), for the reachability check.
  std::array<Pose, 2> grasp_poses(const Pose& object, const Eigen::Vector3d& forward, double dt) const;
  const GraspBehaviourOutput& output() const { return out_; }

 private:
  GraspBehaviourSettings s_;
  CoordinatedGrasp grasp_;
  ForceTracking force_;
  std::array<Pose, 2> standing_hand_, standing_hand_origin_;  // now (carried by walking) and as constructed
  Pose hold_pose_;
  double place_start_z_ = 0.0;  // the hold pose's height as Place began [m]
  Eigen::Vector3d place_point_ = Eigen::Vector3d::Zero(), place_goal_ = Eigen::Vector3d::Zero();  // [m]
  bool has_place_point_ = false, place_aimed_ = false;  // a place point set; Place's level goal taken
  double place_turned_ = 0.0;  // of out_.place_level's angle, turned so far [rad]
  Eigen::Vector3d lift_start_ = Eigen::Vector3d::Zero();
  double lift_clock_ = 0.0, lift_paused_ = 0.0;  // [s] of lift done, [s] it waited for the squeeze
  CoordinatedGraspState grasp_state_;  // virtual object, grasp axis, desired hands, tau_x, tau_q
  ForceTrackingState force_state_;
  GraspBehaviourOutput out_;
  // Lift and Hold: the squeeze offsets' common shift frozen at Lift's start; the load at Hold's
  // start; where the object sat in the hands at the grip and at the last slip
  Eigen::Vector3d common_offset_ = Eigen::Vector3d::Zero(), hold_load_ = Eigen::Vector3d::Zero();
  bool gripped_ = false, loaded_ = false, walking_ = false, place_loaded_ = false, led_ = false;
  Eigen::Vector3d place_load_ = Eigen::Vector3d::Zero(), place_net_ = Eigen::Vector3d::Zero();  // Place's reference, filtered reading [N]
  Eigen::Vector3d held_net_ = Eigen::Vector3d::Zero();  // Hold's net force on the object, low-passed [N]
  std::array<Eigen::Vector3d, 2> squeeze_force_{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // low-passed [N]
  bool squeeze_read_ = false;  // squeeze_force_ holds a reading (else the next one is taken as it is)
  double pulled_for_ = 0.0;  // how long the pull has been beyond max_pull [s]
  Eigen::Vector3d grip_offset_ = Eigen::Vector3d::Zero(), slip_anchor_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d grip_rotation_ = Eigen::Matrix3d::Identity(), slip_rotation_ = Eigen::Matrix3d::Identity();  // hand_R_object
};

}  // namespace dshumanoid
