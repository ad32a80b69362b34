"""`dshumanoid run model`: load the iCub URDF, print a summary (DoF, mass, frames, limits) and
plot the kinematic tree and the main frames in the standing posture."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .. import models
from .._core.model import center_of_mass, forward_kinematics, frame_placement

# Frames drawn with their axes in the plot.
KEY_FRAMES = ("root_link", "chest", "head", "l_hand", "r_hand", "l_sole", "r_sole")


def summarize(model, q) -> dict:
    """Summary of a model at configuration q, as plain JSON-able data."""
    data = model.create_data()
    forward_kinematics(model, data, q)
    joints = []
    for i, name in enumerate(model.joint_names):
        joints.append({
            "name": name, "type": model.joint_types[i],
            "lower_deg": float(np.degrees(model.lower_limits[i])),
            "upper_deg": float(np.degrees(model.upper_limits[i])),
            "velocity_limit": float(model.velocity_limits[i]),
            "effort_limit": float(model.effort_limits[i]),
            "standing_deg": float(np.degrees(q[7 + i])),
        })
    frames = {f: frame_placement(model, data, f)[:3, 3].tolist() for f in KEY_FRAMES if f in model.frame_names}
    return {
        "robot": model.name, "urdf": model.urdf_path, "nq": model.nq, "nv": model.nv,
        "joints": model.njoints, "bodies": model.nbodies, "frames": len(model.frame_names),
        "total_mass_kg": model.total_mass, "collision_elements": len(model.collision_geometry()),
        "standing_com_m": center_of_mass(model, data).tolist(), "standing_frames_m": frames,
        "joint_table": joints,
    }


def draw_standing(model, q):
    """Kinematic tree (body origins joined to their parents), key frame axes and the CoM in the
    standing posture: a 3D view, a front view (y-z) and a side view (x-z); a matplotlib Figure
    (not shown) with one legend for the three views."""
    from matplotlib.figure import Figure

    data = model.create_data()
    forward_kinematics(model, data, q)
    P = data.body_positions
    com = center_of_mass(model, data)
    frames = {f: frame_placement(model, data, f) for f in KEY_FRAMES if f in model.frame_names}
    origins = np.array([T[:3, 3] for T in frames.values()])
    fig = Figure(figsize=(14, 6.5))
    views = [("3D", None), ("front view (y-z)", (1, 2)), ("side view (x-z)", (0, 2))]
    labels = ["x [m]", "y [m]", "z [m]"]
    for k, (title, axes) in enumerate(views):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d" if axes is None else None)
        pick = (lambda v: v) if axes is None else (lambda v, a=axes: v[list(a)])
        links = [(parent, b) for b, parent in enumerate(model.body_parents) if parent >= 0]
        for n, (parent, b) in enumerate(links):
            ax.plot(*zip(pick(P[parent]), pick(P[b])), color="0.3", lw=2,
                    label="kinematic tree (body to parent)" if n == 0 else "_nolegend_")
        ax.scatter(*pick(P.T), s=12, color="k", label="body origins")
        # one quiver per axis direction, so that each is one legend entry
        for i, (color, axis) in enumerate(zip("rgb", "xyz")):
            tips = np.array([0.06 * T[:3, i] for T in frames.values()])
            ax.quiver(*pick(origins.T), *pick(tips.T), color=color, label=f"key frames' {axis} axis",
                      **({} if axes is None else {"angles": "xy", "scale_units": "xy", "scale": 1}))
        for name, T in frames.items():
            ax.text(*pick(T[:3, 3]), f"  {name}", fontsize=7)
        ax.scatter(*pick(com), s=80, color="m", marker="*", label="centre of mass")
        ax.plot(*zip(pick(com), pick(np.array([com[0], com[1], 0.0]))), "m--", lw=1,
                label="CoM projection on the ground")
        if axes is None:
            ax.set(xlim=(-0.35, 0.35), ylim=(-0.35, 0.35), zlim=(0, 1.0), xlabel=labels[0], ylabel=labels[1],
                   zlabel=labels[2])
            ax.set_box_aspect((0.7, 0.7, 1.0))
            handles, names = ax.get_legend_handles_labels()
        else:
            ax.set(xlabel=labels[axes[0]], ylabel=labels[axes[1]], aspect="equal")
            ax.grid(True, lw=0.3)
        ax.set_title(title)
    fig.legend(handles, names, loc="lower center", ncol=4, fontsize=8)
    fig.suptitle(f"{model.name}: {model.njoints} joints, {model.total_mass:.2f} kg, standing posture")
    fig.tight_layout(rect=(0, 0.08, 1, 1))  # the bottom 8 % for the legend
    return fig


def plot_standing(model, q, path: Path) -> None:
    """Write the figure of `draw_standing` to `path` (PNG)."""
    draw_standing(model, q).savefig(path, dpi=110)


def main(out: str = "out/model", model_name: str | None = None) -> int:
    model = models.load_icub(model_name or models.DEFAULT_ICUB)
    q = models.standing_configuration(model)
    summary = summarize(model, q)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    print(f"robot {summary['robot']} from {summary['urdf']}")
    print(f"  DoF: {model.njoints} joints + 6 floating base (nq={model.nq}, nv={model.nv}), "
          f"{model.nbodies} bodies, {summary['frames']} frames, {summary['collision_elements']} collision meshes")
    print(f"  total mass {model.total_mass:.3f} kg; standing CoM "
          + np.array2string(np.asarray(summary["standing_com_m"]), precision=3) + " m")
    print(f"  {'joint':<18}{'lower':>8}{'upper':>8}{'vel':>10}{'effort':>10}{'stand':>8}   [deg, rad/s, N.m]")
    for j in summary["joint_table"]:
        print(f"  {j['name']:<18}{j['lower_deg']:8.1f}{j['upper_deg']:8.1f}{j['velocity_limit']:10.2f}"
              f"{j['effort_limit']:10.1f}{j['standing_deg']:8.1f}")
    json_path = out_dir / "model_summary.json"
    json_path.write_text(json.dumps(summary, indent=2))
    png_path = out_dir / "standing_frames.png"
    plot_standing(model, q, png_path)
    print(f"wrote {os.fspath(json_path)}")
    print(f"wrote {os.fspath(png_path)}")
    return 0
