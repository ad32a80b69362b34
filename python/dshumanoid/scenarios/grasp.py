"""`dshumanoid run grasp`: the iCub stands in front of a table, reaches the box with both hands,
squeezes it, lifts it ~10 cm and holds it; a "person" then grips the box (a force-limited
spring-damper, dshumanoid.sim.actors.Grip), moves it 10 cm to a new reachable place and lets go
(the robot alone holds it from then on), and later takes it out of reach and keeps it: the hands
follow, then return to the standing posture.

MuJoCo simulation at 1 kHz, the C++ GraspController at 200 Hz (every 5 physics steps). Outputs in
`out`: grasp.mp4, grasp_plots.png, grasp_metrics.json.

Success is read from the physics (`PhysicalProbe`, `compute_metrics`): the box counts as held
by the robot on a tick when MuJoCo has contacts between the box and BOTH hand geoms (l_hand,
r_hand), none between the box and the table or the floor, the box is >= 1 cm above its start,
and nothing else acts on it (World.object_attached: no person's grip, no applied force, no
constraint; while the person grips the box it is the person's, not the robot's). A run succeeds when the robot did not fall and held the box that way for
HOLD_MIN_S without a break (or until a person took it away), lifted >= LIFT_MIN_M (median while
held in the controller's hold phase), tilted <= TILT_MAX_RAD, and still holds it at the end, or
a person has taken it and the hands no longer both touch it (released to the person).
Otherwise `failure_mode` names the first reason of FAILURE_MODES that applies.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Mapping

import numpy as np

from .. import models

BOX = "box"
BOX_SIZE = (0.12, 0.20, 0.12)
BOX_MASS = 0.5
TABLE_HEIGHT = 0.50
TABLE_CENTER_XY = (0.40, 0.0)
TABLE_TOP_SIZE = (0.34, 0.80)
BOX_START = (0.31, 0.0, TABLE_HEIGHT + BOX_SIZE[2] / 2)

# Success thresholds (module docstring), read from MuJoCo's state.
HELD_CLEARANCE_M = 0.01   # box this far above its start (and off the table) to count as held
LIFT_MIN_M = 0.08         # median lift while held in the hold phase
HOLD_MIN_S = 3.0          # longest unbroken physical hold
TILT_MAX_RAD = 0.3        # box tilt while held (a wedged, pitched box is not a grasp)

#: failure_mode values, in the order they are tested ("" on success).
FAILURE_MODES = {
    "fell": "the robot fell (root_link below 0.40 m or its tilt 0.5 rad off the commanded one)",
    "unreachable_object": "both hands never touched the box, and the start reach check found it out of reach",
    "not_reached": "both hands never touched the box although the start reach check found it reachable",
    "not_lifted": "both hands touched the box but never held it off the table, or lifted it less than LIFT_MIN_M",
    "handed_over": "a person moved the box the robot held and let go at the end of the move, but the robot had let "
                   "go of it first (e.g. led out of reach): the person kept it",
    "dropped": "the robot held the box, and at the end neither it nor the person holds it",
    "not_released": "a person took the box away (a move with keep) and at the end both hands still touch it",
    "tilted": "the box tilted more than TILT_MAX_RAD while held",
    "hold_too_short": "held, but never HOLD_MIN_S without a break (e.g. a run too short), nor without a break until "
                      "a person took it away",
}


def box_quat(yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a box turned by `yaw` [rad] about the vertical."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def make_scene(box_pos=BOX_START, *, size=BOX_SIZE, mass=BOX_MASS, yaw=0.0, friction=1.0):
    """Scene: a table 0.50 m high whose front edge is 0.23 m in front of the robot, the box on it
    (default 0.5 kg, 12 x 20 x 12 cm, friction 1.0)."""
    from ..sim.scene import BoxSpec, SceneSettings, TableSpec

    table = TableSpec(center_xy=TABLE_CENTER_XY, top_size=TABLE_TOP_SIZE, height=TABLE_HEIGHT)
    box = BoxSpec(BOX, tuple(float(v) for v in size), float(mass), tuple(float(v) for v in box_pos),
                  quat=box_quat(yaw), friction=float(friction), rgba=(0.85, 0.45, 0.1, 1.0))
    return SceneSettings(table=table, boxes=(box,), target_object=BOX)


def make_controller(model, q_standing, *, dt=0.005, collision=True, cache_dir=None, box_size=BOX_SIZE,
                    **settings):
    """The GraspController for the iCub with the scenario's settings; `settings` override
    GraspControllerSettings attributes (e.g. auto_grasp=False)."""
    from .._core.collision import CollisionModel
    from .._core.control import GraspController, GraspControllerSettings

    s = GraspControllerSettings()
    s.dt = dt
    s.box_size = np.array(box_size, dtype=float)
    s.reach_tolerance = 0.03
    # the simulated servos' stiffness: the command compensates their sag (the static torques over it)
    from ..sim.icub_mujoco import IcubSimSettings
    s.servo_stiffness = IcubSimSettings.kp
    # 12 cm commanded: what is left of the sag (about 1 cm at the hands with 3 kg) keeps the lift >= 10 cm
    s.lift_height = 0.12
    # the iCub's palm touches ~4 cm above its hand frame: at 0 the hands held a 12 cm box by its top
    # edges (the contact normals tilted 8-10 deg on a shorter one, which a low friction cannot carry)
    s.hand_drop = 0.04
    # but not onto the table: the iCub's hand reaches 3.3-3.7 cm below its frame (dropped 4 cm, an
    # 8 cm box's hand rested on the table and the wrist read the table's friction as a 13 N squeeze);
    # 2.5 cm, not 4: with 4 cm the palms met 11-12 cm boxes 2.5 cm above their centre and the squeeze
    # tipped them 0.4-0.5 rad (campaign seed 7, trials 5, 7, 8), and an 8 cm box is dropped either way
    s.support_clearance = 0.025
    for name, value in settings.items():
        setattr(s, name, value)
    cm = None
    if collision:
        cm = CollisionModel.from_robot(model, cache_dir=cache_dir or _cache_dir())
    ctrl = GraspController(model, q_standing, models.foot_patches(model), cm, s)
    return ctrl


def _cache_dir() -> str:
    return os.path.join(os.path.expanduser("~"), ".cache", "dshumanoid")


class ReachCheck:
    """Is an object in the controller's reach set, the robot standing at the start? One GraspController
    with auto_grasp off and a full reachability IK (50 iterations, a check every other tick), reset
    and ticked on each sensor set given: its FeasibilityChecker's verdict (the grasp poses on the
    box's faces: hands within reach_tolerance, balanced, free of self-collision). Built once for
    several poses (a controller and its collision model cost far more than a check)."""

    def __init__(self, model, q_standing, *, box_size=BOX_SIZE, collision=True, dt=0.005):
        self.dt = float(dt)
        self.controller = make_controller(model, q_standing, dt=dt, collision=collision, box_size=box_size,
                                          auto_grasp=False, feasibility_iterations=50, check_period=0.0)

    def __call__(self, sensors: Mapping) -> dict:
        """{reachable, reach_position_error_m (max of the two hands)} of the object in `sensors`."""
        ctrl = self.controller
        ctrl.reset()
        s = dict(sensors)
        t0 = float(s["time"])
        info = {}
        for k in range(4):  # a check is solved on one tick and evaluated on the next
            s["time"] = t0 + k * self.dt
            ctrl.step(s)
            info = ctrl.info()
        err = np.asarray(info.get("reach_position_error", [np.nan, np.nan]), float)
        return {"reachable": bool(info["reachable"]), "reach_position_error_m": float(np.max(err))}


def reach_check(model, q_standing, sensors: Mapping, *, box_size=BOX_SIZE, collision=True, dt=0.005) -> dict:
    """ReachCheck(...)(sensors) for one pose: {reachable, reach_position_error_m}."""
    return ReachCheck(model, q_standing, box_size=box_size, collision=collision, dt=dt)(sensors)


@dataclass
class Log:
    t: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    box_pos: list = field(default_factory=list)
    hand_err: list = field(default_factory=list)      # (2,) desired vs commanded [m]
    hand_ori_err: list = field(default_factory=list)  # (2,) [rad]
    meas_hand_err: list = field(default_factory=list)  # (2,) desired vs simulated hand [m]
    f_des: list = field(default_factory=list)         # (2,) |F_d| [N]
    f_meas: list = field(default_factory=list)        # (2,) squeeze [N]
    com: list = field(default_factory=list)           # of the command (controller world)
    sim_com: list = field(default_factory=list)       # of the simulated robot (controller world)
    com_margin: list = field(default_factory=list)
    tau_x: list = field(default_factory=list)
    tau_q: list = field(default_factory=list)
    base_z: list = field(default_factory=list)
    tilt: list = field(default_factory=list)          # simulated base tilt [rad]
    cmd_tilt: list = field(default_factory=list)      # commanded base tilt (the IK bows the pelvis) [rad]
    collision: list = field(default_factory=list)
    self_contacts: list = field(default_factory=list)
    tick_s: list = field(default_factory=list)
    hand_box: list = field(default_factory=list)      # box position relative to the hands' midpoint (3,)
    q_cmd: list = field(default_factory=list)         # commanded configuration (nq), controller world
    cmd_hands: list = field(default_factory=list)     # (2, 3) hands at the command, controller world
    # physics (MuJoCo ground truth, sensor world), see PhysicalProbe
    hand_contact: list = field(default_factory=list)  # (2,) box touches the left / right hand geom
    box_on_table: list = field(default_factory=list)  # box touches the table or the floor
    person: list = field(default_factory=list)        # the person grips the box
    attached: list = field(default_factory=list)      # anything but contacts acts on the box (a grip, a force)
    held: list = field(default_factory=list)          # held by the robot (module docstring)
    box_lift: list = field(default_factory=list)      # box centre above its start [m]
    box_tilt: list = field(default_factory=list)      # angle of the box's z axis from the vertical [rad]
    squeeze_contact: list = field(default_factory=list)  # (2,) horizontal contact force of each hand on the box [N]
    sim_com_margin: list = field(default_factory=list)   # simulated CoM to the edge of the soles in floor contact [m]
    est_com_margin: list = field(default_factory=list)   # the controller's estimated CoM, same margin [m]


class PhysicalProbe:
    """Reads from MuJoCo whether the robot holds the box: contacts of the box with each hand geom,
    the table and the floor; the person's grip and anything else acting on the box but contacts
    (applied forces, constraints); the box's lift and tilt; the hands' squeeze from
    the contact forces; the simulated CoM's margin in the support polygon of the soles touching
    the floor (positive inside)."""

    def __init__(self, backend, box: str = BOX):
        m = backend.model
        self.backend, self.world, self.m, self.d, self.box = backend, backend.world, m, backend.data, box
        self.box_id = m.body(box).id
        self.hand_ids = tuple(m.body(h).id for h in HANDS)
        self.support_ids = {m.body("table").id, 0}          # table and the world body (the floor)
        self.floor_geom = m.geom("floor").id
        self.soles = [m.geom(f"{side}_sole_collision").id for side in ("l", "r")]
        self.start_z = float(backend.object_pose(box)[0][2])
        self.robot_ids = set(int(i) for i in backend.world.robot_body_ids(backend.robot_name))
        self._f6 = np.zeros(6)

    def read(self) -> dict:
        import mujoco

        m, d = self.m, self.d
        n = d.ncon
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        b1, b2 = m.geom_bodyid[g1], m.geom_bodyid[g2]
        on_box = (b1 == self.box_id) | (b2 == self.box_id)
        other = np.where(b1 == self.box_id, b2, b1)
        hands = [bool(np.any(on_box & (other == h))) for h in self.hand_ids]
        on_support = bool(np.any(on_box & np.isin(other, list(self.support_ids))))
        person = self.world.object_held(self.box)
        attached = person or self.world.object_attached(self.box)
        pos = self.backend.object_pose(self.box)[0]
        lift = float(pos[2] - self.start_z)
        tilt = self.world.object_tilt(self.box)
        held = hands[0] and hands[1] and not on_support and not attached and lift >= HELD_CLEARANCE_M
        push = np.zeros((2, 3))
        if hands[0] and hands[1]:
            for i in np.nonzero(on_box)[0]:
                for k, h in enumerate(self.hand_ids):
                    if other[i] == h:
                        mujoco.mj_contactForce(m, d, int(i), self._f6)
                        # all of one hand's contacts act on the box with one sign: its size is the push
                        push[k] += d.contact.frame[i].reshape(3, 3).T @ self._f6[:3]
        squeeze = [float(np.linalg.norm(f[:2])) for f in push]  # horizontal: the vertical part carries the box
        soles_down = [g for g in self.soles
                      if np.any(((g1 == g) & (g2 == self.floor_geom)) | ((g2 == g) & (g1 == self.floor_geom)))]
        margin = support_margin(self.backend.robot_com()[:2], [self._sole_corners(g) for g in soles_down])
        on_robot = bool(np.any(on_box & np.isin(other, list(self.robot_ids))))
        return {"hands": hands, "on_support": on_support, "person": person, "attached": attached, "held": held,
                "lift": lift,
                "tilt": tilt, "squeeze": squeeze, "com_margin": margin, "on_robot": on_robot}

    def _sole_corners(self, g: int) -> np.ndarray:
        c, R, h = self.d.geom_xpos[g], self.d.geom_xmat[g].reshape(3, 3), self.m.geom_size[g]
        return np.array([c + R @ [sx * h[0], sy * h[1], -h[2]] for sx in (-1, 1) for sy in (-1, 1)])[:, :2]


def support_margin(point, patches) -> float:
    """Signed distance [m] of a 2D point to the edge of the convex hull of the patches' corners
    (positive inside); -inf without a patch (no foot on the floor)."""
    pts = np.concatenate([np.asarray(p, float) for p in patches]) if patches else np.zeros((0, 2))
    if len(pts) < 3:
        return -math.inf
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    hull: list = []
    for seq in (pts, pts[::-1]):  # Andrew's monotone chain: lower then upper half, counter-clockwise
        half: list = []
        for q in seq:
            while len(half) >= 2 and _cross2(half[-1] - half[-2], q - half[-2]) <= 0:
                half.pop()
            half.append(q)
        hull += half[:-1]
    p = np.asarray(point, float)
    dist = []
    for a, b in zip(hull, hull[1:] + hull[:1]):
        e = b - a
        dist.append(_cross2(e, p - a) / float(np.linalg.norm(e)))
    return min(dist)


def _cross2(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


PHASES = ["idle", "approach", "grasp", "lift", "hold", "release"]


def run(duration: float = 40.0, *, script: bool = True, box_pos=BOX_START, box_size=BOX_SIZE,
        box_mass: float = BOX_MASS, box_yaw: float = 0.0, box_friction: float = 1.0, video: str | None = None,
        camera: str = "robot", progress: bool = False, control_every: int = 5, collision: bool = True,
        pushes=(), moves=(), viewer: bool | object = False) -> tuple[Log, dict]:
    """Runs the scenario; returns the log and the metrics. script=False: no person (the box stays
    where it is until the robot moves it); the run ends at `duration` [s]. box_*: the box's centre
    (3,) [m], edge lengths (3,) [m], mass [kg], yaw about the vertical [rad] and sliding friction
    (the controller is told its size). pushes: (t [s], body, force (3,) world [N], duration [s])
    applied by backend.push. moves: (phase, delay [s], delta (3,) sensor world [m], duration [s][,
    keep]): `delay` s after the controller first enters `phase`, a person grips the box and moves
    it by `delta` (a min-jerk path over `duration` through the Grip spring-damper), then lets go,
    or with keep True keeps gripping it there (takes it away); keep "if_unreachable" (a move
    during "hold"): takes it away when the move ends outside the reach set (ReachCheck of the
    start pose lifted and moved; a person does not hand a robot back a box beyond its reach) and
    carries it off, CARRY_OFF_M farther from the robot's base (horizontally) in CARRY_OFF_S, lets
    go otherwise; independent of `script`. Every let-go is an event ("person lets go of the box"). video: MP4
    path (None: no rendering) seen from `camera` (dshumanoid.sim.CAMERAS). viewer: True shows the
    run in MuJoCo's viewer at real time (needs a display), or a factory (model, data) -> viewer;
    closing the window ends the run."""
    from ..sim.backend import MujocoBackend

    pending_moves = [_move(mv) for mv in moves]        # checked before the (slow) set-up

    model = models.load_icub()
    q0 = models.standing_configuration(model)
    backend = MujocoBackend(make_scene(box_pos, size=box_size, mass=box_mass, yaw=box_yaw, friction=box_friction))
    if tuple(backend.joint_names) != tuple(model.joint_names):
        raise RuntimeError("MuJoCo and controller joint orders differ")
    ctrl = make_controller(model, q0, dt=backend.dt * control_every, collision=collision, box_size=box_size)
    sensors0 = backend.read_sensors()
    checker = ReachCheck(model, q0, box_size=box_size, collision=collision, dt=backend.dt * control_every)
    reach = checker(sensors0)
    # the poses the person moves a held box to: is the box still in the reach set there?
    lifted = np.array([0.0, 0.0, ctrl.settings.lift_height])
    move_reach = []
    for n, mv in enumerate(pending_moves):
        keep, carry_off = mv[4] is True, False
        if mv[0] == "hold" and mv[4] is not True:
            move_reach.append(checker({**sensors0, "object_pos": np.asarray(sensors0["object_pos"]) + lifted + mv[2]})
                              ["reachable"])
            if mv[4] == KEEP_IF_UNREACHABLE:
                keep = carry_off = not move_reach[-1]
        pending_moves[n] = mv[:4] + (keep, carry_off)   # "if_unreachable" outside "hold": lets go
    carry_offs: list[tuple[float, str]] = []   # (when, phase) a take-away's carry-off starts
    taken_away = False              # a person took the box away (a move with keep, the demo's last stage)
    let_go_at: list[float] = []     # when the person lets go after a move (unless the robot let go first)
    probe = PhysicalProbe(backend)
    start_contact = probe.read()["on_robot"]      # a box placed inside a hand: shoved at the first step
    rec = None
    if video:
        from ..sim.render import VideoRecorder
        rec = VideoRecorder(backend.model, backend.data, video, fps=15, width=480, height=360, camera=camera)
    view = None
    if viewer:
        from ..sim.viewer import RealTimeViewer
        view = (RealTimeViewer(backend.model, backend.data) if viewer is True
                else RealTimeViewer(backend.model, backend.data, launch=viewer))
    log = Log()
    events: list[tuple[float, str]] = []
    stage, stage_t = 0, 0.0  # 0 waiting for hold, 1 moving to a reachable place, 2 moving out of reach, 3 done
    n_steps = int(round(duration / backend.dt))
    wall0 = time.perf_counter()
    ctrl_time = 0.0
    t_hold = None
    last_pct = -1
    render_s = 0.0
    phase_first: dict[str, float] = {}
    gripping = False
    for push_t, body, force, push_duration in pushes:
        backend.push(body, force, push_duration, start=push_t)
        events.append((push_t, f"push {np.round(np.asarray(force, float), 1).tolist()} N at {body} for {push_duration} s"))
    for k in range(n_steps):
        if k % control_every == 0:
            if view is not None:
                view()
                if not view.is_running():
                    events.append((backend.time, "viewer closed: run stopped"))
                    break
            sensors = backend.read_sensors()
            q_des = ctrl.step(sensors).position
            info = ctrl.info()
            ctrl_time += info["seconds"]
            backend.write_joint_targets(q_des)
            t = float(sensors["time"])
            T = ctrl.world_transform
            # simulated hands in the controller world
            hands = []
            for site in ("l_hand_dh_frame", "r_hand_dh_frame"):
                try:
                    p, _ = backend.site_pose(site)
                except ValueError:
                    p = backend.data.body(site).xpos.copy()
                hands.append(T[:3, :3] @ p + T[:3, 3])
            hands = np.array(hands)
            log.t.append(t)
            log.phase.append(info["phase"])
            log.box_pos.append(np.array(sensors["object_pos"]))
            log.hand_err.append(np.linalg.norm(info["hand_target"] - info["commanded_hand_pos"], axis=1))
            log.hand_ori_err.append(np.array(info["hand_orientation_error"]))
            log.meas_hand_err.append(np.linalg.norm(info["hand_target"] - hands, axis=1))
            u = info["desired_force"]
            log.f_des.append(np.linalg.norm(u, axis=1))
            log.f_meas.append(np.array([np.dot(info["measured_force"][h], u[h]) / max(np.linalg.norm(u[h]), 1e-9)
                                        if np.linalg.norm(u[h]) > 1e-9 else np.linalg.norm(info["measured_force"][h])
                                        for h in range(2)]))
            log.com.append(info["com"])
            log.sim_com.append(T[:3, :3] @ backend.robot_com() + T[:3, 3])
            log.com_margin.append(info["com_margin"])
            log.est_com_margin.append(float(info["measured_com_margin"]))
            log.tau_x.append(info["tau_x"])
            log.tau_q.append(info["tau_q"])
            log.base_z.append(float(sensors["base_pos"][2]))
            log.tilt.append(backend.base_tilt())
            qb = ctrl.command[3:7]
            log.cmd_tilt.append(float(np.arccos(np.clip(1.0 - 2.0 * (qb[1] ** 2 + qb[2] ** 2), -1.0, 1.0))))
            log.collision.append(bool(info["collision"]))
            log.self_contacts.append(len(backend.self_contacts()))
            log.tick_s.append(info["seconds"])
            log.hand_box.append(info["object"]["pos"] - hands.mean(axis=0))
            log.q_cmd.append(ctrl.command)
            log.cmd_hands.append(np.array(info["commanded_hand_pos"]))
            ph = probe.read()
            log.hand_contact.append(ph["hands"])
            log.box_on_table.append(ph["on_support"])
            log.person.append(ph["person"])
            log.attached.append(ph["attached"])
            if gripping and not ph["person"]:
                events.append((t, "person lets go of the box"))
            gripping = ph["person"]
            log.held.append(ph["held"])
            log.box_lift.append(ph["lift"])
            log.box_tilt.append(ph["tilt"])
            log.squeeze_contact.append(ph["squeeze"])
            log.sim_com_margin.append(ph["com_margin"])
            phase_first.setdefault(info["phase"], t)
            for when, p_ in list(carry_offs):
                if t >= when:
                    # a person taking a box away carries it off, away from the robot: a pose the robot can
                    # still hold (the reach set from standing is not the holding robot's) is no handover cue
                    box = np.array(sensors["object_pos"])
                    away = box[:2] - np.array(sensors["base_pos"])[:2]
                    away = away / max(np.linalg.norm(away), 1e-9)
                    backend.move_object(BOX, box + CARRY_OFF_M * np.array([away[0], away[1], 0.0]), CARRY_OFF_S,
                                        hold=True)
                    events.append((t, f"person carries the box off by {CARRY_OFF_M} m during {p_}"))
                    carry_offs.remove((when, p_))
            for mv in list(pending_moves):
                p_, d_, dx_, T_, keep_, carry_off_ = mv
                if p_ in phase_first and t - phase_first[p_] >= d_:
                    # a held box the robot let go of during the move the person keeps (its weight carried,
                    # a box slid on the table may not touch it: that keep_if_free rule is for held ones)
                    handing = p_ == "hold" and not keep_
                    path = backend.move_object(BOX, np.array(sensors["object_pos"]) + dx_, T_, hold=keep_,
                                               keep_if_free=handing,
                                               watch_relative_to=CATCH_RELATIVE_TO if handing else ())
                    if handing:
                        let_go_at.append(path.t_end)
                    if carry_off_:
                        carry_offs.append((path.t_end, p_))
                    taken_away = taken_away or keep_
                    what = "takes the box away" if keep_ else "moves the box"
                    events.append((t, f"person {what} by {np.round(dx_, 3).tolist()} m during {p_}"))
                    pending_moves.remove(mv)
            if script:
                if stage == 0 and info["phase"] == "hold":
                    t_hold = t_hold if t_hold is not None else t
                    if t - t_hold > 3.0:
                        target = np.array(sensors["object_pos"]) + [0.0, 0.10, 0.0]
                        backend.move_object(BOX, target, 2.0)      # then lets go: the robot holds it alone
                        events.append((t, "person moves the box 10 cm left"))
                        stage, stage_t = 1, t
                elif stage == 1 and t - stage_t > 5.0:
                    target = np.array(sensors["object_pos"]) + [0.35, 0.0, 0.0]
                    backend.move_object(BOX, target, 4.0, hold=True)   # takes it away and keeps it
                    taken_away = True
                    events.append((t, "person moves the box out of reach"))
                    stage, stage_t = 2, t
        backend.step()
        if rec is not None:
            r0 = time.perf_counter()
            rec.capture()
            render_s += time.perf_counter() - r0
        if progress:
            pct = int(100 * (k + 1) / n_steps)
            if pct != last_pct and pct % 2 == 0:
                last_pct = pct
                bar = "#" * (pct // 4)
                sys.stdout.write(f"\r[{bar:<25}] {pct:3d}%  t={backend.time:5.1f} s  {ctrl.phase:<8}")
                sys.stdout.flush()
    wall = time.perf_counter() - wall0
    if progress:
        sys.stdout.write("\n")
    if rec is not None:
        rec.close()
    if view is not None:
        view.close()
    events.sort()
    # the person was to let go but still grips the box at the end: the robot had let go of it
    handed_over = bool(let_go_at and log.person and log.person[-1] and log.t[-1] > max(let_go_at))
    metrics = compute_metrics(log, events, wall, ctrl_time, duration, reach=reach, render_s=render_s,
                              handed_over=handed_over, taken_away=taken_away)
    metrics["move_reachable"] = all(move_reach) if move_reach else None
    metrics["box_touches_robot_at_start"] = bool(start_contact)
    metrics["box"] = {"position_m": [float(v) for v in box_pos], "size_m": [float(v) for v in box_size],
                      "mass_kg": float(box_mass), "yaw_rad": float(box_yaw), "friction": float(box_friction)}
    return log, metrics


HANDS = ("l_hand", "r_hand")  # the robot's hand bodies in MuJoCo
CATCH_RELATIVE_TO = HANDS     # a let-go box's fall is watched against them (a push jolts both down)
KEEP_IF_UNREACHABLE = "if_unreachable"   # a move's keep: take the box away if the move ends out of reach
CARRY_OFF_M = 0.30   # a take-away ("if_unreachable", out of reach): then carried this far from the robot [m]
CARRY_OFF_S = 3.0    # ... in this long [s] (1.5 s: pulled over max_pull, 2 of 10 robots let go and rocked over)


def _move(mv) -> tuple[str, float, np.ndarray, float, bool | str]:
    """One entry of run's `moves`, checked: (phase, delay, delta, duration, keep)."""
    if not isinstance(mv, (tuple, list)) or len(mv) not in (4, 5):
        raise ValueError(f"moves: each move is (phase, delay [s], delta (3,) [m], duration [s][, keep]), got {mv!r}")
    phase, delay, delta, duration = mv[:4]
    if phase not in PHASES:
        raise ValueError(f"moves: unknown phase {phase!r} in {mv!r}; phases: {', '.join(PHASES)}")
    delta = np.asarray(delta, float)
    if delta.shape != (3,) or not np.all(np.isfinite(delta)):
        raise ValueError(f"moves: delta must be 3 finite numbers [m], got {mv[2]!r}")
    if not (math.isfinite(float(delay)) and float(delay) >= 0):
        raise ValueError(f"moves: delay must be finite and >= 0 [s], got {delay!r}")
    if not (math.isfinite(float(duration)) and float(duration) > 0):
        raise ValueError(f"moves: duration must be > 0 [s], got {duration!r}")
    keep = mv[4] if len(mv) == 5 else False
    if not (isinstance(keep, (bool, np.bool_)) or keep == KEEP_IF_UNREACHABLE):
        raise ValueError(f"moves: keep must be True, False or {KEEP_IF_UNREACHABLE!r}, got {keep!r} in {mv!r}")
    return str(phase), float(delay), delta, float(duration), keep if keep == KEEP_IF_UNREACHABLE else bool(keep)


def _runs(flags) -> list[tuple[int, int]]:
    """[start, end) index ranges of the True stretches of a boolean sequence."""
    f = np.concatenate([[False], np.asarray(flags, bool), [False]])
    edges = np.flatnonzero(np.diff(f.astype(int)))
    return list(zip(edges[::2], edges[1::2]))


def _median(a) -> float | None:
    a = np.asarray(a, float)
    return float(np.median(a)) if a.size else None


def compute_metrics(log: Log, events, wall, ctrl_time, duration, *, reach: dict | None = None,
                    render_s: float = 0.0, handed_over: bool = False, taken_away: bool = False) -> dict:
    """The run's metrics, the holding ones read from the physics (PhysicalProbe), with `success`
    and `failure_mode` (module docstring, FAILURE_MODES). reach: reach_check's result; handed_over:
    a person who was to let go of the box after moving it kept it, the robot having let go;
    taken_away: a person took the box away (a move with keep)."""
    t = np.array(log.t)
    phase = np.array(log.phase)
    box = np.array(log.box_pos)
    tick = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    hold_phase = phase == "hold"
    held = np.array(log.held, bool)
    person = np.array(log.person, bool)
    attached = np.array(log.attached, bool) if log.attached else person
    contact = np.array(log.hand_contact, bool).reshape(-1, 2)
    lift = np.array(log.box_lift)
    tilt = np.array(log.box_tilt)
    f_meas = np.array(log.f_meas).reshape(-1, 2)
    f_des = np.array(log.f_des).reshape(-1, 2)
    sq_contact = np.array(log.squeeze_contact).reshape(-1, 2)
    hb = np.array(log.hand_box)
    sim_margin = np.array(log.sim_com_margin)
    supported = np.isfinite(sim_margin)
    est_margin = np.array(log.est_com_margin)      # -1: the controller saw no foot contact (its sentinel)
    runs = _runs(held)
    longest = float(max((e - s for s, e in runs), default=0) * tick)
    held_hold = held & hold_phase                          # held, the lift ramp over
    lift_held = lift[held_hold] if held_hold.any() else lift[held]
    first_held = runs[0][0] if runs else None
    end = max(1, int(round(0.25 / tick))) if tick > 0 else 1   # the last 0.25 s
    end_held = bool(len(held) and held[-end:].all())
    end_person = bool(len(person) and person[-1])
    # both hands still on the box in the last 0.25 s: still gripped (one hand may rest against a box held beside it)
    end_grip = bool(len(contact) and (contact[-end:, 0] & contact[-end:, 1]).any())
    # the hold up to the tick a person first gripped the box (a take-away ends the robot's hold)
    grip0 = int(np.argmax(person)) if person.any() else None
    held_until_grip = bool(grip0 and held[grip0 - 1])
    fell = (bool(np.min(log.base_z) < 0.40 or np.max(np.abs(np.array(log.tilt) - np.array(log.cmd_tilt))) > 0.5)
            if log.base_z else False)
    reachable = None if reach is None else bool(reach["reachable"])
    touched = bool(len(contact) and (contact[:, 0] & contact[:, 1]).any())
    # slip: the box relative to the hands over the first unbroken hold in the hold phase
    slip = None
    for s_, e_ in _runs(held_hold):
        slip = float(np.max(np.linalg.norm(hb[s_:e_] - hb[s_], axis=1)))
        break
    if fell:
        mode = "fell"
    elif not touched:
        mode = "unreachable_object" if reachable is False else "not_reached"
    elif not held.any():
        mode = "not_lifted"
    elif handed_over:
        mode = "handed_over"
    elif not (end_held or end_person):
        mode = "dropped"
    elif taken_away and end_person and end_grip:
        mode = "not_released"
    elif tilt[held].max() > TILT_MAX_RAD:
        mode = "tilted"
    elif float(np.median(lift_held)) < LIFT_MIN_M:
        mode = "not_lifted"
    elif longest < HOLD_MIN_S - 1e-9 and not (taken_away and held_until_grip):
        mode = "hold_too_short"
    else:
        mode = ""
    m = {
        "success": mode == "",
        "failure_mode": mode,
        "reachable": reachable,
        "reach_position_error_m": None if reach is None else reach["reach_position_error_m"],
        "fell": fell,
        "duration_s": duration,
        "wall_s": wall,
        "render_s": render_s,
        "real_time_factor": duration / wall if wall > 0 else None,
        "real_time_factor_without_rendering": duration / (wall - render_s) if wall > render_s else None,
        "tick_mean_ms": 1e3 * float(np.mean(log.tick_s)) if log.tick_s else None,
        "tick_max_ms": 1e3 * float(np.max(log.tick_s)) if log.tick_s else None,
        "controller_share_of_wall": ctrl_time / wall if wall > 0 else None,
        "phases_s": {p: float(np.sum(phase == p)) * tick for p in PHASES},
        "first_hold_phase_s": float(t[hold_phase][0]) if hold_phase.any() else None,
        "first_held_s": float(t[first_held]) if first_held is not None else None,
        # physics: held by the robot (module docstring)
        "box_held_s": float(held.sum()) * tick,
        "box_longest_hold_s": longest,
        "box_held_at_end": end_held,
        "box_taken_by_person": end_person,
        "box_taken_away": bool(taken_away),
        "held_until_person_gripped": held_until_grip,
        "box_lift_while_held_m": _median(lift_held),
        "box_max_lift_while_held_m": float(lift[held].max()) if held.any() else None,
        "box_max_lift_m": float(lift.max()) if len(lift) else None,
        "box_max_tilt_while_held_rad": float(tilt[held].max()) if held.any() else None,
        "box_max_tilt_rad": float(tilt.max()) if len(tilt) else None,
        "box_slip_while_held_m": slip,
        "squeeze_desired_N": _median(f_des[held].min(axis=1)) if held.any() else None,
        "squeeze_measured_N": _median(f_meas[held].mean(axis=1)) if held.any() else None,   # wrist F/T
        "squeeze_contact_N": _median(sq_contact[held].mean(axis=1)) if held.any() else None,  # MuJoCo contacts
        "hold_phase_without_box_s": float(np.sum(hold_phase & ~held & ~attached)) * tick,
        # CoM margins to the support polygon's edge (positive inside)
        "min_com_margin_m": float(np.min(sim_margin[supported])) if supported.any() else None,  # simulated robot
        "com_margin_unsupported_ticks": int(np.sum(~supported)),   # no sole on the floor: no polygon
        "min_estimated_com_margin_m": float(np.min(est_margin[est_margin != -1.0])) if (est_margin != -1.0).any() else None,
        "min_commanded_com_margin_m": float(np.min(log.com_margin)) if log.com_margin else None,
        "sim_com_xy_range_m": (np.ptp(np.array(log.sim_com)[:, :2], axis=0).tolist() if log.sim_com else None),
        "min_base_height_m": float(np.min(log.base_z)) if log.base_z else None,
        "max_tilt_rad": float(np.max(log.tilt)) if log.tilt else None,
        "max_commanded_tilt_rad": float(np.max(log.cmd_tilt)) if log.cmd_tilt else None,
        "max_tilt_error_rad": float(np.max(np.abs(np.array(log.tilt) - np.array(log.cmd_tilt)))) if log.tilt else None,
        "collision_rejections": int(np.sum(log.collision)),
        "sim_self_contact_ticks": int(np.sum(np.array(log.self_contacts) > 0)),
        "final_phase": log.phase[-1] if log.phase else None,
        "events": [{"t": float(a), "what": b} for a, b in events],
    }
    return m


def draw(log: Log, metrics: dict):
    """The scenario's figure (a matplotlib Figure, not shown): hand errors, squeeze forces, CoM,
    sync parameters, phase and box lift against time, with the metrics' events as numbered
    vertical lines listed in a legend at the bottom."""
    from matplotlib.figure import Figure

    t = np.array(log.t)
    events = metrics.get("events", [])
    fig = Figure(figsize=(11, 15))
    ax = fig.subplots(5, 1, sharex=True)
    he, mhe, oe = np.array(log.hand_err), np.array(log.meas_hand_err), np.array(log.hand_ori_err)
    ax[0].plot(t, he[:, 0], label="left: IK command"); ax[0].plot(t, he[:, 1], label="right: IK command")
    ax[0].plot(t, mhe[:, 0], "--", label="left: simulated"); ax[0].plot(t, mhe[:, 1], "--", label="right: simulated")
    ax[0].set_ylabel("hand position error [m]\n(target - hand)")
    a0 = ax[0].twinx()
    a0.plot(t, oe[:, 0], ":", color="gray", label="left: orientation error")
    a0.plot(t, oe[:, 1], ":", color="k", label="right: orientation error")
    a0.set_ylabel("hand orientation error [rad] (dotted)")
    _twin_legend(ax[0], a0)
    fd, fm = np.array(log.f_des), np.array(log.f_meas)
    ax[1].plot(t, fd[:, 0], label="F_d left"); ax[1].plot(t, fd[:, 1], label="F_d right")
    ax[1].plot(t, fm[:, 0], "--", label="measured left"); ax[1].plot(t, fm[:, 1], "--", label="measured right")
    ax[1].set_ylabel("squeeze force [N]"); ax[1].legend(fontsize=7)
    com = np.array(log.com)
    ax[2].plot(t, log.com_margin, label="CoM margin to the support polygon's edge")
    ax[2].plot(t, com[:, 0], label="CoM x (command)"); ax[2].plot(t, com[:, 1], label="CoM y (command)")
    sc = np.array(log.sim_com)
    ax[2].plot(t, sc[:, 0], "--", label="CoM x (simulated)"); ax[2].plot(t, sc[:, 1], "--", label="CoM y (simulated)")
    ax[2].axhline(0.0, color="k", lw=0.5, label="0 (margin > 0: CoM inside the support polygon)")
    ax[2].set_ylabel("CoM position, margin [m]"); ax[2].legend(fontsize=7)
    ax[3].plot(t, log.tau_x, label="tau_x (position)"); ax[3].step(t, log.tau_q, label="tau_q (orientation)", where="post")
    ax[3].set_ylabel("sync parameter [-]\n(1: hands to the box, 0: to standing)"); ax[3].legend(fontsize=7)
    ax[4].step(t, [PHASES.index(p) for p in log.phase], where="post", color="C0", label="controller phase")
    ax[4].set_yticks(range(len(PHASES))); ax[4].set_yticklabels(PHASES)
    ax[4].set_ylabel("controller phase")
    a4 = ax[4].twinx()
    a4.plot(t, log.box_lift, color="C1", label="box lift above its start")
    held = np.array(log.held, bool)
    if held.any():
        a4.fill_between(t, 0, 1, where=held, color="C2", alpha=0.15, transform=a4.get_xaxis_transform(),
                        label="held by the robot (MuJoCo contacts)")
    a4.set_ylabel("box lift [m]", color="C1")
    _twin_legend(ax[4], a4)
    ax[4].set_xlabel("time [s]")
    handles = []
    for n, e in enumerate(events, 1):
        label = f"E{n} at {e['t']:.2f} s: {e['what']}"
        colour = "crimson"  # outside the colour cycle of the panels' series; the number tells events apart
        for a in ax:
            line = a.axvline(e["t"], color=colour, lw=0.8, ls="-.", label=label)
        handles.append(line)
        ax[0].text(e["t"], 1.01, f"E{n}", color=colour, fontsize=8, ha="center", va="bottom",
                   transform=ax[0].get_xaxis_transform())
    bottom = 0.0
    if handles:
        fig.legend(handles=handles, loc="lower left", fontsize=8, title="events (dash-dotted lines)",
                   title_fontsize=8, bbox_to_anchor=(0.02, 0.0))
        bottom = min(0.3, 0.02 + 0.012 * len(handles))  # figure fraction kept free for the events' legend
    fig.suptitle("grasp scenario")
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return fig


def _twin_legend(ax, twin) -> None:
    """One legend for an Axes and its twinx, drawn on the twin so that its lines do not hide it."""
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    twin.legend(h1 + h2, l1 + l2, fontsize=7)


def plot(log: Log, metrics: dict, path: Path) -> None:
    """Write the figure of `draw` to `path` (PNG)."""
    draw(log, metrics).savefig(path, dpi=90)


# -- options of `dshumanoid run grasp` (also the keys of its --config YAML file) ------------------

@dataclass(frozen=True)
class GraspOptions:
    """What a grasp run varies. Defaults: the demo (the 0.5 kg 12 x 20 x 12 cm box at (0.31, 0) m,
    friction 1, the scripted person, 28 s, a video from the "robot" camera)."""

    mass: float = BOX_MASS                                  # [kg]
    size: tuple[float, float, float] = BOX_SIZE             # edge lengths along the robot's x, y, z [m]
    position: tuple[float, float] = (BOX_START[0], BOX_START[1])   # box centre on the table, robot frame [m]
    yaw: float = 0.0                                        # [rad] about the vertical
    friction: float = 1.0                                   # sliding friction of the box's contacts
    duration: float = 28.0                                  # simulated [s]
    seed: int | None = None                                 # draw the box as campaign trial `seed` does
    camera: str = "robot"                                   # dshumanoid.sim.CAMERAS
    video: bool = True
    person: bool = True                                     # the scripted person (moves the box, takes it away)

    @property
    def box_pos(self) -> tuple[float, float, float]:
        """The box centre resting on the table [m]."""
        return (float(self.position[0]), float(self.position[1]), TABLE_HEIGHT + float(self.size[2]) / 2)

    def validated(self) -> "GraspOptions":
        """ValueError naming the option when the box does not lie on the table top."""
        c, s_ = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        ex, ey = abs(c) * hx + abs(s_) * hy, abs(s_) * hx + abs(c) * hy   # half extents of the turned footprint
        x0, x1 = TABLE_CENTER_XY[0] - TABLE_TOP_SIZE[0] / 2, TABLE_CENTER_XY[0] + TABLE_TOP_SIZE[0] / 2
        y0, y1 = TABLE_CENTER_XY[1] - TABLE_TOP_SIZE[1] / 2, TABLE_CENTER_XY[1] + TABLE_TOP_SIZE[1] / 2
        x, y = self.position
        if not (x0 <= x - ex and x + ex <= x1 and y0 <= y - ey and y + ey <= y1):
            raise ValueError(f"position: the box at ({x:g}, {y:g}) m (size {','.join(f'{v:g}' for v in self.size)} m, "
                             f"yaw {self.yaw:g} rad) is not on the table top: its footprint spans x {x - ex:.3f}..{x + ex:.3f}, "
                             f"y {y - ey:.3f}..{y + ey:.3f} m, the table x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f} m")
        return self

    def run_kwargs(self) -> dict:
        """The keyword arguments of `run` (but video) for these options."""
        return {"script": self.person, "box_pos": self.box_pos, "box_size": tuple(self.size), "box_mass": self.mass,
                "box_yaw": self.yaw, "box_friction": self.friction, "camera": self.camera}


def _number(lo: float, hi: float, unit: str, *, open_low: bool = False):
    """A parser: a number in [lo, hi] ((lo, hi] with open_low) from text or a YAML value."""
    span = f"{'>' if open_low else '>='} {lo:g} and <= {hi:g}" + (f" [{unit}]" if unit else "")

    def parse(value):
        try:
            if isinstance(value, bool):
                raise ValueError
            x = float(value.strip() if isinstance(value, str) else value)
        except (TypeError, ValueError):
            raise ValueError(f"expected a number {span}, got {value!r}") from None
        if not (math.isfinite(x) and (x > lo if open_low else x >= lo) and x <= hi):
            raise ValueError(f"expected a number {span}, got {value!r}")
        return x
    return parse


def _numbers(names: str, lo: float, hi: float, unit: str):
    """A parser: len(names) comma-separated numbers (or a YAML list) each in [lo, hi]."""
    n = len(names)
    one = _number(lo, hi, unit)

    def parse(value):
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)) or len(items) != n:
            raise ValueError(f"expected {n} comma-separated numbers {','.join(names)} [{unit}], got {value!r}")
        try:
            return tuple(one(v) for v in items)
        except ValueError as e:
            raise ValueError(f"{','.join(names)}: {e}") from None
    return parse


def _whole(value):
    if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
        raise ValueError(f"expected a whole number >= 0, got {value!r}")
    try:
        v = int(value.strip() if isinstance(value, str) else value)
    except (TypeError, ValueError):
        raise ValueError(f"expected a whole number >= 0, got {value!r}") from None
    if v < 0:
        raise ValueError(f"expected a whole number >= 0, got {v}")
    return v


def _camera(value):
    from ..sim.scene import CAMERAS

    if value not in CAMERAS:
        raise ValueError(f"unknown camera {value!r}; cameras: {', '.join(CAMERAS)}")
    return str(value)


def _flag(value):
    if not isinstance(value, bool):
        raise ValueError(f"expected true or false, got {value!r}")
    return value


#: option -> parser of its value (text from the command line, or a YAML value); ValueError says what is wrong.
OPTION_PARSERS = {
    "mass": _number(0.0, 50.0, "kg", open_low=True),
    "size": _numbers("xyz", 0.03, 0.40, "m"),
    "position": _numbers("xy", -10.0, 10.0, "m"),
    "yaw": _number(-math.pi, math.pi, "rad"),
    "friction": _number(0.0, 5.0, "", open_low=True),
    "duration": _number(0.0, 3600.0, "s", open_low=True),
    "seed": _whole,
    "camera": _camera,
    "video": _flag,
    "person": _flag,
}


# The resting hands at the start (the robot frame is the world here): bounds of the hand, wrist and
# forearm collision geoms of each arm at the standing posture in MuJoCo (a test checks them) [m].
HANDS_AT_REST = (((0.06, 0.119, 0.49), (0.39, 0.247, 0.674)), ((0.06, -0.247, 0.49), (0.39, -0.119, 0.674)))


def box_clear_of_hands(position, size, yaw: float, margin: float = 0.01) -> bool:
    """Whether a box on the table (centre (x, y), edge lengths, yaw) stays `margin` [m] clear of
    the resting hands' bounds (HANDS_AT_REST): a box drawn inside a hand would shove the robot
    over at the first physics step."""
    c, s_ = abs(math.cos(yaw)), abs(math.sin(yaw))
    ex, ey = c * size[0] / 2 + s_ * size[1] / 2, s_ * size[0] / 2 + c * size[1] / 2
    lo = (position[0] - ex, position[1] - ey, TABLE_HEIGHT)
    hi = (position[0] + ex, position[1] + ey, TABLE_HEIGHT + size[2])
    for a, b in HANDS_AT_REST:
        if all(lo[k] < b[k] + margin and a[k] - margin < hi[k] for k in range(3)):
            return False
    return True


def draw_box(seed: int) -> dict:
    """The box of campaign trial `seed` (seeded, the same on every machine): mass log-uniform in
    0.2-3 kg, size 8-14 x 14-21 x 8-14 cm, yaw +-0.35 rad, friction 0.2-1.2; position: x from the
    table's front edge to 0.37 m (70 % of the draws; ~ the reach of the default box) or from 0.37
    to 0.50 m (within and beyond reach), y +-0.18 m; the footprint on the table, clear of the
    resting hands (between them, or beyond them when too wide; a box that fits nowhere is drawn
    again from the seed's next stream)."""
    for attempt in range(100):
        box = _draw_box_once(np.random.default_rng(np.random.SeedSequence([int(seed), 13, attempt])))
        if box_clear_of_hands(box["position"], box["size"], box["yaw"], margin=0.0):
            return box
    raise RuntimeError(f"draw_box({seed}): no box clear of the hands in 100 draws")  # never seen


def _draw_box_once(rng) -> dict:
    size = (float(rng.uniform(0.08, 0.14)), float(rng.uniform(0.14, 0.21)), float(rng.uniform(0.08, 0.14)))
    mass = float(np.exp(rng.uniform(np.log(0.2), np.log(3.0))))
    yaw = float(rng.uniform(-0.35, 0.35))
    friction = float(rng.uniform(0.2, 1.2))
    c, s_ = abs(math.cos(yaw)), abs(math.sin(yaw))
    ex = c * size[0] / 2 + s_ * size[1] / 2
    x_min = TABLE_CENTER_XY[0] - TABLE_TOP_SIZE[0] / 2 + ex + 0.005
    x_max = min(0.50, TABLE_CENTER_XY[0] + TABLE_TOP_SIZE[0] / 2 - ex - 0.005)   # the whole footprint on the table
    near = bool(rng.uniform() < 0.7)
    x = float(rng.uniform(*((x_min, max(x_min, min(0.37, x_max))) if near else (min(0.37, x_max), x_max))))
    u = float(rng.uniform(-1.0, 1.0))
    ey = s_ * size[0] / 2 + c * size[1] / 2
    margin = 0.01
    hands_x = max(b[0] for _, b in HANDS_AT_REST) + margin           # the hands' far end
    gap = min(a[1] for a, _ in HANDS_AT_REST if a[1] > 0) - margin   # half the room between them
    if x - ex < hands_x and ey > gap:   # too wide to sit between the hands there: beyond them
        x = min(x_max, hands_x + ex)
    y_max = 0.18 if x - ex >= hands_x - margin else max(0.0, gap - ey)   # beyond the hands' bare bounds: anywhere
    position = (x, u * y_max)
    return {"mass": mass, "size": size, "position": position, "yaw": yaw, "friction": friction}


def load_config(path: str | os.PathLike) -> dict:
    """The options of a --config YAML file (a mapping of OPTION_PARSERS keys), parsed; ValueError
    naming the file and the key."""
    import yaml

    where = f"--config {os.fspath(path)}"
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except OSError as e:
        raise ValueError(f"{where}: cannot read it: {e.strerror or e}") from None
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        raise ValueError(f"{where}: not valid YAML{at}") from None
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise ValueError(f"{where}: expected a mapping of options, got {type(values).__name__}")
    out = {}
    for key, value in values.items():
        if key not in OPTION_PARSERS:
            raise ValueError(f"{where}: unknown key {key!r}; known: {', '.join(OPTION_PARSERS)}")
        try:
            out[key] = OPTION_PARSERS[key](value)
        except ValueError as e:
            raise ValueError(f"{where}: {key}: {e}") from None
    return out


def resolve_options(given: Mapping | None = None, config: str | os.PathLike | None = None) -> GraspOptions:
    """GraspOptions from the defaults, then the box of `seed` (draw_box), then the config file's
    values, then `given` (parsed options, e.g. the command line's; None values are not given).
    ValueError naming the option."""
    given = {k: v for k, v in (given or {}).items() if v is not None}
    unknown = sorted(set(given) - set(OPTION_PARSERS))
    if unknown:
        raise ValueError(f"unknown grasp option(s) {unknown}; known: {', '.join(OPTION_PARSERS)}")
    from_file = load_config(config) if config is not None else {}
    seed = given.get("seed", from_file.get("seed"))
    values = {} if seed is None else draw_box(seed)
    values.update(from_file)
    values.update(given)
    return replace(GraspOptions(), **values).validated()


def main(out: str = "out/grasp", model_name: str | None = None, viewer: bool = False,
         options: GraspOptions | None = None) -> int:
    if model_name not in (None, models.DEFAULT_ICUB):
        print(f"grasp scenario: only {models.DEFAULT_ICUB} is supported, got {model_name!r}", file=sys.stderr)
        return 2
    o = (options or GraspOptions()).validated()
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    video = out_dir / "grasp.mp4" if o.video else None
    log, metrics = run(o.duration, video=None if video is None else os.fspath(video), progress=True, viewer=viewer,
                       **o.run_kwargs())
    metrics["options"] = {f.name: getattr(o, f.name) for f in fields(o)}
    plots = out_dir / "grasp_plots.png"
    plot(log, metrics, plots)
    mpath = out_dir / "grasp_metrics.json"
    mpath.write_text(json.dumps(metrics, indent=2))

    def num(key, fmt=".3f"):
        v = metrics[key]
        return "n/a" if v is None else format(v, fmt)
    verdict = "success" if metrics["success"] else f"FAILED: {metrics['failure_mode']}"
    if metrics["box_touches_robot_at_start"]:
        verdict += " (the box started in contact with the robot: place it clear of the hands)"
    print(f"{verdict}; box held {metrics['box_held_s']:.1f} s (longest {metrics['box_longest_hold_s']:.1f} s), "
          f"lifted {num('box_lift_while_held_m')} m, tilt {num('box_max_tilt_while_held_rad')} rad, squeeze "
          f"{num('squeeze_contact_N', '.1f')} N (F_d {num('squeeze_desired_N', '.1f')} N); CoM margin "
          f"{num('min_com_margin_m')} m; real-time factor {num('real_time_factor', '.1f')} "
          f"({num('real_time_factor_without_rendering', '.1f')} without rendering); tick {num('tick_mean_ms')} ms")
    if video is not None:
        print(f"video:   {video}")
    print(f"plots:   {plots}\nmetrics: {mpath}")
    return 0
