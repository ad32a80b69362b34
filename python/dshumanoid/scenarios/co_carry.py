"""`dshumanoid run co-carry` (issue 15 part 3, the paper's Fig. 5): two iCubs pick one long box (a beam, 0.8 x
0.2 x 0.12 m, 2 kg) from a table, one at each end facing each other, carry it along a path with two 90-degree
corners and set it down on a second table.

Each robot runs its own GraspController on its own sensors; nothing is shared but the physics:
- its **perception** of the beam (`EndView`): the beam's pose from its object sensor, reported as the end
  region nearer to it (END_SIZE, END_OFFSET_M from the centre along the beam), the box its grasp takes;
- the **leader** ("b", at +x facing -x) holds its end firmly (no hold admittance) and walks its CoM through the
  walk-DS (`request_walk_to`, facing its heading all the way: `face_motion=False`) so that the beam's centre
  goes through WAYPOINTS (MuJoCo world, the task it is given): sideways off the pick table, backward along
  +x, sideways onto the drop table; there it sets its end down (`request_place`);
- the **follower** ("a", at -x facing +x) has no goal: once holding it is led (`request_guided_walk`, no
  turning: `turn_gain` 0) and walks from what its hands feel through the beam; when its guidance has asked
  for nothing for FOLLOWER_STOP_S it stands; standing, when it sees the beam tip down away from it
  (SET_DOWN_TILT_RAD: the leader setting its end down), it sets its own end down.

Success from MuJoCo: the beam lifted clear of the pick table, at the end resting on the drop table (it carries
the beam's weight) within PLACE_TOL_M of the drop point, no robot fallen, never dropped, its tilt at most
MAX_TILT_RAD while carried (off both tables), and the follower's path within FOLLOW_TOL_M of the leader's
path offset by their starting offset (`follower_path_error_m`).

    log, m = run()       # m["success"], m["failure_mode"], m["max_object_tilt_rad"], m["follower_path_error_m"]
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import models
from .grasp import TABLE_HEIGHT

BEAM = "beam"
BEAM_SIZE = (0.8, 0.2, 0.12)   # [m] x along the beam
BEAM_MASS = 2.0                # [kg]
BEAM_CONTACT_S = 0.005         # as walk-to-grasp's box: stiffer contacts than MuJoCo's 0.02 s (no creep in the palms)
END_OFFSET_M = 0.3             # the grasped end region's centre from the beam's centre [m]
END_SIZE = (0.2, 0.2, 0.12)    # the end region each robot grasps (its controller's box) [m]
REACH_X_M = 0.31               # the region's centre ahead of the base, as the grasp scenario's box [m]
PICK_TABLE, DROP_TABLE = "pick_table", "drop_table"
TABLE_TOP = (0.3, 0.5)         # along the beam, across [m]: the end regions overhang it
# the beam's centre through these (MuJoCo world): sideways off the pick table, 1 m along, sideways onto the drop
# table (its own centre at the last one) [m]
WAYPOINTS = ((0.0, -0.5), (1.0, -0.5), (1.0, 0.0))
WAYPOINT_PASS_M = 0.08         # the leader's CoM this near an intermediate waypoint's target: on to the next [m]
LIFT_HEIGHT_M = 0.05           # each robot lifts its end this much (one end 5 cm up over 0.6 m: 0.08 rad)
HOLD_ADMITTANCE = float(__import__("os").environ.get("CC_HA", "0.005"))
LEADER = "b"
FOLLOWER = "a"
HOLD_BEFORE_S = 1.0            # in Hold this long: the follower is led, the leader (after LEAD_DELAY_S) walks
LEAD_DELAY_S = 2.0
FOLLOWER_STOP_S = 2.0          # guidance asking for nothing this long: the follower stands [s]
SET_DOWN_TILT_RAD = 0.04       # the follower sees the beam pitched down away from it this much: it sets down
WALK_TO = dict(gain=0.5, heading_gain=1.0, heading_tolerance=0.1, max_speed=0.1, arrive_radius=0.05,
               face_motion=False)
SETTINGS = dict(walk_velocity_rate=(2.0, 2.0, 2.0), walk_speed_limits=(0.1, 0.05, 0.3))
GUIDED = dict(gain=6.0, deadband=0.005, turn_gain=0.0, arm_compliance=0.012)
PLACE_TOL_M = 0.15             # the beam's centre within this of the drop point (xy) [m]
MAX_TILT_RAD = 0.15            # the issue's: the beam level within this while carried
FOLLOW_TOL_M = 0.1             # the follower's path within this of the leader's offset path [m]
TILT_MAX_RAD = 0.3             # base tilt beyond this: fallen
BASE_MIN_Z_M = 0.4
DEMO_S = 70.0

FAILURE_MODES = {
    "fell": "a robot fell (base tilt > 0.3 rad or below 0.4 m)",
    "not_picked": "the beam never rose clear of the pick table",
    "dropped": "the beam fell to the floor",
    "tilted": f"the beam tilted more than {MAX_TILT_RAD} rad while carried",
    "not_placed": "the beam is not resting on the drop table at the end",
    "missed_drop": f"the beam rests on the drop table more than {PLACE_TOL_M} m from the drop point",
    "strayed": f"the follower's path left the leader's offset path by more than {FOLLOW_TOL_M} m",
    "diverged": "the simulation diverged",
}


def _quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _tilt(q) -> float:
    """The beam's tilt: the angle of its long axis from the horizontal [rad]."""
    ax = _quat_to_matrix(q)[:, 0]
    return float(math.asin(min(1.0, abs(ax[2]))))


class EndView:
    """A robot's perception of the beam: its object sensor's pose and velocity (the beam's centre) reported as
    the end region `sign` x END_OFFSET_M along the beam's x axis (the end nearer the robot), then its
    controller's tick. `controller`: the GraspController (info(), requests)."""

    def __init__(self, controller, sign: float):
        self.controller, self.sign = controller, float(sign)

    def step(self, s: dict):
        R = _quat_to_matrix(s["object_quat"])
        r = R[:, 0] * (self.sign * END_OFFSET_M)
        s = dict(s)
        s["object_pos"] = np.asarray(s["object_pos"]) + r
        s["object_lin_vel"] = np.asarray(s["object_lin_vel"]) + np.cross(np.asarray(s["object_ang_vel"]), r)
        return self.controller.step(s)


class Leader:
    """The leader's sequencer on its own controller's info(): hold, then the beam's centre through WAYPOINTS
    (its CoM target: the waypoint's region position plus its CoM's offset from the region, sensed when it
    starts), then set its end down. States: pick -> carry -> place -> done; `events` (time, state)."""

    def __init__(self, ctrl, waypoints=WAYPOINTS):
        self.ctrl, self.waypoints = ctrl, tuple(tuple(w) for w in waypoints)
        self.state, self.since, self.hold_since = "pick", 0.0, None
        self.leg = 0
        self.offset = np.zeros(2)      # its CoM from its end region, the region from the beam's centre (world xy)
        self.region = np.zeros(2)
        self.events: list[tuple[float, str]] = [(0.0, "pick")]

    def _enter(self, t, state):
        self.state, self.since = state, t
        self.events.append((t, state))

    def _target(self, k: int) -> np.ndarray:
        """Its CoM target (controller world) for waypoint k."""
        T = np.asarray(self.ctrl.world_transform)
        w = np.array([*self.waypoints[k], 0.0])
        w[:2] += self.region
        return (T[:3, :3] @ w + T[:3, 3])[:2] + self.offset

    def _walk(self, t, k: int, heading: float):
        xy = self._target(k)
        self.ctrl.request_walk_to(float(xy[0]), float(xy[1]), heading, **WALK_TO)
        self.leg, self.leg_since = k, t

    def update(self, t: float, i: dict) -> None:
        phase, loco = i["phase"], i["locomotion"]
        if self.state == "pick":
            self.hold_since = (self.hold_since or t) if phase == "hold" else None
            if self.hold_since is not None and t - self.hold_since >= HOLD_BEFORE_S + LEAD_DELAY_S:
                T = np.asarray(self.ctrl.world_transform)
                x = np.asarray(i["object"]["pos"])                      # its end region, controller world
                com = np.asarray(i["measured_com"])
                self.offset = (com - x)[:2]
                # the region from the beam's centre in the world: its view's offset (END_OFFSET_M along the beam)
                q = np.asarray(i["object"]["quat"])
                Rw = T[:3, :3].T @ _quat_to_matrix(q)
                self.region = (Rw[:, 0] * END_OFFSET_M)[:2]
                f = np.asarray(i["forward"])
                self.heading = math.atan2(f[1], f[0])
                self._walk(t, 0, self.heading)
                self._enter(t, "carry")
        elif self.state == "carry":
            if phase != "hold":
                self._enter(t, "lost")
                return
            last = self.leg == len(self.waypoints) - 1
            com = np.asarray(i["measured_com"])[:2]
            if not last and np.linalg.norm(com - self._target(self.leg)) < WAYPOINT_PASS_M:
                self._walk(t, self.leg + 1, self.heading)      # on to the next without a stop
            elif last and loco == "stand" and t - self.leg_since > 1.0 and (
                    i["walk_command_mode"] == "manual" or i["walk_arrived"]):
                self.ctrl.request_place()
                self._enter(t, "place")
        elif self.state == "place":
            if phase == "idle":
                self._enter(t, "done")


class Follower:
    """The follower's sequencer on its own controller's info(): led once holding; stands when led nowhere for
    FOLLOWER_STOP_S; standing, sets its end down when it sees the beam pitched down away from it by
    SET_DOWN_TILT_RAD. States: pick -> led -> standing -> place -> done."""

    def __init__(self, ctrl):
        self.ctrl = ctrl
        self.state, self.since, self.hold_since, self.still_since = "pick", 0.0, None, None
        self.moved = False
        self.events: list[tuple[float, str]] = [(0.0, "pick")]

    def _enter(self, t, state):
        self.state, self.since = state, t
        self.events.append((t, state))

    def _pitch_away(self, i) -> float:
        """How far the beam's far end is below its near one, as an angle [rad] (its own sensing)."""
        R = _quat_to_matrix(np.asarray(i["object"]["quat"]))
        f = np.asarray(i["forward"])
        ax = R[:, 0] if R[:2, 0] @ f[:2] >= 0 else -R[:, 0]      # the beam's axis pointing away from it
        return float(-math.asin(max(-1.0, min(1.0, ax[2]))))

    def update(self, t: float, i: dict) -> None:
        phase, loco = i["phase"], i["locomotion"]
        if self.state == "pick":
            self.hold_since = (self.hold_since or t) if phase == "hold" else None
            if self.hold_since is not None and t - self.hold_since >= HOLD_BEFORE_S:
                self.ctrl.request_guided_walk(**GUIDED)
                self._enter(t, "led")
        elif self.state == "led":
            v = np.asarray(i["walk_command_velocity"])
            if np.linalg.norm(v) > 1e-6:
                self.still_since, self.moved = None, True
            elif self.still_since is None:
                self.still_since = t
            if self.moved and self.still_since is not None and t - self.still_since >= FOLLOWER_STOP_S:
                self.ctrl.request_stop()
                self._enter(t, "standing")
        elif self.state == "standing":
            if loco == "stand" and phase == "hold" and self._pitch_away(i) >= SET_DOWN_TILT_RAD:
                self.ctrl.request_place()
                self._enter(t, "place")
            elif loco == "stand" and phase == "hold" and np.linalg.norm(i["hand_displacement"]) > 0.02:
                self.ctrl.request_guided_walk(**GUIDED)     # pulled again: led again
                self.moved, self.still_since = False, None
                self._enter(t, "led")
        elif self.state == "place":
            if phase == "idle":
                self._enter(t, "done")


@dataclass
class Log:
    t: list = field(default_factory=list)
    beam: list = field(default_factory=list)        # MuJoCo [m]
    beam_tilt: list = field(default_factory=list)   # [rad]
    com: dict = field(default_factory=lambda: {LEADER: [], FOLLOWER: []})
    tilt: dict = field(default_factory=lambda: {LEADER: [], FOLLOWER: []})
    on_pick: list = field(default_factory=list)     # the tables' vertical force on the beam [N]
    on_drop: list = field(default_factory=list)
    phase: dict = field(default_factory=lambda: {LEADER: [], FOLLOWER: []})


def make_world(drop_xy=WAYPOINTS[-1]):
    """The World: the follower "a" at (-0.61, 0) facing +x, the leader "b" at (0.61, 0) facing -x, the beam on the
    pick table between them, the drop table under the last waypoint."""
    from ..sim.icub_mujoco import IcubSimSettings
    from ..sim.scene import BoxSpec, TableSpec
    from ..sim.world import RobotPlacement, World, WorldSettings

    base_x = END_OFFSET_M + REACH_X_M
    beam = BoxSpec(BEAM, BEAM_SIZE, BEAM_MASS, (0.0, 0.0, TABLE_HEIGHT + BEAM_SIZE[2] / 2),
                   rgba=(0.85, 0.45, 0.1, 1.0), contact_time_constant=BEAM_CONTACT_S)
    tables = (TableSpec(center_xy=(0.0, 0.0), top_size=TABLE_TOP, height=TABLE_HEIGHT, yaw=0.0, name=PICK_TABLE),
              TableSpec(center_xy=(float(drop_xy[0]), float(drop_xy[1])), top_size=TABLE_TOP, height=TABLE_HEIGHT,
                        yaw=0.0, name=DROP_TABLE))
    robots = (RobotPlacement(FOLLOWER, "a/", (-base_x, 0.0), 0.0, settings=IcubSimSettings.walking(), target_object=BEAM),
              RobotPlacement(LEADER, "b/", (base_x, 0.0), math.pi, settings=IcubSimSettings.walking(), target_object=BEAM))
    return World(WorldSettings(robots=robots, tables=tables, boxes=(beam,), control_substeps=5))


def _make_controller(model, q0, world, name, collision, **settings):
    from . import walk
    s = {**SETTINGS, **settings}
    for k in ("walk_velocity_rate", "walk_speed_limits"):
        s[k] = np.asarray(s[k], float)
    return walk.make_controller(model, q0, dt=world.control_dt, collision=collision,
                                sim=world.placement(name).settings, box_size=END_SIZE, lift_height=LIFT_HEIGHT_M,
                                **{**s, "auto_grasp": True})


def run(*, waypoints=WAYPOINTS, duration: float = DEMO_S, video: str | None = None, collision: bool = True,
        leader: dict | None = None, follower: dict | None = None):
    """The co-carry; (Log, metrics). waypoints: the beam centre's path (MuJoCo world) [m], the drop table under
    the last; leader / follower: GraspControllerSettings overrides for each (e.g. follower={"walk_speed_limits":
    (0, 0, 0)}: the break)."""
    import time

    from ..sim.loop import run as run_loop
    from ..sim.world import SimulationError

    wp = np.asarray(waypoints, float)
    if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 1 or not np.all(np.isfinite(wp)):
        raise ValueError(f"waypoints: expected (k, 2) finite points (x, y) [m], got shape {wp.shape}")
    world = make_world(tuple(wp[-1]))
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    # no hold admittance (the hold pose's drift) at either end: two yielding holds coupled through the rigid beam
    # rang at +-50 N from Hold's first tick and each read the other as someone taking it (measured); the
    # follower yields through the arms' admittance once led
    ctrl_l = _make_controller(model, q0, world, LEADER, collision, **{"hold_admittance": HOLD_ADMITTANCE, **(leader or {})})
    ctrl_f = _make_controller(model, q0, world, FOLLOWER, collision, **{"hold_admittance": HOLD_ADMITTANCE, **(follower or {})})
    views = {LEADER: EndView(ctrl_l, +1.0), FOLLOWER: EndView(ctrl_f, -1.0)}
    lead, foll = Leader(ctrl_l, waypoints), Follower(ctrl_f)
    rec = None
    if video:
        from ..sim.render import VideoRecorder
        rec = VideoRecorder(world.model, world.data, video, fps=15, width=480, height=360, camera="side")
    log = Log()
    state = {"fell": False, "diverged": False, "done_at": None}
    wall0 = time.perf_counter()

    def on_tick(w):
        t = w.time
        il, if_ = ctrl_l.info(), ctrl_f.info()
        lead.update(t, il)
        foll.update(t, if_)
        x, q = w.object_pose(BEAM)
        log.t.append(t)
        log.beam.append(np.array(x))
        log.beam_tilt.append(_tilt(q))
        log.on_pick.append(float(w.contact_wrench(BEAM, PICK_TABLE)[2]))
        log.on_drop.append(float(w.contact_wrench(BEAM, DROP_TABLE)[2]))
        for name, i in ((LEADER, il), (FOLLOWER, if_)):
            log.com[name].append(w.robot_com(name))
            log.tilt[name].append(w.base_tilt(name))
            log.phase[name].append(i["phase"])
            if log.tilt[name][-1] > TILT_MAX_RAD or w.base_pose(name)[0][2] < BASE_MIN_Z_M:
                state["fell"] = True
        if rec is not None:
            rec.capture()
        if lead.state == "done" and foll.state == "done" and state["done_at"] is None:
            state["done_at"] = t

    t_run = 0.0
    try:
        while t_run < duration - 1e-9 and not state["fell"]:
            step = min(1.0, duration - t_run)
            run_loop(world, views, [], step, callbacks=[on_tick])
            t_run += step
            if state["done_at"] is not None and world.time - state["done_at"] >= 2.0:
                break
    except SimulationError:
        state["diverged"] = True
    finally:
        if rec is not None:
            rec.close()
    m = compute_metrics(log, wp, state, time.perf_counter() - wall0)
    m["leader_events"] = [(float(a), b) for a, b in lead.events]
    m["follower_events"] = [(float(a), b) for a, b in foll.events]
    return log, m


def _path_error(follower: np.ndarray, leader: np.ndarray) -> float:
    """Largest distance of the follower's points from the leader's path (polyline) offset by their start offset."""
    if len(follower) < 2 or len(leader) < 2:
        return math.nan
    path = leader + (follower[0] - leader[0])
    a, b = path[:-1], path[1:]
    d = b - a
    L2 = np.maximum((d * d).sum(1), 1e-12)
    worst = 0.0
    for p in follower:
        u = np.clip(((p - a) * d).sum(1) / L2, 0.0, 1.0)
        worst = max(worst, float(np.min(np.linalg.norm(a + u[:, None] * d - p, axis=1))))
    return worst


def compute_metrics(log: Log, waypoints: np.ndarray, state: dict, wall: float) -> dict:
    """The run's metrics from MuJoCo (module docstring)."""
    t = np.asarray(log.t)
    beam = np.asarray(log.beam).reshape(-1, 3)
    rest_z = TABLE_HEIGHT + BEAM_SIZE[2] / 2
    on_pick = np.asarray(log.on_pick) > 0.5
    on_drop = np.asarray(log.on_drop) > 0.5
    weight = BEAM_MASS * 9.81
    lifted = (beam[:, 2] > rest_z + 0.02) & ~on_pick if len(beam) else np.zeros(0, bool)
    carried = lifted & ~on_drop
    tilt = np.asarray(log.beam_tilt)
    dropped = bool(len(beam)) and bool(np.any(beam[:, 2] < 0.3))
    placed = bool(len(log.on_drop)) and log.on_drop[-1] > 0.9 * weight
    drop = waypoints[-1]
    err = float(np.linalg.norm(beam[-1, :2] - drop)) if len(beam) else math.nan
    # the follower's path against the leader's from the lift on (1 sample in 20)
    k0 = int(np.argmax(lifted)) if lifted.any() else len(t)
    cf = np.asarray(log.com[FOLLOWER])[k0::20, :2] if len(t) else np.zeros((0, 2))
    cl = np.asarray(log.com[LEADER])[k0::20, :2] if len(t) else np.zeros((0, 2))
    m = {
        "success": False, "failure_mode": "",
        "fell": bool(state["fell"]), "picked": bool(lifted.any()),
        "picked_s": float(t[k0]) if lifted.any() else math.nan,
        "box_dropped": dropped, "placed": placed, "place_error_m": err,
        "max_object_tilt_rad": float(np.max(tilt[carried])) if carried.any() else math.nan,
        "follower_path_error_m": _path_error(cf, cl),
        "leader_travel_m": float(np.linalg.norm(cl[-1] - cl[0])) if len(cl) > 1 else 0.0,
        "follower_travel_m": float(np.linalg.norm(cf[-1] - cf[0])) if len(cf) > 1 else 0.0,
        "max_tilt_rad": float(max(np.max(log.tilt[LEADER]), np.max(log.tilt[FOLLOWER]))) if len(t) else math.nan,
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
    elif not m["max_object_tilt_rad"] <= MAX_TILT_RAD:
        m["failure_mode"] = "tilted"
    elif not placed:
        m["failure_mode"] = "not_placed"
    elif err > PLACE_TOL_M:
        m["failure_mode"] = "missed_drop"
    elif not m["follower_path_error_m"] <= FOLLOW_TOL_M:
        m["failure_mode"] = "strayed"
    else:
        m["success"] = True
    return m


def plot(log: Log, m: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    beam = np.asarray(log.beam)
    for name, label in ((LEADER, "leader CoM"), (FOLLOWER, "follower CoM")):
        c = np.asarray(log.com[name])
        ax[0].plot(c[:, 0], c[:, 1], label=label)
    ax[0].plot(beam[:, 0], beam[:, 1], label="beam centre")
    ax[0].plot(*np.asarray(WAYPOINTS).T, "kx--", label="waypoints")
    ax[0].set_aspect("equal")
    ax[0].legend(fontsize=8)
    t = np.asarray(log.t)
    ax[1].plot(t, log.beam_tilt, label="beam tilt [rad]")
    ax[1].plot(t, beam[:, 2] - beam[0, 2], label="beam height change [m]")
    ax[1].axhline(MAX_TILT_RAD, color="r", lw=0.8, ls="--")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(fontsize=8)
    fig.suptitle(f"co-carry: success {m['success']} ({m['failure_mode'] or 'ok'})")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(out: str = "out/co-carry", model_name: str | None = None, video: bool = True) -> int:
    """`dshumanoid run co-carry`: co_carry.mp4 (unless video False), co_carry_plots.png and co_carry_metrics.json."""
    if model_name is not None and model_name != models.DEFAULT_ICUB:
        raise ValueError(f"the co-carry scenario runs {models.DEFAULT_ICUB} only, not {model_name!r}")
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    log, m = run(video=os.fspath(d / "co_carry.mp4") if video else None)
    plot(log, m, d / "co_carry_plots.png")
    (d / "co_carry_metrics.json").write_text(json.dumps(m, indent=2))
    print(f"co-carry: success {m['success']} ({m['failure_mode'] or 'ok'}), beam tilt <= {m['max_object_tilt_rad']:.3f} rad, "
          f"placed {m['place_error_m']:.3f} m from the drop point, follower path error {m['follower_path_error_m']:.3f} m; "
          f"wrote {os.fspath(d)}")
    return 0 if m["success"] else 1
