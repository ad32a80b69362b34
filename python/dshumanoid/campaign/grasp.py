"""The grasp campaign: `dshumanoid run grasp` without the scripted person, over seeded boxes.

Parameters of a trial (one Parquet column each): the box's x, y [m] (robot frame; from the
table's front edge to 0.50 m: within and beyond reach), mass [kg], friction, yaw [rad], size_x,
size_y, size_z [m] (scenarios.grasp.draw_box), and the perturbations, off unless the campaign is
made with them: person_move_x, person_move_y [m] (1 s into the hold a person grips the box,
moves it by this much in 1.5 s and lets go, actors.Grip, or takes it away when the move ends
outside the reach set and carries it off (scenarios.grasp.CARRY_OFF_M farther from the robot): a
person does not give a robot back a box beyond its reach, so the robot is asked to hand it over
cleanly; 0: no move) and push_y_N [N] (a sideways push on the pelvis for
0.1 s at 8 s, ~2 s into the hold of a near box; 0: no push). Metrics: the run's
(scenarios.grasp.compute_metrics), with `reachable` (the start reach check) and `move_reachable`
(the person's target pose in the reach set too, so the person lets go there; False: a take-away,
`box_taken_away`; None without a move); `liftable`: two hands at the squeeze limit can hold the
weight by friction (2 friction max_squeeze >= m g); `feasible`: reachable and liftable (a box too
slippery for the squeeze should fail cleanly). A trial whose simulation diverges fails as "diverged".
"""
from __future__ import annotations

import functools
import math

from ..scenarios import grasp as scenario
from .runner import Campaign

#: the run's metrics a row keeps (scalars)
METRICS = ("success", "failure_mode", "fell", "reachable", "move_reachable", "reach_position_error_m", "first_held_s",
           "box_held_s",
           "box_longest_hold_s", "box_taken_away", "held_until_person_gripped", "box_held_at_end", "box_lift_while_held_m", "box_max_lift_m",
           "box_max_tilt_while_held_rad", "box_slip_while_held_m", "squeeze_contact_N", "squeeze_measured_N",
           "squeeze_desired_N", "hold_phase_without_box_s", "min_com_margin_m", "min_base_height_m", "max_tilt_rad",
           "collision_rejections", "sim_self_contact_ticks", "final_phase", "box_touches_robot_at_start",
           "real_time_factor")
TIMING = ("real_time_factor",)
PUSH_T = 8.0  # [s]: the scenario's pushes start at a set time; the default box is held from ~6 s


def draw(seed: int, *, moves: bool = False, pushes: bool = False) -> dict:
    """The parameters of trial `seed` (module docstring)."""
    import numpy as np

    box = scenario.draw_box(seed)
    p = {"x": box["position"][0], "y": box["position"][1], "mass": box["mass"], "friction": box["friction"],
         "yaw": box["yaw"], "size_x": box["size"][0], "size_y": box["size"][1], "size_z": box["size"][2],
         "person_move_x": 0.0, "person_move_y": 0.0, "push_y_N": 0.0}
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 14]))  # its own stream: the box stays the same
    if moves:
        d, a = float(rng.uniform(0.05, 0.20)), float(rng.uniform(-math.pi, math.pi))
        p["person_move_x"], p["person_move_y"] = d * math.cos(a), d * math.sin(a)
    if pushes:
        p["push_y_N"] = float(rng.choice([-1.0, 1.0]) * rng.uniform(10.0, 40.0))
    return p


def trial(params: dict, *, duration: float = 12.0) -> dict:
    """One grasp run of `duration` simulated seconds with these parameters -> the row's metrics."""
    from ..sim.world import SimulationError

    o = scenario.GraspOptions(mass=params["mass"], size=(params["size_x"], params["size_y"], params["size_z"]),
                              position=(params["x"], params["y"]), yaw=params["yaw"], friction=params["friction"],
                              duration=duration, video=False, person=False).validated()
    moves, pushes = [], []
    if params.get("person_move_x", 0.0) or params.get("person_move_y", 0.0):
        moves.append(("hold", 1.0, (params["person_move_x"], params["person_move_y"], 0.0), 1.5,
                      scenario.KEEP_IF_UNREACHABLE))
    if params.get("push_y_N", 0.0):
        pushes.append((PUSH_T, "root_link", (0.0, params["push_y_N"], 0.0), 0.1))
    # two hands at the squeeze limit hold the box's weight by friction (necessary, not sufficient)
    liftable = 2.0 * params["friction"] * max_squeeze() >= params["mass"] * GRAVITY
    try:
        _, m = scenario.run(duration, moves=moves, pushes=pushes, **o.run_kwargs())
    except SimulationError as e:
        return {"success": False, "failure_mode": "diverged", "fell": False, "diverged": str(e), "liftable": liftable}
    row = {k: m[k] for k in METRICS}
    row["liftable"] = liftable
    row["feasible"] = bool(m["reachable"]) and liftable
    return row


GRAVITY = 9.81  # [m/s^2]


@functools.cache
def max_squeeze() -> float:
    """The controller's squeeze limit per hand [N] (HoldParameters.max_squeeze, its default)."""
    from .._core.control import GraspControllerSettings

    return float(GraspControllerSettings().max_squeeze)


def make_campaign(duration: float = 12.0, moves: bool = False, pushes: bool = False) -> Campaign:
    """The grasp campaign, each trial `duration` simulated seconds; moves / pushes: draw the
    person's moves / the pushes (module docstring)."""
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be > 0 s, got {duration!r}")
    return Campaign(name="grasp", draw=functools.partial(draw, moves=bool(moves), pushes=bool(pushes)),
                    trial=functools.partial(trial, duration=float(duration)),
                    settings={"duration_s": float(duration), "moves": bool(moves), "pushes": bool(pushes)},
                    timing=TIMING, plot_pairs=(("x", "y"), ("mass", "friction"), ("yaw", "size_y")))
