"""The walk scenario (issue 14 part 3): the iCub in MuJoCo (IcubSimSettings.walking()) on an empty floor,
its GraspController's walk behaviour driven by scripted velocity requests, optionally pushed at the
pelvis. Success is read from the physics (MuJoCo's ground truth), never from the controller's state:
the base's tilt and height (no fall), the feet's floor contacts (stepping), the base's travel.

    log, m = run(10.0, commands=[(0.5, (0.0, 0.0, 0.0)), (8.0, None)])   # step in place, stop at 8 s
    m["success"], m["fell"], m["steps"], m["distance_m"]

`commands`: (time [s], (vx, vy, yaw rate) or None = stop or a callable f(controller, backend)) in time order; `pushes`: (start [s],
force (3,) world [N], duration [s]) at root_link.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import models

TILT_MAX_RAD = 0.3        # base tilt beyond this: fallen
BASE_MIN_Z_M = 0.4        # root_link below this: fallen
CONTACT_N = 5.0           # a foot carrying more than this normal force touches the floor
FAR_OBJECT = (5.0, 0.0, 0.5)  # no object in this scene: the controller is told of one far away


def make_controller(model, q_standing, *, dt=0.005, collision=True, sim=None, **settings):
    """The GraspController with auto_grasp off and the servo sag feed-forward and velocity lead for the
    simulated servos of `sim` (IcubSimSettings; default IcubSimSettings.walking()); `settings` override
    GraspControllerSettings attributes (e.g. footstep_feedback=False)."""
    from ..sim.icub_mujoco import IcubSimSettings
    from .grasp import make_controller as make

    sim = sim or IcubSimSettings.walking()
    base = {"auto_grasp": False, "servo_stiffness": sim.kp, "servo_damping": sim.kd}
    return make(model, q_standing, dt=dt, collision=collision, **{**base, **settings})


@dataclass
class Log:
    t: list = field(default_factory=list)
    base: list = field(default_factory=list)          # root_link position, MuJoCo [m]
    tilt: list = field(default_factory=list)          # [rad]
    heading: list = field(default_factory=list)       # the robot's facing direction's yaw, MuJoCo [rad]
    com: list = field(default_factory=list)           # simulated CoM [m]
    contact: list = field(default_factory=list)       # (left, right) feet on the floor (MuJoCo)
    foot_force: list = field(default_factory=list)    # (left, right) floor normal force [N]
    foot_z: list = field(default_factory=list)        # (left, right) height of each foot body's origin, MuJoCo [m]
    walk_state: list = field(default_factory=list)    # the controller's, for the plots only
    stance: list = field(default_factory=list)
    adjustment: list = field(default_factory=list)    # footstep feedback K e applied [m]
    error: list = field(default_factory=list)         # the walk's step error (4, 2) [m, m/s]
    phase: list = field(default_factory=list)
    velocity: list = field(default_factory=list)      # the step's commanded (vx, vy, w)
    status: list = field(default_factory=list)


class FootContacts:
    """Floor contact of each foot from MuJoCo's contacts: the normal force of the floor on the foot's
    bodies (sole box and foot shell)."""

    def __init__(self, backend):
        m = backend.model
        self.m, self.d = m, backend.data
        self.floor = m.geom("floor").id
        self.feet = [{m.body(b).id for b in (f"{s}_foot", f"{s}_ankle_2") if _has_body(m, b)} for s in ("l", "r")]
        self._f6 = np.zeros(6)
        # the foot body whose origin's height says how far the foot is lifted
        self.foot_body = [next(m.body(b).id for b in (f"{s}_foot", f"{s}_ankle_2") if _has_body(m, b)) for s in ("l", "r")]

    def heights(self) -> np.ndarray:
        """(left, right) height of each foot body's origin [m] (MuJoCo)."""
        return np.array([self.d.xpos[b][2] for b in self.foot_body])

    def read(self) -> np.ndarray:
        import mujoco

        m, d = self.m, self.d
        out = np.zeros(2)
        for i in range(d.ncon):
            c = d.contact[i]
            if self.floor not in (c.geom1, c.geom2):
                continue
            other = m.geom_bodyid[c.geom2 if c.geom1 == self.floor else c.geom1]
            for k in range(2):
                if other in self.feet[k]:
                    mujoco.mj_contactForce(m, d, i, self._f6)
                    out[k] += abs(self._f6[0])
        return out


def _has_body(m, name: str) -> bool:
    try:
        m.body(name)
        return True
    except KeyError:
        return False


def run(duration: float = 10.0, *, commands: Sequence = ((0.5, (0.0, 0.0, 0.0)),), pushes: Sequence = (),
        sim: dict | None = None, collision: bool = True, stop_on_fall: bool = True, video: str | None = None,
        camera: str = "side", **settings):
    """Runs the scenario for `duration` [s]; returns (Log, metrics). `sim`: IcubSimSettings.walking() overrides;
    `settings`: GraspControllerSettings overrides; video: MP4 path (None: no rendering) from `camera`."""
    import time

    from ..sim.backend import MujocoBackend
    from ..sim.icub_mujoco import IcubSimSettings
    from ..sim.scene import SceneSettings

    robot = IcubSimSettings.walking(**(sim or {}))
    scene = SceneSettings(robot=robot, table=None, boxes=())
    backend = MujocoBackend(scene, control_substeps=5)
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    if tuple(backend.joint_names) != tuple(model.joint_names):
        raise RuntimeError("MuJoCo and controller joint orders differ")
    ctrl = make_controller(model, q0, dt=backend.dt, collision=collision, sim=robot, **settings)
    for start, force, dur in pushes:
        backend.push("root_link", force, dur, start=start)
    feet = FootContacts(backend)
    rec = None
    if video:
        from ..sim.render import VideoRecorder
        rec = VideoRecorder(backend.model, backend.data, video, fps=15, width=480, height=360, camera=camera)
    log = Log()
    pending = sorted(commands, key=lambda c: c[0])
    k = 0
    wall0 = time.perf_counter()
    fell_at = None
    while backend.time < duration - 1e-9:
        s = backend.read_sensors()
        t = float(s["time"])
        while k < len(pending) and pending[k][0] <= t + 1e-9:
            cmd = pending[k][1]
            if callable(cmd):      # a scenario's own act: cmd(controller, backend)
                cmd(ctrl, backend)
            elif cmd is None:
                ctrl.request_stop()
            else:
                ctrl.request_walk(*cmd)
            k += 1
        s["object_pos"], s["object_quat"] = np.array(FAR_OBJECT), np.array([1.0, 0.0, 0.0, 0.0])
        s["object_lin_vel"], s["object_ang_vel"] = np.zeros(3), np.zeros(3)
        cmd_out = ctrl.step(s)
        backend.write_joint_targets(cmd_out)
        backend.step()
        info = ctrl.info()
        f = feet.read()
        log.t.append(backend.time)
        log.base.append(backend.base_pose()[0])
        log.tilt.append(backend.base_tilt())
        f_dir = backend.world.facing(backend.robot_name)
        log.heading.append(math.atan2(f_dir[1], f_dir[0]))
        log.com.append(backend.robot_com())
        log.foot_force.append(f)
        log.foot_z.append(feet.heights())
        log.contact.append(f > CONTACT_N)
        log.walk_state.append(info["walk_state"])
        log.stance.append(info["stance"])
        log.adjustment.append(np.asarray(info["footstep_adjustment"]))
        log.velocity.append(np.asarray(info["walk_velocity"]))
        log.error.append(np.asarray(info["walk_error"]))
        log.phase.append(info["walk_phase"])
        log.status.append(cmd_out.status)
        if rec is not None:
            rec.capture()
        if fell_at is None and (log.tilt[-1] > TILT_MAX_RAD or log.base[-1][2] < BASE_MIN_Z_M):
            fell_at = backend.time
            if stop_on_fall:
                break
    if rec is not None:
        rec.close()
    m = compute_metrics(log, duration, time.perf_counter() - wall0, commands=pending)
    return log, m


def contact_switches(contact: np.ndarray, dt: float, min_s: float = 0.1) -> int:
    """Single-support phases of either foot at least min_s long (the other foot off the floor), i.e. steps,
    from MuJoCo's contacts (T, 2)."""
    single = contact[:, 0] ^ contact[:, 1]
    side = np.where(contact[:, 0], 0, 1)
    steps, run_len, last = 0, 0, -1
    for i in range(len(single)):
        if single[i]:
            if run_len and side[i] != side[i - 1]:
                run_len = 0
            run_len += 1
            if run_len == int(round(min_s / dt)) and side[i] != last:
                steps += 1
                last = side[i]
        else:
            run_len = 0
    return steps


def speed_error(log: Log, commands: Sequence, settle_s: float = 4.0, window_s: float = 0.8) -> tuple[float, float]:
    """(mean forward speed [m/s], RMS speed error [m/s]) of MuJoCo's base against the requested vx, over the
    times a non-zero request has stood for settle_s (the first-order approach) until the next command; the speed
    is the base's travel over window_s (two steps) along x. nan when no such time."""
    t = np.asarray(log.t)
    x = np.asarray(log.base)[:, 0] if len(t) else np.zeros(0)
    errs, speeds = [], []
    for k, (t0, cmd) in enumerate(commands):
        if cmd is None or callable(cmd) or cmd[0] == 0.0:
            continue
        t1 = commands[k + 1][0] if k + 1 < len(commands) else (t[-1] if len(t) else t0)
        sel = np.flatnonzero((t >= t0 + settle_s) & (t <= t1 - window_s))
        n = int(round(window_s / (t[1] - t[0]))) if len(t) > 1 else 0
        for i in sel:
            if i + n < len(t):
                v = (x[i + n] - x[i]) / (t[i + n] - t[i])
                speeds.append(v)
                errs.append(v - cmd[0])
    if not errs:
        return math.nan, math.nan
    return float(np.mean(speeds)), float(np.sqrt(np.mean(np.square(errs))))


def compute_metrics(log: Log, duration: float, wall: float, commands: Sequence = ()) -> dict:
    t = np.asarray(log.t)
    base = np.asarray(log.base).reshape(-1, 3)
    tilt = np.asarray(log.tilt)
    contact = np.asarray(log.contact, bool).reshape(-1, 2)
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.005
    fell = (not len(t)) or bool(tilt.max() > TILT_MAX_RAD) or bool(base[:, 2].min() < BASE_MIN_Z_M) \
        or bool(t[-1] < duration - 1e-6)
    steps = contact_switches(contact, dt)
    travel = base[-1, :2] - base[0, :2] if len(t) else np.zeros(2)
    m = {
        "duration_s": float(t[-1]) if len(t) else 0.0,
        "fell": fell,
        "max_tilt_rad": float(tilt.max()) if len(t) else math.nan,
        "min_base_z_m": float(base[:, 2].min()) if len(t) else math.nan,
        "steps": int(steps),
        "distance_m": float(np.linalg.norm(travel)),
        "travel_m": [float(travel[0]), float(travel[1])],
        "turned_rad": float(np.sum(np.angle(np.exp(1j * np.diff(np.asarray(log.heading)))))) if len(t) > 1 else 0.0,
        "left_single_support_s": float(np.sum(contact[:, 0] & ~contact[:, 1]) * dt),
        "right_single_support_s": float(np.sum(contact[:, 1] & ~contact[:, 0]) * dt),
        # how far each foot rose above where it started (MuJoCo's foot bodies) [m]
        "foot_lift_m": (np.asarray(log.foot_z).max(axis=0) - np.asarray(log.foot_z)[0]).tolist() if len(t) else [0.0, 0.0],
        "mean_speed_mps": speed_error(log, commands)[0],
        "rms_speed_error_mps": speed_error(log, commands)[1],
        "held_ticks": int(sum(s != "tracking" for s in log.status)),
        "wall_s": wall,
        "failure_mode": "fell" if fell else "",
    }
    m["success"] = not fell
    return m


def plot(log: Log, metrics: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(log.t)
    base = np.asarray(log.base)
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(t, base[:, 0], label="base x")
    ax[0].plot(t, base[:, 1], label="base y")
    ax[0].plot(t, base[:, 2], label="base z")
    ax[0].set_ylabel("[m]")
    ax[0].legend(loc="upper left")
    ax[1].plot(t, log.tilt)
    ax[1].axhline(TILT_MAX_RAD, color="r", ls="--", lw=0.8)
    ax[1].set_ylabel("tilt [rad]")
    f = np.asarray(log.foot_force)
    ax[2].plot(t, f[:, 0], label="left")
    ax[2].plot(t, f[:, 1], label="right")
    ax[2].set_ylabel("floor force [N]")
    ax[2].legend(loc="upper left")
    a = np.asarray(log.adjustment)
    ax[3].plot(t, a[:, 0], label="feedback x")
    ax[3].plot(t, a[:, 1], label="feedback y")
    ax[3].set_ylabel("[m]")
    ax[3].set_xlabel("t [s]")
    ax[3].legend(loc="upper left")
    fig.suptitle(f"walk: success {metrics['success']}, steps {metrics['steps']}, distance {metrics['distance_m']:.2f} m")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


#: The demo: step in place from 0.5 s, walk forward at 0.1 m/s from 2 s, stop at 10 s, stand.
DEFAULT_SCRIPT = ((0.5, (0.0, 0.0, 0.0)), (2.0, (0.1, 0.0, 0.0)), (10.0, None))
DEMO_S = 20.0
DEMO_MIN_TRAVEL_M = 0.5


def main(out: str = "out/walk", model_name: str | None = None, video: bool = True) -> int:
    """`dshumanoid run walk`: the demo script; walk.mp4 (unless video False), walk_plots.png and
    walk_metrics.json in `out`. Success (from MuJoCo): no fall and at least 0.5 m forward."""
    if model_name is not None and model_name != models.DEFAULT_ICUB:
        raise ValueError(f"the walk scenario runs {models.DEFAULT_ICUB} only, not {model_name!r}")
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    log, m = run(DEMO_S, commands=DEFAULT_SCRIPT, video=os.fspath(d / "walk.mp4") if video else None)
    travel_x = m["travel_m"][0]
    if not m["fell"] and travel_x < DEMO_MIN_TRAVEL_M:
        m["success"], m["failure_mode"] = False, "did_not_walk"
    plot(log, m, d / "walk_plots.png")
    (d / "walk_metrics.json").write_text(json.dumps(m, indent=2))
    print(f"walk: success {m['success']} ({m['failure_mode'] or 'ok'}), {m['steps']} steps, "
          f"{travel_x:.2f} m forward, mean speed {m['mean_speed_mps']:.3f} m/s "
          f"(RMS error {m['rms_speed_error_mps']:.3f}), max tilt {m['max_tilt_rad']:.3f} rad; wrote {os.fspath(d)}")
    return 0 if m["success"] else 1


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(main(os.environ.get("OUT", "out/walk")), indent=2))
