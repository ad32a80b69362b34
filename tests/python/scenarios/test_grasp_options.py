"""`dshumanoid run grasp` options: they reach the MuJoCo scene (box mass, size, pose, friction), a
--config YAML file and --seed give them too (the command line wins), bad values are one-line usage
errors, and the "robot" camera frames the whole robot."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from dshumanoid import cli
from dshumanoid.scenarios import grasp


def options(*argv):
    """The GraspOptions the command line `dshumanoid run grasp ARGV` resolves to."""
    args = cli.build_parser().parse_args(["run", "grasp", *argv])
    given = {k: getattr(args, k) for k in cli.GRASP_OPTIONS if getattr(args, k) is not None}
    return grasp.resolve_options(given, args.config)


def backend_for(o):
    from dshumanoid.sim.backend import MujocoBackend

    kw = o.run_kwargs()
    return MujocoBackend(grasp.make_scene(kw["box_pos"], size=kw["box_size"], mass=kw["box_mass"], yaw=kw["box_yaw"],
                                          friction=kw["box_friction"]))


def test_the_defaults_are_the_demo():
    o = options()
    assert o == grasp.GraspOptions()
    assert o.box_pos == pytest.approx(grasp.BOX_START)
    assert (o.mass, o.size, o.yaw, o.friction, o.duration, o.video, o.person) == (0.5, grasp.BOX_SIZE, 0.0, 1.0, 28.0,
                                                                                 True, True)
    b = backend_for(o)
    assert b.model.body("box").mass[0] == pytest.approx(0.5)


def test_mass_size_position_yaw_and_friction_change_the_mujoco_box():
    o = options("--mass", "2.5", "--size", "0.10,0.18,0.09", "--position", "0.36,0.05", "--yaw", "0.3",
                "--friction", "0.4")
    b = backend_for(o)
    m = b.model
    assert m.body("box").mass[0] == pytest.approx(2.5)
    np.testing.assert_allclose(m.geom("box_geom").size, [0.05, 0.09, 0.045])
    assert m.geom("box_geom").friction[0] == pytest.approx(0.4)
    pos, quat = b.object_pose("box")
    np.testing.assert_allclose(pos, [0.36, 0.05, grasp.TABLE_HEIGHT + 0.045], atol=1e-9)
    np.testing.assert_allclose(quat, [math.cos(0.15), 0, 0, math.sin(0.15)], atol=1e-9)


def test_the_box_friction_governs_its_contact_with_the_hands():
    # MuJoCo would take the larger of the pair's coefficients (the hands' 1.0): the box has priority
    b = backend_for(options("--friction", "0.15"))
    m = b.model
    assert m.geom("box_geom").priority[0] > m.geom("l_hand_collision").priority[0]
    assert m.geom("box_geom").priority[0] > m.geom("table_top").priority[0]


def test_the_run_gets_the_options(monkeypatch, tmp_path):
    seen = {}

    def fake_run(duration, **kw):
        seen.update(kw, duration=duration)
        raise RuntimeError("stop here")
    monkeypatch.setattr(grasp, "run", fake_run)
    code = cli.main(["run", "grasp", "--out", str(tmp_path), "--mass", "1.5", "--position", "0.33,-0.04",
                     "--no-video", "--no-person", "--duration", "3", "--camera", "front"])
    assert code == 1  # the fake run's error, reported on one line
    assert seen["duration"] == 3.0 and seen["box_mass"] == 1.5 and seen["video"] is None
    assert seen["script"] is False and seen["camera"] == "front"
    assert seen["box_pos"] == pytest.approx((0.33, -0.04, grasp.TABLE_HEIGHT + grasp.BOX_SIZE[2] / 2))


def test_config_file_then_command_line(tmp_path):
    cfg = tmp_path / "grasp.yml"
    cfg.write_text("mass: 1.2\nsize: [0.1, 0.2, 0.1]\nposition: [0.34, 0.02]\nvideo: false\nduration: 9\n")
    o = options("--config", str(cfg), "--mass", "0.8")
    assert o.mass == 0.8                        # the command line wins
    assert o.size == (0.1, 0.2, 0.1) and o.position == (0.34, 0.02) and o.video is False and o.duration == 9.0


def test_seed_draws_the_campaign_box_and_given_options_win():
    drawn = grasp.draw_box(7)
    assert grasp.draw_box(7) == drawn and grasp.draw_box(8) != drawn
    o = options("--seed", "7")
    assert (o.mass, o.size, o.position, o.yaw, o.friction) == (drawn["mass"], drawn["size"], drawn["position"],
                                                               drawn["yaw"], drawn["friction"])
    assert options("--seed", "7", "--mass", "0.3").mass == 0.3
    # every drawn box lies on the table, clear of the resting hands
    for seed in range(500):
        box = grasp.draw_box(seed)
        grasp.GraspOptions(**box).validated()
        assert grasp.box_clear_of_hands(box["position"], box["size"], box["yaw"], margin=0.0), seed


def test_the_hands_at_rest_bound_the_mujoco_hands_and_a_box_inside_one_touches_the_robot():
    b = backend_for(grasp.GraspOptions())
    m, d = b.model, b.data
    for side, (lo, hi) in zip("lr", grasp.HANDS_AT_REST):
        for part in ("hand", "wrist_1", "forearm"):
            g = m.geom(f"{side}_{part}_collision").id
            c, h = m.geom_aabb[g][:3], m.geom_aabb[g][3:]
            R, p = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
            corners = np.array([p + R @ (c + h * [sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            assert np.all(corners.min(axis=0) >= np.array(lo) - 1e-3) and np.all(corners.max(axis=0) <= np.array(hi) + 1e-3)
    inside = grasp.GraspOptions(position=(0.30, -0.15))
    assert not grasp.box_clear_of_hands(inside.position, inside.size, inside.yaw)
    assert grasp.PhysicalProbe(backend_for(inside)).read()["on_robot"]
    assert not grasp.PhysicalProbe(b).read()["on_robot"]      # the default box is clear


@pytest.mark.parametrize("argv,message", [
    (["--mass", "0"], r"argument --mass: expected a number > 0 and <= 50 \[kg\], got '0'"),
    (["--mass", "heavy"], r"argument --mass: expected a number > 0 and <= 50 \[kg\], got 'heavy'"),
    (["--size", "0.1,0.2"], r"argument --size: expected 3 comma-separated numbers x,y,z \[m\], got '0.1,0.2'"),
    (["--size", "0.1,0.2,1"], r"argument --size: x,y,z: expected a number >= 0.03 and <= 0.4 \[m\], got '1'"),
    (["--position", "0.9,0"], r"position: the box at \(0.9, 0\) m .* is not on the table top"),
    (["--position", "0.24,0"], r"footprint spans x 0.180..0.300"),
    (["--yaw", "nan"], r"argument --yaw: expected a number >= -3.14159 and <= 3.14159 \[rad\], got 'nan'"),
    (["--friction", "-1"], r"argument --friction: expected a number > 0 and <= 5, got '-1'"),
    (["--duration", "0"], r"argument --duration: expected a number > 0 and <= 3600 \[s\], got '0'"),
    (["--seed", "-2"], r"argument --seed: expected a whole number >= 0, got -2"),
    (["--camera", "ceiling"], r"argument --camera: unknown camera 'ceiling'; cameras: .*robot"),
    (["--config", "/nonexistent/g.yml"], r"--config /nonexistent/g.yml: no such file"),
])
def test_bad_options_are_one_line_usage_errors(argv, message, capsys):
    import re
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "grasp", *argv])
    assert e.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert re.search(message, last), last


@pytest.mark.parametrize("text,message", [
    ("mas: 1\n", r"--config .*: unknown key 'mas'; known: mass, size"),
    ("mass: -1\n", r"--config .*: mass: expected a number > 0"),
    ("video: 3\n", r"--config .*: video: expected true or false, got 3"),
    ("- 1\n- 2\n", r"--config .*: expected a mapping of options, got list"),
    ("mass: [1\n", r"--config .*: not valid YAML \(line 2\)"),
])
def test_bad_config_files_are_one_line_usage_errors(text, message, tmp_path):
    import re
    cfg = tmp_path / "bad.yml"
    cfg.write_text(text)
    p = subprocess.run([sys.executable, "-m", "dshumanoid", "run", "grasp", "--config", str(cfg)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert re.search(message, p.stderr.strip().splitlines()[-1]), p.stderr


def test_grasp_options_are_refused_for_another_scenario(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "model", "--mass", "2"])
    assert e.value.code == 2
    assert "--mass is for the grasp scenario, not 'model'" in capsys.readouterr().err


def test_the_robot_camera_frames_the_whole_robot():
    """MuJoCo's segmentation rendering of the first frame: the robot's pixels span >= 60 % of the
    frame height, touch no frame edge (nothing cut off), and both feet and shins are visible
    (the table does not hide the legs)."""
    from dshumanoid.sim import _gl
    _gl.configure_gl()
    import mujoco

    from dshumanoid.sim.render import make_renderer

    b = backend_for(grasp.GraspOptions())
    m = b.model
    W, H = 480, 360            # the scenario's video
    r = make_renderer(m, W, H)
    try:
        r.enable_segmentation_rendering()
        r.update_scene(b.data, camera="robot")
        seg = r.render()
    finally:
        r.close()
    ids, types = seg[..., 0], seg[..., 1]
    body = np.where(types == int(mujoco.mjtObj.mjOBJ_GEOM), m.geom_bodyid[np.clip(ids, 0, m.ngeom - 1)], -1)
    robot = np.isin(body, b.world.robot_body_ids("icub"))
    rows, cols = np.flatnonzero(robot.any(axis=1)), np.flatnonzero(robot.any(axis=0))
    assert (rows[-1] - rows[0] + 1) / H >= 0.60, (rows[0], rows[-1])
    assert rows[0] > 0 and rows[-1] < H - 1 and cols[0] > 0 and cols[-1] < W - 1
    for link in ("l_foot", "r_foot", "l_lower_leg", "r_lower_leg", "head"):
        assert (body == m.body(link).id).sum() > 30, link


def test_a_short_run_writes_success_and_failure_mode(tmp_path):
    p = subprocess.run([sys.executable, "-m", "dshumanoid", "run", "grasp", "--out", str(tmp_path), "--no-video",
                        "--duration", "1", "--mass", "0.7"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    m = json.loads((tmp_path / "grasp_metrics.json").read_text())
    assert m["success"] is False and m["failure_mode"] == "not_reached"   # 1 s: the hands are still on their way
    assert m["options"]["mass"] == 0.7 and m["box"]["mass_kg"] == 0.7
    for key in ("box_held_s", "box_lift_while_held_m", "box_max_tilt_while_held_rad", "squeeze_contact_N",
                "min_com_margin_m", "real_time_factor", "real_time_factor_without_rendering", "reachable"):
        assert key in m, key
    assert m["reachable"] is True and m["min_com_margin_m"] > 0
    assert not (tmp_path / "grasp.mp4").exists()
    assert "FAILED: not_reached" in p.stdout, p.stdout


@pytest.mark.parametrize("move, message", [
    (("hover", 1.0, (0, 0, 0), 1.0), r"moves: unknown phase 'hover'"),
    (("hold", 1.0, (0, 0), 1.0), r"moves: delta must be 3 finite numbers \[m\], got \(0, 0\)"),
    (("hold", 1.0, (0, 0, 0), 0.0), r"moves: duration must be > 0 \[s\], got 0.0"),
    (("hold", 1.0), r"moves: each move is \(phase, delay \[s\], delta \(3,\) \[m\], duration \[s\]\[, keep\]\)"),
    (("hold", 1.0, (0, 0, 0), 1.0, "maybe"),
     r"moves: keep must be True, False or 'if_unreachable', got 'maybe'"),
], ids=["phase", "delta", "duration", "length", "keep"])
def test_a_bad_move_is_named_before_the_run(move, message):
    with pytest.raises(ValueError, match=message):
        grasp.run(1.0, script=False, moves=[move])
