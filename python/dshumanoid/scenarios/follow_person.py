"""`dshumanoid run follow-person` (issue 15 part 2, the paper's co-manipulation with a human): a person hands
the iCub a box and leads it by the box along a path (default 3 m with two 90-degree turns: 1 m ahead, 1 m to
the left, 1 m ahead), and the robot follows, holding it.

The person (`Person`, an actor on the physics only): holds the box out in front of the robot where the grasp
scenario's table would put it (a force-limited grip, `FollowPath`, that gives way upward only); lets go when the
robot has lifted it LIFTED_M out of the hand; LEAD_AFTER_S later takes the box again through a force-limited spring-damper (`SpringPull`, no weld,
horizontal: the robot carries the weight) whose anchor walks the path at the person's speed, turned with its
heading about the robot's CoM as guided_walk's hands are.

The robot (the controller alone): auto_grasp takes the box once reachable, lifts and holds it; in
Hold (LEAD_HOLD_S into it) the scenario requests guided walking (`request_guided_walk`): led, the hold pose keeps
still and both arms yield alike to the pull on the box (Hold's external force, the arm admittance), and the
hands' displacement times the gain is the walking velocity, turning toward a pull ahead.

Metrics from MuJoCo (as guided_walk's: the robot's CoM projected on the person's path from where the CoM was
when the person started): progress_m, lag_s (mean after LAG_FROM_S of leading), lag_max_s, mean_speed_mps,
rms_speed_error_mps, steps, fell; box_held_at_end (both hands touch it and it is off the floor), dropped;
success: handed over, no fall, no drop, held at the end, progress >= FOLLOW_SHARE of the path, lag_s <=
MAX_LAG_S.

    log, m = run()          # m["success"], m["failure_mode"], m["lag_s"], m["progress_m"]
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import models
from ..sim.actors import Actor, FollowPath, Grip, SpringPull
from .grasp import BOX_SIZE, TABLE_HEIGHT
from .guided_walk import GUIDANCE, PATH, SETTINGS, PersonPath, follow_trace, plot_progress
from .walk import BASE_MIN_Z_M, TILT_MAX_RAD   # fallen: base tilt beyond, or root_link below

BOX = "box"
BOX_MASS = 0.5
BOX_CONTACT_S = 0.005      # as walk-to-grasp's: at MuJoCo's 0.02 s the squeezed box creeps through the palms walking
REACH_X_M = 0.31           # the box's centre ahead of the base where the grasp scenario grasps it [m]
HANDS = ("l_hand", "r_hand")   # the robot's hand bodies in MuJoCo
LIFTED_M = 0.02            # the box this far above where it was held out: the robot took it, the person lets go [m]
LEAD_AFTER_S = 2.0         # the person starts leading this long after the lift [s]
LEAD_HOLD_S = 1.0          # the robot is led (guided walking requested) after this long in Hold [s]
SPEED = 0.1                # the person's walking speed [m/s]
# the person's pull on the box [N/m, N.s/m, N], a gentle lead: a 10 N pull dragged the box through the palms
# (8 cm in 20 s, MuJoCo's soft contacts creep) until the slip check let it go at the second turn
SPRING = dict(stiffness=60.0, damping=20.0, max_force=6.0)
# guided walking as guided_walk's, the arms softer (12 mm/N: with 8 mm/N at 6 N the robot lagged 1.03 s)
GUIDANCE = {**GUIDANCE, "arm_compliance": 0.012}
FOLLOW_SHARE = 0.8
MAX_LAG_S = 1.0
LAG_FROM_S = 5.0           # lag counted from this long after the person starts [s]
DROPPED_Z_M = 0.3          # the box's centre below this: on the floor [m]
DEMO_S = 60.0

FAILURE_MODES = {
    "fell": "the robot fell (base tilt > 0.3 rad or below 0.4 m)",
    "not_handed_over": "the box was never lifted out of the person's hand",
    "dropped": "the box fell to the floor",
    "not_held": "the box is not in both hands at the end",
    "did_not_follow": f"the robot's CoM came less than {FOLLOW_SHARE} of the way along the person's path",
    "lagged": f"the robot followed more than {MAX_LAG_S} s behind the person on average",
    "diverged": "the simulation diverged",
}


class Person(Actor):
    """Hands the box over and leads the robot by it (module docstring). `handed_at`, `lifted_at`, `lead_start`
    [s] (None until then); `path` (the PersonPath once leading), `origin` (the CoM xy it is laid from), `spring`."""

    def __init__(self, points=PATH, speed: float = SPEED, spring: dict | None = None, robot: str = "icub"):
        self.points, self.speed = points, float(speed)
        PersonPath(points, speed)          # checks the path now, not at the handover
        self.spring_kw = {**SPRING, **(spring or {})}
        self.robot = robot
        self.grip: FollowPath | None = None
        self.spring: SpringPull | None = None
        self.path: PersonPath | None = None
        self.origin = np.zeros(2)
        self.handed_at = self.lifted_at = self.lead_start = None
        self._z0 = math.nan
        self._hand = np.zeros(3)
        self.done = False

    def _anchor(self, box0: np.ndarray, t: float) -> np.ndarray:
        p = self.path
        s = p.s(t)
        psi = p.heading(s)
        c, sn = math.cos(psi), math.sin(psi)
        off = box0[:2] - self.origin
        xy = self.origin + p.position(s) + np.array([c * off[0] - sn * off[1], sn * off[0] + c * off[1]])
        return np.array([xy[0], xy[1], box0[2]])

    def update(self, world, t: float) -> None:
        pos = world.object_pose(BOX)[0]
        if self.grip is None:                                  # holding it out, where it is at the start
            x0, q0 = world.object_pose(BOX)
            self._z0 = float(x0[2])
            self._hand = x0.copy()
            self.grip = FollowPath(BOX, lambda _t, q=q0.copy(): (self._hand, q), hold=True,
                                   grip=Grip(stiffness=200.0, damping=20.0, max_force=20.0))
        if self.lifted_at is None:
            # the person's hand gives way upward only (a robot lifting it takes it; the hands' own sag is no
            # taking: without the hand under it, the grasp's target followed the sinking box down 1.5 cm and
            # the robot crouched 8 cm, leaning 0.2 rad)
            self._hand[2] = max(self._hand[2], float(pos[2]))
            if pos[2] >= self._z0 + LIFTED_M:
                self.grip.release(world)
                self.handed_at = self.lifted_at = t
            else:
                self.grip.update(world, t)
            return
        if self.lead_start is None:
            if t - self.lifted_at < LEAD_AFTER_S - 1e-9:
                return
            self.lead_start = t
            self.origin = world.robot_com(self.robot)[:2].copy()
            self.path = PersonPath(self.points, self.speed, start=t)
            box0 = pos.copy()
            self.spring = SpringPull(BOX, lambda tt: self._anchor(box0, tt), **self.spring_kw)
        self.spring.update(world, t)

    def stop(self, world) -> None:
        if self.grip is not None:
            self.grip.stop(world)


@dataclass
class Log:
    t: list = field(default_factory=list)
    com: list = field(default_factory=list)        # MuJoCo [m]
    box: list = field(default_factory=list)
    tilt: list = field(default_factory=list)       # base [rad]
    held: list = field(default_factory=list)       # both hands touch the box
    pull: list = field(default_factory=list)       # the person's force on the box [N]
    phase: list = field(default_factory=list)      # the controller's, for the plots
    locomotion: list = field(default_factory=list)
    walk_velocity: list = field(default_factory=list)  # the guided request (vx, vy, wz)
    contact: list = field(default_factory=list)    # each foot on the floor (MuJoCo)
    walk_state: list = field(default_factory=list)  # the controller's, for speed_metrics' windows
    tick_s: list = field(default_factory=list)     # the controller's tick on its own clock [s] (bench walk-grasp)


def make_world():
    """The World: the iCub (walking settings) at the origin facing +x, the box held out in front of it."""
    from ..sim.icub_mujoco import IcubSimSettings
    from ..sim.scene import BoxSpec
    from ..sim.world import RobotPlacement, World, WorldSettings

    box = BoxSpec(BOX, tuple(float(v) for v in BOX_SIZE), BOX_MASS, (REACH_X_M, 0.0, TABLE_HEIGHT + BOX_SIZE[2] / 2),
                  rgba=(0.85, 0.45, 0.1, 1.0), contact_time_constant=BOX_CONTACT_S)
    robot = RobotPlacement("icub", "", (0.0, 0.0), 0.0, settings=IcubSimSettings.walking(), target_object=BOX)
    return World(WorldSettings(robots=(robot,), tables=(), boxes=(box,), control_substeps=5))


def run(*, points=PATH, speed: float = SPEED, duration: float | None = None, guidance: dict | None = None,
        spring: dict | None = None, video: str | None = None, collision: bool = True, **settings):
    """The follow; (Log, metrics). points: the person's path (robot frame at the lead's start: x ahead, y left)
    [m]; guidance: request_guided_walk's keywords; spring: the person's SpringPull; settings:
    GraspControllerSettings overrides. duration default: the handover, the path at `speed` and 6 s."""
    import time

    from ..sim.loop import run as run_loop
    from ..sim.world import SimulationError
    from . import walk

    path_len = PersonPath(points, speed).length
    duration = duration or 12.0 + path_len / speed + 6.0
    guidance = {**GUIDANCE, **(guidance or {})}
    world = make_world()
    model = models.load_icub()
    s = {**SETTINGS, **settings}
    for k in ("walk_velocity_rate", "walk_speed_limits"):
        s[k] = np.asarray(s[k], float)
    ctrl = walk.make_controller(model, models.standing_configuration(model), dt=world.control_dt, collision=collision,
                                sim=world.placement("icub").settings, **{**s, "auto_grasp": True})
    person = Person(points, speed, spring)
    feet = walk.FootContacts(world)
    rec = None
    if video:
        from ..sim.render import VideoRecorder
        rec = VideoRecorder(world.model, world.data, video, fps=15, width=480, height=360, camera="side")
    log = Log()
    state = {"fell": False, "diverged": False, "led_at": None, "hold_since": None}
    wall0 = time.perf_counter()

    def on_tick(w):
        t = w.time
        i = ctrl.info()
        if i["phase"] == "hold":
            state["hold_since"] = t if state["hold_since"] is None else state["hold_since"]
        else:
            state["hold_since"] = None
        if state["led_at"] is None and state["hold_since"] is not None and t - state["hold_since"] >= LEAD_HOLD_S:
            ctrl.request_guided_walk(**guidance)
            state["led_at"] = t
        log.t.append(t)
        log.com.append(w.robot_com("icub"))
        log.box.append(np.array(w.object_pose(BOX)[0]))
        log.tilt.append(w.base_tilt("icub"))
        touching = {b for b, _ in w.contacts("icub", BOX)}
        log.held.append(all(h in touching for h in HANDS))
        log.pull.append(person.spring.force.copy() if person.spring is not None else np.zeros(3))
        log.phase.append(i["phase"])
        log.locomotion.append(i["locomotion"])
        log.walk_velocity.append(np.asarray(i["walk_command_velocity"], float).copy())
        log.contact.append(feet.read() > walk.CONTACT_N)
        log.walk_state.append(i["walk_state"])
        log.tick_s.append(float(ctrl.tick_seconds[0]))
        if rec is not None:
            rec.capture()
        if log.tilt[-1] > TILT_MAX_RAD or w.base_pose("icub")[0][2] < BASE_MIN_Z_M:
            state["fell"] = True

    t_run = 0.0
    try:
        while t_run < duration - 1e-9 and not state["fell"]:
            step = min(1.0, duration - t_run)
            run_loop(world, {"icub": ctrl}, [person], step, callbacks=[on_tick])
            t_run += step
    except SimulationError:
        state["diverged"] = True
    finally:
        if rec is not None:
            rec.close()
    m = compute_metrics(log, person, state, time.perf_counter() - wall0)
    m["guidance_gain"] = float(guidance["gain"])
    return log, m


def compute_metrics(log: Log, person: Person, state: dict, wall: float) -> dict:
    """The run's metrics from MuJoCo (module docstring)."""
    from .walk import contact_switches
    from .walk_to import speed_metrics

    t = np.asarray(log.t)
    box = np.asarray(log.box).reshape(-1, 3)
    dropped = bool(len(box)) and bool(np.any(box[:, 2] < DROPPED_Z_M))
    held_end = bool(log.held) and log.held[-1] and not dropped
    m = {
        "success": False, "failure_mode": "",
        "fell": bool(state["fell"]), "box_dropped": dropped, "box_held_at_end": held_end,
        "handed_over_s": person.handed_at, "lifted_s": person.lifted_at, "lead_start_s": person.lead_start,
        "guided_from_s": state["led_at"],
        "max_tilt_rad": float(np.max(log.tilt)) if log.tilt else math.nan,
        "max_pull_N": float(np.max(np.linalg.norm(np.asarray(log.pull).reshape(-1, 3), axis=1))) if log.pull else 0.0,
        "duration_s": float(t[-1]) if len(t) else 0.0,
        "wall_s": wall, "real_time_factor": (float(t[-1]) / wall) if len(t) and wall > 0 else math.nan,
        "progress_m": 0.0, "lag_s": math.nan, "lag_max_s": math.nan, "final_path_error_m": math.nan,
        "mean_speed_mps": math.nan, "rms_speed_error_mps": math.nan,
        "steps": contact_switches(np.asarray(log.contact, bool).reshape(-1, 2), float(t[1] - t[0])) if len(t) > 1 else 0, "path_length_m": float(PersonPath(person.points, person.speed).length),
        "person_speed_mps": person.speed,
    }
    p = person.path
    trace = {"t": [], "progress": [], "person": []}
    if p is not None and len(t):
        com = np.asarray(log.com)[:, :2] - person.origin
        tr = follow_trace(p, t, com, p.start + LAG_FROM_S)
        end = p.start + p.length / p.speed
        mean, rms = speed_metrics(log, p.start, lambda i, j: p.speed if p.start <= t[i] and t[j] <= end else 0.0)
        m.update({
            "progress_m": tr["progress_m"], "lag_s": tr["lag_s"], "lag_max_s": tr["lag_max_s"],
            "mean_speed_mps": mean, "rms_speed_error_mps": rms,
            "final_path_error_m": float(np.linalg.norm(com[-1] - p.position(p.length))),
        })
        trace = {k: tr[k] for k in ("t", "progress", "person")}
    m["_trace"] = trace
    if state["diverged"]:
        m["failure_mode"] = "diverged"
    elif m["fell"]:
        m["failure_mode"] = "fell"
    elif person.lifted_at is None:
        m["failure_mode"] = "not_handed_over"
    elif dropped:
        m["failure_mode"] = "dropped"
    elif not held_end:
        m["failure_mode"] = "not_held"
    elif m["progress_m"] < FOLLOW_SHARE * m["path_length_m"]:
        m["failure_mode"] = "did_not_follow"
    elif not m["lag_s"] <= MAX_LAG_S:
        m["failure_mode"] = "lagged"
    else:
        m["success"] = True
    return m


def plot(log: Log, m: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_progress(ax[0], m["_trace"])
    com, box = np.asarray(log.com), np.asarray(log.box)
    ax[1].plot(com[:, 0], com[:, 1], label="CoM (MuJoCo)")
    ax[1].plot(box[:, 0], box[:, 1], label="box")
    ax[1].set_aspect("equal")
    ax[1].legend()
    fig.suptitle(f"follow-person: success {m['success']} ({m['failure_mode'] or 'ok'}), lag {m['lag_s']:.2f} s")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(out: str = "out/follow-person", model_name: str | None = None, video: bool = True) -> int:
    """`dshumanoid run follow-person`: follow_person.mp4 (unless video False), follow_person_plots.png and
    follow_person_metrics.json in `out`."""
    if model_name is not None and model_name != models.DEFAULT_ICUB:
        raise ValueError(f"the follow-person scenario runs {models.DEFAULT_ICUB} only, not {model_name!r}")
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    log, m = run(video=os.fspath(d / "follow_person.mp4") if video else None)
    plot(log, m, d / "follow_person_plots.png")
    m.pop("_trace")
    (d / "follow_person_metrics.json").write_text(json.dumps(m, indent=2))
    print(f"follow-person: success {m['success']} ({m['failure_mode'] or 'ok'}), progress {m['progress_m']:.2f} of "
          f"{m['path_length_m']:.1f} m, lag {m['lag_s']:.2f} s (max {m['lag_max_s']:.2f}), max pull "
          f"{m['max_pull_N']:.1f} N; wrote {os.fspath(d)}")
    return 0 if m["success"] else 1
