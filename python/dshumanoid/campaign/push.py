"""The push campaign (issue 14 part 6): `dshumanoid campaign push --trials N --seed S --out DIR`.

Trial seed -> one case: a push direction (8, every 45 deg; 0 forward, 90 to the left, world axes, the
robot faces +x), a phase of the step (0, 0.25, 0.5, 0.75) and a mode ("standing" | "walking" at 0.2 m/s
requested). For each case a 0.1 s constant force at the pelvis (root_link; actors.Push, MuJoCo's
xfrc_applied) and, per controller, the largest impulse survived found by bisection over
[0, max_impulse]:
- "stepping": the walk behaviour with its time-projection footstep feedback (standing: stepping in place);
- "stance_only": no stepping answer: standing still (Stand, both feet down; standing) or walking with the
  footstep feedback off (walking: the steps keep their nominal footholds);
- "3lp_model": the linear model's own prediction (walking.three_lp): the largest impulse whose
  first footstep change K(phase) e stays inside the footstep clip (max_footstep_adjustment, 0.1 m).
Survived (from MuJoCo): no fall until `horizon_s` after the push, and "up" (base tilt <= 0.1 rad from then
on) within 4 steps (MuJoCo's foot contacts) of the push. Pushes start at the first control tick from
`push_after_s` (standing 3 s, walking 4 s: the feedback is on and the velocity near the request) at
which the walk clock crosses the phase (stance_only standing: push_after_s + phase x step time).

The runner's trials give one row each (`push_trials.parquet`: the case and each controller's columns);
at the end `push.parquet` holds them one row per (trial, controller) with the contract columns trial,
seed, mode, controller, direction_deg, phase, max_impulse_Ns, recovery_steps, and `push_polar.png` the
recoverable impulse per direction.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from .runner import Campaign

DIRECTIONS_DEG = tuple(range(0, 360, 45))
PHASES = (0.0, 0.25, 0.5, 0.75)
MODES = ("standing", "walking")
CONTROLLERS = ("stepping", "stance_only", "3lp_model")
WALK_SPEED = 0.2          # [m/s]
PUSH_S = 0.1              # [s]
UP_TILT_RAD = 0.1         # "up": the base tilt stays below this
MAX_RECOVERY_STEPS = 4
PUSH_AFTER_S = {"standing": 3.0, "walking": 4.0}
#: the Parquet columns of push.parquet every row has
CONTRACT = ("trial", "seed", "mode", "controller", "direction_deg", "phase", "max_impulse_Ns", "recovery_steps")


def draw(seed: int, *, directions=DIRECTIONS_DEG, phases=PHASES, modes=MODES) -> dict:
    """Trial `seed`'s case: direction_deg, phase, mode, each drawn uniformly from its set."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 6]))
    return {"direction_deg": float(rng.choice(np.asarray(directions, float))),
            "phase": float(rng.choice(np.asarray(phases, float))),
            "mode": str(rng.choice(np.asarray(modes)))}


@functools.cache
def _robot():
    from .. import models

    model = models.load_icub()
    return model, models.standing_configuration(model)


def push_run(mode: str, controller: str, direction_deg: float, phase: float, impulse: float, *,
             horizon_s: float = 5.0, feedback: bool = True) -> dict:
    """One push in MuJoCo -> {survived, fell, recovery_steps (None if never up), push_time_s}.
    controller "stepping" | "stance_only"; feedback False breaks the stepping controller's footstep feedback."""
    from ..scenarios import walk
    from ..sim.backend import MujocoBackend
    from ..sim.icub_mujoco import IcubSimSettings
    from ..sim.scene import SceneSettings

    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if controller not in ("stepping", "stance_only"):
        raise ValueError(f"controller must be 'stepping' or 'stance_only' for a simulated push, got {controller!r}")
    if not (0.0 <= phase < 1.0):
        raise ValueError(f"phase must be in [0, 1), got {phase!r}")
    if not (math.isfinite(impulse) and impulse >= 0.0):
        raise ValueError(f"impulse must be finite and >= 0 [N.s], got {impulse!r}")
    model, q0 = _robot()
    robot = IcubSimSettings.walking()
    backend = MujocoBackend(SceneSettings(robot=robot, table=None, boxes=()), control_substeps=5)
    stepping = controller == "stepping" or mode == "walking"
    ctrl = walk.make_controller(model, q0, dt=backend.dt, sim=robot,
                                footstep_feedback=bool(feedback and controller == "stepping"))
    feet = walk.FootContacts(backend)
    a = math.radians(direction_deg)
    force = impulse / PUSH_S * np.array([math.cos(a), math.sin(a), 0.0])
    step_time = ctrl.settings.step_time
    t_after = PUSH_AFTER_S[mode]
    far = (np.array(walk.FAR_OBJECT), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    t_push = None if stepping else t_after + phase * step_time
    if t_push is not None and impulse > 0:
        backend.push("root_link", force, PUSH_S, start=t_push)
    requested = False
    prev_phase = None
    t_end = math.inf if t_push is None else t_push + PUSH_S + horizon_s
    contact, tilt, times = [], [], []
    fell = False
    while backend.time < t_end - 1e-9:
        s = backend.read_sensors()
        t = float(s["time"])
        if stepping and not requested and t >= 0.5 - 1e-9:
            ctrl.request_walk(WALK_SPEED if mode == "walking" else 0.0, 0.0, 0.0)
            requested = True
        s["object_pos"], s["object_quat"], s["object_lin_vel"], s["object_ang_vel"] = far
        backend.write_joint_targets(ctrl.step(s).position)
        if t_push is None and t >= t_after:
            ph = ctrl.info()["walk_phase"]
            crossed = prev_phase is not None and ((prev_phase < phase <= ph) or (phase == 0.0 and ph < prev_phase))
            prev_phase = ph
            if crossed:
                t_push = backend.time
                t_end = t_push + PUSH_S + horizon_s
                if impulse > 0:
                    backend.push("root_link", force, PUSH_S, start=t_push)
            elif t > t_after + 3 * step_time:
                raise RuntimeError(f"the walk clock did not reach phase {phase} within 3 steps of {t_after} s")
        backend.step()
        if t_push is not None and backend.time >= t_push - 1e-9:
            times.append(backend.time)
            contact.append(feet.read() > walk.CONTACT_N)
            tilt.append(backend.base_tilt())
            if tilt[-1] > walk.TILT_MAX_RAD or backend.base_pose()[0][2] < walk.BASE_MIN_Z_M:
                fell = True
                break
    tilt_a = np.asarray(tilt)
    recovery_steps = None
    if not fell and len(tilt_a):
        high = np.flatnonzero(tilt_a > UP_TILT_RAD)
        i_up = int(high[-1]) + 1 if len(high) else 0
        if i_up < len(tilt_a):
            recovery_steps = walk.contact_switches(np.asarray(contact, bool)[: i_up + 1], backend.dt)
    survived = (not fell) and recovery_steps is not None and recovery_steps <= MAX_RECOVERY_STEPS
    return {"survived": bool(survived), "fell": bool(fell), "recovery_steps": recovery_steps,
            "push_time_s": float(t_push) if t_push is not None else math.nan}


def bisect_impulse(run, max_impulse: float, iterations: int) -> tuple[float, dict | None, int]:
    """(largest impulse survived, that run's result, runs made): bisection over [0, max_impulse] with
    `run(impulse) -> {survived, ...}`; max_impulse itself is tried first (survived: it is the answer)."""
    r = run(max_impulse)
    if r["survived"]:
        return max_impulse, r, 1
    lo, hi, best, n = 0.0, max_impulse, None, 1
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        r = run(mid)
        n += 1
        if r["survived"]:
            lo, best = mid, r
        else:
            hi = mid
    return lo, best, n


@functools.cache
def _model_gain_per_Ns():
    """(K(phase) table (n, 4), the pelvis-impulse velocity change (swing, pelvis) per N.s, clip [m]) of the
    controller's 3LP (the iCub's refit) and time projection."""
    from .._core.control import GraspControllerSettings
    from .._core.walking import StepTiming, ThreeLp, ThreeLpParameters, TimeProjection, TimeProjectionSettings

    model, q0 = _robot()
    s = GraspControllerSettings()
    lp = ThreeLp(ThreeLpParameters.from_robot(model, q0, "l_sole", "r_sole"))
    tp = TimeProjection(lp, TimeProjectionSettings(timing=StepTiming(step_time=s.step_time),
                                                   max_adjustment=s.max_footstep_adjustment))
    c = np.asarray(lp.single_support_coefficients)   # rows (s'', p''), column 4: per N of pelvis force
    return np.asarray(tp.gain_table), c[:, 4].copy(), float(s.max_footstep_adjustment)


def model_max_impulse(direction_deg: float, phase: float) -> float:
    """The 3LP's largest recoverable pelvis impulse [N.s] at `phase` in `direction_deg`: an impulse J changes
    the swing and pelvis velocities by J (ds'', dp'') per N (the impulsive limit of the 0.1 s push); the
    landing then moves by K(phase) e, which must stay within the clip on each axis. In the linear model this
    is independent of the walking speed (errors add to any nominal gait) and later steps need less (the
    closed-loop errors shrink >= 4x per step)."""
    table, b, clip = _model_gain_per_Ns()
    x = phase * (len(table) - 1)
    i = min(int(x), len(table) - 2)
    k = table[i] + (x - i) * (table[i + 1] - table[i])
    per_Ns = abs(k[2] * b[0] + k[3] * b[1])     # landing change per N.s along one axis [m]
    a = math.radians(direction_deg)
    share = max(abs(math.cos(a)), abs(math.sin(a)))
    return clip / (per_Ns * share) if per_Ns * share > 0 else math.inf


def trial(params: dict, *, max_impulse: float = 20.0, iterations: int = 5, horizon_s: float = 5.0,
          feedback: bool = True, controllers=("stepping", "stance_only")) -> dict:
    """One case -> per controller its largest impulse survived (max_impulse_Ns_<controller>) and recovery
    steps at it; success: the stepping controller survived at least the smallest bisection step."""
    mode, d, ph = params["mode"], params["direction_deg"], params["phase"]
    row = {}
    for controller in controllers:
        run = functools.partial(_survives, mode, controller, d, ph, horizon_s=horizon_s, feedback=feedback)
        j, r, n = bisect_impulse(run, max_impulse, iterations)
        row[f"max_impulse_Ns_{controller}"] = j
        row[f"recovery_steps_{controller}"] = (r or {}).get("recovery_steps")
        row[f"runs_{controller}"] = n
    row["max_impulse_Ns_3lp_model"] = model_max_impulse(d, ph)
    row["recovery_steps_3lp_model"] = 1
    row["success"] = row.get("max_impulse_Ns_stepping", 0.0) > 0.0
    row["failure_mode"] = "" if row["success"] else "fell_at_every_impulse"
    row["fell"] = not row["success"]
    return row


def _survives(mode, controller, d, ph, impulse, *, horizon_s, feedback):
    return push_run(mode, controller, d, ph, impulse, horizon_s=horizon_s, feedback=feedback)


def long_rows(rows) -> list[dict]:
    """The runner's rows (one per trial) -> push.parquet's (one per trial and controller)."""
    out = []
    for r in rows:
        for c in CONTROLLERS:
            steps = r.get(f"recovery_steps_{c}")
            out.append({"trial": int(r["trial"]), "seed": int(r["seed"]), "mode": r.get("mode"), "controller": c,
                        "direction_deg": r.get("direction_deg"), "phase": r.get("phase"),
                        "max_impulse_Ns": r.get(f"max_impulse_Ns_{c}"),
                        "recovery_steps": None if steps is None or (isinstance(steps, float) and math.isnan(steps))
                        else int(steps),
                        "error": r.get("error", "")})
    return out


def finish(rows, out) -> None:
    """push.parquet (long_rows) and push_polar.png in `out`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = long_rows(rows)
    names = list(CONTRACT) + ["error"]
    types = {"trial": pa.int64(), "seed": pa.int64(), "mode": pa.string(), "controller": pa.string(),
             "direction_deg": pa.float64(), "phase": pa.float64(), "max_impulse_Ns": pa.float64(),
             "recovery_steps": pa.int64(), "error": pa.string()}
    table = pa.table({n: pa.array([r[n] for r in rows], type=types[n]) for n in names})
    out = Path(out)
    pq.write_table(table, out / "push.parquet")
    plot_polar(rows, out / "push_polar.png")


def plot_polar(rows, path) -> None:
    """The recoverable impulse per direction (mean over the trials there), per mode and controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, subplot_kw={"projection": "polar"}, figsize=(10, 5))
    for ax, mode in zip(axes, MODES):
        for c, style in zip(CONTROLLERS, ("o-", "s--", "^:")):
            sel = [r for r in rows if r["mode"] == mode and r["controller"] == c and r["max_impulse_Ns"] is not None]
            if not sel:
                continue
            dirs = sorted({r["direction_deg"] for r in sel})
            mean = [float(np.mean([r["max_impulse_Ns"] for r in sel if r["direction_deg"] == d])) for d in dirs]
            th = np.radians(dirs + dirs[:1])
            ax.plot(th, mean + mean[:1], style, label=c)
        ax.set_title(f"{mode}: largest impulse survived [N.s]")
        if ax.get_lines():
            ax.legend(loc="lower left", fontsize=7)
        else:
            ax.text(0.5, 0.5, "no trials", transform=ax.transAxes, ha="center")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def make_campaign(*, duration=None, max_impulse: float = 20.0, iterations: int = 5, horizon_s: float = 5.0,
                  feedback: bool = True, directions=DIRECTIONS_DEG, phases=PHASES, modes=MODES) -> Campaign:
    """The push campaign; duration (the CLI's --duration) sets horizon_s, the seconds after the push."""
    if duration is not None:
        horizon_s = float(duration)
    for name, v in (("max_impulse", max_impulse), ("horizon_s", horizon_s)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"push campaign: {name} must be > 0, got {v!r}")
    if int(iterations) != iterations or iterations < 0:
        raise ValueError(f"push campaign: iterations must be a whole number >= 0, got {iterations!r}")
    bad = [m for m in modes if m not in MODES]
    if bad or not modes:
        raise ValueError(f"push campaign: modes must be some of {MODES}, got {tuple(modes)!r}")
    settings = {"max_impulse": float(max_impulse), "iterations": int(iterations), "horizon_s": float(horizon_s),
                "feedback": bool(feedback), "directions": [float(d) for d in directions],
                "phases": [float(p) for p in phases], "modes": list(modes)}
    return Campaign(name="push_trials",
                    draw=functools.partial(draw, directions=tuple(directions), phases=tuple(phases), modes=tuple(modes)),
                    trial=functools.partial(trial, max_impulse=float(max_impulse), iterations=int(iterations),
                                            horizon_s=float(horizon_s), feedback=bool(feedback)),
                    settings=settings, finish=finish)


def summary_lines(rows, out) -> list[str]:
    """The CLI's summary: per mode and controller the trials and the mean / min largest impulse survived."""
    import os

    lines = []
    long = long_rows(rows)
    for mode in MODES:
        for c in CONTROLLERS:
            v = [r["max_impulse_Ns"] for r in long if r["mode"] == mode and r["controller"] == c
                 and r["max_impulse_Ns"] is not None]
            if v:
                lines.append(f"{mode:<9} {c:<12} {len(v):3d} trials: largest impulse survived mean {np.mean(v):.2f} "
                             f"N.s, min {np.min(v):.2f}, max {np.max(v):.2f}")
    errors = sum(bool(r.get("error")) for r in rows)
    lines.append(f"trials that failed to run: {errors}")
    lines.append(f"results: {os.path.join(os.fspath(out), 'push.parquet')} (per trial: push_trials.parquet)\n"
                 f"plot:    {os.path.join(os.fspath(out), 'push_polar.png')}")
    return lines
