"""`dshumanoid bench two-robots`: a world with two iCubs, each stepping in place under its own GraspController
(issue 15: a 2-robot world >= 2x real time), against the same world with one robot in the same process.

The world (sim.world.World): two iCubs (IcubSimSettings.walking()) 1.5 m apart facing each other, a box far away
on the floor (each controller's object, out of reach); MuJoCo at 1 kHz, the controllers at 200 Hz through the one
loop (sim.loop.run: each robot's controller ticked on its own port's sensors, the world stepped once for all). Both
robots step in place from 0.5 s. `samples`: simulated seconds (default 10).

Reported: real-time factor of the whole loop, MuJoCo alone, each controller's tick (mean / p95 / max, its own
wall clock), for the 2-robot world and the 1-robot world, and the ratio of their real-time factors.
Goal (issue 15): the 2-robot world >= 2x real time.
"""
from __future__ import annotations

import json
import math
import platform

GOAL_RTF = 2.0
START_S = 0.5


def _world(n: int):
    from ..sim.icub_mujoco import IcubSimSettings
    from ..sim.scene import BoxSpec
    from ..sim.world import RobotPlacement, World, WorldSettings

    robots = [RobotPlacement("a", "a/", (-0.75, 0.0), 0.0, settings=IcubSimSettings.walking(), target_object="far_box"),
              RobotPlacement("b", "b/", (0.75, 0.0), math.pi, settings=IcubSimSettings.walking(),
                             target_object="far_box")][:n]
    box = BoxSpec("far_box", (0.1, 0.1, 0.1), 0.5, (0.0, 5.0, 0.05))
    return World(WorldSettings(robots=tuple(robots), tables=(), boxes=(box,), control_substeps=5))


def _one(n: int, duration: float) -> dict:
    from .. import models
    from ..scenarios import walk
    from ..sim.loop import run as run_loop

    world = _world(n)
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    ctrls = {name: walk.make_controller(model, q0, dt=world.control_dt, sim=world.placement(name).settings)
             for name in world.robot_names}
    started = []
    fell = {name: False for name in ctrls}

    def start(w):
        if not started and w.time >= START_S - 1e-9:
            for c in ctrls.values():
                c.request_walk(0.0, 0.0, 0.0)
            started.append(w.time)
        for name in ctrls:
            fell[name] = fell[name] or w.base_tilt(name) > walk.TILT_MAX_RAD

    stats = run_loop(world, ctrls, [], duration, callbacks=[start])
    s = stats.summary()
    s["robots"] = n
    s["fell"] = fell
    s["walk_state"] = {name: str(c.walk_state).split(".")[-1].lower() for name, c in ctrls.items()}
    return s


def run(samples: int = 10, seed: int = 0) -> dict:
    """samples: simulated seconds (>= 2). seed: unused (deterministic), kept for the CLI."""
    duration = float(samples)
    if not duration >= 2.0:
        raise ValueError(f"samples (simulated seconds) must be >= 2 for the two-robots benchmark, got {samples!r}")
    one, two = _one(1, duration), _one(2, duration)
    r = {"benchmark": "two-robots", "machine": platform.machine(), "python": platform.python_version(), "seed": seed,
         "simulated_s": duration, "one_robot": one, "two_robots": two,
         "real_time_factor": two["real_time_factor"],
         "ratio_to_one_robot": two["real_time_factor"] / one["real_time_factor"],
         "goal_real_time_factor": GOAL_RTF}
    r["goal_real_time_factor_met"] = r["real_time_factor"] >= GOAL_RTF
    return r


def format_table(r: dict) -> str:
    lines = [f"two-robots benchmark: {r['simulated_s']:.1f} s simulated, both iCubs stepping in place from "
             f"{START_S} s, MuJoCo at 1 kHz, controllers at 200 Hz, one core"]
    for key, label in (("one_robot", "1 robot "), ("two_robots", "2 robots")):
        s = r[key]
        ticks = ", ".join(f"{k[len('controller_'):]} tick mean {v['mean_ms']:.3f} ms p95 {v['p95_ms']:.3f} ms"
                          for k, v in s.items() if k.startswith("controller_"))
        lines.append(f"{label}: real-time factor {s['real_time_factor']:.2f}x (MuJoCo alone "
                     f"{s['real_time_factor_physics_only']:.2f}x); {ticks}; fell {s['fell']}")
    lines.append(f"2 robots / 1 robot (real-time factor): {r['ratio_to_one_robot']:.2f}; goal: 2 robots >= "
                 f"{r['goal_real_time_factor']:.0f}x real time {'met' if r['goal_real_time_factor_met'] else 'NOT met'}")
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 10, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main("--json" in sys.argv))
