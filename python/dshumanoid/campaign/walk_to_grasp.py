"""The walk-to-grasp campaign (issue 15): `dshumanoid run walk-to-grasp` over seeded layouts
(scenarios.walk_to_grasp.draw_layout): the box 0.5-2.5 m from the robot at any bearing, the drop point 1-2 m
away on the other side, and (with moves, the default) a person sliding the box along its table by up to 1 m
once, at 2-20 s. Parameters (one Parquet column each): distance, bearing, drop_distance, drop_bearing, move_t
(-1: no move), move_along. Metrics (from MuJoCo): success (picked, carried, resting on the drop table within
0.1 m of the drop point, out of the hands, no fall), failure_mode, fell, picked, grasped_s (the time to grasp,
reported against distance), placed, place_error_m, place_depth_m (beyond the drop point, into the drop table),
box_dropped, max_tilt_rad, stance_plans (the walks to a stance: more than one after a move), mission_state,
release_reasons (why the controller let go, each release in order, comma-separated: "set_down" for a good trial;
its own account, not read for success), real_time_factor. Each trial runs at most TRIAL_S simulated seconds.
"""
from __future__ import annotations

import functools
import math

from ..scenarios import walk_to_grasp as scenario
from .runner import Campaign

METRICS = ("success", "failure_mode", "fell", "picked", "grasped_s", "placed", "place_error_m", "place_depth_m",
           "set_down", "box_dropped", "box_touches_robot_at_end", "max_tilt_rad", "max_box_tilt_rad", "stance_plans",
           "mission_state", "release_reasons", "duration_s", "real_time_factor")
TIMING = ("real_time_factor",)
TRIAL_S = 120.0   # simulated seconds per trial: a 2.5 m walk, a 1 m move, two turns in place and a 3 m carry at 0.12 m/s


def draw(seed: int, *, moves: bool = True) -> dict:
    """The parameters of trial `seed` (module docstring)."""
    lay = scenario.draw_layout(seed, move=moves)
    return {"distance": lay.distance, "bearing": lay.bearing, "drop_distance": lay.drop_distance,
            "drop_bearing": lay.drop_bearing, "move_t": -1.0 if lay.move_t is None else lay.move_t,
            "move_along": lay.move_along}


def trial(params: dict, *, duration: float = TRIAL_S) -> dict:
    """One walk-to-grasp run of at most `duration` simulated seconds -> the row's metrics."""
    from ..sim.world import SimulationError

    lay = scenario.Layout(params["distance"], params["bearing"], params["drop_distance"], params["drop_bearing"],
                          None if params["move_t"] < 0 else params["move_t"], params["move_along"])
    try:
        _, m = scenario.run(lay, duration=duration)
    except SimulationError as e:
        return {"success": False, "failure_mode": "diverged", "fell": False, "diverged": str(e)}
    row = {k: m[k] for k in METRICS}
    row["failure_mode"] = row["failure_mode"] or ""
    return row


def make_campaign(duration: float = TRIAL_S, moves: bool = True) -> Campaign:
    """The walk-to-grasp campaign, each trial at most `duration` simulated seconds; moves: draw the person's move."""
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be > 0 s, got {duration!r}")
    return Campaign(name="walk-to-grasp", draw=functools.partial(draw, moves=bool(moves)),
                    trial=functools.partial(trial, duration=float(duration)),
                    settings={"duration_s": float(duration), "moves": bool(moves)},
                    timing=TIMING, plot_pairs=(("distance", "bearing"), ("move_t", "move_along")))
