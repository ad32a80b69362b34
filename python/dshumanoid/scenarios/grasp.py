"""`dshumanoid run grasp`: the iCub stands in front of a table, reaches the box with both hands,
squeezes it, lifts it ~10 cm and holds it; a "person" then moves the box to a new reachable place
and later out of reach: the hands follow, then return to the standing posture.

MuJoCo simulation at 1 kHz, the C++ GraspController at 200 Hz (every 5 physics steps). Outputs in
`out`: grasp.mp4, grasp_plots.png, grasp_metrics.json.
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import models

BOX = "box"
BOX_SIZE = (0.12, 0.20, 0.12)
TABLE_HEIGHT = 0.50
BOX_START = (0.31, 0.0, TABLE_HEIGHT + BOX_SIZE[2] / 2)


def make_scene(box_pos=BOX_START):
    """Scene: a table 0.50 m high whose front edge is 0.23 m in front of the robot, the 0.5 kg box on it."""
    from ..sim.scene import BoxSpec, SceneSettings, TableSpec

    table = TableSpec(center_xy=(0.40, 0.0), top_size=(0.34, 0.80), height=TABLE_HEIGHT)
    box = BoxSpec(BOX, BOX_SIZE, 0.5, tuple(box_pos), rgba=(0.85, 0.45, 0.1, 1.0))
    return SceneSettings(table=table, boxes=(box,), target_object=BOX)


def make_controller(model, q_standing, *, dt=0.005, collision=True, cache_dir=None):
    """The GraspController for the iCub with the scenario's settings."""
    from .._core.collision import CollisionModel
    from .._core.control import GraspController, GraspControllerSettings

    s = GraspControllerSettings()
    s.dt = dt
    s.box_size = np.array(BOX_SIZE)
    s.reach_tolerance = 0.03
    # The simulated hands sit 1-2 cm below the IK command under the box's weight (PD position
    # control): command 12 cm for a ~10 cm lift.
    s.lift_height = 0.12
    cm = None
    if collision:
        cache = cache_dir or os.path.join(os.path.expanduser("~"), ".cache", "dshumanoid")
        cm = CollisionModel.from_robot(model, cache_dir=cache)
    ctrl = GraspController(model, q_standing, models.foot_patches(model), cm, s)
    return ctrl


@dataclass
class Log:
    t: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    box_pos: list = field(default_factory=list)
    hand_err: list = field(default_factory=list)      # (2,) desired vs commanded [m]
    hand_ori_err: list = field(default_factory=list)  # (2,) [rad]
    meas_hand_err: list = field(default_factory=list)  # (2,) desired vs simulated hand [m]
    f_des: list = field(default_factory=list)         # (2,) |F_d| [N]
    f_meas: list = field(default_factory=list)        # (2,) squeeze [N]
    com: list = field(default_factory=list)           # of the command (controller world)
    sim_com: list = field(default_factory=list)       # of the simulated robot (controller world)
    com_margin: list = field(default_factory=list)
    tau_x: list = field(default_factory=list)
    tau_q: list = field(default_factory=list)
    base_z: list = field(default_factory=list)
    tilt: list = field(default_factory=list)          # simulated base tilt [rad]
    cmd_tilt: list = field(default_factory=list)      # commanded base tilt (the IK bows the pelvis) [rad]
    collision: list = field(default_factory=list)
    self_contacts: list = field(default_factory=list)
    tick_s: list = field(default_factory=list)
    hand_box: list = field(default_factory=list)      # box position relative to the hands' midpoint (3,)
    q_cmd: list = field(default_factory=list)         # commanded configuration (nq), controller world
    cmd_hands: list = field(default_factory=list)     # (2, 3) hands at the command, controller world


PHASES = ["idle", "approach", "grasp", "lift", "hold", "release"]


def run(duration: float = 40.0, *, script: bool = True, box_pos=BOX_START, video: str | None = None,
        progress: bool = False, control_every: int = 5, collision: bool = True,
        pushes=(), moves=(), viewer: bool | object = False) -> tuple[Log, dict]:
    """Runs the scenario; returns the log and the metrics. script=False: no person (the box stays
    where it is until the robot moves it); the run ends at `duration` [s]. pushes: (t [s], body,
    force (3,) world [N], duration [s]) applied by backend.push. moves: (phase, delay [s], delta
    (3,) sensor world [m], duration [s]): `delay` s after the controller first enters `phase`, a
    person moves the box by `delta` (kinematic path over `duration`, then the box is let go on
    the table); independent of `script`. viewer: True shows the run in MuJoCo's viewer at real time
    (needs a display), or a factory (model, data) -> viewer; closing the window ends the run."""
    from ..sim.backend import MujocoBackend

    model = models.load_icub()
    q0 = models.standing_configuration(model)
    backend = MujocoBackend(make_scene(box_pos))
    if tuple(backend.joint_names) != tuple(model.joint_names):
        raise RuntimeError("MuJoCo and controller joint orders differ")
    ctrl = make_controller(model, q0, dt=backend.dt * control_every, collision=collision)
    rec = None
    if video:
        from ..sim.render import VideoRecorder
        rec = VideoRecorder(backend.model, backend.data, video, fps=15, width=480, height=360)
    view = None
    if viewer:
        from ..sim.viewer import RealTimeViewer
        view = (RealTimeViewer(backend.model, backend.data) if viewer is True
                else RealTimeViewer(backend.model, backend.data, launch=viewer))
    log = Log()
    events: list[tuple[float, str]] = []
    stage, stage_t = 0, 0.0  # 0 waiting for hold, 1 moving to a reachable place, 2 moving out of reach, 3 done
    n_steps = int(round(duration / backend.dt))
    wall0 = time.perf_counter()
    ctrl_time = 0.0
    t_hold = None
    last_pct = -1
    render_s = 0.0
    pending_moves = [(str(p), float(d), np.asarray(dx, float), float(T)) for p, d, dx, T in moves]
    phase_first: dict[str, float] = {}
    release_at: list[float] = []
    for push_t, body, force, push_duration in pushes:
        backend.push(body, force, push_duration, start=push_t)
        events.append((push_t, f"push {np.round(np.asarray(force, float), 1).tolist()} N at {body} for {push_duration} s"))
    for k in range(n_steps):
        if k % control_every == 0:
            if view is not None:
                view()
                if not view.is_running():
                    events.append((backend.time, "viewer closed: run stopped"))
                    break
            sensors = backend.read_sensors()
            q_des = ctrl.step(sensors)
            info = ctrl.info()
            ctrl_time += info["seconds"]
            backend.write_joint_targets(q_des)
            t = float(sensors["time"])
            T = ctrl.world_transform
            # simulated hands in the controller world
            hands = []
            for site in ("l_hand_dh_frame", "r_hand_dh_frame"):
                try:
                    p, _ = backend.site_pose(site)
                except ValueError:
                    p = backend.data.body(site).xpos.copy()
                hands.append(T[:3, :3] @ p + T[:3, 3])
            hands = np.array(hands)
            log.t.append(t)
            log.phase.append(info["phase"])
            log.box_pos.append(np.array(sensors["object_pos"]))
            log.hand_err.append(np.linalg.norm(info["hand_target"] - info["commanded_hand_pos"], axis=1))
            log.hand_ori_err.append(np.array(info["hand_orientation_error"]))
            log.meas_hand_err.append(np.linalg.norm(info["hand_target"] - hands, axis=1))
            u = info["desired_force"]
            log.f_des.append(np.linalg.norm(u, axis=1))
            log.f_meas.append(np.array([np.dot(info["measured_force"][h], u[h]) / max(np.linalg.norm(u[h]), 1e-9)
                                        if np.linalg.norm(u[h]) > 1e-9 else np.linalg.norm(info["measured_force"][h])
                                        for h in range(2)]))
            log.com.append(info["com"])
            log.sim_com.append(T[:3, :3] @ backend.robot_com() + T[:3, 3])
            log.com_margin.append(info["com_margin"])
            log.tau_x.append(info["tau_x"])
            log.tau_q.append(info["tau_q"])
            log.base_z.append(float(sensors["base_pos"][2]))
            log.tilt.append(backend.base_tilt())
            qb = ctrl.command[3:7]
            log.cmd_tilt.append(float(np.arccos(np.clip(1.0 - 2.0 * (qb[1] ** 2 + qb[2] ** 2), -1.0, 1.0))))
            log.collision.append(bool(info["collision"]))
            log.self_contacts.append(len(backend.self_contacts()))
            log.tick_s.append(info["seconds"])
            log.hand_box.append(info["object"]["pos"] - hands.mean(axis=0))
            log.q_cmd.append(ctrl.command)
            log.cmd_hands.append(np.array(info["commanded_hand_pos"]))
            phase_first.setdefault(info["phase"], t)
            for mv in list(pending_moves):
                p_, d_, dx_, T_ = mv
                if p_ in phase_first and t - phase_first[p_] >= d_:
                    backend.move_object(BOX, np.array(sensors["object_pos"]) + dx_, T_)
                    events.append((t, f"person moves the box by {np.round(dx_, 3).tolist()} m during {p_}"))
                    release_at.append(t + T_)
                    pending_moves.remove(mv)
            for tr in list(release_at):
                if t >= tr:
                    backend.release_object(BOX)
                    release_at.remove(tr)
            if script:
                if stage == 0 and info["phase"] == "hold":
                    t_hold = t_hold if t_hold is not None else t
                    if t - t_hold > 3.0:
                        target = np.array(sensors["object_pos"]) + [0.0, 0.10, 0.0]
                        backend.move_object(BOX, target, 2.0)
                        events.append((t, "person moves the box 10 cm left"))
                        stage, stage_t = 1, t
                elif stage == 1 and t - stage_t > 5.0:
                    target = np.array(sensors["object_pos"]) + [0.35, 0.0, 0.0]
                    backend.move_object(BOX, target, 4.0)
                    events.append((t, "person moves the box out of reach"))
                    stage, stage_t = 2, t
        backend.step()
        if rec is not None:
            r0 = time.perf_counter()
            rec.capture()
            render_s += time.perf_counter() - r0
        if progress:
            pct = int(100 * (k + 1) / n_steps)
            if pct != last_pct and pct % 2 == 0:
                last_pct = pct
                bar = "#" * (pct // 4)
                sys.stdout.write(f"\r[{bar:<25}] {pct:3d}%  t={backend.time:5.1f} s  {ctrl.phase:<8}")
                sys.stdout.flush()
    wall = time.perf_counter() - wall0
    if progress:
        sys.stdout.write("\n")
    if rec is not None:
        rec.close()
    if view is not None:
        view.close()
    events.sort()
    metrics = compute_metrics(log, events, wall, ctrl_time, duration)
    metrics["render_s"] = render_s
    metrics["real_time_factor_without_video"] = duration / (wall - render_s) if wall > render_s else None
    return log, metrics


def compute_metrics(log: Log, events, wall, ctrl_time, duration) -> dict:
    t = np.array(log.t)
    phase = np.array(log.phase)
    box = np.array(log.box_pos)
    held = np.isin(phase, ["hold"])
    table_top = TABLE_HEIGHT + BOX_SIZE[2] / 2
    f_meas = np.array(log.f_meas)
    f_des = np.array(log.f_des)
    squeeze = held & (f_des.min(axis=1) > 1.0) if len(t) else held
    hb = np.array(log.hand_box)
    tick = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    person = [e for e in events if e[1].startswith("person")]
    if person:  # slip relative to the hands while held, before a person moves the box
        held_still = held & (t < person[0][0])
    else:
        held_still = held
    m = {
        "duration_s": duration,
        "wall_s": wall,
        "real_time_factor": duration / wall if wall > 0 else None,
        "tick_mean_ms": 1e3 * float(np.mean(log.tick_s)) if log.tick_s else None,
        "tick_max_ms": 1e3 * float(np.max(log.tick_s)) if log.tick_s else None,
        "controller_share_of_wall": ctrl_time / wall if wall > 0 else None,
        "phases_s": {p: float(np.sum(phase == p)) * tick for p in PHASES},
        "first_hold_s": float(t[held][0]) if held.any() else None,
        "box_max_lift_m": float(box[:, 2].max() - table_top) if len(box) else None,
        "box_lift_while_held_m": float(np.median(box[held, 2]) - table_top) if held.any() else None,
        "squeeze_desired_N": float(np.median(f_des[squeeze])) if squeeze.any() else None,
        "squeeze_measured_N": float(np.median(f_meas[squeeze])) if squeeze.any() else None,
        "box_slip_while_held_m": (float(np.max(np.linalg.norm(hb[held_still] - hb[held_still][0], axis=1)))
                                  if held_still.any() else None),
        "box_held_s": float(np.sum(held_still)) * tick,
        "min_com_margin_m": float(np.min(log.com_margin)) if log.com_margin else None,
        "sim_com_xy_range_m": (np.ptp(np.array(log.sim_com)[:, :2], axis=0).tolist() if log.sim_com else None),
        "min_base_height_m": float(np.min(log.base_z)) if log.base_z else None,
        "max_tilt_rad": float(np.max(log.tilt)) if log.tilt else None,
        "max_commanded_tilt_rad": float(np.max(log.cmd_tilt)) if log.cmd_tilt else None,
        "max_tilt_error_rad": float(np.max(np.abs(np.array(log.tilt) - np.array(log.cmd_tilt)))) if log.tilt else None,
        "fell": (bool(np.min(log.base_z) < 0.40 or np.max(np.abs(np.array(log.tilt) - np.array(log.cmd_tilt))) > 0.5)
                 if log.base_z else None),
        "collision_rejections": int(np.sum(log.collision)),
        "sim_self_contact_ticks": int(np.sum(np.array(log.self_contacts) > 0)),
        "final_phase": log.phase[-1] if log.phase else None,
        "events": [{"t": float(a), "what": b} for a, b in events],
    }
    return m


def draw(log: Log, metrics: dict):
    """The scenario's figure (a matplotlib Figure, not shown): hand errors, squeeze forces, CoM,
    sync parameters, phase and box lift against time, with the metrics' events as numbered
    vertical lines listed in a legend at the bottom."""
    from matplotlib.figure import Figure

    t = np.array(log.t)
    events = metrics.get("events", [])
    fig = Figure(figsize=(11, 15))
    ax = fig.subplots(5, 1, sharex=True)
    he, mhe, oe = np.array(log.hand_err), np.array(log.meas_hand_err), np.array(log.hand_ori_err)
    ax[0].plot(t, he[:, 0], label="left: IK command"); ax[0].plot(t, he[:, 1], label="right: IK command")
    ax[0].plot(t, mhe[:, 0], "--", label="left: simulated"); ax[0].plot(t, mhe[:, 1], "--", label="right: simulated")
    ax[0].set_ylabel("hand position error [m]\n(target - hand)")
    a0 = ax[0].twinx()
    a0.plot(t, oe[:, 0], ":", color="gray", label="left: orientation error")
    a0.plot(t, oe[:, 1], ":", color="k", label="right: orientation error")
    a0.set_ylabel("hand orientation error [rad] (dotted)")
    _twin_legend(ax[0], a0)
    fd, fm = np.array(log.f_des), np.array(log.f_meas)
    ax[1].plot(t, fd[:, 0], label="F_d left"); ax[1].plot(t, fd[:, 1], label="F_d right")
    ax[1].plot(t, fm[:, 0], "--", label="measured left"); ax[1].plot(t, fm[:, 1], "--", label="measured right")
    ax[1].set_ylabel("squeeze force [N]"); ax[1].legend(fontsize=7)
    com = np.array(log.com)
    ax[2].plot(t, log.com_margin, label="CoM margin to the support polygon's edge")
    ax[2].plot(t, com[:, 0], label="CoM x (command)"); ax[2].plot(t, com[:, 1], label="CoM y (command)")
    sc = np.array(log.sim_com)
    ax[2].plot(t, sc[:, 0], "--", label="CoM x (simulated)"); ax[2].plot(t, sc[:, 1], "--", label="CoM y (simulated)")
    ax[2].axhline(0.0, color="k", lw=0.5, label="0 (margin > 0: CoM inside the support polygon)")
    ax[2].set_ylabel("CoM position, margin [m]"); ax[2].legend(fontsize=7)
    ax[3].plot(t, log.tau_x, label="tau_x (position)"); ax[3].step(t, log.tau_q, label="tau_q (orientation)", where="post")
    ax[3].set_ylabel("sync parameter [-]\n(1: hands to the box, 0: to standing)"); ax[3].legend(fontsize=7)
    ax[4].step(t, [PHASES.index(p) for p in log.phase], where="post", color="C0", label="controller phase")
    ax[4].set_yticks(range(len(PHASES))); ax[4].set_yticklabels(PHASES)
    ax[4].set_ylabel("controller phase")
    box = np.array(log.box_pos)
    a4 = ax[4].twinx()
    a4.plot(t, box[:, 2] - (TABLE_HEIGHT + BOX_SIZE[2] / 2), color="C1", label="box lift above the table")
    a4.set_ylabel("box lift [m]", color="C1")
    _twin_legend(ax[4], a4)
    ax[4].set_xlabel("time [s]")
    handles = []
    for n, e in enumerate(events, 1):
        label = f"E{n} at {e['t']:.2f} s: {e['what']}"
        colour = "crimson"  # outside the colour cycle of the panels' series; the number tells events apart
        for a in ax:
            line = a.axvline(e["t"], color=colour, lw=0.8, ls="-.", label=label)
        handles.append(line)
        ax[0].text(e["t"], 1.01, f"E{n}", color=colour, fontsize=8, ha="center", va="bottom",
                   transform=ax[0].get_xaxis_transform())
    bottom = 0.0
    if handles:
        fig.legend(handles=handles, loc="lower left", fontsize=8, title="events (dash-dotted lines)",
                   title_fontsize=8, bbox_to_anchor=(0.02, 0.0))
        bottom = min(0.3, 0.02 + 0.012 * len(handles))  # figure fraction kept free for the events' legend
    fig.suptitle("grasp scenario")
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return fig


def _twin_legend(ax, twin) -> None:
    """One legend for an Axes and its twinx, drawn on the twin so that its lines do not hide it."""
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    twin.legend(h1 + h2, l1 + l2, fontsize=7)


def plot(log: Log, metrics: dict, path: Path) -> None:
    """Write the figure of `draw` to `path` (PNG)."""
    draw(log, metrics).savefig(path, dpi=90)


def main(out: str = "out/grasp", model_name: str | None = None, viewer: bool = False) -> int:
    if model_name not in (None, models.DEFAULT_ICUB):
        print(f"grasp scenario: only {models.DEFAULT_ICUB} is supported, got {model_name!r}", file=sys.stderr)
        return 2
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    video = out_dir / "grasp.mp4"
    log, metrics = run(28.0, video=os.fspath(video), progress=True, viewer=viewer)
    plots = out_dir / "grasp_plots.png"
    plot(log, metrics, plots)
    mpath = out_dir / "grasp_metrics.json"
    mpath.write_text(json.dumps(metrics, indent=2))
    print(f"box lifted {metrics['box_lift_while_held_m']} m while held; squeeze {metrics['squeeze_measured_N']} N "
          f"(F_d {metrics['squeeze_desired_N']} N); real-time factor {metrics['real_time_factor']:.1f} "
          f"({metrics['real_time_factor_without_video']:.1f} without the video); "
          f"tick {metrics['tick_mean_ms']:.3f} ms")
    print(f"video:   {video}\nplots:   {plots}\nmetrics: {mpath}")
    return 0
