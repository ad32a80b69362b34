"""`dshumanoid bench scenario-grasp`: the grasp scenario (issue 5) without video, timed.

The loop is the scenario's own (MuJoCo at 1 kHz, the C++ GraspController at 200 Hz, every 5
physics steps) stripped of logging: sensors -> controller tick -> targets -> 5 physics steps,
ticked flat (GraspController.step_flat: sensordata -> tick -> ctrl through the port's SensorLayout, as
sim.loop.run does), then once more through the sensor dict (read_sensors -> step ->
write_joint_targets) for its glue cost. The box is reached, squeezed, lifted and held; 3 s into
the hold a "person" grips it (a
force-limited spring-damper), moves it 10 cm to the left in 2 s and lets go (as in `dshumanoid run
grasp`). `samples` is the number of SIMULATED SECONDS (default
15; the hold starts at ~7-8 s).

Reported:
- real-time factor of the whole loop (simulation + controller): simulated time / wall time;
  also the simulation alone and the controller alone (summed tick times), on one core (MuJoCo and
  the controller are single-threaded);
- the controller tick (GraspController::step, std::chrono::steady_clock inside C++): median,
  p95, mean, max over all ticks, broken into the pipeline's stages (validate, estimate: the state
  estimator; feasibility: the amortised reachability IK; supervise; behaviours: virtual object,
  grasp points, grasp-DS, force tracking; ik; gate: self-collision of the IK result; command);
  plus the ticks with and without a reachability check separately (with check_period 0, every
  tick has one).
Paper (Sec. II): 6-7 ms per tick. Goals (issue 10): mean tick <= 0.2 ms, p95 <= 0.3 ms with the
state estimation, loop >= 4x real time.
"""
from __future__ import annotations

import json
import platform
import time

import numpy as np

PAPER_TICK_MS = (6.0, 7.0)
GOAL_TICK_MS = 0.2      # mean (issue 10, with state estimation)
GOAL_TICK_P95_MS = 0.3  # p95
GOAL_RTF = 4.0
PARTS = ("validate", "estimate", "feasibility", "supervise", "behaviours", "ik", "gate", "command")


def _stats_ms(a) -> dict:
    a = 1e3 * np.asarray(a, dtype=float)
    if a.size == 0:
        return {"median_ms": 0.0, "p95_ms": 0.0, "mean_ms": 0.0, "max_ms": 0.0, "n": 0}
    return {"median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95)), "mean_ms": float(a.mean()),
            "max_ms": float(a.max()), "n": int(a.size)}


def _loop(model, q0, duration: float, control_every: int, flat: bool):
    """One timed run of the loop; flat: the tick without a sensor dict (GraspController.step_flat on the
    world's sensordata and ctrl, as sim.loop.run ticks a GraspController), else read_sensors -> step ->
    write_joint_targets."""
    from ..scenarios import grasp
    from ..sim.backend import MujocoBackend

    backend = MujocoBackend(grasp.make_scene())
    ctrl = grasp.make_controller(model, q0, dt=backend.dt * control_every)
    port = backend.port
    layout = port.sensor_layout(model, ctrl.description)
    readings, commands = backend.data.sensordata, backend.data.ctrl     # views of MuJoCo's memory
    n_ticks = int(round(duration / (backend.dt * control_every)))
    tick = np.zeros(n_ticks)
    parts = np.zeros((n_ticks, len(PARTS)))
    sim_s = 0.0
    phases: dict[str, int] = {}
    t_hold = None
    moved = False
    collisions = 0
    record_s = 0.0    # the bench's own bookkeeping, left out of the loop's wall time
    wall0 = time.perf_counter()
    for k in range(n_ticks):
        if flat:
            status = ctrl.step_flat(readings, backend.world.sample_time, layout, commands)
        else:
            status = ctrl.step(backend.read_sensors()).status
            backend.write_joint_targets(ctrl.joint_command.position)
        s0 = time.perf_counter()
        backend.step(control_every)
        s1 = time.perf_counter()
        sim_s += s1 - s0
        timing = ctrl.tick_seconds
        tick[k] = timing[0]
        parts[k] = timing[1:]
        phase = ctrl.phase
        phases[phase] = phases.get(phase, 0) + 1
        collisions += status == "collision"
        if phase == "hold" and not moved:
            t = backend.time
            t_hold = t if t_hold is None else t_hold
            if t - t_hold > 3.0:
                backend.move_object(grasp.BOX, backend.object_pose(grasp.BOX)[0] + [0.0, 0.10, 0.0], 2.0)
                moved = True
        record_s += time.perf_counter() - s1
    wall = time.perf_counter() - wall0 - record_s
    return backend, tick, parts, sim_s, wall, record_s, phases, moved, collisions


def run(samples: int = 15, seed: int = 0, control_every: int = 5) -> dict:
    """samples: simulated seconds. seed: unused (the scenario is deterministic), kept for the CLI.
    The loop runs twice: ticked flat (the measurement) and through the sensor dict (for its glue)."""
    from .. import models

    duration = float(samples)
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    backend, tick, parts, sim_s, wall, record_s, phases, moved, collisions = _loop(model, q0, duration,
                                                                                   control_every, flat=True)
    _, tick_d, _, sim_d, wall_d, _, _, _, _ = _loop(model, q0, duration, control_every, flat=False)
    n_ticks = tick.size
    ctrl_s = float(tick.sum())
    with_check = parts[:, PARTS.index("feasibility")] > 1e-6  # a check runs an IK (us); other ticks read ~ns
    r = {
        "benchmark": "scenario-grasp", "robot": model.name, "machine": platform.machine(),
        "python": platform.python_version(), "seed": seed,
        "simulated_s": duration, "physics_dt_s": backend.dt, "control_dt_s": backend.dt * control_every,
        "ticks": n_ticks, "wall_s": wall, "bench_record_s": record_s,
        "real_time_factor": duration / wall,
        "real_time_factor_simulation_only": duration / sim_s if sim_s > 0 else None,
        "real_time_factor_controller_only": duration / ctrl_s if ctrl_s > 0 else None,
        "controller_share_of_wall": ctrl_s / wall,
        "glue": "flat (GraspController.step_flat on the world's sensordata and ctrl: no sensor dict)",
        "glue_us_per_tick": 1e6 * (wall - sim_s - ctrl_s) / n_ticks,
        "real_time_factor_dict_glue": duration / wall_d,
        "glue_us_per_tick_dict": 1e6 * (wall_d - sim_d - float(tick_d.sum())) / n_ticks,
        "tick": _stats_ms(tick),
        "tick_with_feasibility_check": _stats_ms(tick[with_check]),
        "tick_without_feasibility_check": _stats_ms(tick[~with_check]),
        "parts": {p: _stats_ms(parts[:, i]) for i, p in enumerate(PARTS)},
        "parts_share_of_tick_time": {p: float(parts[:, i].sum() / max(ctrl_s, 1e-12)) for i, p in enumerate(PARTS)},
        "phases_ticks": phases,
        "box_moved_by_person": moved,
        "collision_rejections": collisions,
        "paper_tick_ms": list(PAPER_TICK_MS), "goal_tick_ms": GOAL_TICK_MS, "goal_tick_p95_ms": GOAL_TICK_P95_MS,
        "goal_real_time_factor": GOAL_RTF,
    }
    r["speedup_vs_paper_tick"] = float(np.mean(PAPER_TICK_MS)) / max(r["tick"]["mean_ms"], 1e-12)
    r["goal_tick_met"] = r["tick"]["p95_ms"] <= GOAL_TICK_P95_MS        # the tail: p95 of all ticks
    r["goal_tick_mean_met"] = r["tick"]["mean_ms"] <= GOAL_TICK_MS      # on average
    r["goal_real_time_factor_met"] = r["real_time_factor"] >= GOAL_RTF
    return r


def format_table(r: dict) -> str:
    lines = [f"grasp scenario benchmark: {r['robot']}, {r['simulated_s']:.1f} s simulated "
             f"({r['ticks']} controller ticks at {1 / r['control_dt_s']:.0f} Hz, physics at {1 / r['physics_dt_s']:.0f} Hz), "
             f"no video, one core",
             f"whole loop (simulation + controller): {r['wall_s']:.2f} s wall, real-time factor "
             f"{r['real_time_factor']:.2f}x (goal >= {r['goal_real_time_factor']:.0f}x: "
             f"{'met' if r['goal_real_time_factor_met'] else 'NOT met'})",
             f"  simulation alone {r['real_time_factor_simulation_only']:.2f}x, controller alone "
             f"{r['real_time_factor_controller_only']:.2f}x; controller share of the wall time "
             f"{100 * r['controller_share_of_wall']:.1f} %",
             f"  glue (sensors in, targets out) {r['glue_us_per_tick']:.0f} us per tick ticked flat; through the "
             f"sensor dict {r['glue_us_per_tick_dict']:.0f} us, loop {r['real_time_factor_dict_glue']:.2f}x",
             f"{'controller tick':<40}{'median ms':>10}{'p95 ms':>10}{'mean ms':>10}{'max ms':>10}{'share':>8}"]

    def row(label, s, share=None):
        sh = f"{100 * share:7.1f}%" if share is not None else ""
        return f"{label:<40}{s['median_ms']:10.3f}{s['p95_ms']:10.3f}{s['mean_ms']:10.3f}{s['max_ms']:10.3f}{sh:>8}"

    lines.append(row("  total", r["tick"], 1.0))
    labels = {"validate": "validate", "estimate": "state estimation", "feasibility": "reachability (amortised)",
              "supervise": "supervisor", "behaviours": "behaviours (VO, grasp-DS, force)", "ik": "IK",
              "gate": "self-collision gate", "command": "command (FK, margins)"}
    for p in PARTS:
        lines.append(row("    " + labels[p][:36], r["parts"][p], r["parts_share_of_tick_time"][p]))
    lines.append(row(f"  ticks with a feasibility check ({r['tick_with_feasibility_check']['n']})",
                     r["tick_with_feasibility_check"]))
    lines.append(row(f"  ticks without ({r['tick_without_feasibility_check']['n']})", r["tick_without_feasibility_check"]))
    lines.append(f"paper: {r['paper_tick_ms'][0]:.0f}-{r['paper_tick_ms'][1]:.0f} ms per tick -> mean tick "
                 f"{r['speedup_vs_paper_tick']:.1f}x faster; goals: mean <= {r['goal_tick_ms']} ms "
                 f"{'met' if r['goal_tick_mean_met'] else 'NOT met'}, p95 <= {r['goal_tick_p95_ms']} ms "
                 f"{'met' if r['goal_tick_met'] else 'NOT met'}")
    lines.append("phases (ticks): " + ", ".join(f"{k} {v}" for k, v in r["phases_ticks"].items()))
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 15, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main(json_output="--json" in sys.argv))
