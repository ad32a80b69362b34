"""`dshumanoid bench walking`: the walk scenario (issue 14) without video or logging, timed.

The loop is `dshumanoid run walk`'s (MuJoCo at 1 kHz with IcubSimSettings.walking(), the C++
GraspController at 200 Hz, every 5 physics steps) stripped of logging: read sensors -> controller.step
-> write targets -> 5 physics steps. Script: step in place from 0.5 s, forward 0.2 m/s from 2 s, a 30 N
x 0.1 s sideways push at the pelvis at 6 s, stop at 0.7 of the run. `samples` is the number of SIMULATED
SECONDS (default 12).

Reported:
- real-time factor of the whole loop (simulation + controller): simulated time / wall time; also MuJoCo
  alone (its physics steps timed in the same process, the same run) and the controller alone (summed
  tick times), one core;
- the controller tick (GraspController::step on C++'s steady clock) over all ticks and over the walking
  ticks only (the walk behaviour running: estimate, time projection, task set, IK, collision), with the
  pipeline's stages.
Goals (issue 14): walking tick mean <= 0.3 ms, p95 <= 0.5 ms; loop >= 4x real time.
"""
from __future__ import annotations

import json
import platform
import time

import numpy as np

from .scenario_grasp import PARTS, _stats_ms

GOAL_TICK_MS = 0.3       # mean of the walking ticks (issue 14)
GOAL_TICK_P95_MS = 0.5   # p95
GOAL_RTF = 4.0
PUSH_T, PUSH_N, PUSH_S = 6.0, 30.0, 0.1   # [s], [N] along +y, [s]


def run(samples: int = 12, seed: int = 0) -> dict:
    """samples: simulated seconds (>= 1). seed: unused (the scenario is deterministic), kept for the CLI."""
    from .. import models
    from ..scenarios import walk
    from ..sim.backend import MujocoBackend
    from ..sim.icub_mujoco import IcubSimSettings
    from ..sim.scene import SceneSettings

    duration = float(samples)
    if not duration >= 1.0:
        raise ValueError(f"samples (simulated seconds) must be >= 1 for the walking benchmark, got {samples!r}")
    robot = IcubSimSettings.walking()
    backend = MujocoBackend(SceneSettings(robot=robot, table=None, boxes=()), control_substeps=5)
    model = models.load_icub()
    ctrl = walk.make_controller(model, models.standing_configuration(model), dt=backend.dt, sim=robot)
    if duration > PUSH_T + 1.0:
        backend.push("root_link", (0.0, PUSH_N, 0.0), PUSH_S, start=PUSH_T)
    script = [(0.5, (0.0, 0.0, 0.0)), (min(2.0, 0.2 * duration), (0.2, 0.0, 0.0)), (0.7 * duration, None)]
    far = (np.array(walk.FAR_OBJECT), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    n_ticks = int(round(duration / backend.dt))
    tick = np.zeros(n_ticks)
    parts = np.zeros((n_ticks, len(PARTS)))
    walking = np.zeros(n_ticks, bool)
    states: dict[str, int] = {}
    sim_s = record_s = 0.0
    k_cmd = 0
    fell = False
    wall0 = time.perf_counter()
    for k in range(n_ticks):
        s = backend.read_sensors()
        t = float(s["time"])
        while k_cmd < len(script) and script[k_cmd][0] <= t + 1e-9:
            cmd = script[k_cmd][1]
            ctrl.request_stop() if cmd is None else ctrl.request_walk(*cmd)
            k_cmd += 1
        s["object_pos"], s["object_quat"], s["object_lin_vel"], s["object_ang_vel"] = far
        command = ctrl.step(s)
        backend.write_joint_targets(command.position)
        s0 = time.perf_counter()
        backend.step()
        s1 = time.perf_counter()
        sim_s += s1 - s0
        timing = ctrl.tick_seconds
        tick[k] = timing[0]
        parts[k] = timing[1:]
        state = str(ctrl.walk_state).split(".")[-1].lower()
        walking[k] = state != "idle"
        states[state] = states.get(state, 0) + 1
        fell = fell or backend.base_tilt() > walk.TILT_MAX_RAD
        record_s += time.perf_counter() - s1
    wall = time.perf_counter() - wall0 - record_s
    ctrl_s = float(tick.sum())
    r = {
        "benchmark": "walking", "robot": model.name, "machine": platform.machine(),
        "python": platform.python_version(), "seed": seed,
        "simulated_s": duration, "physics_dt_s": backend.dt / 5, "control_dt_s": backend.dt,
        "ticks": n_ticks, "walking_ticks": int(walking.sum()), "wall_s": wall, "bench_record_s": record_s,
        "real_time_factor": duration / wall,
        "real_time_factor_simulation_only": duration / sim_s if sim_s > 0 else None,
        "real_time_factor_controller_only": duration / ctrl_s if ctrl_s > 0 else None,
        "controller_share_of_wall": ctrl_s / wall,
        "tick": _stats_ms(tick),
        "walking_tick": _stats_ms(tick[walking]),
        "parts": {p: _stats_ms(parts[walking, i]) for i, p in enumerate(PARTS)},
        "walk_states_ticks": states,
        "pushed": duration > PUSH_T + 1.0, "fell": bool(fell),
        "goal_tick_ms": GOAL_TICK_MS, "goal_tick_p95_ms": GOAL_TICK_P95_MS, "goal_real_time_factor": GOAL_RTF,
    }
    r["goal_tick_mean_met"] = r["walking_tick"]["mean_ms"] <= GOAL_TICK_MS
    r["goal_tick_met"] = r["walking_tick"]["p95_ms"] <= GOAL_TICK_P95_MS
    r["goal_real_time_factor_met"] = r["real_time_factor"] >= GOAL_RTF
    return r


def format_table(r: dict) -> str:
    lines = [f"walking benchmark: {r['robot']}, {r['simulated_s']:.1f} s simulated ({r['ticks']} controller ticks at "
             f"{1 / r['control_dt_s']:.0f} Hz, {r['walking_ticks']} of them walking; physics at "
             f"{1 / r['physics_dt_s']:.0f} Hz), no video, one core; pushed {r['pushed']}, fell {r['fell']}",
             f"whole loop (simulation + controller): {r['wall_s']:.2f} s wall, real-time factor "
             f"{r['real_time_factor']:.2f}x (goal >= {r['goal_real_time_factor']:.0f}x: "
             f"{'met' if r['goal_real_time_factor_met'] else 'NOT met'})",
             f"  MuJoCo alone {r['real_time_factor_simulation_only']:.2f}x, controller alone "
             f"{r['real_time_factor_controller_only']:.2f}x; controller share of the wall time "
             f"{100 * r['controller_share_of_wall']:.1f} %",
             f"{'controller tick':<40}{'median ms':>10}{'p95 ms':>10}{'mean ms':>10}{'max ms':>10}"]

    def row(label, s):
        return f"{label:<40}{s['median_ms']:10.3f}{s['p95_ms']:10.3f}{s['mean_ms']:10.3f}{s['max_ms']:10.3f}"

    lines.append(row("  all ticks", r["tick"]))
    lines.append(row("  walking ticks", r["walking_tick"]))
    for p in PARTS:
        lines.append(row("    " + p, r["parts"][p]))
    lines.append(f"goals (walking ticks): mean <= {r['goal_tick_ms']} ms {'met' if r['goal_tick_mean_met'] else 'NOT met'}, "
                 f"p95 <= {r['goal_tick_p95_ms']} ms {'met' if r['goal_tick_met'] else 'NOT met'}")
    lines.append("walk states (ticks): " + ", ".join(f"{k} {v}" for k, v in r["walk_states_ticks"].items()))
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 12, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main(json_output="--json" in sys.argv))
