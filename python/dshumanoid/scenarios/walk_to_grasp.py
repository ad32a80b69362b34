"""`dshumanoid run walk-to-grasp` (issue 15 part 1, the paper's Fig. 4): a box on a table out of reach, at
any bearing; the iCub walks (walk-DS) to a pre-grasp stance in front of it, facing it, stops, grasps and
lifts it (the grasp behaviour, auto_grasp once the reach check says reachable), steps back, walks holding it
to a second table, sets it down (Place: lowered until the table carries it), lets go and steps away. A person
may move the box along its table once (MoveObject, a force-limited grip, no weld) while the robot walks or
reaches: the stance is re-planned from the box as the robot senses it; a reach under way follows the box or
gives up (the controller's own reach check), and the robot walks again.

The mission (`Mission`) is a sequencer over the controller's requests (request_walk_to, request_walk,
request_place) that reads only what the controller senses (its info(): the object's pose, the estimated CoM
and heading, its states). Success is read from MuJoCo: the box lifted clear of the pick table, at the end at
rest on the drop table within PLACE_TOL_M of the drop point and touching no robot body, set down (the drop table
carried SET_DOWN_SHARE of its weight while the hands still touched it: not let fall onto it), no fall;
place_depth_m: the box's end beyond the drop point along the drop table's depth (negative: toward its near edge,
0.08 m from the drop point).

    log, m = run(draw_layout(seed))     # m["success"], m["failure_mode"], m["place_error_m"], m["grasped_s"]
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import models
from ..sim.actors import MoveObject
from .grasp import BOX_SIZE, TABLE_HEIGHT
from .walk import BASE_MIN_Z_M, TILT_MAX_RAD   # fallen: base tilt beyond, or root_link below

BOX = "box"
PICK_TABLE, DROP_TABLE = "pick_table", "drop_table"
BOX_MASS = 0.5
BOX_CONTACT_S = 0.005     # the box's contact time constant (BoxSpec.contact_time_constant): at MuJoCo's 0.02 s
                          # the squeezed box crept 5 cm forward-down through the hands in 8 s of walking and fell
REACH_X_M = 0.31          # the box's centre ahead of the base where the grasp scenario grasps it [m]
TABLE_DEPTH_M = 0.34      # along the robot's approach [m]; the box 0.09 m in front of its centre (the grasp scenario's)
PICK_TABLE_LENGTH_M = 2.4  # across: room for the person's move along it [m]
DROP_TABLE_LENGTH_M = 0.8
PLACE_TOL_M = 0.10        # the box's centre within this of the drop point (xy) [m]
SET_DOWN_SHARE = 0.3      # the drop table carrying this share of the box's weight while the hands touch it: set down
LIFT_CLEAR_M = 0.03       # the box this far above its resting height, off the pick table: picked [m]
REPLAN_M = 0.05           # the sensed box this far from where the stance was planned: plan again [m]
TURN_FIRST_M, TURN_FIRST_RAD = 0.15, 0.3   # a target this far and off the heading: turn in place first [m, rad]
TURN_ARRIVE_M = 0.15      # ... within this of the spot [m]
PRE_STANCE_M = 0.35       # the approach's first point this far behind the stance (the CoM 0.6 m from the table) [m]
CORRIDOR_SIDE_M, CORRIDOR_SLOPE = 0.10, 0.5   # the approach corridor: beside the stance at most max(0.1 m, 0.5 x behind)
NEAR_TABLE_M = 0.6        # the box this near (from the CoM) when it has to be planned again: step back first [m]
UNREACHABLE_S = 1.5       # standing idle this long with the box out of reach: walk to a new stance [s]
STANCE_BACK_M = 0.02      # the stance this much farther than the grasp scenario's (the walk stops within ~2 cm;
                          # 2 cm closer, the reach check's posture was in self-collision) [m]
RETREAT = (-0.1, 2.5)     # step back before walking with the box: (vx [m/s], duration [s])
SETTLE_S = 1.5            # then stopped, at least this long before turning toward the drop table [s]
PLACE_SETTLE_S = 1.0      # at the drop table, stopped this long before setting the box down: asked at the stop, the
                          # wrists still rang from it and read the table's support 5 cm above it (trial 87) [s]
WALK_AWAY = (-0.1, 2.5)   # and after setting it down
HANDS_CLEAR = (0.2, 4.0)  # ... once both hands are this far from the box's centre [m], or this long after letting go [s]
WALK_TO = dict(gain=0.5, heading_gain=1.0, heading_tolerance=0.08, max_speed=0.12)
# sideways at most 0.05 m/s (as guided walking): the walk-DS's sideways share at the walk's 0.15 m/s limit, with a
# 0.5 rad/s turn and the box in the hands, tipped the robot over (sideways 0.15 m/s fell alone then: docs/walking.md);
# turns at most 0.2 rad/s: at 0.5 rad/s the test's carry fell in its turn (with the slip check on the sensors' base);
# at 0.3 rad/s, turning in place with the box toward a drop table behind, the base tilt grew after ~6 s and the robot
# fell (campaign seed 8, trial 15): 71 of 100 trials (seed 8) at 0.3 rad/s, 18 fell; 83 at 0.2, 11 fell (seed 7,
# on which 0.3 was tuned: 56 of the first 62 at 0.3, 46 at 0.2);
# the walk's tilt answers off (com_lead, trunk_tilt_gain, swing_level_gain: docs/walking.md, "The body's tilt
# answered"): campaign seed 7, 40 trials: 21 of 40 with them, 25-27 with them off while carrying, 31 without
SETTINGS = dict(walk_velocity_rate=(2.0, 2.0, 2.0), walk_speed_limits=(0.15, 0.05, 0.2), com_lead=0.0, trunk_tilt_gain=0.0,
                swing_level_gain=0.0)
DEMO_S = 70.0

FAILURE_MODES = {
    "fell": "the robot fell (base tilt > 0.3 rad or below 0.4 m)",
    "not_picked": "the box never rose clear of the pick table",
    "dropped": "the box fell to the floor",
    "not_placed": "the box is not resting on the drop table at the end",
    "missed_drop": f"the box rests on the drop table more than {PLACE_TOL_M} m from the drop point",
    "not_set_down": "the box fell onto the drop table: the table never carried it while the hands still held it",
    "still_held": "the box still touches the robot at the end",
    "diverged": "the simulation diverged",
}


@dataclass
class Layout:
    """Where things are (MuJoCo world; the robot starts at the origin facing +x).

    distance [m] and bearing [rad]: the box from the robot's start; the pick table faces the robot (its depth
    along the bearing); drop_distance, drop_bearing: the drop point, the drop table facing the origin;
    move_t [s] (None: no move), move_along [m]: a person slides the box along its table by that much in
    move_s seconds.
    """

    distance: float = 1.2
    bearing: float = 0.5
    drop_distance: float = 1.2
    drop_bearing: float = -1.6
    move_t: float | None = None
    move_along: float = 0.0
    move_s: float = 3.0

    def box_start(self) -> np.ndarray:
        u = np.array([math.cos(self.bearing), math.sin(self.bearing)])
        return np.array([*(self.distance * u), TABLE_HEIGHT + BOX_SIZE[2] / 2])

    def move_target(self) -> np.ndarray:
        across = np.array([-math.sin(self.bearing), math.cos(self.bearing), 0.0])
        return self.box_start() + self.move_along * across

    def drop_point(self) -> np.ndarray:
        u = np.array([math.cos(self.drop_bearing), math.sin(self.drop_bearing)])
        return np.array([*(self.drop_distance * u), TABLE_HEIGHT + BOX_SIZE[2] / 2])


def draw_layout(seed: int, *, move: bool = True) -> Layout:
    """Trial `seed`: the box 0.5-2.5 m away at any bearing; the drop point 1.0-2.0 m away on the other side
    (bearing + 180 +- 60 deg); a move along the table by up to 1 m (either way) at 2-20 s (while the robot walks
    or reaches), unless `move` is False."""
    rng = np.random.default_rng(seed)
    d = float(rng.uniform(0.5, 2.5))
    b = float(rng.uniform(-math.pi, math.pi))
    dd = float(rng.uniform(1.0, 2.0))
    db = math.remainder(b + math.pi + float(rng.uniform(-math.pi / 3, math.pi / 3)), 2 * math.pi)
    t = float(rng.uniform(2.0, 20.0))
    along = float(rng.uniform(-1.0, 1.0))
    return Layout(d, b, dd, db, t if move else None, along if move else 0.0)


def make_world(layout: Layout):
    """The World: the iCub (walking settings) at the origin, the pick table with the box and the drop table."""
    from ..sim.icub_mujoco import IcubSimSettings
    from ..sim.scene import BoxSpec, TableSpec
    from ..sim.world import RobotPlacement, World, WorldSettings

    def table(name, point, yaw, length):
        u = np.array([math.cos(yaw), math.sin(yaw)])
        c = point[:2] + (REACH_X_M - 0.22) * u     # the box 0.09 m before the centre, as in the grasp scenario
        return TableSpec(center_xy=(float(c[0]), float(c[1])), top_size=(TABLE_DEPTH_M, length), height=TABLE_HEIGHT,
                         yaw=float(yaw), name=name)

    drop = layout.drop_point()
    tables = (table(PICK_TABLE, layout.box_start(), layout.bearing, PICK_TABLE_LENGTH_M),
              table(DROP_TABLE, drop, math.atan2(drop[1], drop[0]), DROP_TABLE_LENGTH_M))
    b = layout.bearing
    box = BoxSpec(BOX, tuple(float(v) for v in BOX_SIZE), BOX_MASS, tuple(float(v) for v in layout.box_start()),
                  quat=(math.cos(b / 2), 0.0, 0.0, math.sin(b / 2)), rgba=(0.85, 0.45, 0.1, 1.0),
                  contact_time_constant=BOX_CONTACT_S)
    robot = RobotPlacement("icub", "", (0.0, 0.0), 0.0, settings=IcubSimSettings.walking(), target_object=BOX)
    return World(WorldSettings(robots=(robot,), tables=tables, boxes=(box,), control_substeps=5))


def _yaw_of(q) -> float:
    w, x, y, z = (float(v) for v in q)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


class Mission:
    """The walk-to-grasp sequencer (module docstring), in the controller's world, on the controller's own
    readings. States: to_pick (walk to the stance, re-planned as the box moves) -> pick (the controller's
    approach, grasp, lift) -> retreat -> settle -> to_drop (a turn in place, then the walk) -> place -> walk_away
    -> done. `events`: (time, state)."""

    def __init__(self, ctrl, layout: Layout, reach_com_m: float):
        self.ctrl, self.layout = ctrl, layout
        self.reach_com_m = reach_com_m        # the box's distance ahead of the CoM at a grasp [m]
        self.state = "to_pick"
        self.events: list[tuple[float, str]] = []
        self.planned_for: np.ndarray | None = None   # the box's xy the stance was planned for (the fixed world)
        self.walking_to = False
        self.pending: list = []               # the legs after this one: (xy, heading), the sensors' fixed world
        self.backing: float | None = None     # stepping back since [s]
        self.backed = False
        self.leg_since = 0.0
        self.since = 0.0
        self.tries = 0
        self.stood_at: float | None = None    # standing idle since [s]
        self.let_go: float | None = None      # the box let go at [s]
        self.at_drop: float | None = None     # stopped at the drop table at [s]

    def _enter(self, t, state):
        self.state, self.since = state, t
        self.events.append((t, state))

    def _fixed(self, xy, heading=0.0):
        """A planar target (xy [m], heading [rad]) from the controller's world to the sensors' fixed one (the
        controller moves its world, planar, at every stop)."""
        T = np.asarray(self.ctrl.world_transform)
        return T[:2, :2].T @ (xy - T[:2, 3]), heading - math.atan2(T[1, 0], T[0, 0])

    def _controller(self, xy, heading=0.0):
        """The inverse of _fixed, with the controller's world as it is now."""
        T = np.asarray(self.ctrl.world_transform)
        return T[:2, :2] @ xy + T[:2, 3], heading + math.atan2(T[1, 0], T[0, 0])

    def _stance(self, box_x, box_q, com):
        """The CoM target and heading to grasp the box at box_x from a robot whose CoM is at com (xy): along the
        box's x axis, from its side nearer the robot."""
        yaw = _yaw_of(box_q)
        u = np.array([math.cos(yaw), math.sin(yaw)])
        if u @ (box_x[:2] - com) < 0:   # face the box's side nearer the robot
            u = -u
        return box_x[:2] - (self.reach_com_m + STANCE_BACK_M) * u, math.atan2(u[1], u[0])

    def _approach(self, t, box_x, box_q, com):
        """Walk to the stance for the box at box_x from com (xy); from outside its approach corridor (beside the
        stance, or nearer the table than it) by a point PRE_STANCE_M farther back first: walked straight at the
        stance along the table (after the person's move), the hand and then the thigh met the table's edge and the
        robot fell (campaign seed 7, trials 2 and 8)."""
        xy, h = self._stance(box_x, box_q, com)
        u = np.array([math.cos(h), math.sin(h)])
        back = float(-(com - xy) @ u)                              # behind the stance, along the approach [m]
        side = abs(float((com - xy) @ np.array([-u[1], u[0]])))    # beside it [m]
        if back < -CORRIDOR_SIDE_M or side > max(CORRIDOR_SIDE_M, CORRIDOR_SLOPE * back):
            self._walk_to(t, xy - PRE_STANCE_M * u, h, then=[(xy, h)])
        else:
            self._walk_to(t, xy, h)

    def _walk_to(self, t, xy, heading, turn_first: bool = True, then=()):
        """Walk to xy, heading, then to each (xy, heading) of `then`, all in the controller's world now; facing
        away from xy (and turn_first), turn in place toward it first (a turn while walking forward at the
        walk-DS's heading rate tipped the robot over with the box behind it at 4 s; turning first it fell later,
        at 26-35 s); with the box in the hands too (walking backward and sideways while turning toward the drop
        table, the robot fell: Mission.update, "settle")."""
        i = self.ctrl.info()
        com = np.asarray(i["measured_com"])[:2]
        yaw = math.atan2(i["forward"][1], i["forward"][0])
        d = np.asarray(xy, float) - com
        b = math.atan2(d[1], d[0])
        # the later legs kept in the sensors' fixed world: each stop moves the controller's world
        # (relocalisation; 0.45 m after a 50 s walk) and a target kept in it then lies elsewhere
        self.pending = [self._fixed(np.asarray(p, float), float(h)) for p, h in then]
        kw = WALK_TO
        if turn_first and np.linalg.norm(d) > TURN_FIRST_M and abs(math.remainder(b - yaw, 2 * math.pi)) > TURN_FIRST_RAD:
            self.pending.insert(0, self._fixed(np.asarray(xy, float), float(heading)))
            # turning in place, the CoM sways 3 cm: outside a 5 cm radius the walk-DS walked back to the spot,
            # turning toward that motion, and the heading swung +-0.7 rad
            xy, heading, kw = com, b, {**WALK_TO, "arrive_radius": TURN_ARRIVE_M}
        self.ctrl.request_walk_to(float(xy[0]), float(xy[1]), float(heading), **kw)
        self.walking_to = True
        self.leg_since = t

    def _arrived(self, t, i) -> bool:
        """The walk's leg is done (standing again); a pending leg is started instead."""
        if not (self.walking_to and i["locomotion"] == "stand" and
                (i["walk_command_mode"] == "manual" or i["walk_arrived"]) and t - self.leg_since > 1.0):
            return False
        if self.pending:
            legs = [self._controller(*leg) for leg in self.pending]
            self._walk_to(t, *legs[0], then=legs[1:])
            return False
        self.walking_to = False
        return True

    def update(self, t: float, i: dict) -> None:
        """One control period at t [s]; i: the controller's info() of this tick."""
        c = self.ctrl
        phase, loco = i["phase"], i["locomotion"]
        box_x, box_q = np.asarray(i["object"]["pos"]), np.asarray(i["object"]["quat"])
        if not self.events:
            self._enter(t, self.state)
        if self.state == "to_pick":
            if phase in ("lift", "hold"):
                self._enter(t, "pick")
                return
            reaching = phase in ("approach", "grasp")
            # the box as its sensor reads it (xy, the fixed world)
            sensed = self._fixed(box_x[:2])[0]
            moved = self.planned_for is None or np.linalg.norm(sensed - self.planned_for) > REPLAN_M
            if reaching:
                # the grasp tracks a moving box itself and gives up when it leaves the reach set (asked to let go
                # at a 5 cm move, the robot let go of boxes its own hands had pushed that far)
                return
            if loco != "stand":
                self.stood_at = None
            elif self.stood_at is None:
                self.stood_at = t
            if self.backing is not None:       # stepping back from the table before walking again
                if t - self.backing < RETREAT[1]:
                    return
                self.backing = None
                c.request_stop()
                return
            if loco == "stand" and not self.walking_to and phase == "idle":
                # standing: not reachable from here (the checks since the stop said so), or the box moved
                com = np.asarray(i["measured_com"])[:2]
                if moved and self.tries and np.linalg.norm(box_x[:2] - com) < NEAR_TABLE_M and not self.backed:
                    c.request_walk(RETREAT[0], 0.0, 0.0)   # the new stance may be along the table: not through it
                    self.backing, self.backed = t, True
                    return
                if moved or (self.stood_at is not None and t - self.stood_at > UNREACHABLE_S and not i["reachable"]):
                    self.backed = False
                    self.planned_for = sensed.copy()
                    self.tries += 1
                    self.since = t
                    self._approach(t, box_x, box_q, com)
            elif loco == "walk" and moved and self.walking_to:
                self.planned_for = sensed.copy()
                self._approach(t, box_x, box_q, np.asarray(i["measured_com"])[:2])   # a new target while walking
            self._arrived(t, i)               # there: the reach check decides from here
        elif self.state == "pick":
            if phase == "hold" and t - self.since > 1.0:
                c.request_walk(RETREAT[0], 0.0, 0.0)
                self._enter(t, "retreat")
            elif phase in ("idle", "release"):
                self._enter(t, "to_pick")    # lost it: start over
        elif self.state == "retreat":
            if t - self.since >= RETREAT[1]:
                c.request_stop()
                self._enter(t, "settle")
        elif self.state == "settle":
            # standing again, then turned in place toward the drop table before walking there: walked backward,
            # sideways and turning at once with the box (it is behind the robot), the robot fell in 15 of 100
            # campaign trials (seed 7), 4-6 s into that walk; stopped and turned first, none of 14 of them rerun
            if loco == "stand" and t - self.since >= SETTLE_S:
                p = self._controller(self.layout.drop_point()[:2])[0]   # where it is in the controller's world now
                com = np.asarray(i["measured_com"])
                h = math.atan2(p[1] - com[1], p[0] - com[0])
                # the held box's offset from the CoM, in the robot's axes, put over the drop point
                yaw = math.atan2(i["forward"][1], i["forward"][0])
                R = np.array([[math.cos(h - yaw), -math.sin(h - yaw)], [math.sin(h - yaw), math.cos(h - yaw)]])
                off = R @ (box_x[:2] - com[:2])
                self._walk_to(t, p[:2] - off, h)
                self._enter(t, "to_drop")
        elif self.state == "to_drop":
            if self.at_drop is None and self._arrived(t, i):
                self.at_drop = t
            if self.at_drop is not None and t - self.at_drop >= PLACE_SETTLE_S:
                # at the drop point: the walk stops within its 5 cm arrive radius, and a box set down 7 cm short
                # of it hung off the table's near edge and tipped off (campaign seed 7, 9 of 100 trials)
                c.request_place(np.asarray(self.layout.drop_point()[:2], float))
                self._enter(t, "place")
        elif self.state == "place":
            # stepped away once the hands have drawn back from the box (or after HANDS_CLEAR[1]): stepping back at
            # once, the sway brought an opening hand back against the box's side, which dragged it off the table's
            # edge (campaign seed 7, trial 10)
            if phase == "idle":
                if self.let_go is None:
                    self.let_go = t
                hands = np.asarray(i["measured_hand_pos"])
                clear = bool(np.all(np.linalg.norm(hands - box_x, axis=1) > HANDS_CLEAR[0]))
                if clear or t - self.let_go >= HANDS_CLEAR[1]:
                    c.request_walk(WALK_AWAY[0], 0.0, 0.0)
                    self._enter(t, "walk_away")
        elif self.state == "walk_away":
            if t - self.since >= WALK_AWAY[1]:
                c.request_stop()
                self._enter(t, "done")


@dataclass
class Log:
    t: list = field(default_factory=list)
    box: list = field(default_factory=list)        # MuJoCo [m]
    box_tilt: list = field(default_factory=list)   # [rad]
    base: list = field(default_factory=list)
    tilt: list = field(default_factory=list)
    com: list = field(default_factory=list)
    on_pick: list = field(default_factory=list)    # the pick table's vertical force on the box [N]
    on_drop: list = field(default_factory=list)
    touching_robot: list = field(default_factory=list)  # the box touches a robot body
    phase: list = field(default_factory=list)      # the controller's, for the plots
    locomotion: list = field(default_factory=list)
    mission: list = field(default_factory=list)


def run(layout: Layout | None = None, *, duration: float = DEMO_S, video: str | None = None, collision: bool = True,
        **settings):
    """Runs the mission for `layout` (default Layout()) up to `duration` [s] (it ends 2 s after the mission is
    done); (Log, metrics). settings: GraspControllerSettings overrides."""
    import time

    from ..sim.loop import run as run_loop
    from . import walk

    layout = layout or Layout()
    world = make_world(layout)
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    port = world.robot("icub")
    if tuple(port.joint_names) != tuple(model.joint_names):
        raise RuntimeError("MuJoCo and controller joint orders differ")
    s = {**SETTINGS, **settings}
    s["walk_velocity_rate"] = np.asarray(s["walk_velocity_rate"], float)
    s["walk_speed_limits"] = np.asarray(s["walk_speed_limits"], float)
    ctrl = walk.make_controller(model, q0, dt=world.control_dt, collision=collision,
                                sim=world.placement("icub").settings, **{**s, "auto_grasp": True})
    actors = []
    mover = None
    if layout.move_t is not None and layout.move_along != 0.0:
        mover = _MoveIfFree(BOX, layout.move_target(), layout.move_s, start=layout.move_t)
        actors.append(mover)
    com0 = world.robot_com("icub")
    reach_com = REACH_X_M - float(com0[0])     # the box ahead of the standing CoM at a grasp [m]
    rec = None
    if video:
        from ..sim.render import VideoRecorder
        rec = VideoRecorder(world.model, world.data, video, fps=15, width=480, height=360, camera="side")
    log = Log()
    mission: list[Mission] = []
    wall0 = time.perf_counter()
    state = {"fell": False, "done_at": None, "diverged": False, "releases": []}

    def on_tick(w):
        t = w.time
        if not mission:
            mission.append(Mission(ctrl, layout, reach_com))
        m = mission[0]
        i = ctrl.info()
        m.update(t, i)
        if i["phase"] == "release" and (not log.phase or log.phase[-1] != "release"):   # the controller's account
            state["releases"].append((float(t), str(i["release_reason"])))
        bx = w.object_pose(BOX)[0]
        log.t.append(t)
        log.box.append(np.array(bx))
        log.box_tilt.append(w.object_tilt(BOX))
        bp = w.base_pose("icub")[0]
        log.base.append(np.array(bp))
        log.tilt.append(w.base_tilt("icub"))
        log.com.append(w.robot_com("icub"))
        log.on_pick.append(float(w.contact_wrench(BOX, PICK_TABLE)[2]))
        log.on_drop.append(float(w.contact_wrench(BOX, DROP_TABLE)[2]))
        log.touching_robot.append(bool(w.contacts("icub", BOX)))
        log.phase.append(i["phase"])
        log.locomotion.append(i["locomotion"])
        log.mission.append(m.state)
        if rec is not None:
            rec.capture()
        if log.tilt[-1] > TILT_MAX_RAD or bp[2] < BASE_MIN_Z_M:
            state["fell"] = True
        if m.state == "done" and state["done_at"] is None:
            state["done_at"] = t

    chunk = 1.0
    t_run = 0.0
    try:
        while t_run < duration - 1e-9 and not state["fell"]:
            run_loop(world, {"icub": ctrl}, actors, chunk, callbacks=[on_tick])
            t_run += chunk
            if state["done_at"] is not None and world.time - state["done_at"] >= 2.0:
                break
    except Exception as e:  # MuJoCo's divergence (SimulationError) ends the trial, classified
        from ..sim.world import SimulationError
        if not isinstance(e, SimulationError):
            raise
        state["diverged"] = True
    finally:
        if rec is not None:
            rec.close()
    m = compute_metrics(log, layout, mission[0] if mission else None, state, time.perf_counter() - wall0)
    m["box_moved"] = bool(mover is not None and mover.path is not None)
    m["move_skipped"] = bool(mover is not None and mover.skipped)
    m["move_stopped"] = bool(mover is not None and mover.stopped)
    return log, m


class _MoveIfFree(MoveObject):
    """MoveObject that skips the move when, at its start, the box touches the robot (a person slides a box
    along the table while the robot walks or reaches, not one it is squeezing or holding): `skipped`; and lets
    go when the box meets the robot during the move (`stopped`: a person does not shove it on into the robot;
    pushed on into an idle hand at up to the grip's 40 N, the robot was tipped over, campaign seed 7 trial 5)."""

    skipped = False
    stopped = False

    def update(self, world, t):
        if self.holding and world.contacts("icub", self.obj):
            self.stopped = True
            self.release(world)
            return
        super().update(world, t)

    def _begin(self, world, t):
        if self.skipped or (self.start is not None and t < self.start - 1e-9):
            return False
        if world.contacts("icub", self.obj):
            self.skipped, self.done = True, True
            return False
        return super()._begin(world, t)


def compute_metrics(log: Log, layout: Layout, mission, state, wall: float) -> dict:
    """The trial's metrics from MuJoCo (module docstring)."""
    t = np.asarray(log.t)
    box = np.asarray(log.box).reshape(-1, 3)
    rest_z = TABLE_HEIGHT + BOX_SIZE[2] / 2
    on_pick = np.asarray(log.on_pick) > 0.5
    lifted = (box[:, 2] > rest_z + LIFT_CLEAR_M) & ~on_pick if len(box) else np.zeros(0, bool)
    grasped_s = float(t[np.argmax(lifted)]) if lifted.any() else math.nan
    drop = layout.drop_point()
    end = box[-1] if len(box) else np.full(3, math.nan)
    on_drop_end = bool(log.on_drop) and log.on_drop[-1] > 0.5 * BOX_MASS * 9.81
    place_err = float(np.linalg.norm(end[:2] - drop[:2]))
    reach = float(np.linalg.norm(drop[:2]))
    # the drop table's depth axis, away from its near edge (it faces the origin; a drop point there: no depth)
    into = drop[:2] / reach if reach > 0 else np.zeros(2)
    place_depth = float((end[:2] - drop[:2]) @ into)
    dropped = bool(len(box)) and bool(np.any(box[:, 2] < 0.2))
    # set down: the drop table carried a share of it while it still touched the robot (not let fall onto it)
    set_down = bool(np.any((np.asarray(log.on_drop) > SET_DOWN_SHARE * BOX_MASS * 9.81) &
                           np.asarray(log.touching_robot, bool))) if log.on_drop else False
    m = {
        "layout": asdict(layout),
        "success": False, "failure_mode": "",
        "fell": bool(state["fell"]),
        "picked": bool(lifted.any()), "grasped_s": grasped_s,
        "placed": on_drop_end, "place_error_m": place_err, "place_depth_m": place_depth, "set_down": set_down,
        "box_dropped": dropped,
        "box_touches_robot_at_end": bool(log.touching_robot[-1]) if log.touching_robot else False,
        "max_tilt_rad": float(np.max(log.tilt)) if log.tilt else math.nan,
        "max_box_tilt_rad": float(np.max(log.box_tilt)) if log.box_tilt else math.nan,
        "mission_events": [(float(a), b) for a, b in (mission.events if mission else [])],
        "mission_state": mission.state if mission else None,
        "stance_plans": mission.tries if mission else 0,
        # why the controller let go each time (its info()["release_reason"]): diagnostics, not success
        "releases": [(float(a), b) for a, b in state["releases"]],
        "release_reasons": ",".join(b for _, b in state["releases"]),
        "duration_s": float(t[-1]) if len(t) else 0.0,
        "wall_s": wall, "real_time_factor": (float(t[-1]) / wall) if len(t) and wall > 0 else math.nan,
    }
    if state["diverged"]:
        m["failure_mode"] = "diverged"
    elif m["fell"]:
        m["failure_mode"] = "fell"
    elif not m["picked"]:
        m["failure_mode"] = "not_picked"
    elif dropped:
        m["failure_mode"] = "dropped"
    elif not on_drop_end:
        m["failure_mode"] = "not_placed"
    elif place_err > PLACE_TOL_M:
        m["failure_mode"] = "missed_drop"
    elif not set_down:
        m["failure_mode"] = "not_set_down"
    elif m["box_touches_robot_at_end"]:
        m["failure_mode"] = "still_held"
    else:
        m["success"] = True
    return m


def plot(log: Log, m: dict, path: Path) -> None:
    """Top view (paths of the CoM and the box, tables' points) and the box's height with the phases."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    com, box = np.asarray(log.com).reshape(-1, 3), np.asarray(log.box).reshape(-1, 3)
    L = Layout(**m["layout"])
    ax[0].plot(com[:, 0], com[:, 1], label="robot CoM (MuJoCo)")
    ax[0].plot(box[:, 0], box[:, 1], label="box")
    ax[0].plot(*L.box_start()[:2], "o", label="box start")
    ax[0].plot(*L.drop_point()[:2], "x", ms=10, label="drop point")
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].legend(fontsize=8)
    ax[0].set_title(f"walk-to-grasp: {'success' if m['success'] else m['failure_mode']}")
    t = np.asarray(log.t)
    ax[1].plot(t, box[:, 2], label="box height [m]")
    ax[1].set_xlabel("t [s]")
    for a, b in m["mission_events"]:
        ax[1].axvline(a, color="0.7", lw=0.8)
        ax[1].text(a, float(np.nanmax(box[:, 2])) if len(box) else 0.0, b, rotation=90, fontsize=7, va="top")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(out: str = "out/walk-to-grasp", model_name: str | None = None, video: bool = True, seed: int | None = None) -> int:
    """`dshumanoid run walk-to-grasp`: walk_to_grasp.mp4 (unless video False), walk_to_grasp_plots.png and
    walk_to_grasp_metrics.json in `out`; seed: a campaign trial's layout (default: Layout())."""
    if model_name is not None and model_name != models.DEFAULT_ICUB:
        raise ValueError(f"the walk-to-grasp scenario runs {models.DEFAULT_ICUB} only, not {model_name!r}")
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    layout = Layout() if seed is None else draw_layout(seed)
    log, m = run(layout, video=os.fspath(d / "walk_to_grasp.mp4") if video else None)
    plot(log, m, d / "walk_to_grasp_plots.png")
    (d / "walk_to_grasp_metrics.json").write_text(json.dumps(m, indent=2))
    print(f"walk-to-grasp: success {m['success']} ({m['failure_mode'] or 'ok'}), picked at {m['grasped_s']:.1f} s, "
          f"placed {m['place_error_m']:.3f} m from the drop point, max tilt {m['max_tilt_rad']:.3f} rad; wrote {os.fspath(d)}")
    return 0 if m["success"] else 1
