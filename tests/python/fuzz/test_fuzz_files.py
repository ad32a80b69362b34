"""Fuzzed settings, robot-description and LPV-DS model files: a ValueError naming the problem or a
model that works (finite velocities, settings that round-trip), never a crash or a hang."""
from hypothesis import given, strategies as st

from fuzz_harness import judge

SETTING_KEYS = ["dt", "ik_iterations", "feasibility_iterations", "check_period", "reach_tolerance", "grasp_time",
                "lift_height", "hold_admittance", "max_pull", "closing_rate", "approach_offset", "box_size", "auto_grasp",
                "F_max", "k_F", "k_G", "max_offset", "bogus"]
SCALARS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10**6, 10**6).map(str),
                    st.sampled_from(["true", "false", "yes", "'0.01'", "~", "[]", "{}", "[0.1, 0.1, 0.1]",
                                     "[0.1, -1, 0.1]", "[1, 2]", ".nan", "-.inf", "1e999", "0x10", "!!str 3"]),
                    st.text(max_size=12).map(lambda t: '"' + t.replace('"', "").replace("\\", "") + '"'))


@st.composite
def settings_doc(draw):
    lines = [f"{draw(st.sampled_from(SETTING_KEYS))}: {draw(SCALARS)}" for _ in range(draw(st.integers(0, 6)))]
    doc = "\n".join(lines) + "\n"
    if draw(st.booleans()):  # raw noise and broken structure
        doc = draw(st.sampled_from(["", "- a\n- b\n", "dt: [\n", "{", "dt: {a: 1}\n", ":\n", "dt: 0.01\ndt: 0.02\n"])) + doc
    return doc


@given(settings_doc())
def test_settings_documents(worker, doc):
    a = judge(worker.run({"kind": "settings_yaml", "text": doc}), {"text": doc})
    if a["status"] == "ok":
        assert a["round_trip"], a


@given(st.dictionaries(st.sampled_from(["name", "base_frame", "imu_frame", "pelvis_frame", "base_forward", "feet",
                                        "hands", "bogus"]),
                       st.one_of(SCALARS, st.just("{left: {frame: l_sole}, right: {frame: r_sole}}"),
                                 st.just("{left: {frame: 3}}"), st.just("[0, 1, 0]")), max_size=5))
def test_robot_description_documents(worker, fields):
    doc = "".join(f"{k}: {v}\n" for k, v in fields.items())
    judge(worker.run({"kind": "description_yaml", "text": doc}), {"text": doc})


GOOD_LPVDS = """name: fuzz
K: 2
M: 2
Priors: [0.5, 0.5]
Mu: [1.0, 0.0, 0.0, 1.0]
Sigma: [1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]
A: [-1.0, 0.0, 0.0, -1.0, -2.0, 0.0, 0.0, -2.0]
attractor: [0.0, 0.0]
"""


@st.composite
def lpvds_doc(draw):
    lines = GOOD_LPVDS.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.integers(0, len(lines) - 1))
        key = lines[k].split(":")[0]
        how = draw(st.sampled_from(["value", "drop", "duplicate", "number"]))
        if how == "value":
            lines[k] = f"{key}: {draw(SCALARS)}"
        elif how == "drop":
            lines[k] = ""
        elif how == "duplicate":
            lines.append(lines[k])
        else:  # one entry of a list replaced
            head, _, rest = lines[k].partition(": ")
            if rest.startswith("["):
                items = rest.strip("[]").split(", ")
                items[draw(st.integers(0, len(items) - 1))] = draw(SCALARS)
                lines[k] = f"{head}: [{', '.join(items)}]"
    return "\n".join(lines) + "\n"


@given(lpvds_doc())
def test_lpvds_model_files(worker, doc):
    a = judge(worker.run({"kind": "lpvds_yaml", "text": doc}), {"text": doc})
    if a["status"] == "ok":
        assert a["finite"], a
