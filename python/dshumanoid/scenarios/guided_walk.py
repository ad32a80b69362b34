"""`dshumanoid run guided-walk` (issue 14 parts 4-5): a simulated person leads the iCub by its hands along
a path (3 m with two turns: 1 m ahead, 1 m to the left, 1 m ahead again), and the controller's guided
walking (request_guided_walk: the idle arms yield to the wrist F/T force, and the hands' displacement
from their hold pose, the admittance's offset plus the servos' deflection measured from the joint
encoders' FK against the commanded hands, times a gain is the walk velocity; it turns toward a pull
ahead) follows. The person is two force-limited spring-dampers (sim.actors.SpringPull) from the hands to points
that move along the path with it (their offsets turned with the path's heading), not welds.

Metrics from MuJoCo (the robot's CoM projected on the path): `progress_m` (arc length reached), `lag_s`
(how far behind the person the robot's progress is, in seconds of the person's walk: mean over the walk
after LAG_FROM_S; `lag_max_s` its largest), mean_speed_mps, rms_speed_error_mps (CoM speed against the
person's), steps, fell; success: no fall, progress >= FOLLOW_SHARE of the path, lag_s <= MAX_LAG_S.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from . import walk
from .walk_to import speed_metrics

PATH = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (2.0, 1.0))   # relative to the robot's start, facing +x [m]
SPEED = 0.1               # the person's walking speed [m/s]
START_S = 3.0             # the person starts walking (the robot steps in place from 0.5 s) [s]
TURN_BLEND_M = 0.2        # the person's heading turns over +-this around a corner [m]
# each hand [N/m, N.s/m, N]: 15-20 N per hand tipped the robot over (tilt 0.2-0.3 rad within 3 s) before it moved
SPRING = dict(stiffness=150.0, damping=20.0, max_force=10.0)
# the arms yield to the pull (arm admittance 8 mm/N: a 5 N pull moves the hands 3 cm; with stiff arms the servos
# deflect 0.2-0.4 mm/N and the whole robot leaned instead of walking): velocity 6/s per metre beyond 5 mm
GUIDANCE = dict(gain=6.0, deadband=0.005, turn_gain=1.0, arm_compliance=0.008)
# the walk's velocity follows a request within ~1 s (rate 1/s; the default 0.5/s lagged the person by 1.3 s on
# average); faster limits (0.2 m/s, 0.08 m/s sideways) fell at the first corner, measured (docs/walking.md)
SETTINGS = dict(walk_speed_limits=(0.15, 0.05, 0.5), walk_velocity_rate=(1.0, 1.0, 2.0))
FOLLOW_SHARE = 0.8
MAX_LAG_S = 1.0
LAG_FROM_S = 8.0


class PersonPath:
    """The person's walk: arc length s(t) at `speed` from `start` (then stopped at the end), position P(s)
    on the polyline and heading psi(s) (blended linearly over +-blend around each corner)."""

    def __init__(self, points=PATH, speed=SPEED, start=START_S, blend=TURN_BLEND_M):
        self.p = np.asarray(points, float)
        if self.p.ndim != 2 or self.p.shape[1] != 2 or len(self.p) < 2:
            raise ValueError(f"path: expected >= 2 points (x, y), got shape {self.p.shape}")
        seg = np.diff(self.p, axis=0)
        self.len = np.linalg.norm(seg, axis=1)
        if not (self.len > 0).all():
            raise ValueError("path: two consecutive points are the same")
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"path: speed must be > 0, got {speed!r}")
        self.cum = np.concatenate([[0.0], np.cumsum(self.len)])
        self.length = float(self.cum[-1])
        self.yaw = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        self.speed, self.start, self.blend = float(speed), float(start), float(blend)

    def s(self, t: float) -> float:
        return float(np.clip(self.speed * (t - self.start), 0.0, self.length))

    def position(self, s: float) -> np.ndarray:
        i = int(np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.len) - 1))
        return self.p[i] + (s - self.cum[i]) / self.len[i] * (self.p[i + 1] - self.p[i])

    def heading(self, s: float) -> float:
        psi = float(self.yaw[0])
        for k in range(1, len(self.yaw)):   # each corner's turn, spread over +-blend
            a = np.clip((s - (self.cum[k] - self.blend)) / (2 * self.blend), 0.0, 1.0)
            psi += a * float(self.yaw[k] - self.yaw[k - 1])
        return psi

    def progress(self, xy: np.ndarray) -> float:
        """Arc length of the point of the path closest to xy."""
        best, arg = math.inf, 0.0
        for i in range(len(self.len)):
            d = self.p[i + 1] - self.p[i]
            u = float(np.clip(np.dot(xy - self.p[i], d) / self.len[i] ** 2, 0.0, 1.0))
            dist = float(np.linalg.norm(self.p[i] + u * d - xy))
            if dist < best:
                best, arg = dist, float(self.cum[i] + u * self.len[i])
        return arg


def follow_trace(path: PersonPath, t: np.ndarray, com: np.ndarray, lag_from: float, every: int = 10) -> dict:
    """How a robot follows a person along `path`: its CoM xy (T, 2) (relative to the path's origin) projected on
    the path against the person's arc length, every `every`-th sample of t [s]: {"t", "progress", "person"}
    (lists) and progress_m (the last projection), lag_s / lag_max_s (mean / largest of (person - robot) / speed
    from lag_from [s] on, nan before)."""
    ts = np.asarray(t)[::every]
    sigma = np.array([path.progress(c) for c in np.asarray(com)[::every]])
    s_person = np.array([path.s(x) for x in ts])
    lag = (s_person - sigma) / path.speed
    sel = ts >= lag_from
    return {"t": ts.tolist(), "progress": sigma.tolist(), "person": s_person.tolist(),
            "progress_m": float(sigma[-1]) if len(sigma) else 0.0,
            "lag_s": float(np.mean(lag[sel])) if sel.any() else math.nan,
            "lag_max_s": float(np.max(lag[sel])) if sel.any() else math.nan}


def plot_progress(ax, trace: dict) -> None:
    """The person's arc length and the robot's projected progress against time (follow_trace's)."""
    ax.plot(trace["t"], trace["person"], label="person (arc length)")
    ax.plot(trace["t"], trace["progress"], label="robot's CoM (projected)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("along the path [m]")
    ax.legend()


def run(*, path: PersonPath | None = None, duration: float | None = None, guidance: dict | None = None,
        spring: dict | None = None, video: str | None = None, **settings):
    """The guided walk; (walk.Log, metrics). guidance: request_guided_walk's keywords (gain 0: the break);
    spring: SpringPull's stiffness, damping, max_force; settings: GraspControllerSettings overrides."""
    from ..sim.actors import SpringPull

    path = path or PersonPath()
    duration = duration or path.start + path.length / path.speed + 4.0
    guidance = {**GUIDANCE, **(guidance or {})}
    spring = {**SPRING, **(spring or {})}
    settings = {**SETTINGS, **settings}
    for k in ("walk_speed_limits", "walk_velocity_rate"):
        settings[k] = np.asarray(settings[k], float)
    frame = {}

    def begin(ctrl, backend):   # at t=0: the person takes both hands where they are
        c0 = backend.robot_com()[:2].copy()
        frame["c0"] = c0
        for side in ("l", "r"):
            bid = backend.world.body_id(f"{side}_hand")
            h0 = backend.data.xpos[bid].copy()

            def anchor(t, h0=h0):
                s = path.s(t)
                psi = path.heading(s)
                c, sn = math.cos(psi), math.sin(psi)
                off = h0[:2] - c0
                xy = c0 + path.position(s) + np.array([c * off[0] - sn * off[1], sn * off[0] + c * off[1]])
                return np.array([xy[0], xy[1], h0[2]])

            backend.add_actor(SpringPull(f"{side}_hand", anchor, **spring))

    def guide(ctrl, backend):
        ctrl.request_guided_walk(**guidance)

    log, m = walk.run(duration, commands=[(0.0, begin), (0.5, guide)], **({"video": video} if video else {}),
                      **settings)
    t = np.asarray(log.t)
    com = np.asarray(log.com)[:, :2] - frame["c0"]
    tr = follow_trace(path, t, com, LAG_FROM_S)
    person_speed = lambda i, j: path.speed if path.start <= t[i] and t[j] <= path.start + path.length / path.speed \
        else 0.0  # noqa: E731
    mean, rms = speed_metrics(log, path.start, person_speed)
    m.update({
        "path_length_m": path.length, "person_speed_mps": path.speed, "guidance_gain": float(guidance["gain"]),
        "progress_m": tr["progress_m"], "lag_s": tr["lag_s"], "lag_max_s": tr["lag_max_s"],
        "mean_speed_mps": mean, "rms_speed_error_mps": rms,
        "final_path_error_m": float(np.linalg.norm(com[-1] - path.position(path.length))) if len(com) else math.nan,
    })
    if not m["fell"]:
        if m["progress_m"] < FOLLOW_SHARE * path.length:
            m["success"], m["failure_mode"] = False, "did_not_follow"
        elif not m["lag_s"] <= MAX_LAG_S:
            m["success"], m["failure_mode"] = False, "lagged"
    m["_trace"] = {k: tr[k] for k in ("t", "progress", "person")}
    return log, m


def plot(log, m, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = m["_trace"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_progress(ax[0], tr)
    com = np.asarray(log.com)
    ax[1].plot(np.asarray(PATH)[:, 0] + com[0, 0], np.asarray(PATH)[:, 1] + com[0, 1], "k--", label="path")
    ax[1].plot(com[:, 0], com[:, 1], label="CoM (MuJoCo)")
    ax[1].set_aspect("equal")
    ax[1].legend()
    fig.suptitle(f"guided walk: success {m['success']} ({m['failure_mode'] or 'ok'}), lag {m['lag_s']:.2f} s")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(out: str = "out/guided-walk", model_name: str | None = None, video: bool = True) -> int:
    """`dshumanoid run guided-walk`: guided_walk.mp4 (unless video False), guided_walk_plots.png and
    guided_walk_metrics.json in `out`."""
    from .. import models

    if model_name is not None and model_name != models.DEFAULT_ICUB:
        raise ValueError(f"the guided-walk scenario runs {models.DEFAULT_ICUB} only, not {model_name!r}")
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    log, m = run(video=os.fspath(d / "guided_walk.mp4") if video else None)
    plot(log, m, d / "guided_walk_plots.png")
    m.pop("_trace")
    (d / "guided_walk_metrics.json").write_text(json.dumps(m, indent=2))
    print(f"guided walk: success {m['success']} ({m['failure_mode'] or 'ok'}), {m['steps']} steps, progress "
          f"{m['progress_m']:.2f} of {m['path_length_m']:.1f} m, lag {m['lag_s']:.2f} s (max {m['lag_max_s']:.2f}), "
          f"mean speed {m['mean_speed_mps']:.3f} m/s; wrote {os.fspath(d)}")
    return 0 if m["success"] else 1
