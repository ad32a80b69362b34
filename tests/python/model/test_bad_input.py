"""Every bad input gives a ValueError naming the file, element, index or value."""
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models

LINK = '<link name="{n}"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>{extra}</link>'
JOINT = '<joint name="{n}" type="{t}"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/>{limit}</joint>'
LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="2"/>'


def urdf(tmp_path, body, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?><robot name="toy">{body}</robot>')
    return path


def two_links(joint_type="revolute", limit=LIMIT, extra=""):
    return (LINK.format(n="base", extra="") + LINK.format(n="arm", extra=extra)
            + JOINT.format(n="shoulder", t=joint_type, p="base", c="arm", limit=limit))


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.urdf.* does not exist"):
        dsh.RobotModel.from_urdf(tmp_path / "nowhere.urdf")


def test_malformed_xml(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x"><link name="a"></robot')
    with pytest.raises(ValueError, match="broken.urdf.*malformed XML at line 1, column"):
        dsh.RobotModel.from_urdf(path)


def test_two_roots(tmp_path):
    body = LINK.format(n="a", extra="") + LINK.format(n="b", extra="")
    with pytest.raises(ValueError, match=r"robot.urdf.*(root|Two).*\b(a|b)\b"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, body))


def test_revolute_joint_without_limits(tmp_path):
    with pytest.raises(ValueError, match="robot.urdf.*shoulder"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, two_links(limit="")))


def test_unsupported_joint_type(tmp_path):
    with pytest.raises(ValueError, match="shoulder.*floating"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, two_links("floating", limit="")))


def test_unknown_locked_joint(tmp_path):
    with pytest.raises(ValueError, match="elbow.*does not exist"):
        dsh.RobotModel.from_urdf(urdf(tmp_path, two_links()), locked_joints={"elbow": 0.0})


def test_unresolvable_mesh_only_fails_when_geometry_is_requested(tmp_path):
    mesh = '<collision><geometry><mesh filename="package://nopkg/meshes/arm.stl"/></geometry></collision>'
    model = dsh.RobotModel.from_urdf(urdf(tmp_path, two_links(extra=mesh)))
    assert model.njoints == 1
    with pytest.raises(ValueError, match="link 'arm' collision 0.*package://nopkg/meshes/arm.stl"):
        model.collision_geometry()


def test_relative_mesh_resolves_next_to_the_urdf(tmp_path):
    (tmp_path / "arm.stl").write_text("solid arm\nendsolid arm\n")
    mesh = '<collision><geometry><mesh filename="arm.stl"/></geometry></collision>'
    model = dsh.RobotModel.from_urdf(urdf(tmp_path, two_links(extra=mesh)))
    (g,) = model.collision_geometry()
    assert g["mesh_path"] == str(tmp_path / "arm.stl")


@pytest.fixture(scope="module")
def icub_and_data():
    model = models.load_icub()
    return model, model.create_data()


def test_configuration_of_wrong_size(icub_and_data):
    model, data = icub_and_data
    with pytest.raises(ValueError, match="size 38, expected nq = 39"):
        dsh.forward_kinematics(model, data, np.zeros(38))


def test_configuration_with_nan_names_index_and_joint(icub_and_data):
    model, data = icub_and_data
    q = model.neutral()
    q[7 + model.joint_id("l_knee")] = np.nan
    with pytest.raises(ValueError, match=r"q\[10\].*l_knee.*nan"):
        dsh.forward_kinematics(model, data, q)


def test_unnormalised_base_quaternion(icub_and_data):
    model, data = icub_and_data
    q = model.neutral()
    q[3:7] = [1.0, 0.1, 0.0, 0.0]
    with pytest.raises(ValueError, match="base quaternion.*norm 1.00499"):
        dsh.forward_kinematics(model, data, q)


def test_unknown_frame_suggests_the_closest(icub_and_data):
    model, data = icub_and_data
    dsh.forward_kinematics(model, data, model.neutral())
    with pytest.raises(ValueError, match="unknown frame 'l_hadn'.*closest: 'l_hand'"):
        dsh.frame_placement(model, data, "l_hadn")
    with pytest.raises(ValueError, match=r"frame index must be in \[0, \d+\], got 9999"):
        dsh.frame_jacobian(model, data, 9999)
    with pytest.raises(ValueError, match=r"frame index must be in \[0, \d+\], got -1"):
        dsh.frame_placement(model, data, -1)
    # True is not frame 1 (issue 11); a NumPy integer is an index like an int
    with pytest.raises(TypeError, match=r"frame must be a frame name \(str\) or index \(int\), got True"):
        dsh.frame_placement(model, data, True)
    np.testing.assert_array_equal(dsh.frame_placement(model, data, np.int64(3)), dsh.frame_placement(model, data, 3))


def test_kinematics_before_forward_kinematics(icub_and_data):
    model, _ = icub_and_data
    with pytest.raises(RuntimeError, match="forward_kinematics"):
        dsh.frame_placement(model, model.create_data(), "l_hand")


def test_data_of_another_model(icub_and_data, tmp_path):
    model, _ = icub_and_data
    toy = dsh.RobotModel.from_urdf(urdf(tmp_path, two_links()))
    with pytest.raises(ValueError, match="another model"):
        dsh.forward_kinematics(model, toy.create_data(), model.neutral())


# ---------------------------------------------------------------- URDF files that crashed or misled (issue 11)
# Each file is loaded in a fresh interpreter, so that a segfault or a stack overflow fails its test.

LOADERS = {
    "from_urdf": "import dshumanoid as dsh; dsh.RobotModel.from_urdf(sys.argv[1])",
    # the sim's read_urdf (dshumanoid.sim.icub_mujoco) goes through this one
    "read_urdf_tree": "from dshumanoid._core.model import read_urdf_tree; read_urdf_tree(sys.argv[1])",
}
SIM_READ_URDF = "from dshumanoid.sim.icub_mujoco import read_urdf; read_urdf(sys.argv[1])"
CHILD = """import sys
try:
    {load}
except Exception as e:
    print(type(e).__name__ + ": " + str(e))
else:
    print("loaded")
"""


def load_in_subprocess(path, loader="from_urdf"):
    """'loaded', or '<exception type>: <message>' of loading path with loader in a new interpreter."""
    result = subprocess.run([sys.executable, "-c", CHILD.format(load=LOADERS.get(loader, loader)), str(path)],
                            capture_output=True, text=True, timeout=300,
                            env={**os.environ, "PYTHONIOENCODING": "utf-8"})
    assert result.returncode == 0, f"{loader} crashed (exit code {result.returncode}): {result.stderr[-2000:]}"
    return result.stdout.strip()


def inertial_link(n, mass="1", ixx="0.1", iyy="0.1", izz="0.1", extra=""):
    return (f'<link name="{n}"><inertial><mass value="{mass}"/><inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" '
            f'ixy="0" ixz="0" iyz="0"/></inertial>{extra}</link>')


def fixed(n, p, c):
    return f'<joint name="{n}" type="fixed"><parent link="{p}"/><child link="{c}"/></joint>'


def chain(n):
    """Links l0 ... ln joined by n revolute joints j0 ... j(n-1)."""
    return "".join(LINK.format(n=f"l{i}", extra="") for i in range(n + 1)) + "".join(
        JOINT.format(n=f"j{i}", t="revolute", p=f"l{i}", c=f"l{i + 1}", limit=LIMIT) for i in range(n))


def arm(extra="", **inertial):
    """base -- fixed joint -- arm, the arm with the given inertial values and extra elements."""
    return LINK.format(n="base", extra="") + inertial_link("arm", extra=extra, **inertial) + fixed("j", "base", "arm")


def shoulder(lower="-1", upper="1", effort="10", velocity="2", extra=""):
    limit = f'<limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="{velocity}"/>{extra}'
    return two_links(limit=limit)


def geometry(kind, shape):
    return arm(extra=f"<{kind}><geometry>{shape}</geometry></{kind}>")


# Inputs that crashed the process (or recursed through the tree), through both loaders.
CRASHES = {
    "self_loop": (two_links() + fixed("loop", "arm", "arm"),
                  r"joint 'loop' has link 'arm' as both parent and child \(a self-loop"),
    "cycle": (LINK.format(n="base", extra="") + LINK.format(n="a", extra="") + LINK.format(n="b", extra="")
              + fixed("j0", "base", "a") + fixed("j1", "a", "b") + fixed("j2", "b", "a"),
              r"the joints form a cycle: 'a' -\(j1\)-> 'b' -\(j2\)-> 'a'"),
    "cycle_apart_from_the_root": (LINK.format(n="base", extra="") + LINK.format(n="a", extra="")
                                  + LINK.format(n="b", extra="") + fixed("j1", "a", "b") + fixed("j2", "b", "a"),
                                  r"the joints form a cycle: 'a' -\(j1\)-> 'b' -\(j2\)-> 'a'"),
    "chain_of_7000_links": (chain(7000), r"the chain from root link 'l0' to link 'l1001' is more than 1000 joints long, "
                                         r"the limit \(far above any robot"),
    "100000_nested_elements": (LINK.format(n="base", extra="") + "<gazebo>" + "<a>" * 100000 + "</a>" * 100000
                               + "</gazebo>", r"XML elements nested deeper than 100 levels at line 1, column \d+"),
}


@pytest.mark.parametrize("loader", sorted(LOADERS))
@pytest.mark.parametrize("case", sorted(CRASHES))
def test_crash_cases_are_clear_errors(tmp_path, case, loader):
    body, message = CRASHES[case]
    out = load_in_subprocess(urdf(tmp_path, body), loader)
    assert out.startswith("ValueError: URDF '") and "robot.urdf" in out, out
    assert re.search(message, out), out


# Inputs that loaded silently wrong, or failed with an unclear message.
MISLEADING = {
    # before: c added below both parents, the robot weighing 5 kg for its 4 links of 1 kg
    "two_parents": (LINK.format(n="base", extra="") + LINK.format(n="a", extra="") + LINK.format(n="b", extra="")
                    + LINK.format(n="c", extra="") + fixed("j_a", "base", "a") + fixed("j_b", "base", "b")
                    + fixed("a_c", "a", "c") + fixed("b_c", "b", "c"),
                    r"link 'c' has two parents: joint 'a_c' \(from link 'a'\) and joint 'b_c' \(from link 'b'\)"),
    "disconnected_link": (two_links() + LINK.format(n="stray", extra=""),
                          r"2 root links \(links that are no joint's child\): 'base', 'stray'"),
    # before: urdfdom logged "Could not parse inertial" and the link became massless
    "mass_nan": (arm(mass="nan"), r"Inertial: mass \[nan\] is not a float; Could not parse inertial element for Link \[arm\]"),
    "mass_with_unit": (arm(mass="1.0kg"), r"mass \[1\.0kg\] is not a float; Could not parse inertial element for Link \[arm\]"),
    "mass_overflow": (arm(mass="1e999"), r"mass \[1e999\] is not a float; Could not parse inertial element for Link \[arm\]"),
    "inertia_nan": (arm(ixx="nan"), r"inertia element ixx is not a valid double; Could not parse inertial element for Link \[arm\]"),
    "box_with_unit": (geometry("visual", '<box size="1 1 1kg"/>'), r"\[1kg\].*Could not parse visual element for Link \[arm\]"),
    "negative_mass": (arm(mass="-1"), r"link 'arm' <inertial>: mass -1 is negative"),
    "mass_0_with_inertia": (arm(mass="0"), r"link 'arm' <inertial>: mass 0 with a nonzero inertia \(a massless frame"),
    "inertia_not_positive_definite": (arm(ixx="-0.1"), r"link 'arm' <inertial>: the inertia is not positive-definite "
                                                       r"\(principal moments -0.1 0.1 0.1 kg.m\^2\)"),
    "point_mass": (arm(ixx="0", iyy="0", izz="0"), r"the inertia is not positive-definite \(principal moments 0 0 0"),
    "inertia_triangle_inequality": (arm(izz="0.5"), r"link 'arm' <inertial>: the inertia violates the triangle inequality "
                                                    r"\(principal moments 0.1 0.1 0.5: 0.1 \+ 0.1 < 0.5\)"),
    "overflowing_inertia": (arm(mass="1e300").replace("<mass", '<origin xyz="1e10 0 0"/><mass'),
                            r"body 'base': mass, centre of mass or inertia overflow \(mass 1e\+300\)"),
    # before: a negative velocity limit froze the joint while the IK said converged
    "negative_velocity_limit": (shoulder(velocity="-2"), r"joint 'shoulder' <limit> velocity -2 is negative"),
    "negative_effort_limit": (shoulder(effort="-10"), r"joint 'shoulder' <limit> effort -10 is negative"),
    "lower_above_upper": (shoulder(lower="1", upper="-1"), r"joint 'shoulder' has lower limit 1 above upper limit -1"),
    "negative_damping": (shoulder(extra='<dynamics damping="-1"/>'),
                         r"joint 'shoulder' <dynamics> damping -1 must be finite and non-negative"),
    "negative_box": (geometry("collision", '<box size="-0.1 0.1 0.1"/>'),
                     r"link 'arm' collision 0: box size -0.1 0.1 0.1 must be finite and non-negative"),
    "negative_cylinder": (geometry("collision", '<cylinder radius="-0.1" length="1"/>'),
                          r"link 'arm' collision 0: cylinder radius -0.1 must be finite and non-negative"),
    "negative_sphere": (geometry("visual", '<sphere radius="-1"/>'),
                        r"link 'arm' visual 0: sphere radius -1 must be finite and non-negative"),
    "zero_mesh_scale": (geometry("visual", '<mesh filename="arm.stl" scale="0 1 1"/>'),
                        r"link 'arm' visual 0: mesh scale 0 1 1 must be finite and nonzero"),
}


@pytest.mark.parametrize("case", sorted(MISLEADING))
def test_misleading_cases_are_clear_errors(tmp_path, case):
    body, message = MISLEADING[case]
    out = load_in_subprocess(urdf(tmp_path, body))
    assert out.startswith("ValueError: URDF '") and "robot.urdf" in out, out
    assert re.search(message, out), out


def test_the_tree_reader_gives_the_same_errors(tmp_path):
    """read_urdf_tree (the sim's reader) shares the loader's checks: the same message for every case."""
    from dshumanoid._core.model import read_urdf_tree

    for case, (body, _) in MISLEADING.items():
        path = urdf(tmp_path, body, f"{case}.urdf")
        with pytest.raises(ValueError) as from_urdf:
            dsh.RobotModel.from_urdf(path)
        with pytest.raises(ValueError) as tree:
            read_urdf_tree(str(path))
        assert str(tree.value) == str(from_urdf.value), case


def test_the_sims_read_urdf_gives_the_loaders_error(tmp_path):
    pytest.importorskip("mujoco")
    out = load_in_subprocess(urdf(tmp_path, CRASHES["cycle"][0]), SIM_READ_URDF)
    assert re.fullmatch(r"ValueError: cannot read URDF .*robot.urdf: URDF '.*robot.urdf': the joints form a cycle: "
                        r"'a' -\(j1\)-> 'b' -\(j2\)-> 'a' \(a URDF is a tree\)", out), out


def test_invalid_utf8_is_a_value_error_with_its_position(tmp_path):
    # before: UnicodeDecodeError (a ValueError too) from the message holding the raw name
    path = tmp_path / "robot.urdf"
    data = (b'<robot name="toy">' + LINK.format(n="base", extra="").encode() + b'<link name="ar\xffm"/>'
            + JOINT.format(n="j", t="fixed", p="base", c="ar\xffm", limit="").encode("latin-1") + b"</robot>")
    path.write_bytes(data)
    out = load_in_subprocess(path)
    column = data.index(b"\xff") + 1  # all ASCII before it
    assert re.fullmatch(rf"ValueError: URDF '.*robot.urdf': invalid UTF-8 byte \\xFF at line 1, column {column}, "
                        r"after '.*</link><link name=\"ar' \(a URDF must be UTF-8\)", out), out


def test_a_dtd_entity_bomb_is_refused(tmp_path):
    # before: "Could not find the 'robot' element"
    path = tmp_path / "robot.urdf"
    path.write_text('<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa">'
                    + "".join(f'<!ENTITY {b} "' + f"&{a};" * 10 + '">' for a, b in zip("abcdefgh", "bcdefghi"))
                    + ']>\n<robot name="&i;">' + two_links() + "</robot>")
    out = load_in_subprocess(path)
    assert "ValueError: URDF" in out and "robot.urdf': the declaration '<!DOCTYPE' at line 2, column 1 is refused" in out, out


def test_a_chain_at_the_depth_limit_loads(tmp_path):
    assert load_in_subprocess(urdf(tmp_path, chain(1000))) == "loaded"


def test_massless_frames_are_accepted(tmp_path):
    """A link without <inertial>, or with mass 0 and a zero inertia, is a frame (sites in the sim)."""
    from dshumanoid._core.model import read_urdf_tree

    body = two_links() + '<link name="tip"/>' + fixed("to_tip", "arm", "tip") + inertial_link(
        "marker", mass="0", ixx="0", iyy="0", izz="0") + fixed("to_marker", "arm", "marker")
    model = dsh.RobotModel.from_urdf(urdf(tmp_path, body))
    assert model.total_mass == 2.0 and {"tip", "marker"} <= set(model.frame_names)
    masses = {link["name"]: link["mass"] for link in read_urdf_tree(str(tmp_path / "robot.urdf"))["links"]}
    assert masses == {"base": 1.0, "arm": 1.0, "tip": 0.0, "marker": 0.0}


def test_icub_frames_without_inertial_still_load(icub_urdf):
    from dshumanoid._core.model import read_urdf_tree

    root = ET.parse(icub_urdf).getroot()
    frames = {link.get("name") for link in root.findall("link") if link.find("inertial") is None}
    assert len(frames) == 174  # sole, F/T, DH, IMU and skin frames of iCubGazeboV2_5
    tree = read_urdf_tree(str(icub_urdf))
    assert {link["name"] for link in tree["links"] if link["mass"] == 0.0} == frames
    model = models.load_icub()
    assert frames <= set(model.frame_names)
