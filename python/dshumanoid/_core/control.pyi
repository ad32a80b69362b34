# The grasp controller of issue 5 (bindings/bind_control.cpp, cpp/include/dshumanoid/control/controller.hpp).
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .collision import CollisionModel
from .model import RobotModel

class GraspControllerSettings:
    """Parameters of GraspController; defaults in controller.hpp."""
    def __init__(self) -> None:
        """The defaults of controller.hpp (GraspControllerSettings().to_yaml() lists them)."""
    dt: float
    """control period [s] (0.005)"""
    ik_iterations: int
    """Gauss-Newton iterations of the control IK per tick, from the last command (1)"""
    feasibility_iterations: int
    """reachability IK iterations per check, warm-started from the last check's posture (1)"""
    check_period: float
    """reachability check period [s] (0.02; 0: every 2nd tick); the tick after a check evaluates its posture"""
    reach_tolerance: float
    """hand position error still reachable [m] (0.02; x2 while reachable: hysteresis)"""
    reach_orientation_tolerance: float
    """[rad] (0.3)"""
    approach_tolerance: float
    """hands this close to the offset grasp points: start closing [m] (0.03)"""
    grasp_time: float
    """squeeze this long before lifting [s] (2)"""
    lift_height: float
    """[m] (0.10)"""
    lift_duration: float
    """[s] (2)"""
    release_time: float
    """[s] (1)"""
    auto_grasp: bool
    """grasp whenever the object is reachable; False: wait for request_grasp() (True)"""
    auto_lift: bool
    """lift after grasp_time of squeezing; False: wait for request_lift() (True)"""
    collision_check: bool
    """self-collision check of every command; needs the CollisionModel (True)"""
    collision_hold_chains: bool
    """walking, a result in collision: the joints between each colliding pair's bodies go back to the last
    command's and the rest (the legs) is taken; False: the whole command is held (True)"""
    ik_collision_distance: float
    """control IK, with a collision model: pairs nearer than this are kept apart by QP rows [m] (0: off) (0.02)"""
    ik_collision_margin: float
    """control IK: ... at least this far apart [m], below ik_collision_distance (0.005)"""
    box_size: NDArray[np.float64]
    """edge lengths of the grasped box [m]"""
    approach_offset: float
    """[m] (0.05)"""
    hand_drop: float
    """the hand frames this far below the grasped faces' centres (where the palm touches) [m] (0)"""
    support_clearance: float
    """the hand frames at least this far above the object's lowest point (caps hand_drop) [m] (0)"""
    closing_rate: float
    """[1/s] (5)"""
    sync_rate: float
    """natural frequency of tau_x [1/s] (4)"""
    F_max: float
    """desired squeeze [N] (15)"""
    k_F: float
    """force-tracking gain [m/(N s)] (0.005)"""
    k_G: float
    """[1/s] (2)"""
    max_offset: float
    """[m] (0.2)"""
    hold_admittance: float
    """Hold: the hold pose moves at this rate per newton of external pull [m/(N s)] (0.02)"""
    hold_deadband: float
    """external pull below this is not a pull [N] (3)"""
    max_pull: float
    """Hold: a pull (or push) beyond this for pull_time takes the object: release rather than be pulled over [N] (25)"""
    pull_time: float
    """Hold: the pull beyond max_pull must last this long to take the object (a knock is not a take) [s] (0.1)"""
    follow_lag: float
    """Hold: the commanded hands this far behind the hold's targets: the hold pose yields no further that way [m] (0.04)"""
    max_speed: float
    """Hold: the hold pose's speed limit; a faster pull grows until max_pull [m/s] (0.25)"""
    max_bow: float
    """Hold: led so far that the command bows the pelvis forward this much: the object is taken, release [rad]
    (0.2)"""
    servo_stiffness: float
    """the joints' position-servo stiffness [N.m/rad]: the command adds the static torques of the torso and arm
    joints at the measured posture over it, so those servos do not sag (0: off) (0)"""
    servo_damping: float
    """the servos' damping on the joint velocity [N.m.s/rad] (a position actuator's kv): the command leads by
    servo_damping / servo_stiffness times its own velocity, so the servos do not lag (0: off) (0)"""
    slip_distance: float
    """object motion relative to the measured hands that raises the squeeze [m] (0.01)"""
    slip_gain: float
    """F_d multiplier per slip_distance slipped [-] (1.25)"""
    max_squeeze: float
    """the squeeze a slip may raise F_d to [N] (40)"""
    slip_angle: float
    """object rotation relative to the measured hands that raises the squeeze [rad] (0.05)"""
    lost_distance: float
    """slip that loses the object at max_squeeze (twice that below it): release, stand [m] (0.05)"""
    lost_angle: float
    """rotation in the grip that loses the object at max_squeeze (twice that below it): release, stand [rad] (0.35)"""
    place_speed: float
    """Place: the hold pose goes down this fast [m/s] (0.05)"""
    place_depth: float
    """Place: at most this far below where it began, then it lets go [m] (0.25)"""
    place_share: float
    """Place: set down once a support carries this share of the held (vertical) load [-] (0.5)"""
    place_reach: float
    """Place at a point (request_place(at)): the object moved level toward it at most this far [m] (0.08)"""
    place_level_rate: float
    """Place turns the object's tilt (its axis nearest the vertical) back first, at this rate (0: not) [rad/s] (0.5)"""
    step_time: float
    """Walk: step period [s] (0.4)"""
    swing_height: float
    """Walk: foot lift [m] (0.03)"""
    sideways_lift: float
    """Walk: the feet lift at least this share of a step's sideways travel 2 |vy| T (walking sideways the body rolls with the step) [m/m] (0.4)"""
    com_lead: float
    """Walk: the CoM target leads the 3LP's by this times the step's forward velocity [m per m/s = s] (0.05)"""
    trunk_tilt_gain: float
    """Walk: the pelvis and torso targets turn against the measured base tilt (roll, pitch) by this share [-] (1.0)"""
    swing_level_gain: float
    """Walk: the swing foot's orientation target turns against the measured base tilt by this share, faded by the lift, so its sole stays level [-] (1.0)"""
    walk_speed_limits: NDArray[np.float64]
    """Walk: |vx|, |vy| [m/s] and |yaw rate| [rad/s] a request saturates at (3,) ((0.3, 0.3, 1.0))"""
    walk_velocity_rate: NDArray[np.float64]
    """Walk: first-order approach of the requested (vx, vy, yaw rate), once per step (3,) [1/s] ((0.5, 1, 2))"""
    footstep_feedback: bool
    """Walk: time-projection footstep feedback from the state estimate (True)"""
    max_footstep_adjustment: float
    """Walk: the feedback K e clipped per axis [m] (0.1)"""
    feedback_after_steps: int
    """Walk: steps walked before the feedback is on (2)"""
    walk_start_steps: int
    """Walk: steps over which the sway and the lift ramp up from standing (2)"""
    walk_stop_steps: int
    """Walk: steps over which they ramp down to standing (2)"""
    step_width: float
    """Walk: lateral distance of the feet [m] (0: as they stand)"""
    swing_weight: float
    """Walk: IK weight of the soft swing-foot task (10)"""
    error_bias_rate: float
    """Walk: the CoM error's recurring part per phase and stance side is learnt as a running mean with this
    weight per update and taken off the feedback's error (0: off, the error against the 3LP alone) (0.05)"""
    feedback_deadband: float
    """Walk: the landing moves by the footstep feedback's change beyond this per axis (the stance ankle holds
    smaller errors) [m] (0.03)"""
    walk_compliance: float
    """Walk, the damper: this fraction of the CoM velocity error's mean over a lifted step (beyond
    walk_compliance_deadband) joins the next step's velocity: a push or a pull is walked along (0: off) (0.5)"""
    walk_compliance_deadband: float
    """Walk: the damper's deadband on the step's mean CoM velocity error [m/s] (0.03)"""
    walk_landing_correction_rate: float
    """Walk: where a foot lands against its commanded place (measured at touch-down) is learnt per foot with
    this gain per landing and taken off its next landings (0: off) (0.3)"""
    @staticmethod
    def from_yaml(path: str) -> GraspControllerSettings:
        """Settings from a YAML file: one flat mapping whose keys are these attribute names (box_size a
        list of 3 numbers); missing keys keep the defaults above; an empty file gives the defaults.
        ValueError naming the key on an unknown key, a wrong type or a non-finite number."""
    @staticmethod
    def from_yaml_string(text: str) -> GraspControllerSettings:
        """As from_yaml, from a YAML string."""
    def to_yaml(self) -> str:
        """All the settings as YAML (GraspControllerSettings().to_yaml(): the documented defaults)."""

class LimbDescription:
    frame: str
    """task frame (sole, palm)"""
    ft_sensor: str
    """name of its F/T sensor: the key prefix of <ft_sensor>_wrench in the sensors (iCub: l_ankle)"""
    ft_frame: str
    """frame the F/T sensor reads in"""

class RobotDescription:
    """Frames and sensors the controller uses (YAML: dshumanoid/data/robots/icub.yaml); default: the iCub."""
    def __init__(self) -> None: ...
    @staticmethod
    def from_yaml(path: str) -> RobotDescription: ...
    @staticmethod
    def from_yaml_string(text: str) -> RobotDescription:
        """From YAML text (keys as in icub.yaml; keys left out keep the iCub defaults); ValueError naming the
        key on a bad entry."""
    def check(self, model: RobotModel) -> None: ...
    name: str
    """robot name (iCub)"""
    base_frame: str
    """the floating-base frame: the URDF root link (root_link)"""
    base_forward: NDArray[np.float64]
    """facing direction of the robot in base_frame axes, a horizontal unit vector (3,) (iCub: (-1, 0, 0))"""
    imu_frame: str
    """frame the IMU reads world_R_imu and the gyro in (root_link)"""
    pelvis_frame: str
    """frame of the pelvis orientation task (root_link)"""
    torso_frame: str
    """frame of the torso orientation task (chest)"""
    head_frame: str
    """frame of the head orientation task (head)"""
    feet: tuple[LimbDescription, LimbDescription]
    """(left, right) feet as LimbDescription: sole frame, ankle F/T sensor and its frame"""
    hands: tuple[LimbDescription, LimbDescription]
    """(left, right) hands as LimbDescription: palm frame, wrist F/T sensor and its frame"""

class ForceTorque:
    """A six-axis F/T reading in its sensor frame: the distal side's wrench on the proximal side."""
    def __init__(self) -> None:
        """Zero force and torque."""
    force: NDArray[np.float64]
    """(3,) [N]"""
    torque: NDArray[np.float64]
    """(3,) [N.m], about the sensor origin"""

class RobotSensors:
    """One tick's sensor readings, typed (control/controller.hpp), in the sensor world. Its arrays
    read as read-only views; assign a whole array to change one (s.q = q)."""
    def __init__(self) -> None:
        """Zeros, identity quaternions, empty q and dq."""
    @staticmethod
    def from_dict(sensors: Mapping[str, ArrayLike], description: RobotDescription | None = None) -> RobotSensors:
        """The readings of a sensor dict (a sim RobotPort's read_sensors(); keys as GraspController.step), the
        F/T sensors picked by the description's names (default: the iCub's l_ankle, r_ankle, l_wrist,
        r_wrist). ValueError naming a missing or malformed key."""
    time: float
    """instant of the readings [s]"""
    q: NDArray[np.float64]
    """joint positions (njoints, model order) [rad]"""
    dq: NDArray[np.float64]
    """joint velocities (njoints) [rad/s]"""
    imu_quat: NDArray[np.float64]
    """world_R_imu (w, x, y, z)"""
    imu_gyro: NDArray[np.float64]
    """angular velocity, IMU axes (3,) [rad/s]"""
    foot_force: NDArray[np.float64]
    """ankle F/T forces (2, 3) rows left, right, each in its sensor frame [N] (a copy; assign to change)"""
    foot_torque: NDArray[np.float64]
    """ankle F/T torques (2, 3) [N.m] (a copy; assign to change)"""
    hand_force: NDArray[np.float64]
    """wrist F/T forces (2, 3) rows left, right, each in its sensor frame [N] (a copy; assign to change)"""
    hand_torque: NDArray[np.float64]
    """wrist F/T torques (2, 3) [N.m] (a copy; assign to change)"""
    base_pos: NDArray[np.float64]
    """base position (3,) [m]: the localisation fix, first tick only"""
    base_quat: NDArray[np.float64]
    """base orientation (w, x, y, z), first tick only"""
    object_pos: NDArray[np.float64]
    """the object's centre (3,) [m]"""
    object_quat: NDArray[np.float64]
    """the object's orientation (w, x, y, z)"""
    object_lin_vel: NDArray[np.float64]
    """the object's velocity (3,) [m/s]"""
    object_ang_vel: NDArray[np.float64]
    """the object's angular velocity (3,), world [rad/s]"""

class JointCommand:
    """One tick's output (control/controller.hpp): joint position targets and why they are what
    they are. NumPy takes it as its position array: np.asarray(command), and a sim
    RobotPort's write_joint_targets(command)."""
    @property
    def time(self) -> float:
        """of the sensors it answers [s]"""
    @property
    def position(self) -> NDArray[np.float64]:
        """joint targets (njoints, model order) [rad], never NaN (a copy)"""
    @property
    def status(self) -> str:
        """tracking (the IK's new posture), ik_failed, collision or error (the last safe command kept), chains_held
        (walking, in self-collision: the colliding chains kept, the rest the IK's; collision_hold_chains)"""
    @property
    def held(self) -> bool:
        """True when the last safe command was kept"""
    def __array__(self, dtype: object = None, copy: object = None) -> NDArray[np.float64]:
        """The joint targets as a NumPy array (always a fresh one)."""
    def __len__(self) -> int:
        """njoints"""

class SensorLayout:
    """Where each RobotSensors field sits in one flat reading array (MuJoCo's sensordata) and where each
    joint target goes in a flat command array (MuJoCo's ctrl): 0-based indices, for
    GraspController.step_flat (control/sensor_layout.hpp). A sim RobotPort builds one:
    port.sensor_layout(model). Object fields -1: no object (pose NaN, velocities zero)."""
    def __init__(self) -> None: ...
    q: list[int]
    """(njoints) indices of the joint positions, model joint order"""
    dq: list[int]
    """(njoints) indices of the joint velocities"""
    imu_quat: list[int]
    """4 indices (w, x, y, z)"""
    imu_gyro: list[int]
    """3 indices"""
    foot_ft: list[list[int]]
    """(left, right) x 6 indices: force x y z, torque x y z"""
    hand_ft: list[list[int]]
    """(left, right) x 6 indices: force x y z, torque x y z"""
    wrench_sign: float
    """1 or -1 (MuJoCo's force/torque sensors give the parent's wrench on the child: -1)"""
    base_pos: list[int]
    """3 indices"""
    base_quat: list[int]
    """4 indices"""
    object_pos: list[int]
    """3 indices, or all -1"""
    object_quat: list[int]
    """4 indices, or all -1"""
    object_lin_vel: list[int]
    """3 indices, or all -1"""
    object_ang_vel: list[int]
    """3 indices, or all -1"""
    command_index: list[int]
    """(njoints) command-array index of each joint's target"""
    command_lo: NDArray[np.float64]
    """(njoints) lower clip of the targets [rad]"""
    command_hi: NDArray[np.float64]
    """(njoints) upper clip of the targets [rad]"""
    def validate(self, njoints: int, reading_size: int, command_size: int) -> None:
        """ValueError naming the field, entry and value of an index outside the arrays' sizes, or a size mismatch."""
    def read(self, readings: ArrayLike, time: float) -> RobotSensors:
        """The RobotSensors these readings give (time [s]); what step_flat passes to the tick."""

class GraspController:
    """The controller: one staged tick per step(sensors) (validate, estimate, feasibility, supervise,
    behaviours, ik, gate, command); supervisor regions locomotion {stand, walk} x manipulation
    {idle, approach, grasp, lift, hold, release}."""
    def __init__(self, model: RobotModel, q_standing: ArrayLike, feet: Sequence[tuple[str, ArrayLike]],
                 collision: CollisionModel | None = None, settings: GraspControllerSettings | None = None,
                 description: RobotDescription | None = None) -> None: ...
    @property
    def settings(self) -> GraspControllerSettings:
        """The GraspControllerSettings it was built with."""
    @property
    def description(self) -> RobotDescription:
        """The RobotDescription it was built with (frames and sensors)."""
    @property
    def model(self) -> RobotModel:
        """The RobotModel it runs on (its joint order is the command's)."""
    def step_flat(self, readings: NDArray[np.float64], time: float, layout: SensorLayout,
                  commands: NDArray[np.float64]) -> str:
        """One tick from a flat reading array straight into a flat command array, with no sensor dict:
        readings (k,) float64 (MuJoCo's data.sensordata), time [s] of the readings, layout a SensorLayout
        (port.sensor_layout(model)), commands (m,) float64 written in place at layout.command_index, clipped
        (MuJoCo's data.ctrl; other entries untouched). Returns the command status (str); the command is
        also in joint_command. The same tick as step(port.read_sensors()). ValueError on a bad layout
        (the field, entry and value), a wrong dtype (no silent copy: the commands must be the array itself)."""
    def step(self, sensors: Mapping[str, ArrayLike] | RobotSensors) -> JointCommand:
        """sensors: a RobotSensors, or a dict with time, q, dq (njoints), imu_quat (w,x,y,z), imu_gyro,
        <ft_sensor>_wrench of the description's feet and hands (sensor frame), base_pos, base_quat (first
        tick: the localisation fix), object_pos, object_quat, object_lin_vel, object_ang_vel (optional; as a sim
        RobotPort's read_sensors()). Returns the JointCommand (position: the joint targets (njoints,) [rad], never
        NaN; NumPy takes it as that array). ValueError on bad input."""
    def reset(self) -> None:
        """Back to stand x idle at the standing posture; the sensor-to-controller world transform is taken again
        at the next tick."""
    def request_grasp(self) -> None:
        """Ask for a grasp (settings.auto_grasp False, or after a failed grasp): taken once the object is
        reachable; cleared on entering approach."""
    def request_lift(self) -> None:
        """Ask for the lift (settings.auto_lift False): taken after grasp_time of squeezing; cleared on entering
        lift."""
    def request_release(self) -> None:
        """Ask to let go: approach returns to idle, grasp, lift and hold go to release (the hands open); cleared
        on entering idle or release."""
    def request_place(self, at: NDArray[np.float64] | None = None) -> None:
        """Set the held object down: from hold (standing) the hands go down at settings.place_speed until a
        support carries settings.place_share of the load they held (or settings.place_depth), then release.
        at: (2,) x, y [m] in the sensors' world (as RobotSensors.object_pos): first the object moves level
        toward it, at most settings.place_reach. ValueError when not finite. Cleared on entering release or
        idle."""
    def request_walk(self, vx: float, vy: float = 0.0, yaw_rate: float = 0.0) -> None:
        """Walk at (vx, vy) [m/s] in the robot's axes (x forward, y left), turning at yaw_rate [rad/s], each
        saturated at settings.walk_speed_limits. From stand (manipulation idle or hold) the walk starts stepping in
        place, then approaches the velocity; while walking it sets a new velocity. ValueError when not finite."""
    def request_stop(self) -> None:
        """Stop walking: the velocity decays, the steps ramp down, the feet come together, then stand."""
    def request_walk_to(self, x: float, y: float, heading: float = 0.0, *, gain: float = 1.0, max_speed: float = 0.1,
                        heading_gain: float = 2.0, max_turn_rate: float = 0.5, arrive_radius: float = 0.05, heading_tolerance: float = 0.1,
                        face_motion: bool = True) -> None:
        """Walk the CoM to (x, y) [m] (controller world) and turn to `heading` [rad] through the walk-DS (facing its
        motion on the way, or `heading` all the way when face_motion is False); stops there. request_walk / request_stop end it. ValueError naming a bad argument."""
    def request_guided_walk(self, *, gain: float = 3.0, deadband: float = 0.01, turn_gain: float = 1.0,
                            average_time: float = 0.8, arm_compliance: float = 0.008, arm_force_deadband: float = 1.0,
                            arm_time_constant: float = 0.3, max_arm_offset: float = 0.08) -> None:
        """Guided walking: the hands' displacement from their hold pose beyond `deadband` [m] times `gain` [1/s]
        is the walk velocity; the robot turns toward the pull at turn_gain [1/s] per rad (at most +-pi/2 rad, scaled
        by the requested speed's share of the forward limit; a pull from more than 135 deg behind is walked backwards
        without a turn). The idle arms yield to the pull:
        arm_compliance [m/N] of hand offset per newton of horizontal wrist force beyond arm_force_deadband [N],
        first order in arm_time_constant [s], at most max_arm_offset [m]. ValueError naming a bad argument."""
    @property
    def walk_command_mode(self) -> str:
        """what drives the walk: manual (request_walk), walk_to, guided"""
    @property
    def walk_state(self) -> str:
        """walk behaviour state: idle, start, walk, stiff or stop"""
    @property
    def phase(self) -> str:
        """manipulation state: idle, approach, grasp, lift, hold, place or release"""
    @property
    def locomotion(self) -> str:
        """locomotion state: stand or walk"""
    @property
    def transitions(self) -> list[tuple[str, str, str, str]]:
        """the supervisor's tables: (region, from, guard name, to)"""
    @property
    def joint_command(self) -> JointCommand:
        """the last tick's JointCommand (a copy)"""
    @property
    def command(self) -> NDArray[np.float64]:
        """commanded configuration (nq), controller world"""
    @property
    def standing(self) -> NDArray[np.float64]:
        """the standing configuration q_standing (nq) it was built with"""
    @property
    def world_transform(self) -> NDArray[np.float64]:
        """(4, 4) sensor world -> controller world"""
    @property
    def tick_seconds(self) -> NDArray[np.float64]:
        """(9,) [s] the last tick's duration, then its stages': validate, estimate, feasibility,
        supervise, behaviours, ik, gate, command (info()'s seconds and stage_seconds, no dict built)"""
    def info(self) -> dict[str, Any]:
        """ControllerData of the last tick: phase, locomotion, reachable, collision, chains_held (walking: only the colliding chains kept), ik_failed, tau_x,
        tau_x_dot, tau_q, desired_hand_pos, grasp_points, hand_target, commanded_hand_pos,
        desired_force, measured_force ((2, 3), rows left/right), hand_orientation_error (2,), forward,
        com, com_margin, measured_com, measured_com_margin, estimated_base_pos, estimated_base_quat,
        estimated_com_velocity, contact, virtual_object, object ({pos, quat}), reach_position_error,
        reach_balanced, reach_collision_free, measured_hand_pos ((2, 3), from the encoders), in Lift and
        Hold: external_force (the pull on the object beyond its load [N], Hold), slip (the object's motion
        relative to the measured hands since the grip [m]), slip_angle (its rotation in the grip [rad]),
        squeeze_limit (F_d's magnitude now [N]), lift_progress (0-1: the lift waits while a raised squeeze builds up), object_lost, object_taken (pulled beyond max_pull for pull_time), place_descent (how far place went down [m]), placed (set down on a support); place_shift (3,) (the level move toward request_place's point, clipped at place_reach [m]); place_level (3,) (the object's tilt Place turns back, a world rotation vector [rad]); place_requested (a request_place not yet taken or cleared); set_down (placed since the last request_grasp: auto_grasp waits for it); relocalised (3,) (the last stop's correction of the controller world to the measured feet: x, y [m], yaw [rad]); settled_for (how long the measured CoM has moved slower than 0.03 m/s: a walk starts after 0.3 s of it [s]); commanded_bow (the command's forward pitch of the pelvis from standing [rad]);
        grasp_failed (the object slipped out and was released: auto_grasp waits for request_grasp()); release_reason (why the hands
        last let go: '' before a release and from each Approach, 'set_down', 'requested', 'unreachable', 'object_lost',
        'object_taken', 'led_too_far' or 'hold_lag'); seconds (the tick [s]), stage_seconds ({stage: [s]},
        each on its own clock), error."""


class EstimatorSettings:
    """Settings of StateEstimator (defaults: the iCub)."""
    def __init__(self) -> None:
        """Defaults: the iCub (imu_frame root_link, foot_frames l_sole/r_sole, foot_ft_frames l_foot/r_foot,
        contact_on 40 N, contact_off 20 N)."""
    imu_frame: str
    foot_frames: tuple[str, str]
    foot_ft_frames: tuple[str, str]
    contact_on: float   # [N]
    contact_off: float  # [N]


class StateEstimator:
    """Floating-base estimate from stance-leg kinematics (contacts from the ankle F/T sensors) and the IMU."""
    def __init__(self, model: Any, settings: EstimatorSettings | None = None) -> None:
        """model must outlive the estimator (kept alive); settings: EstimatorSettings (None: the iCub defaults).
        ValueError naming the setting for a frame the model lacks or contact_on <= contact_off."""
    def reset(self, q: ArrayLike) -> None:
        """Start over from configuration q (nq,): the localisation fix."""
    def update(self, sensors: dict[str, Any], foot_ft_sensors: tuple[str, str] = ("l_ankle", "r_ankle")) -> dict[str, Any]:
        """sensors: time, q, dq, imu_quat, imu_gyro and <foot_ft_sensors[i]>_wrench (the feet's F/T, sensor
        frame). Returns q (nq,), v (nv,), base_pos, base_quat, base_lin_vel, base_ang_vel, com, com_velocity,
        contact, normal_force, anchors (2, 3), contact_switches."""
