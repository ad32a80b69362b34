"""Fuzzed URDFs: random valid trees must load with the right mass and joints; broken topology,
bad numbers and hostile XML must give a ValueError, never a crash, a hang or a silent model."""
import math

from hypothesis import given, strategies as st

from fuzz_harness import judge

GOOD_NUMBER = st.floats(0.05, 5.0)
BAD_NUMBERS = st.sampled_from(["nan", "inf", "-inf", "1.0kg", "1e999", "", "0x10", "--1", "1,5"])


@st.composite
def link_xml(draw, name, mass=None, inertia=None):
    if draw(st.booleans()) and mass is None and inertia is None:
        return f'<link name="{name}"/>', 0.0  # a massless frame
    m = draw(GOOD_NUMBER) if mass is None else mass
    i = inertia or (lambda a, b, c: (a, b, c))(*sorted([draw(GOOD_NUMBER) for _ in range(3)]))
    if inertia is None:  # principal moments obeying the triangle inequality: c <= a + b
        a, b, c = i
        i = (a, b, min(c, a + b))
    ixx, iyy, izz = i
    return (f'<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="{m}"/>'
            f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>'), m


def joint_xml(name, parent, child, jtype, limit=None):
    lim = limit if limit is not None else ('<limit lower="-1" upper="1" effort="10" velocity="2"/>'
                                           if jtype in ("revolute", "prismatic") else "")
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>{lim}</joint>')


def robot(body):
    return f'<?xml version="1.0"?><robot name="fuzz">{body}</robot>'


@st.composite
def valid_tree(draw):
    n = draw(st.integers(1, 12))
    parents = [None] + [draw(st.integers(0, k - 1)) for k in range(1, n)]
    body, mass, movable = [], 0.0, 0
    for k in range(n):
        xml, m = draw(link_xml(f"l{k}"))
        body.append(xml)
        mass += m
    for k in range(1, n):
        jtype = draw(st.sampled_from(["revolute", "prismatic", "fixed", "continuous"]))
        movable += jtype != "fixed"
        body.append(joint_xml(f"j{k}", f"l{parents[k]}", f"l{k}", jtype))
    order = draw(st.permutations(range(len(body))))  # element order must not matter
    return robot("".join(body[i] for i in order)), mass, movable, n


@given(valid_tree())
def test_random_trees_load_with_their_mass_and_joints(worker, tree):
    text, mass, movable, n = tree
    a = judge(worker.run({"kind": "urdf", "text": text}), {"text": text})
    if a["status"] == "error":  # a valid tree may only be refused when it has no mass at all
        assert mass == 0.0, a
        return
    assert math.isclose(a["mass"], mass, rel_tol=1e-9, abs_tol=1e-12), (a, mass)
    assert a["njoints"] == movable and a["links_in_tree"] == n and a["finite"], a


@st.composite
def broken_topology(draw):
    n = draw(st.integers(2, 8))
    links = [draw(link_xml(f"l{k}"))[0] for k in range(n)]
    joints = [joint_xml(f"j{k}", f"l{k - 1}", f"l{k}", "fixed") for k in range(1, n)]
    kind = draw(st.sampled_from(["self_loop", "cycle", "two_parents", "disconnected", "unknown_link", "duplicate_link"]))
    if kind == "self_loop":
        k = draw(st.integers(0, n - 1))
        joints.append(joint_xml("jx", f"l{k}", f"l{k}", "fixed"))
    elif kind == "cycle":
        joints.append(joint_xml("jx", f"l{n - 1}", "l0", "fixed"))
    elif kind == "two_parents":
        k = draw(st.integers(1, n - 1))
        joints.append(joint_xml("jx", f"l{(k + 1) % n}", f"l{k}", "fixed"))
    elif kind == "disconnected":
        links.append(draw(link_xml("island"))[0])
    elif kind == "unknown_link":
        joints.append(joint_xml("jx", "l0", "nowhere", "fixed"))
    else:
        links.append(links[0])
    return robot("".join(links + joints)), kind


@given(broken_topology())
def test_broken_topology_is_refused(worker, case):
    text, kind = case
    a = judge(worker.run({"kind": "urdf", "text": text}), {"text": text, "broken": kind})
    assert a["status"] == "error", f"{kind} accepted: {a}"


@st.composite
def bad_numbers(draw):
    field = draw(st.sampled_from(["mass", "ixx", "izz", "origin", "limit_velocity", "limit_effort", "limit_lower",
                                  "axis", "negative_mass", "negative_inertia", "triangle", "negative_velocity",
                                  "box_size"]))
    value = draw(BAD_NUMBERS)
    mass, ixx, izz, origin, lim = "1", "0.1", "0.1", "0 0 0.2", dict(lower="-1", upper="1", effort="10", velocity="2")
    axis, geom = "0 0 1", ""
    if field == "mass":
        mass = value
    elif field == "ixx":
        ixx = value
    elif field == "izz":
        izz = value
    elif field == "origin":
        origin = f"0 {value} 0"
    elif field == "axis":
        axis = f"0 0 {value}"
    elif field.startswith("limit_"):
        lim[field[6:]] = value
    elif field == "negative_mass":
        mass = str(-draw(GOOD_NUMBER))
    elif field == "negative_inertia":
        ixx = str(-draw(GOOD_NUMBER))
    elif field == "triangle":  # izz > ixx + iyy: no rigid body has these moments
        izz = "0.5"
    elif field == "negative_velocity":
        lim["velocity"] = str(-draw(GOOD_NUMBER))
    elif field == "box_size":
        geom = f'<collision><geometry><box size="0.1 {-draw(GOOD_NUMBER)} 0.1"/></geometry></collision>'
    link = (f'<link name="arm"><inertial><mass value="{mass}"/><inertia ixx="{ixx}" iyy="0.1" izz="{izz}" '
            f'ixy="0" ixz="0" iyz="0"/></inertial>{geom}</link>')
    limit = "<limit " + " ".join(f'{k}="{v}"' for k, v in lim.items()) + "/>"
    joint = (f'<joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>'
             f'<origin xyz="{origin}"/><axis xyz="{axis}"/>{limit}</joint>')
    base = '<link name="base"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    return robot(base + link + joint), f"{field}={value}"


@given(bad_numbers())
def test_bad_numbers_are_refused(worker, case):
    text, what = case
    a = judge(worker.run({"kind": "urdf", "text": text}), {"text": text, "bad": what})
    assert a["status"] == "error", f"{what} accepted: {a}"


@st.composite
def hostile_xml(draw):
    kind = draw(st.sampled_from(["deep", "chain", "entities", "bad_utf8", "truncated", "garbage"]))
    if kind == "deep":
        d = draw(st.integers(5_000, 100_000))
        return robot("<link name='a'>" + "<x>" * d + "</x>" * d + "</link>"), kind
    if kind == "chain":  # deeper than any robot: loads or is refused with the depth limit, no crash
        n = draw(st.integers(3_000, 8_000))
        body = "".join(f'<link name="l{k}"/>' for k in range(n))
        body += "".join(joint_xml(f"j{k}", f"l{k - 1}", f"l{k}", "fixed") for k in range(1, n))
        return robot(body), kind
    if kind == "entities":
        lol = '<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">' + "".join(
            f'<!ENTITY a{k} "{("&a;" if k == 0 else f"&a{k - 1};") * 10}">' for k in range(8)) + "]>"
        return lol + '<robot name="x"><link name="&a7;"/></robot>', kind
    if kind == "bad_utf8":
        return b'<robot name="x"><link name="\xff\xfe"/><link name="b"/></robot>'.decode("utf-8", "surrogateescape"), kind
    if kind == "truncated":
        text, *_ = draw(valid_tree())
        return text[: draw(st.integers(1, max(1, len(text) - 1)))], kind
    return draw(st.text(max_size=200)), kind


@given(hostile_xml())
def test_hostile_xml_never_crashes(worker, case):
    text, kind = case
    a = judge(worker.run({"kind": "urdf", "text": text}), {"text": text[:300], "hostile": kind})
    if kind in ("deep", "entities", "bad_utf8", "truncated"):
        assert a["status"] == "error", f"{kind} accepted: {a}"
