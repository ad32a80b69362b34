"""Grasps by iCubs placed anywhere in one world: each robot gets its own table and box in front of
it (the grasp scenario's layout in its robot frame) and its own GraspController; they share
nothing but the physics. Success is read from MuJoCo: each box's rise above its start, the
robots' self-contacts, and the base heights (no fall).

    log = run_placed_grasps([RobotPlacement("a", "a/", (-0.6, 0.0), 0.0),
                             RobotPlacement("b", "b/", (0.6, 0.0), math.pi)], duration=20.0)
"""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from .. import models
from .grasp import BOX_SIZE, BOX_START, TABLE_HEIGHT, make_controller


def make_world(placements: Sequence, control_substeps: int = 5):
    """A World with the robots of `placements` (RobotPlacement), each with a table and a 0.5 kg box
    in front of it at the grasp scenario's place, seen in its robot frame."""
    from ..sim.scene import BoxSpec, TableSpec
    from ..sim.world import World, WorldSettings

    tables, boxes, robots = [], [], []
    for p in placements:
        tag = p.name
        c = p.world_point((0.40, 0.0))
        tables.append(TableSpec(center_xy=(float(c[0]), float(c[1])), top_size=(0.34, 0.80), height=TABLE_HEIGHT,
                                yaw=p.world_yaw(0.0), name=f"table_{tag}"))
        b = p.world_point(BOX_START)
        yaw = p.world_yaw(0.0)
        boxes.append(BoxSpec(f"box_{tag}", BOX_SIZE, 0.5, tuple(float(v) for v in b),
                             quat=(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)), rgba=(0.85, 0.45, 0.1, 1.0)))
        robots.append(dataclasses.replace(p, target_object=f"box_{tag}"))
    return World(WorldSettings(robots=tuple(robots), tables=tuple(tables), boxes=tuple(boxes),
                               control_substeps=control_substeps))


def run_placed_grasps(placements: Sequence, duration: float = 20.0, *, collision: bool = True) -> dict:
    """Runs one GraspController per robot for `duration` [s]; returns per robot (MuJoCo ground
    truth): box rise [m] at the end and its max, the controller phases seen, the median squeeze of
    each hand on the box during Hold from MuJoCo's contact forces [N] (and the controller's median
    F_d then, raised above F_max by a slip), self-contact
    ticks, min base height [m], plus the loop's RunStats."""
    from ..sim.loop import run

    world = make_world(placements)
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    names = world.robot_names
    ctrls = {}
    for r in names:
        port = world.robot(r)
        if tuple(port.joint_names) != tuple(model.joint_names):
            raise RuntimeError("MuJoCo and controller joint orders differ")
        ctrls[r] = make_controller(model, q0, dt=world.control_dt, collision=collision)
    start = {r: world.object_pose(world.target_object(r))[0].copy() for r in names}
    log = {r: {"rise": [], "phases": set(), "self_contact_ticks": 0, "min_base_z": math.inf, "squeeze": [],
               "squeeze_desired": []}
           for r in names}

    def record(w):
        for r in names:
            L = log[r]
            box = w.target_object(r)
            L["rise"].append(float(w.object_pose(box)[0][2] - start[r][2]))
            if ctrls[r].phase == "hold":
                # the squeeze from MuJoCo's contacts: each hand's push on the box across the grasp
                # (horizontal part; the vertical part is the friction carrying the box)
                pushes = [w.contact_wrench(box, w.prefix(r) + hand)[:2] for hand in ("l_hand", "r_hand")]
                L["squeeze"].append([float(np.linalg.norm(f)) for f in pushes])
                L["squeeze_desired"].append(ctrls[r].info()["squeeze_limit"])  # F_d, raised on a slip
            L["phases"].add(ctrls[r].phase)
            L["self_contact_ticks"] += bool(w.self_contacts(r))
            L["min_base_z"] = min(L["min_base_z"], float(w.base_pose(r)[0][2]))

    stats = run(world, ctrls, (), duration, callbacks=[record])
    out = {"stats": stats}
    for r in names:
        rise = np.array(log[r]["rise"])
        sq = np.array(log[r]["squeeze"]).reshape(-1, 2)
        out[r] = {"final_rise_m": float(rise[-1]), "max_rise_m": float(rise.max()), "phases": sorted(log[r]["phases"]),
                  "squeeze_N": np.median(sq, axis=0).tolist() if len(sq) else None,
                  "squeeze_desired_N": float(np.median(log[r]["squeeze_desired"])) if len(sq) else None,
                  "self_contact_ticks": log[r]["self_contact_ticks"], "min_base_z_m": log[r]["min_base_z"],
                  "final_phase": ctrls[r].phase}
    return out
