"""`dshumanoid run walk` (issue 14 parts 4-5): the iCub walks to a target through the walk-DS (the C++
controller's request_walk_to: each tick the walk-DS on the estimated CoM gives the velocity and the heading
rate, saturated at the walking limits), takes a sideways push on the way, turns in place to the final
heading and stops there. Success is read from MuJoCo: no fall, the robot's CoM within TARGET_TOL_M of the
target and its facing within HEADING_TOL_RAD of the heading at the end, standing (both feet down).

    log, m = run(TARGET, HEADING)        # m["success"], m["target_error_m"], m["heading_error_rad"]
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from . import walk

TARGET = (0.6, 0.25)          # the CoM's target, MuJoCo world [m] (the robot starts near the origin facing +x)
HEADING = math.pi / 4         # final facing [rad]
PUSH = (5.0, (0.0, -30.0, 0.0), 0.1)   # 3 N.s to the right at the pelvis on the way
# the walk-DS slower than its default (gain 0.5 1/s) and the walk's velocity approach faster (2 1/s): the
# closed loop of the two first-order lags is then critically damped (gain 1 and 0.5 1/s overshot 0.15 m);
# the heading likewise (heading gain 2 overshot the final turn by 0.25 rad after the stop)
WALK_TO = dict(gain=0.5, heading_gain=1.0, heading_tolerance=0.05)
SETTINGS = dict(walk_velocity_rate=(2.0, 2.0, 2.0))
TARGET_TOL_M = 0.1
HEADING_TOL_RAD = 0.2
DEMO_S = 24.0
WINDOW_S = 0.8                # speed over two steps


def walk_to_command(x: float, y: float, heading: float, **kwargs):
    """A walk.run command: request_walk_to the MuJoCo-world (x, y, heading) given in the controller's world."""
    def act(ctrl, backend):
        T = np.asarray(ctrl.world_transform)         # sensor (MuJoCo) world -> controller world
        z = float(backend.robot_com()[2])
        p = T[:3, :3] @ np.array([x, y, z]) + T[:3, 3]
        yaw = math.atan2(T[1, 0], T[0, 0])
        ctrl.request_walk_to(float(p[0]), float(p[1]), float(heading + yaw), **kwargs)
    return act


def speed_metrics(log, t_start: float, requested=None) -> tuple[float, float]:
    """(mean planar speed of MuJoCo's CoM [m/s] while walking, RMS error of that speed against `requested`:
    t -> desired planar speed [m/s], nan if None) over WINDOW_S windows from t_start."""
    t = np.asarray(log.t)
    c = np.asarray(log.com)[:, :2]
    walking = np.asarray([s not in ("idle",) for s in log.walk_state])
    n = int(round(WINDOW_S / (t[1] - t[0]))) if len(t) > 1 else 0
    speeds, errs = [], []
    for i in range(0, len(t) - n, max(n // 4, 1)):
        if t[i] < t_start or not walking[i] or not walking[i + n]:
            continue
        v = float(np.linalg.norm(c[i + n] - c[i]) / (t[i + n] - t[i]))
        speeds.append(v)
        if requested is not None:
            errs.append(v - requested(i, i + n))
    mean = float(np.mean(speeds)) if speeds else math.nan
    rms = float(np.sqrt(np.mean(np.square(errs)))) if errs else math.nan
    return mean, rms


def run(target=TARGET, heading=HEADING, *, duration: float = DEMO_S, pushes=(PUSH,), video: str | None = None,
        walk_to: dict | None = None, **settings):
    """The walk to `target` (MuJoCo world CoM [m]) and `heading` [rad]; (walk.Log, metrics). walk_to: keyword
    arguments of request_walk_to (gain, max_speed, ...); settings: GraspControllerSettings overrides."""
    settings = {**SETTINGS, **settings}
    settings["walk_velocity_rate"] = np.asarray(settings["walk_velocity_rate"], float)
    walk_to = {**WALK_TO, **(walk_to or {})}
    log, m = walk.run(duration, commands=[(0.5, walk_to_command(target[0], target[1], heading, **walk_to))],
                      pushes=pushes, video=video, **settings)
    com = np.asarray(log.com)
    err = float(np.linalg.norm(com[-1, :2] - np.asarray(target))) if len(com) else math.nan
    herr = abs(math.remainder(log.heading[-1] - heading, 2 * math.pi)) if log.heading else math.nan
    inside = np.flatnonzero(np.linalg.norm(com[:, :2] - np.asarray(target), axis=1) <= TARGET_TOL_M) if len(com) else []
    vel = np.asarray(log.velocity).reshape(-1, 3)

    def requested(i, j):  # the walk-DS's request as the steps took it (planar speed)
        return float(np.mean(np.linalg.norm(vel[i:j, :2], axis=1)))

    mean, rms = speed_metrics(log, 0.5 + 2.0, requested)
    stopped = bool(log.walk_state) and log.walk_state[-1] == "idle"
    m.update({
        "target_m": [float(target[0]), float(target[1])], "heading_rad": float(heading),
        "target_error_m": err, "heading_error_rad": herr,
        "reached_target_s": float(log.t[inside[0]]) if len(inside) else math.nan,
        "stopped": stopped, "mean_speed_mps": mean, "rms_speed_error_mps": rms,
        "base_target_error_m": float(np.linalg.norm(np.asarray(log.base)[-1, :2] - np.asarray(target)))
        if log.base else math.nan,
    })
    if not m["fell"]:
        if not err <= TARGET_TOL_M:
            m["success"], m["failure_mode"] = False, "missed_target"
        elif not herr <= HEADING_TOL_RAD:
            m["success"], m["failure_mode"] = False, "wrong_heading"
        elif not stopped:
            m["success"], m["failure_mode"] = False, "did_not_stop"
    return log, m


def main(out: str = "out/walk", model_name: str | None = None, video: bool = True) -> int:
    """`dshumanoid run walk`: walk.mp4 (unless video False), walk_plots.png and walk_metrics.json in `out`."""
    from .. import models

    if model_name is not None and model_name != models.DEFAULT_ICUB:
        raise ValueError(f"the walk scenario runs {models.DEFAULT_ICUB} only, not {model_name!r}")
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    log, m = run(video=os.fspath(d / "walk.mp4") if video else None)
    walk.plot(log, m, d / "walk_plots.png")
    (d / "walk_metrics.json").write_text(json.dumps(m, indent=2))
    print(f"walk: success {m['success']} ({m['failure_mode'] or 'ok'}), {m['steps']} steps, CoM "
          f"{m['target_error_m']:.3f} m from the target, facing {m['heading_error_rad']:.3f} rad off, mean speed "
          f"{m['mean_speed_mps']:.3f} m/s (RMS error {m['rms_speed_error_mps']:.3f}), max tilt "
          f"{m['max_tilt_rad']:.3f} rad; wrote {os.fspath(d)}")
    return 0 if m["success"] else 1
